"""``transgrasp bench``: per-stage latency of the whole pipeline over a fixed set of 640x480 frames."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser("bench", help="time every pipeline stage on fixed frames (JSON out)", description=__doc__)
    p.add_argument("--data", type=Path, help="synthetic dataset to take frames from (default: generate 3 scenes)")
    p.add_argument("--frames", type=int, default=3, help="number of frames (default 3)")
    p.add_argument("--repeats", type=int, default=2, help="timed runs per frame after one warm-up (default 2)")
    p.add_argument("--threads", type=int, help="torch threads (default: torch's choice)")
    p.add_argument("--det-weights", type=Path, help="detector run/weights (default: shipped)")
    p.add_argument("--depth-weights", type=Path, help="depth run/weights (default: shipped)")
    p.add_argument("--out", type=Path, default=Path("runs/bench.json"), help="JSON file to write")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from transgrasp.bench import run_bench
    from transgrasp.core.errors import InputError
    from transgrasp.core.io import atomic_save_json, check_output_path, ensure_output_dir

    if args.frames < 1 or args.repeats < 1:
        raise InputError("--frames and --repeats must be at least 1")
    if args.threads is not None and args.threads < 1:
        raise InputError(f"--threads must be at least 1 (or left out for torch's choice), got {args.threads}")
    ensure_output_dir(args.out.parent)
    check_output_path(args.out)
    console = Console()
    with console.status("generating frames and timing the pipeline"):
        result = run_bench(
            data=args.data,
            n_frames=args.frames,
            repeats=args.repeats,
            threads=args.threads,
            det_weights=args.det_weights,
            depth_weights=args.depth_weights,
        )
    atomic_save_json(args.out, result)
    t = Table(title=f"pipeline latency, {result['frames']} frames x {result['repeats']} (s)")
    t.add_column("stage")
    t.add_column("median", justify="right")
    t.add_column("max", justify="right")
    for k, v in result["median_s"].items():
        t.add_row(k, f"{v:.3f}", f"{result['max_s'][k]:.3f}")
    console.print(t)
    gt = result.get("ground_truth_perception")
    if gt:
        stages = ", ".join(f"{k} {v:.3f}" for k, v in gt["median_s"].items() if k not in ("segmentation", "depth"))
        console.print(f"with ground-truth masks and depth (every vessel grasp-checked), median s: {stages}")
        console.print(f"networks + full grasp stage: {result['median_networks_plus_full_grasp_stage_s']:.3f} s")
    for note in result["notes"]:
        console.print(f"[dim]note: {note}[/]")
    console.print(f"wrote {args.out}")
    return 0
