"""`transgrasp train depth`: train TransGraspNet-Depth (or the TDCNet baseline) with the shared loop."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "depth",
        help="train the depth-completion network (EGAG + MGR loss, or the TDCNet baseline)",
        description=(
            "Train TransGraspNet-Depth on a dataset with raw + ground-truth depth (our synthetic format, "
            "ClearGrasp or TransCG). Writes RUN/config.yaml, RUN/metrics.jsonl, checkpoints and "
            "RUN/model.safetensors; `transgrasp eval depth --weights RUN` evaluates it."
        ),
    )
    p.add_argument("--config", type=Path, action="append", required=True,
                   help="run YAML, e.g. configs/depth_lite.yaml (repeatable; later files override earlier ones, "
                        "e.g. a fine-tuning recipe over a preset)")
    p.add_argument("--data", type=Path, required=True, help="dataset folder (layout auto-detected)")
    p.add_argument("--out", type=Path, required=True, help="run folder to write")
    p.add_argument(
        "--kind", default=None, help="dataset layout if auto-detection fails (synth, cleargrasp-synthetic, transcg)"
    )
    p.add_argument("--init", type=Path, default=None,
                   help="start from these weights (run folder or .safetensors), e.g. for fine-tuning")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its latest checkpoint")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config value, e.g. --set train.max_steps=200 (repeatable)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (logs still go to metrics.jsonl)")
    p.set_defaults(func=run, resume_hint="continue from the last checkpoint: rerun the same command with --resume")


def run(args: argparse.Namespace) -> int:
    from transgrasp.core.config import load_layered
    from transgrasp.core.errors import InputError
    from transgrasp.core.io import check_output_path
    from transgrasp.datasets import open_dataset
    from transgrasp.datasets.split import split_dataset
    from transgrasp.training import fit
    from transgrasp.training.depth import DepthRunConfig, DepthTask

    check_output_path(args.out, folder=True)
    cfg = load_layered(DepthRunConfig, args.config, args.overrides or ())
    dataset = open_dataset(args.data, kind=args.kind)
    train, val = split_dataset(dataset, cfg.data.val_fraction, cfg.data.split_seed)
    if not len(train):
        raise InputError(f"no training samples in {args.data} (data.val_fraction={cfg.data.val_fraction} leaves none)")
    task = DepthTask(cfg, train, val if len(val) else None)
    result = fit(
        task, cfg.train, args.out, run_config=task.run_config(), resume=args.resume, init_weights=args.init,
        progress=not args.no_progress,
    )
    where = result.weights or result.checkpoint
    status = "stopped early (resume with --resume)" if result.stopped_early else "finished"
    last = result.evals[-1] if result.evals else {}
    metrics = ", ".join(f"{k}={v:.4f}" for k, v in last.items() if k != "step")
    print(f"train depth {status}: {result.step}/{result.total_steps} steps in {result.elapsed_s:.0f} s; "
          f"{len(train)} train / {len(val)} val samples; weights: {where}" + (f"; {metrics}" if metrics else ""))
    return 0
