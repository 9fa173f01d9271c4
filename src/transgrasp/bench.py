"""End-to-end latency: the pipeline's per-stage timings over a fixed set of 640x480 frames.

Frames come from a synthetic dataset folder, or are generated (the same seeds every run, so
the set is fixed). The networks are the shipped ones; when none ship yet, randomly initialised
networks of the same architecture stand in — their latency is the same, their output is not
used for anything but timing — and the JSON says so.
"""

from __future__ import annotations

import os
import platform
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

from transgrasp.core.frame import RGBDFrame
from transgrasp.core.instances import Instances
from transgrasp.core.transform import RigidTransform

__all__ = ["BENCH_SEEDS", "bench_frames", "run_bench"]

#: Scenes of the default benchmark set (clutter, 640x480).
BENCH_SEEDS = (7, 11, 23)


def bench_frames(
    data: Path | None, n_frames: int, width: int, height: int
) -> list[tuple[RGBDFrame, Instances | None, np.ndarray | None]]:
    """The benchmark's frames with their ground truth ``(frame, glass instances, GT depth)``: the first
    ``n_frames`` samples of ``data``, or generated scenes (ground truth ``None`` where a dataset has none)."""
    from transgrasp.datasets import instances_from_masks

    frames: list[tuple[RGBDFrame, Instances | None, np.ndarray | None]] = []
    if data is not None:
        from transgrasp.datasets import open_dataset

        ds = open_dataset(data)
        for i in range(min(n_frames, len(ds))):
            s = ds[i]
            T = s.meta.get("T_world_cam")
            T_base_cam = None if T is None else RigidTransform.from_matrix(np.asarray(T), "cam", "base")
            f = s.to_frame("raw")
            glass = s.masks[s.transparent] if len(s.masks) else s.masks
            inst = instances_from_masks(glass) if len(glass) and s.depth_gt_m is not None else None
            frames.append((RGBDFrame(f.rgb, f.depth_m, f.intrinsics, T_base_cam=T_base_cam), inst, s.depth_gt_m))
        return frames
    from transgrasp.trials.scenes import generate_scene

    for seed in BENCH_SEEDS[:n_frames]:
        sample, scene = generate_scene(seed, "clutter", width, height, render_rgb=True)
        T = scene.T_world_cam
        frame = RGBDFrame(
            sample.rgb,
            sample.depth_raw_m,
            scene.intrinsics,
            T_base_cam=RigidTransform(T.rotation, T.translation, "cam", "base"),
        )
        glass = [o.object_id for o in scene.objects if o.transparent and np.any(sample.instance_ids == o.object_id)]
        masks = np.stack([sample.instance_ids == i for i in glass]) if glass else np.zeros((0, height, width), bool)
        frames.append((frame, instances_from_masks(masks) if glass else None, sample.depth_gt_m))
    return frames


def _median_stages(runs: list[dict[str, float]]) -> dict[str, float]:
    keys = sorted({k for r in runs for k in r})
    return {k: round(statistics.median(r.get(k, 0.0) for r in runs), 4) for k in keys}


def _networks(det_weights: Path | None, depth_weights: Path | None) -> tuple[Any, Any, list[str]]:
    from transgrasp.assets import DEPTH_LITE, DET_LITE, shipped
    from transgrasp.depth.config import DepthConfig
    from transgrasp.depth.inference import Completer
    from transgrasp.perception.config import DetModelConfig
    from transgrasp.perception.inference import Segmenter

    notes = []
    if det_weights is not None or shipped(DET_LITE):
        seg = Segmenter.from_pretrained(det_weights)
    else:
        from transgrasp.training.det import load_run_config

        lite = Path(__file__).resolve().parents[2] / "configs" / "det_lite.yaml"  # a source checkout's preset
        model_cfg = load_run_config([lite]).model if lite.is_file() else DetModelConfig()
        seg = Segmenter.from_config(model_cfg)
        notes.append("no detector weights: a randomly initialised lite detector was timed")
    if depth_weights is not None or shipped(DEPTH_LITE):
        comp = Completer.from_pretrained(depth_weights or DEPTH_LITE)
    else:
        comp = Completer.from_config(DepthConfig())
        notes.append("no depth weights: a randomly initialised lite depth network was timed")
    return seg, comp, notes


def run_bench(
    *,
    data: Path | None = None,
    n_frames: int = 3,
    repeats: int = 2,
    width: int = 640,
    height: int = 480,
    det_weights: Path | None = None,
    depth_weights: Path | None = None,
    threads: int | None = None,
) -> dict[str, Any]:
    """Time every stage of the pipeline on each frame (``repeats`` runs after one warm-up)."""
    import torch

    from transgrasp.pipeline import Pipeline, PipelineConfig

    if threads is not None:
        torch.set_num_threads(threads)
    frames = bench_frames(data, n_frames, width, height)
    seg, comp, notes = _networks(det_weights, depth_weights)
    pipe = Pipeline(PipelineConfig(), segmenter=seg, completer=comp)
    pipe(frames[0][0])  # warm-up: allocators, lazy imports
    per_stage: dict[str, list[float]] = {}
    statuses = []
    gt_runs: list[dict[str, float]] = []
    gt_statuses = []
    gt_pipe = Pipeline(PipelineConfig(segmentation="given", depth="given"))
    for frame, gt_inst, gt_depth in frames:
        for _ in range(repeats):
            t0 = time.perf_counter()
            res = pipe(frame)
            wall = time.perf_counter() - t0
            for k, v in res.timings_s.items():
                per_stage.setdefault(k, []).append(v)
            per_stage.setdefault("wall", []).append(wall)
            statuses.append(res.status)
        if gt_inst is not None and gt_depth is not None:
            # the grasp stages' worst case: every vessel found and its depth right, so each is grasp-checked
            for _ in range(repeats):
                gt = gt_pipe(frame, instances=gt_inst, depth_m=gt_depth)
                gt_runs.append({**gt.timings_s, "objects": float(len(gt_inst))})
                gt_statuses.append(gt.status)
    net = {k: round(statistics.median(v), 4) for k, v in per_stage.items()}
    out: dict[str, Any] = {
        "frames": len(frames),
        "repeats": repeats,
        "resolution": [width, height],
        "torch_threads": torch.get_num_threads(),
        "cpus": os.cpu_count(),
        "device": "cpu",
        "python": platform.python_version(),
        "median_s": net,
        "max_s": {k: round(max(v), 4) for k, v in per_stage.items()},
        "statuses": statuses,
        "notes": notes,
    }
    if gt_runs:
        gt_med = _median_stages(gt_runs)
        grasp_s = sum(gt_med.get(k, 0.0) for k in ("geometry", "candidates", "refine", "plan"))
        out["ground_truth_perception"] = {
            "what": "the same frames with ground-truth glass masks and depth: every vessel is grasp-checked",
            "median_s": gt_med,
            "statuses": gt_statuses,
        }
        out["median_networks_plus_full_grasp_stage_s"] = round(
            net.get("segmentation", 0.0) + net.get("depth", 0.0) + grasp_s, 4
        )
    return out
