"""`transgrasp train det`: train TransGraspNet-Det (or a Table I ablation variant) with the shared loop."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "det",
        help="train the transparent-object detector (Mask R-CNN + E-CBAM + Edge Branch)",
        description=(
            "Train TransGraspNet-Det on an instance-mask dataset (our synthetic format, COCO, Trans10K, "
            "ClearGrasp, ...; layout auto-detected). Config files are merged in order, e.g. "
            "--config configs/det_lite.yaml --config configs/det_variant_baseline.yaml. Writes RUN/config.yaml, "
            "RUN/metrics.jsonl, RUN/checkpoints/step_*/ and RUN/model.safetensors; a stopped run continues "
            "with --resume. Evaluate with `transgrasp eval det --weights RUN`."
        ),
    )
    p.add_argument("--config", type=Path, action="append", default=[],
                   help="run YAML (repeatable; later files override earlier ones); required unless --resume")
    p.add_argument("--data", type=Path, required=True, help="training dataset folder (or COCO .json)")
    p.add_argument("--val-data", type=Path, default=None,
                   help="held-out dataset for evaluation (default: data.val_fraction of --data, split by id hash)")
    p.add_argument("--out", type=Path, required=True, help="run folder to write")
    p.add_argument("--resume", action="store_true",
                   help="continue the run in --out from its latest checkpoint, with its saved config")
    p.add_argument("--init", type=Path, default=None,
                   help="start from these detector weights (run folder or .safetensors), e.g. stage-2 fine-tuning")
    p.add_argument("--backbone-weights", type=Path, default=None,
                   help="local torchvision ImageNet ResNet weights (.safetensors or .pth) of model.backbone.depth")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config value, e.g. --set train.max_steps=200 (repeatable)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (logs still go to metrics.jsonl)")
    p.set_defaults(func=run, resume_hint="continue from the last checkpoint with --resume (and no --config: the run's "
                   "saved config is used)")


def run(args: argparse.Namespace) -> int:
    from transgrasp.core.config import to_dict
    from transgrasp.core.errors import InputError
    from transgrasp.core.io import check_output_path
    from transgrasp.datasets import open_dataset
    from transgrasp.datasets.split import split_dataset
    from transgrasp.training import fit
    from transgrasp.training.det import DetTask, load_run_config

    check_output_path(args.out, folder=True)
    saved = args.out / "config.yaml"
    if args.resume and saved.is_file():
        if args.config:
            raise InputError("--resume continues with the run's saved config.yaml; drop --config (use --set to change)")
        cfg = load_run_config([saved], args.overrides)
        backbone_weights = None  # the resolved config and the checkpoint already hold everything
    else:
        if not args.config:
            raise InputError("give --config (e.g. configs/det_lite.yaml), or --resume an existing run")
        cfg = load_run_config(args.config, args.overrides)
        backbone_weights = args.backbone_weights
    dataset = open_dataset(args.data, kind=cfg.data.kind or None)
    if args.val_data is not None:
        train, val = dataset, open_dataset(args.val_data, kind=cfg.data.kind or None)
    elif cfg.data.val_fraction > 0:
        train, val = split_dataset(dataset, cfg.data.val_fraction, cfg.data.split_seed)
    else:
        train, val = dataset, None
    if not len(train):
        raise InputError(f"no training images in {args.data} (data.val_fraction={cfg.data.val_fraction} leaves none)")
    task = DetTask(cfg, train, val if val is not None and len(val) else None, backbone_weights=backbone_weights)
    result = fit(
        task, task.config.train, args.out, run_config=to_dict(task.config), resume=args.resume,
        init_weights=args.init, progress=not args.no_progress,
    )
    where = result.weights or result.checkpoint
    status = "stopped early (continue with --resume)" if result.stopped_early else "finished"
    last = result.evals[-1] if result.evals else {}
    shown = ("ap_box", "ap_mask", "boundary_iou_ap", "boundary_f")
    metrics = ", ".join(f"{k}={last[k]:.1f}" for k in shown if k in last)
    n_val = len(val) if val is not None else 0
    print(f"train det {status}: {result.step}/{result.total_steps} steps in {result.elapsed_s:.0f} s; "
          f"{len(train)} train / {n_val} val images; weights: {where}" + (f"; {metrics}" if metrics else ""))
    return 0
