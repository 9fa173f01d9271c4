"""``transgrasp show``: montage of one synthetic sample."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("show", help="write a montage PNG of a synthetic sample (RGB, depths, error, masks)",
                              description="Montage: RGB, raw depth, GT depth, raw-GT error, instance masks, edges.")
    p.add_argument("dir", type=Path, help="dataset folder written by `transgrasp synth`")
    p.add_argument("--sample", default=None, help="sample id (default: the first)")
    p.add_argument("--out", type=Path, default=None, help="PNG path (default DIR/montage_<id>.png)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from transgrasp.core.io import check_output_path
    from transgrasp.synth.montage import montage

    if args.out is not None:
        check_output_path(args.out)
    print(montage(args.dir, args.sample, args.out))
    return 0
