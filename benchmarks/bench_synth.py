"""Synthetic data: seconds per sample by stage (compose, settle, render, AOV, sensor, write) and 2-worker throughput.

Target (issue 3): <= 2 s per 320x240 clutter sample at 64 spp with llvm_ad_rgb on 2 cores.
Wall seconds depend on what else runs on the machine, so each figure also gives the process CPU
seconds (all render threads; <= 4 CPU-s is the 2-core target) and the 1-minute load average.

Each configuration generates ``--samples`` fresh scenes in one process. The first pays one-time
costs (the BSDF pool, loading or compiling the path-tracing kernel: Dr.Jit keeps compiled
kernels on disk, so a first run on a new machine pays ~0.5 s more); ``steady`` is the mean over
the others, which is what a dataset run pays per sample. ``--sensor-study N`` also runs the
sensor statistics over N clutter scenes (AOV passes only) and writes them beside the timings;
``--sensor-distance LO,HI`` runs that study at another camera-distance band.

Example (the figures in results/synth.json): ``python benchmarks/bench_synth.py --samples 4``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import tempfile
import time
from pathlib import Path
from typing import Any

from _common import peak_rss_mb, write  # benchmarks/ is on sys.path when run as a script
from transgrasp.datasets.synthetic import write_sample
from transgrasp.synth.config import SynthConfig
from transgrasp.synth.generate import generate_sample
from transgrasp.synth.render import select_variant
from transgrasp.synth.runner import run_synth
from transgrasp.synth.study import sensor_study

SPP = 64


def _one(cfg: SynthConfig, scenario: str, width: int, height: int, index: int, out: Path) -> dict[str, float]:
    t0, c0 = time.perf_counter(), time.process_time()
    s = generate_sample(cfg, seed=99, index=index, scenario=scenario, width=width, height=height)
    t1, c1 = time.perf_counter(), time.process_time()
    write_sample(out, s.sample_id + f"_{scenario}_{width}", rgb=s.rgb, depth_raw_m=s.depth_raw_m,
                 depth_gt_m=s.depth_gt_m, normals_gt=s.normals_gt, instance_ids=s.instance_ids, meta=s.meta)
    t2, c2 = time.perf_counter(), time.process_time()
    return {**s.timings_s, "write_s": t2 - t1, "total_s": t2 - t0, "cpu_s": c2 - c0, "generate_cpu_s": c1 - c0,
            "load_avg_1min": os.getloadavg()[0], "objects": float(len(s.meta["objects"]))}


def _summary(rows: list[dict[str, float]]) -> dict[str, Any]:
    def mean(group: list[dict[str, float]]) -> dict[str, float]:
        return {k: round(sum(r[k] for r in group) / len(group), 3) for k in group[0]}

    out: dict[str, Any] = {"samples": len(rows), "first": mean(rows[:1])}
    if len(rows) > 1:
        out["steady"] = mean(rows[1:])
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "synth.json")
    parser.add_argument("--samples", type=int, default=4, help="fresh scenes per configuration (first = warm-up)")
    parser.add_argument("--sensor-study", type=int, default=0, metavar="N",
                        help="also run the sensor study on N scenes")
    parser.add_argument("--sensor-distance", default=None, metavar="LO,HI",
                        help="camera-distance band (m) of the sensor study, e.g. 0.5,0.7 (the real captures')")
    parser.add_argument("--resolutions", default="320x240,640x480")
    parser.add_argument("--workers-samples", type=int, default=6, help="samples of the 2-worker run")
    parser.add_argument("--note", default="", help="conditions to record with the figures (e.g. other load)")
    args = parser.parse_args()
    cfg = SynthConfig()
    cfg.render.spp = SPP
    variant = select_variant(cfg.render.variant, cfg.render.fallback_variant)
    load_before = round(os.getloadavg()[0], 2)
    per_sample: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for res in args.resolutions.split(","):
            w, h = (int(x) for x in res.split("x"))
            for scenario in ("single", "clutter"):
                rows = [_one(cfg, scenario, w, h, k, Path(tmp)) for k in range(args.samples)]
                per_sample[f"{scenario}_{res}"] = _summary(rows)
                print(scenario, res, json.dumps(per_sample[f"{scenario}_{res}"]), flush=True)
        n = args.workers_samples
        children0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        run_synth(cfg, Path(tmp) / "workers2", n_scenes=n, seed=5, scenario="clutter", width=320, height=240,
                  workers=2)
        wall = time.perf_counter() - t0
        children1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    child_cpu = (children1.ru_utime + children1.ru_stime) - (children0.ru_utime + children0.ru_stime)
    result: dict[str, Any] = {
        "variant": variant, "spp": SPP, "per_sample_s": per_sample,
        "two_workers_clutter_320x240": {"samples": n, "wall_s": round(wall, 2), "samples_per_s": round(n / wall, 3),
                                        "worker_cpu_s_per_sample": round(child_cpu / n, 3),
                                        "load_avg_1min_after": round(os.getloadavg()[0], 2)},
        "load_avg_1min_before": load_before,
        "target": "<= 2 s per 320x240 clutter sample at 64 spp (llvm_ad_rgb, 2 cores), i.e. <= 4 CPU-s",
        "peak_rss_mb": round(peak_rss_mb(), 1),
    }
    if args.note:
        result["conditions"] = args.note
    if args.sensor_study:
        study_cfg = SynthConfig()
        suffix = ""
        if args.sensor_distance:
            lo, hi = (float(x) for x in args.sensor_distance.split(","))
            study_cfg.scene.camera_distance_m = (lo, hi)
            suffix = f"_{lo:g}-{hi:g}m"
        study = sensor_study(study_cfg, n_scenes=args.sensor_study)
        result[f"sensor_study{suffix}"] = study["summary"]
        study_path = args.out.with_name(f"synth_sensor_study{suffix}.json")
        study_path.parent.mkdir(parents=True, exist_ok=True)
        study_path.write_text(json.dumps(study, indent=2) + "\n")
    write(args.out, result)


if __name__ == "__main__":
    main()
