"""Raw-top-1 versus refined-top-1 geometric quality over a dataset (paper Table III).

For every vessel instance of every sample: back-project its mask with the chosen depth
(``gt``, ``raw`` sensor depth, or ``completed`` by a depth completer), fit its frame, sample
antipodal candidates (the raw, task-agnostic ranking), refine them, and measure both top-1
grasps against the ground-truth frame from ``meta.json`` (``T_world_cam``, objects'
``T_world_obj``, ``upright``, ``dims``) — or, where a sample carries no poses, against the
frame fitted to its ground-truth depth.

The evaluators sit below the pipeline's floor, so the caller hands in the pipeline's constructor
(``make_pipeline``); the settings the evaluation needs are chosen here.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from transgrasp.core.errors import InputError, TransGraspError
from transgrasp.core.grasp import Grasp
from transgrasp.core.transform import RigidTransform
from transgrasp.evaluation.grasp_quality import approach_error, compare_top1, height_offset, ideal_mode
from transgrasp.geometry import TablePlane, fit_object_frame
from transgrasp.grasp.object import object_cloud
from transgrasp.grasp.refine import RefineConfig, Refusal
from transgrasp.grasp.sampler import SamplerConfig

__all__ = ["GroundTruthObject", "evaluate_grasp_quality", "ground_truth_objects"]

DepthSource = Literal["gt", "raw", "completed"]


@dataclass(frozen=True)
class GroundTruthObject:
    """True frame of one object in the camera frame: ``centroid`` (3,), unit ``axis`` (3,) up, ``up`` (3,)."""

    object_id: int
    centroid: np.ndarray
    axis: np.ndarray
    up: np.ndarray
    upright: bool
    source: str = field(default="meta")


def ground_truth_objects(meta: dict[str, Any]) -> tuple[dict[int, GroundTruthObject], TablePlane | None]:
    """Object frames and the table plane (world z = 0, up +z) from a synthetic ``meta.json``; empty without poses."""
    if "T_world_cam" not in meta:
        return {}, None
    T_world_cam = RigidTransform.from_matrix(np.asarray(meta["T_world_cam"], dtype=np.float64), "cam", "world")
    T_cam_world = T_world_cam.inverse()
    table = TablePlane.from_base_height(0.0, T_world_cam)
    out = {}
    for obj in meta.get("objects", []):
        if "T_world_obj" not in obj:
            continue
        T_world_obj = RigidTransform.from_matrix(np.asarray(obj["T_world_obj"], dtype=np.float64), "obj", "world")
        T_cam_obj = T_cam_world @ T_world_obj
        axis = T_cam_obj.rotation[:, 2]
        dims = obj.get("dims", {})
        if "height_m" in dims:
            local = np.array([0.0, 0.0, float(dims["height_m"]) / 2])
        else:
            local = np.asarray(obj.get("com_obj", [0.0, 0.0, 0.0]), dtype=np.float64)
        centroid = T_cam_obj.apply(local[None])[0]
        up = table.normal
        if axis @ up < 0:
            axis = -axis
        out[int(obj["id"])] = GroundTruthObject(int(obj["id"]), centroid, axis, up, bool(obj.get("upright", True)))
    return out, table


def _model_row(model: Any) -> dict[str, Any] | None:
    """The per-object row's summary of the one-view model: kind, pose, fit quality, IoU, foot, notes (or why there is
    none); None when no model was attempted."""
    if model is None:
        return None
    d = model.to_dict()
    if d.get("model") is None:
        return {"kind": None, "code": d.get("code"), "reason": d.get("reason")}
    out = {"kind": d["model"], "pose": d.get("pose"), "quality": d.get("quality"), "iou": d.get("iou"),
           "foot_m": d.get("foot_m"), "height_m": d.get("height_m"), "max_radius_m": d.get("max_radius_m"),
           "notes": d.get("notes", [])}
    return out


def evaluate_grasp_quality(
    dataset: Any,
    make_pipeline: Callable[..., Any],
    *,
    depth: DepthSource = "gt",
    completer: Callable[..., np.ndarray] | None = None,
    sampler: SamplerConfig | None = None,
    refine: RefineConfig | None = None,
    test: str = "wilcoxon",
    limit: int = 0,
    progress: Callable[[Iterable[int]], Iterable[int]] | None = None,
    object_model: Literal["revolution", "off"] = "revolution",
) -> dict[str, Any]:
    """Table III over a dataset: ``{"raw": {...}, "refined": {...}, "p_angle", "p_offset", ...}``.

    Every sample goes through the user's :class:`~transgrasp.pipeline.Pipeline` (ground-truth masks of every
    instance, the chosen depth, the bench's true plane), so the table measures the path users run: one-view
    object models where they fit, the per-pixel cloud otherwise.

    Args:
        dataset: a :mod:`transgrasp.datasets` reader (``__len__``, ``__getitem__`` -> Sample).
        make_pipeline: builds the pipeline from :class:`~transgrasp.pipeline.PipelineConfig` fields given as
            keywords (those not given keep their defaults), e.g.
            ``lambda **settings: Pipeline(PipelineConfig(**settings))``.
        depth: which depth the grasp stage sees; the sensor's frame holds the raw depth (``gt``: the true depth,
            the upper bound) — it is what the object models take their evidence from.
        completer: ``completer(rgb, depth_raw_m, edge_map, masks) -> depth_m`` for ``depth="completed"``.
        limit: at most this many samples (0 = all).
        progress: wraps the sample index iterable (e.g. a rich progress bar).
        object_model: 'revolution' (the pipeline's default) or 'off' (the per-pixel cloud only: the ablation).

    Only transparent (vessel) instances are evaluated; distractors are scene. An object
    whose refinement refuses is counted in ``n_refused`` and left out of the paired
    statistics (it has no refined top-1); objects without enough depth are ``n_skipped``.
    The raw top-1 is the generator's best among its own candidates (the refiner's side sweep
    is not part of it); an object where only the sweep found candidates has no raw top-1
    (``n_without_raw``) and counts in ``refined_all`` (every refined top-1) but not in the pairs.
    ``objects`` holds one row per evaluated object: ids, catalogue ``name`` (where the sample's meta has one),
    the ideal mode, the one-view ``model`` (kind, pose, quality, IoU, foot, notes; or its NoModel code and
    reason), and the raw and refined top-1 errors (None where refused).
    """
    from transgrasp.core.frame import RGBDFrame
    from transgrasp.datasets import instances_from_masks

    if depth not in ("gt", "raw", "completed"):
        raise InputError(f"depth must be gt, raw or completed, got {depth!r}")
    if depth == "completed" and completer is None:
        raise InputError("depth='completed' needs a completer (e.g. transgrasp.depth.Completer.from_pretrained(path))")
    n = len(dataset) if limit <= 0 else min(limit, len(dataset))
    if n == 0:
        raise InputError("the dataset is empty")
    # raw depth: the user's default path (the models' depth inside the masks, the raw depth elsewhere); the
    # ground-truth and the completed depth are handed in as they are
    use_models = depth == "raw" and object_model != "off"
    settings: dict[str, Any] = {
        "segmentation": "given", "depth": "model" if use_models else "given", "depth_fallback": "raw",
        "object_model": object_model, "normals": "knn", "plan": False,
    }
    if sampler is not None:  # else the pipeline's own default sampler
        settings["sampler"] = sampler
    if refine is not None:
        settings["refine"] = refine
    pipe = make_pipeline(**settings)
    rows: list[dict[str, Any]] = []
    skipped: dict[str, int] = {}
    refused: dict[str, int] = {}
    indices: Iterable[int] = range(n)
    if progress is not None:
        indices = progress(indices)
    for i in indices:
        sample = dataset[i]
        intr = sample.intrinsics
        if intr is None:
            raise InputError(f"sample {sample.sample_id} has no intrinsics; the grasp evaluation needs them")
        sensor = sample.depth_gt_m if depth == "gt" else sample.depth_raw_m
        if depth == "gt":
            d = sample.depth_gt_m
        elif depth == "raw":
            d = sample.depth_raw_m
        else:
            assert completer is not None
            d = completer(sample.rgb, sample.depth_raw_m, None, sample.masks)
        if d is None or sensor is None:
            raise InputError(f"sample {sample.sample_id} has no {depth} depth")
        gts, table = ground_truth_objects(sample.meta)
        names = {int(o["id"]): o.get("catalogue_name") for o in sample.meta.get("objects", []) if "id" in o}
        frame = RGBDFrame(np.asarray(sample.rgb), np.asarray(sensor, np.float32), intr, nonfinite="zero")
        res = pipe(frame, instances=instances_from_masks(np.asarray(sample.masks, bool)),
                   depth_m=None if use_models else np.asarray(d, np.float32), table=table)
        for k in range(len(sample.object_ids)):
            if not bool(sample.transparent[k]):
                continue
            oid = int(sample.object_ids[k])
            obj = res.objects[k]
            if obj.scored is None:
                key = (obj.skipped or "no object frame").split(";")[0][:80]
                skipped[key] = skipped.get(key, 0) + 1
                continue
            gt = gts.get(oid)
            if gt is None:
                if sample.depth_gt_m is None:
                    skipped["no ground-truth frame"] = skipped.get("no ground-truth frame", 0) + 1
                    continue
                try:
                    ref_geo = fit_object_frame(object_cloud(sample.depth_gt_m, intr, sample.masks[k]),
                                               up_hint=None if table is None else table.normal)
                except TransGraspError:
                    skipped["no ground-truth frame"] = skipped.get("no ground-truth frame", 0) + 1
                    continue
                up = ref_geo.axis if table is None else table.normal
                gt = GroundTruthObject(oid, ref_geo.centroid, ref_geo.axis, up,
                                       ideal_mode(ref_geo.axis, up) == "side", "gt_depth_fit")
            cands = obj.scored.grasps
            if len(cands) == 0:
                skipped["no candidates"] = skipped.get("no candidates", 0) + 1
                continue
            # the generator's own top-1: among the candidates it proposed (not the refiner's side sweep)
            given = np.flatnonzero(obj.scored.given)
            raw_top1: Grasp | None = None
            if given.size:
                top = cands[int(given[np.argmax(cands.scores[given])])]
                assert isinstance(top, Grasp)
                raw_top1 = top
            mode = "side" if gt.upright else "top"
            row: dict[str, Any] = {"sample_id": sample.sample_id, "object_id": oid, "ideal": mode,
                                   "gt_source": gt.source, "name": names.get(oid),
                                   "geometry": obj.geometry.axis_method if obj.geometry is not None else None,
                                   "model": _model_row(obj.model)}
            for name, g in (("raw", raw_top1), ("refined", obj.choice)):
                if isinstance(g, Refusal) or g is None:
                    row[name] = None
                    for reason, count in (g.reasons.items() if isinstance(g, Refusal) else ()):
                        refused[reason] = refused.get(reason, 0) + count
                    continue
                row[name] = {
                    "angle_err_deg": float(np.degrees(approach_error(g.approach[None], gt.axis, gt.up, mode)[0])),
                    "offset_mm": float(1000 * height_offset(g.translation[None], gt.centroid, gt.axis)[0]),
                    "score": g.score,
                }
            rows.append(row)
    paired = [r for r in rows if r["raw"] is not None and r["refined"] is not None]

    def col(name: str, key: str) -> np.ndarray:
        return np.array([r[name][key] for r in paired], dtype=np.float64)

    out = compare_top1(col("raw", "angle_err_deg"), col("raw", "offset_mm"), col("refined", "angle_err_deg"),
                       col("refined", "offset_mm"), test)
    refined_all = [r["refined"] for r in rows if r["refined"] is not None]

    def stat(key: str) -> dict[str, float | None]:
        v = np.array([r[key] for r in refined_all], dtype=np.float64)
        return {"mean": float(v.mean()) if v.size else None, "std": float(v.std()) if v.size else None}

    out.update({
        "refined_all": {"angle_err_deg": stat("angle_err_deg"), "offset_mm": stat("offset_mm"),
                        "n": len(refined_all)},
        "n_without_raw": sum(1 for r in rows if r["raw"] is None),
        "depth": depth,
        "object_model": object_model,
        "n_samples": n,
        "n_objects": len(rows),
        "n_model_frames": sum(1 for r in rows if r.get("geometry") == "model"),
        "n_refused": sum(1 for r in rows if r["refined"] is None),
        "refusal_reasons": refused,
        "n_skipped": int(sum(skipped.values())),
        "skipped_reasons": skipped,
        "objects": rows,
    })
    return out
