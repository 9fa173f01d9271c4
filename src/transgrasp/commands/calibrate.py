"""`transgrasp calibrate`: fit the grasp score weights to labelled outcomes."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "calibrate",
        help="fit the grasp score weights w0..w5 to labelled grasp outcomes",
        description=(
            "Regress success (0/1) on the score components (raw, radial, angle, centroid, anti, q) of labelled "
            "grasps, e.g. from `transgrasp trials --label-candidates K`. Labels: CSV with header "
            "group,candidate,raw,radial,angle,centroid,anti,q,success (or JSON {\"rows\": [...]}). Reports the "
            "correlation with success and the held-out top-1 accuracy (groups split by a seeded shuffle) next to "
            "the default weights and raw-only; writes weights.json, usable with --weights elsewhere."
        ),
    )
    p.add_argument("--labels", type=Path, required=True, help="labels CSV or JSON")
    p.add_argument("--out", type=Path, required=True, help="weights JSON to write")
    p.add_argument("--method", choices=["linear", "nnls", "logistic"], default="linear",
                   help="linear least squares (the paper), non-negative least squares, or logistic regression")
    p.add_argument("--heldout", type=float, default=0.3, help="fraction of groups held out for the report")
    p.add_argument("--seed", type=int, default=0, help="seed of the held-out split")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from transgrasp.core.io import atomic_save_json, check_output_path
    from transgrasp.grasp.calibration import calibrate, read_labels

    check_output_path(args.out)
    labels = read_labels(args.labels)
    result = calibrate(labels, method=args.method, heldout_fraction=args.heldout, seed=args.seed)
    result["labels"] = str(args.labels)
    atomic_save_json(args.out, result)
    console = Console()
    wt = Table(title=f"weights ({args.method}, {result['n_rows']} grasps, {result['n_groups']} groups)")
    for name in result["weights"]:
        wt.add_column(name)
    wt.add_row(*(f"{v:.3f}" for v in result["weights"].values()))
    console.print(wt)
    ft = Table(title="fit quality")
    for col in ("weights", "split", "correlation", "top-1", "groups"):
        ft.add_column(col)

    def f(x: Any) -> str:
        return "-" if x is None else f"{x:.3f}"

    for name, key in (("fitted", "train"), ("fitted", "heldout"), ("default", "heldout_default_weights"),
                      ("raw only", "heldout_raw_only")):
        r = result[key]
        split = "train" if key == "train" else "held-out"
        ft.add_row(name, split, f(r["correlation"]), f(r["top1"]), str(r["n_groups"]))
    console.print(ft)
    console.print(f"wrote {args.out}")
    return 0
