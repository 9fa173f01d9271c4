"""One-view object models: fitting cost per object, and the whole ``grasp`` at 1280x720 (issue 12's targets).

* ``fit_ms``: :func:`transgrasp.shape.fit_standing_revolution` per object — on a rendered 1280x720 cylinder
  (always), and on the real Tracebot frames with their true masks when ``../shared/real`` is beside the repo.
* ``pipeline_1280x720_s``: the pipeline end to end on the real frames (true masks, and the shipped detector),
  one-view models, no plan — what ``transgrasp grasp`` runs after reading the files.
Targets: fitting <= 50 ms per object, ``grasp`` <= 1.0 s at 1280x720 on 2 cores.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np

from _common import parse_out, peak_rss_mb, write
from transgrasp.core.camera import CameraIntrinsics
from transgrasp.geometry import TablePlane
from transgrasp.shape import RevolutionModel, fit_standing_revolution

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "real" / "tracebot_d435"


def _stats(xs: list[float], scale: float = 1.0) -> dict[str, float]:
    return {"median": round(statistics.median(xs) * scale, 2), "max": round(max(xs) * scale, 2), "n": len(xs)}


def synthetic_fit_ms(repeats: int = 10) -> dict[str, float]:
    K = CameraIntrinsics(906.3, 905.1, 625.7, 355.5, 1280, 720)
    pitch = np.radians(35)
    up = np.array([0.0, -np.cos(pitch), -np.sin(pitch)])
    foot = np.array([0.0, 0.0, 0.45 / np.sin(pitch)])
    model = RevolutionModel(axis=up, foot=foot, heights_m=np.array([0.0, 0.12]), radii_m=np.array([0.025, 0.025]))
    depth, _ = model.render(K)
    mask = depth > 0
    plane = TablePlane(up, 0.45)
    fit_standing_revolution(mask, K, plane, depth_m=depth)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fit_standing_revolution(mask, K, plane, depth_m=depth)
        times.append(time.perf_counter() - t0)
    return _stats(times, 1e3)


def real_frames() -> dict[str, object]:
    from transgrasp.datasets import instances_from_masks
    from transgrasp.datasets.real import load_real
    from transgrasp.pipeline import Pipeline, PipelineConfig

    frames = load_real(REAL)
    given = Pipeline(PipelineConfig(segmentation="given", plan=False))
    fit, total_given, total_net, stages = [], [], [], {}
    net = None
    try:
        net = Pipeline.from_pretrained(config=PipelineConfig(plan=False))
    except Exception as exc:  # no shipped detector: report the given-mask figures only
        stages["network_error"] = str(exc)
    for i in range(len(frames)):
        s = frames[i]
        inst = instances_from_masks(s.masks)
        res = given(s.frame, instances=inst)
        fit.append(res.timings_s.get("models", 0.0) / max(len(inst), 1))
        total_given.append(res.timings_s["total"])
        for k, v in res.timings_s.items():
            stages.setdefault(k, []).append(v)
        if net is not None:
            t0 = time.perf_counter()
            net(s.frame)
            total_net.append(time.perf_counter() - t0)
    out: dict[str, object] = {
        "frames": len(frames),
        "fit_ms_per_object": _stats(fit, 1e3),
        "pipeline_given_masks_s": _stats(total_given),
        "stages_given_masks_median_s": {k: round(statistics.median(v), 4) for k, v in stages.items()
                                        if isinstance(v, list)},
    }
    if total_net:
        out["pipeline_network_masks_s"] = _stats(total_net)
    return out


def main() -> None:
    out = parse_out("shape")
    result: dict[str, object] = {"synthetic_fit_ms_1280x720": synthetic_fit_ms()}
    if REAL.is_dir():
        result["tracebot_real_1280x720"] = real_frames()
    else:
        result["tracebot_real_1280x720"] = f"not measured: {REAL} is missing"
    result["targets"] = {"fit_ms_per_object": 50, "grasp_1280x720_s": 1.0}
    result["peak_rss_mb"] = round(peak_rss_mb(), 1)
    write(out, result)


if __name__ == "__main__":
    main()
