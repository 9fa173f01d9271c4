"""Writing a :class:`~transgrasp.pipeline.PipelineResult` to a folder (all files atomic)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from transgrasp.core.grasp import GraspGroup
from transgrasp.core.io import atomic_path, atomic_save_json, atomic_save_npy, cv2, write_depth_png
from transgrasp.pipeline import PipelineResult

__all__ = ["ranked_grasps", "write_outputs"]

#: depth PNGs hold metres x this (0.1 mm steps; 6.5 m range).
DEPTH_PNG_SCALE = 10000.0


def ranked_grasps(result: PipelineResult, top_k: int | None = None) -> GraspGroup:
    """All objects' passing grasps, best S_final first, score column = S_final (graspnetAPI layout)."""
    groups = []
    for obj in result.objects:
        if obj.scored is not None and len(obj.scored.order):
            groups.append(obj.scored.ranked(top_k).array)
    if not groups:
        return GraspGroup(frame="cam")
    return GraspGroup(np.concatenate(groups), frame="cam").sort_by_score()


def write_outputs(
    result: PipelineResult,
    out_dir: str | Path,
    *,
    report: bool = True,
    all_objects: bool = False,
    depth_gt_m: np.ndarray | None = None,
    keyframes: list[tuple[str, np.ndarray]] | None = None,
    extra: dict[str, Any] | None = None,
) -> dict[str, Path]:
    """Write result.json, grasps.npy, depth_completed.png, depth_source.png, instances.png (+ report.png/.html)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    doc = result.to_json(depth_scale=DEPTH_PNG_SCALE)
    if all_objects:
        doc["chosen_per_object"] = [
            {**o.scored.record(int(o.scored.order[0])), "object_index": o.index}
            for o in result.objects
            if o.scored is not None and o.chosen is not None
        ]
    if extra:
        doc.update(extra)
    files = {
        "result": out / "result.json",
        "grasps": out / "grasps.npy",
        "depth_completed": out / "depth_completed.png",
        "instances": out / "instances.png",
    }
    atomic_save_npy(files["grasps"], ranked_grasps(result).array)
    depth = np.where(result.depth_completed_m < 65535 / DEPTH_PNG_SCALE, result.depth_completed_m, 0)
    write_depth_png(files["depth_completed"], depth.astype(np.float32), depth_scale=DEPTH_PNG_SCALE)
    with atomic_path(files["instances"], suffix=".png") as tmp:
        cv2().imwrite(str(tmp), result.instances.id_image())
    if result.depth_source_map is not None:
        files["depth_source"] = out / "depth_source.png"
        with atomic_path(files["depth_source"], suffix=".png") as tmp:
            cv2().imwrite(str(tmp), result.depth_source_map.astype(np.uint8))
    if report:
        from transgrasp.report import write_report, write_report_html

        files["report"] = write_report(result, out / "report.png", depth_gt_m=depth_gt_m, keyframes=keyframes or ())
        files["report_html"] = out / "report.html"
    atomic_save_json(files["result"], doc)
    if report:
        write_report_html(files["report"], doc, files["report_html"])
    return files
