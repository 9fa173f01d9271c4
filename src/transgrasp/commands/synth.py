"""``transgrasp synth``: generate a synthetic transparent-labware dataset (or merge shards)."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "synth",
        help="generate synthetic transparent-labware RGB-D samples (path-traced glass, D435-like raw depth)",
        description=(
            "Generate samples into DIR: DIR/<sample_id>/{rgb,depth_raw,depth_gt,normals_gt,instances}.png + meta.json "
            "and DIR/annotations.json (COCO). Sample k depends only on (--seed, k): re-running skips finished "
            "samples and changes no byte. With --merge, (re)build one annotations.json over generated folders."
        ),
    )
    p.add_argument("--out", type=Path, help="dataset folder (created if missing); with --merge: where the merged "
                   "annotations.json goes (default: the first merged folder)")
    p.add_argument("--scenes", type=int, default=4, help="number of samples in the run (default 4)")
    p.add_argument("--seed", type=int, default=0, help="run seed (default 0)")
    p.add_argument("--scenario", choices=("single", "clutter"), default="clutter",
                   help="single: one vessel (Scenario-I); clutter: 3-8 vessels plus distractors (Scenario-II)")
    p.add_argument("--resolution", default="640x480", help="WIDTHxHEIGHT (default 640x480; D435 intrinsics scaled)")
    p.add_argument("--spp", type=int, default=None, help="path-tracing samples per pixel (default from config: 64)")
    p.add_argument("--workers", type=int, default=1, help="parallel worker processes (default 1)")
    p.add_argument("--shard", default=None, help="i/N: generate only indices k with k %% N == i (0-based)")
    p.add_argument("--config", type=Path, default=None, help="YAML config (e.g. configs/synth_default.yaml)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config entry, e.g. --set scene.wall_probability=0 (repeatable)")
    p.add_argument("--variant", default=None, help="Mitsuba variant to try first (default llvm_ad_rgb)")
    p.add_argument("--redo-corrupted", action="store_true", help="regenerate corrupted sample folders instead of "
                   "stopping with an error")
    p.add_argument("--merge", nargs="+", type=Path, metavar="DIR", default=None,
                   help="merge generated folders into one annotations.json instead of generating")
    p.set_defaults(func=run, resume_hint="finished samples are kept: rerun the same command to resume")


def run(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from transgrasp.core.config import apply_overrides, load_yaml
    from transgrasp.core.errors import InputError
    from transgrasp.core.io import check_output_path
    from transgrasp.synth.camera import parse_resolution
    from transgrasp.synth.config import SynthConfig
    from transgrasp.synth.runner import merge_datasets, parse_shard, run_synth, shard_indices

    console = Console(stderr=True)
    if args.merge is not None:
        path = merge_datasets(args.merge, args.out)
        console.print(f"wrote {path}")
        return 0
    if args.out is None:
        raise InputError("--out DIR is required (the dataset folder to write)")
    width, height = parse_resolution(args.resolution)
    shard = parse_shard(args.shard)
    cfg = load_yaml(SynthConfig, args.config) if args.config else SynthConfig()
    cfg = apply_overrides(cfg, list(args.overrides))
    if args.spp is not None:
        if args.spp < 1:
            raise InputError(f"--spp must be a positive integer, got {args.spp}")
        cfg.render.spp = int(args.spp)
    if args.variant:
        cfg.render.variant = args.variant
    if args.scenes < 1:
        raise InputError(f"--scenes must be a positive integer, got {args.scenes}")
    if args.workers < 1:
        raise InputError(f"--workers must be a positive integer, got {args.workers}")
    if cfg.render.spp < 1:
        raise InputError(f"--spp (render.spp) must be a positive integer, got {cfg.render.spp}")
    check_output_path(args.out, folder=True)  # before the progress bar starts
    total = len(shard_indices(args.scenes, shard))
    columns = (TextColumn("[bold]synth[/] {task.description}"), BarColumn(), MofNCompleteColumn(),
               TextColumn("{task.fields[last]}"), TimeElapsedColumn(), TimeRemainingColumn())
    with Progress(*columns, console=console, transient=False) as progress:
        task = progress.add_task(f"{args.scenario} {width}x{height} {cfg.render.spp} spp", total=total, last="")

        def tick(sid: str, status: str) -> None:
            progress.update(task, advance=1, last=f"{sid} {status}")

        summary = run_synth(cfg, args.out, n_scenes=args.scenes, seed=args.seed, scenario=args.scenario,
                            width=width, height=height, workers=args.workers, shard=shard,
                            redo_corrupted=args.redo_corrupted, on_progress=tick)
    per = {k: v / max(len(summary.generated), 1) for k, v in summary.timings_s.items()}
    console.print(
        f"{len(summary.generated)} generated ({len(summary.redone)} redone), {len(summary.skipped)} already there; "
        f"{summary.wall_s:.1f} s; per sample: " + ", ".join(f"{k[:-2]} {v:.2f} s" for k, v in per.items())
    )
    console.print(f"dataset: {summary.out}  (annotations: {summary.out / 'annotations.json'})")
    return 0
