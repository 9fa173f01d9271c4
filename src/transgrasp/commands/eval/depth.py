"""`transgrasp eval depth`: the paper-style depth table (raw / classical fill / TDCNet baseline / ours)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "depth",
        help="evaluate depth completion: raw, classical fill, TDCNet baseline and ours",
        description=(
            "Depth and surface-normal errors inside the transparent masks (ground-truth masks and their "
            "contours are given to every method as the detector's output), per image then averaged. "
            "Writes {method: {rmse, mae, rel, d105, d110, d125, normal_mean_deg, normal_median_deg}} "
            "(metres, percent, degrees) and prints the table."
        ),
    )
    p.add_argument("--data", type=Path, required=True, help="dataset folder with raw + ground-truth depth")
    p.add_argument("--out", type=Path, required=True, help="JSON file to write")
    p.add_argument("--weights", type=Path, default=None,
                   help="our model: run folder or .safetensors with its config.yaml (default: the shipped model)")
    p.add_argument("--baseline-weights", type=Path, default=None,
                   help="TDCNet-style baseline run (configs/depth_baseline.yaml) for its row")
    p.add_argument("--classical", choices=["ipbasic", "inpaint"], default="ipbasic", help="classical fill method")
    p.add_argument("--kind", default=None, help="dataset layout if auto-detection fails")
    p.add_argument("--split", choices=["all", "val"], default="all",
                   help="'val' evaluates only the held-out split that `train depth` did not train on")
    p.add_argument("--val-fraction", type=float, default=0.2, help="split fraction used with --split val")
    p.add_argument("--cleargrasp-size", action="store_true", help="compute depth errors at ClearGrasp's 256x144")
    p.add_argument("--limit", type=int, default=0, help="evaluate at most N samples (0 = all)")
    p.add_argument("--per-object", type=Path, default=None, metavar="FILE.csv",
                   help="also write one row per method, image and object (RMSE, MAE, bias = median of "
                        "prediction minus truth, missing share) and print the objects that carry most of the "
                        "best method's error")
    p.set_defaults(func=run)


def _shipped_weights() -> Path | None:
    from transgrasp.assets import DEPTH_LITE, shipped

    return DEPTH_LITE if shipped(DEPTH_LITE) else None


def run(args: argparse.Namespace) -> int:
    import sys

    from rich.console import Console
    from rich.progress import Progress

    from transgrasp.core.errors import InputError
    from transgrasp.core.io import atomic_save_json, check_output_path
    from transgrasp.datasets import open_dataset
    from transgrasp.datasets.split import Subset, split_dataset
    from transgrasp.depth import ClassicalCompleter, Completer
    from transgrasp.evaluation.depth import RAW, evaluate_methods, format_table
    from transgrasp.evaluation.depth_metrics import CLEARGRASP_EVAL_SIZE

    # a pipe or log file gets the full-width table rather than one wrapped at 80 columns
    console = Console() if sys.stdout.isatty() else Console(width=150)
    check_output_path(args.out)
    if args.per_object is not None:
        check_output_path(args.per_object)
    if args.limit < 0:
        raise InputError(f"--limit must be >= 0 (0 = all), got {args.limit}")
    dataset = open_dataset(args.data, kind=args.kind)
    if args.split == "val":
        _, dataset = split_dataset(dataset, args.val_fraction, 0)
    if args.limit > 0:
        dataset = Subset(dataset, dataset.ids[: args.limit])
    from transgrasp.pipeline import ModelCompleter

    methods: dict[str, Any] = {RAW: None, f"classical ({args.classical})": ClassicalCompleter(args.classical),
                               "one-view models (+classical)": ModelCompleter("classical")}
    if args.baseline_weights is not None:
        methods["TDCNet baseline"] = Completer.from_pretrained(args.baseline_weights)
    ours = args.weights or _shipped_weights()
    if ours is not None:
        methods["ours (EGAG + MGR)"] = Completer.from_pretrained(ours)
    else:
        console.print("[yellow]no --weights given and no shipped depth model in this install: "
                      "evaluating raw and classical only (train one with `transgrasp train depth`)[/]")
    rows: list[dict[str, Any]] | None = [] if args.per_object is not None else None
    with Progress(console=console) as bar:
        task = bar.add_task("eval depth", total=len(dataset))
        results = evaluate_methods(
            (dataset[i] for i in range(len(dataset))), methods,
            resize_to=CLEARGRASP_EVAL_SIZE if args.cleargrasp_size else None,
            progress=lambda n: bar.advance(task, n), per_object=rows,
        )
    # NaN (no pixel with a defined normal) is written as null: JSON has no NaN
    atomic_save_json(args.out, {m: {k: (None if v != v else v) for k, v in r.items()} for m, r in results.items()})
    console.print(format_table(results))
    console.print(f"wrote {args.out}")
    if rows is not None and args.per_object is not None:
        _write_rows(args.per_object, rows)
        best = min((m for m in results if m != RAW), key=lambda m: results[m]["rmse"], default=RAW)
        console.print(_worst_table(rows, best))
        console.print(f"wrote {args.per_object} ({len(rows)} rows)")
    return 0


def _write_rows(path: Path, rows: list[dict[str, Any]]) -> None:
    import csv
    import io

    from transgrasp.core.io import atomic_write_text

    buf = io.StringIO()
    keys = ["method", "sample", "object", "name", "n_pixels", "rmse_m", "mae_m", "bias_m", "missing", "sse_m2"]
    w = csv.DictWriter(buf, fieldnames=keys)
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r[k] is None else r[k]) for k in keys})
    atomic_write_text(path, buf.getvalue())


def _worst_table(rows: list[dict[str, Any]], method: str, n: int = 10) -> Any:
    """The ``n`` objects with the largest share of ``method``'s squared error (pooled over every pixel)."""
    from rich.table import Table

    mine = [r for r in rows if r["method"] == method]
    total = sum(r["sse_m2"] for r in mine) or 1.0
    t = Table(title=f"{method}: the {n} objects with the largest share of its squared depth error")
    for col in ("sample", "object", "name", "pixels", "RMSE mm", "bias mm", "missing %", "share %"):
        t.add_column(col, justify="left" if col in ("sample", "name") else "right")
    for r in sorted(mine, key=lambda r: -r["sse_m2"])[:n]:
        t.add_row(r["sample"], str(r["object"]), r["name"], str(r["n_pixels"]),
                  "-" if r["rmse_m"] is None else f"{r['rmse_m'] * 1e3:.1f}",
                  "-" if r["bias_m"] is None else f"{r['bias_m'] * 1e3:+.1f}",
                  f"{100 * r['missing']:.0f}", f"{100 * r['sse_m2'] / total:.1f}")
    return t
