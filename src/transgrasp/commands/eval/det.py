"""`transgrasp eval det`: AP_box, AP_mask, Boundary IoU AP and Boundary F of detectors, as the paper's Table I."""

from __future__ import annotations

import argparse
import functools
from pathlib import Path
from typing import Any

_METHODS = {
    "baseline": "Baseline (Mask R-CNN)",
    "attention": "+ Attention only",
    "edge": "+ Edge Branch only",
    "full": "Ours (full method)",
}


def register(sub: Any) -> None:
    p = sub.add_parser(
        "det",
        help="evaluate detectors: AP_box, AP_mask (pycocotools), Boundary IoU AP, Boundary F",
        description=(
            "Evaluate one or more trained detectors (run folders from `transgrasp train det`, e.g. the four "
            "Table I variants) on a dataset with instance masks. Prints a Table-I-style table and writes "
            '{variant: {"ap_box", "ap_mask", "boundary_iou_ap", "boundary_f"}} in percent (an RGB-D detector, '
            'model.input_channels=rgbd, is "<variant>+rgbd" and gets each image\'s raw depth). Without --weights '
            "the detector shipped with the package is evaluated."
        ),
    )
    p.add_argument("--weights", type=Path, nargs="+", default=None,
                   help="run folder(s), checkpoint folder(s) or .safetensors file(s) with their config.yaml")
    p.add_argument("--data", type=Path, required=True, help="dataset folder (or COCO .json) with ground truth")
    p.add_argument("--out", type=Path, required=True, help="JSON file to write")
    p.add_argument("--held-out", action="store_true",
                   help="evaluate only the validation split the run held out of --data (its data.val_fraction)")
    p.add_argument("--max-images", type=int, default=0, help="evaluate at most this many images (0 = all)")
    p.add_argument("--device", default="cpu", help="torch device (cpu, cuda)")
    p.set_defaults(func=run)


def _run_data_config(weights: Path) -> Any:
    from transgrasp.checkpoint import resolve_weights_path
    from transgrasp.core.errors import CheckpointError, InputError
    from transgrasp.perception.inference import config_beside
    from transgrasp.training.det import DetRunConfig, load_run_config

    try:
        return load_run_config([config_beside(resolve_weights_path(weights))]).data
    except (InputError, CheckpointError):  # a bare model config (no data section): use the defaults
        return DetRunConfig().data


def run(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.progress import Progress
    from rich.table import Table

    from transgrasp.core.errors import InputError
    from transgrasp.core.io import atomic_save_json, check_output_path
    from transgrasp.datasets import open_dataset
    from transgrasp.datasets.split import split_dataset
    from transgrasp.evaluation.det import TABLE_KEYS, evaluate_detector
    from transgrasp.perception import Segmenter, variant_name

    check_output_path(args.out)
    if args.max_images < 0:
        raise InputError(f"--max-images must be >= 0 (0 = all), got {args.max_images}")
    dataset = open_dataset(args.data)
    runs = args.weights if args.weights else [None]
    results: dict[str, dict[str, float]] = {}
    flags: dict[str, tuple[bool, bool]] = {}
    console = Console()
    for weights in runs:
        seg = Segmenter.from_pretrained(weights, device=args.device)
        data_cfg = _run_data_config(weights) if weights is not None else None
        label_mode = data_cfg.label_mode if data_cfg is not None else "transparent"
        samples_ds = dataset
        if args.held_out and data_cfg is not None:
            samples_ds = split_dataset(dataset, data_cfg.val_fraction, data_cfg.split_seed)[1]
        n = len(samples_ds) if args.max_images <= 0 else min(args.max_images, len(samples_ds))
        samples = [samples_ds[i] for i in range(n)]
        name = variant_name(seg.config) + ("+rgbd" if seg.wants_depth else "")  # the RGB-D input variant
        key = name if name not in results else f"{name}:{Path(weights).name if weights else 'shipped'}"
        with Progress(console=console, transient=True) as bar:
            job = bar.add_task(f"eval det {key}", total=n)
            metrics = evaluate_detector(seg, samples, label_mode, progress=functools.partial(bar.advance, job))
        results[key] = {k: round(metrics[k], 2) for k in TABLE_KEYS}
        flags[key] = (seg.config.attention.enabled, seg.config.edge.enabled)
    atomic_save_json(args.out, results)

    table = Table(title=f"Instance segmentation on {args.data} ({n} images)")
    for col in ("ID", "Method", "E-CBAM", "Edge Branch", "AP_box (%)", "AP_mask (%)", "Boundary IoU AP (%)",
                "Boundary F (%)"):
        table.add_column(col, justify="left" if col == "Method" else "center")
    base = results.get("baseline")
    for i, (key, row) in enumerate(results.items(), start=1):
        cells = []
        for k in TABLE_KEYS:
            cell = f"{row[k]:.1f}"
            if base is not None and key != "baseline":
                cell += f" ({row[k] - base[k]:+.1f})"
            cells.append(cell)
        att, edge = flags[key]
        variant = key.split(":")[0]
        method = _METHODS.get(variant.removesuffix("+rgbd"), variant) + (" RGB-D" if variant.endswith("+rgbd") else "")
        method += f" [{key.split(':', 1)[1]}]" if ":" in key else ""
        table.add_row(str(i), method, "✓" if att else "×", "✓" if edge else "×", *cells)
    console.print(table)
    console.print(f"wrote {args.out}")
    return 0
