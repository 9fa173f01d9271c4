"""``transgrasp demo``: the main job on a built-in default (what ``make demo`` runs)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser("demo", help="run the built-in demo and write its report", description=__doc__)
    p.add_argument("--out", type=Path, default=Path("runs/demo"), help="output folder (default: runs/demo)")
    p.add_argument("--oracle", action="store_true",
                   help="also run the scene with ground-truth masks and depth (into OUT/oracle) for comparison")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from transgrasp.core.io import ensure_output_dir
    from transgrasp.demo import run_demo

    run_demo(ensure_output_dir(args.out), oracle=args.oracle)
    return 0
