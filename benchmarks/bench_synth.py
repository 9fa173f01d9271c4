"""Synthetic data: seconds per sample by stage (compose, settle, render, AOV, sensor, write) and 2-worker throughput.

Target (issue 3): <= 2 s per 320x240 clutter sample at 64 spp with llvm_ad_rgb on 2 cores.
Wall seconds depend on what else runs on the machine, so each figure also gives the process CPU
seconds (all render threads; <= 4 CPU-s is the 2-core target) and the 1-minute load average.
Each figure is one freshly composed scene (Mitsuba compiles kernels per scene structure, so the
first-render cost is part of what a user pays). ``--sensor-study N`` also runs the sensor
statistics over N clutter scenes (AOV passes only) and writes them beside the timings.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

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
    t2 = time.perf_counter()
    return {**{k: round(v, 3) for k, v in s.timings_s.items()}, "write_s": round(t2 - t1, 3),
            "total_s": round(t2 - t0, 3), "cpu_s": round(c1 - c0, 3), "load_avg_1min": round(os.getloadavg()[0], 2),
            "objects": len(s.meta["objects"])}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "synth.json")
    parser.add_argument("--sensor-study", type=int, default=0, metavar="N",
                        help="also run the sensor study on N scenes")
    parser.add_argument("--resolutions", default="320x240,640x480")
    args = parser.parse_args()
    cfg = SynthConfig()
    cfg.render.spp = SPP
    variant = select_variant(cfg.render.variant, cfg.render.fallback_variant)
    per_sample: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for res in args.resolutions.split(","):
            w, h = (int(x) for x in res.split("x"))
            for scenario in ("single", "clutter"):
                per_sample[f"{scenario}_{res}"] = _one(cfg, scenario, w, h, 0, Path(tmp))
                print(scenario, res, per_sample[f"{scenario}_{res}"], flush=True)
        t0 = time.perf_counter()
        n = 4
        run_synth(cfg, Path(tmp) / "workers2", n_scenes=n, seed=5, scenario="clutter", width=320, height=240,
                  workers=2)
        wall = time.perf_counter() - t0
    result = {"variant": variant, "spp": SPP, "per_sample_s": per_sample,
              "two_workers_clutter_320x240": {"samples": n, "wall_s": round(wall, 2),
                                              "samples_per_s": round(n / wall, 3)},
              "target": "<= 2 s per 320x240 clutter sample at 64 spp (llvm_ad_rgb, 2 cores)",
              "peak_rss_mb": round(peak_rss_mb(), 1)}
    if args.sensor_study:
        study = sensor_study(cfg, n_scenes=args.sensor_study)
        result["sensor_study"] = study["summary"]
        study_path = args.out.with_name("synth_sensor_study.json")
        study_path.parent.mkdir(parents=True, exist_ok=True)
        study_path.write_text(json.dumps(study, indent=2) + "\n")
    write(args.out, result)


if __name__ == "__main__":
    main()
