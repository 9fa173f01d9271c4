"""`transgrasp eval grasp`: raw-top-1 vs refined-top-1 geometric quality (paper Table III)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "grasp",
        help="grasp pose quality: raw (task-agnostic) vs refined top-1, angle and centre offset",
        description=(
            "For every vessel in the dataset: sample antipodal candidates on its cloud (raw ranking), refine them "
            "with the geometry-physics scores, and measure both top-1 grasps against the ground-truth principal-"
            "axis frame: approach angle error (deg) and centre offset along the height (mm), mean ± std, with a "
            "paired test. Writes {raw: {angle_err_deg: {mean, std}, offset_mm: {mean, std}, n}, refined: {...}, "
            "p_angle, p_offset, ...} and prints the table."
        ),
    )
    p.add_argument("--data", type=Path, required=True, help="dataset folder (our synthetic format, or any reader's)")
    p.add_argument("--out", type=Path, required=True, help="JSON file to write")
    p.add_argument("--depth", choices=["gt", "raw", "completed"], default="gt",
                   help="depth the grasp stage sees (completed: the depth network, see --depth-weights)")
    p.add_argument("--depth-weights", type=Path, default=None,
                   help="depth network run folder or .safetensors for --depth completed (default: shipped model)")
    p.add_argument("--config", type=Path, default=None, help="grasp config YAML (configs/grasp_*.yaml)")
    p.add_argument("--weights", type=Path, default=None, help="score weights JSON from `transgrasp calibrate`")
    p.add_argument("--test", choices=["wilcoxon", "ttest"], default="wilcoxon", help="paired test")
    p.add_argument("--kind", default=None, help="dataset layout if auto-detection fails")
    p.add_argument("--limit", type=int, default=0, help="evaluate at most N samples (0 = all)")
    p.add_argument("--no-model", action="store_true",
                   help="plan on the per-pixel cloud only, without one-view object models (the ablation)")
    p.set_defaults(func=run)


def _completer(weights: Path | None) -> Any:
    from transgrasp.depth.inference import Completer

    return Completer.from_pretrained(weights)  # None: the shipped model, or a clear error


def _pipeline(**settings: Any) -> Any:
    from transgrasp.pipeline import Pipeline, PipelineConfig

    return Pipeline(PipelineConfig(**settings))


def run(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.progress import track
    from rich.table import Table

    from transgrasp.core.errors import InputError
    from transgrasp.core.io import atomic_save_json, check_output_path
    from transgrasp.datasets import open_dataset
    from transgrasp.evaluation.grasp import evaluate_grasp_quality
    from transgrasp.grasp.config import load_grasp_config
    from transgrasp.grasp.refine import ScoreWeights

    check_output_path(args.out)
    if args.limit < 0:
        raise InputError(f"--limit must be >= 0 (0 = all), got {args.limit}")
    cfg = load_grasp_config(args.config)
    if args.weights is not None:
        cfg.refine.weights = ScoreWeights.from_json(args.weights)
    ds = open_dataset(args.data, kind=args.kind)
    completer = _completer(args.depth_weights) if args.depth == "completed" else None
    result = evaluate_grasp_quality(
        ds, _pipeline, depth=args.depth, completer=completer, sampler=cfg.sampler, refine=cfg.refine, test=args.test,
        limit=args.limit, progress=lambda it: track(list(it), description="grasp eval"),
        object_model="off" if args.no_model else "revolution",
    )
    atomic_save_json(args.out, result)
    table = Table(title=f"Top-1 grasp quality ({args.depth} depth, {'no models' if args.no_model else 'models'}, "
                        f"{result['n_objects']} vessels, "
                        f"{result['n_refused']} refused, {result['n_skipped']} skipped)")
    for col in ("Strategy", "Score basis", "Angle err (deg)", "Offset (mm)", "n"):
        table.add_column(col)

    def fmt(d: dict[str, Any]) -> str:
        return "-" if d["mean"] is None else f"{d['mean']:.1f} ± {d['std']:.1f}"

    table.add_row("Raw", "antipodal sampler", fmt(result["raw"]["angle_err_deg"]), fmt(result["raw"]["offset_mm"]),
                  str(result["raw"]["n"]))
    table.add_row("Refined", "geo. + phy.", fmt(result["refined"]["angle_err_deg"]),
                  fmt(result["refined"]["offset_mm"]), str(result["refined"]["n"]))
    console = Console()
    console.print(table)
    console.print(f"paired {result['test']}: p_angle = {result['p_angle']}, p_offset = {result['p_offset']}")
    console.print(f"wrote {args.out}")
    return 0
