"""One-view object models: fitting cost per object, and the whole ``grasp`` at 1280x720 (issue 12's targets).

* ``fit_ms``: :func:`transgrasp.shape.fit_standing_revolution` per object — on a rendered 1280x720 cylinder
  (always), and on the real Tracebot frames with their true masks when ``../shared/real`` is beside the repo.
* ``pipeline_1280x720_s``: the pipeline end to end on the real frames (true masks, and the shipped detector),
  one-view models, no plan — what ``transgrasp grasp`` runs after reading the files.
* ``consistency_stage``: the stage on the detector's masks (issue 16), ms per detection: the mask-only
  pre-check alone, and the whole stage (pre-check, fits of what survives it, merges, checks) without and with
  the recovery from the depth; the recovery's cost per frame (proposals alone, and proposals + their fits), and
  the machine's 1-minute load average before and after (the 2-core target is shared: load inflates every figure).
Targets: fitting <= 50 ms per object, ``grasp`` <= 1.0 s at 1280x720 on 2 cores.
"""

from __future__ import annotations

import os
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
    if net is not None:
        out["consistency_stage"] = consistency_stage(frames, net)
    return out


def consistency_stage(frames, net) -> dict[str, object]:  # type: ignore[no-untyped-def]
    """The consistency stage on the shipped detector's masks: ms per detection for the mask-only pre-check and
    for the whole stage (pre-check, model fits of the survivors, merges, checks), issue 16's <= 30 ms target."""
    from dataclasses import replace

    from transgrasp.geometry.projection import backproject
    from transgrasp.shape import fit_object_model
    from transgrasp.shape.consistency import run_consistency
    from transgrasp.shape.recover import propose_from_depth
    from transgrasp.shape.verify import precheck_mask

    cfg = net.config
    load_before = os.getloadavg()[0]  # the 2-core target is shared: a loaded machine inflates every figure
    no_recover = replace(cfg.verify, recover=False)
    stage_shape = replace(cfg.shape, behind_free=False)  # as the pipeline's stage fits the detector's masks
    pre_ms, stage_ms, stage_rec_ms, rec_ms, prop_ms, n_det, n_pre = [], [], [], [], [], 0, 0
    for i in range(len(frames)):
        fr = frames[i].frame
        inst = net.segmenter(fr.rgb)
        if len(inst) == 0:
            continue
        occ = inst.masks.any(axis=0)
        table = net._fit_table(backproject(fr.depth_m, fr.intrinsics, mask=(fr.depth_m > 0) & ~occ), fr, [])
        plane = (np.asarray(table.normal), float(table.offset_m))

        def fit(mask: np.ndarray, occupied: np.ndarray, fr=fr, table=table):  # type: ignore[no-untyped-def]
            others = occupied & ~mask
            return fit_object_model(mask, fr.intrinsics, table, depth_m=fr.depth_m,
                                    occluders=others if others.any() else None, cfg=stage_shape)

        for m in inst.masks:
            t0 = time.perf_counter()
            n_pre += precheck_mask(m, fr.depth_m, fr.intrinsics, plane[0], plane[1], occ, cfg.verify) is not None
            pre_ms.append((time.perf_counter() - t0) * 1e3)
        t0 = time.perf_counter()
        kept, _, _ = run_consistency(inst.masks, inst.scores, inst.labels, fit, fr.depth_m, fr.intrinsics, plane,
                                     no_recover, occupied=occ)
        t1 = time.perf_counter()
        run_consistency(inst.masks, inst.scores, inst.labels, fit, fr.depth_m, fr.intrinsics, plane, cfg.verify,
                        occupied=occ)
        t2 = time.perf_counter()
        covered = np.any([d.mask for d in kept], axis=0) if kept else None
        propose_from_depth(fr.depth_m, fr.intrinsics, plane[0], plane[1], covered, cfg.verify)
        t3 = time.perf_counter()
        stage_ms.append((t1 - t0) * 1e3 / len(inst))
        stage_rec_ms.append((t2 - t1) * 1e3 / len(inst))
        rec_ms.append(max(t2 - t1 - (t1 - t0), 0.0) * 1e3)
        prop_ms.append((t3 - t2) * 1e3)
        n_det += len(inst)
    return {"detections": n_det, "dropped_by_precheck": n_pre, "precheck_ms_per_detection": _stats(pre_ms),
            "stage_ms_per_detection": _stats(stage_ms),
            "stage_with_recovery_ms_per_detection": _stats(stage_rec_ms),
            "recovery_ms_per_frame": _stats(rec_ms), "proposals_ms_per_frame": _stats(prop_ms),
            "target_ms_per_detection": 30,
            "load_average_1min": {"before": round(load_before, 2), "after": round(os.getloadavg()[0], 2)}}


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
