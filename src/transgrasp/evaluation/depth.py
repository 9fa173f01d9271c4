"""Compare depth-completion methods on a dataset: the paper-style table (raw / classical / TDCNet / ours).

Every method is a callable with the :class:`~transgrasp.depth.Completer` signature
``(rgb, depth_m, edge_map, masks) -> depth_m``; ``raw`` is the sensor depth itself. Each method
sees the ground-truth transparent masks as its "detected" masks and their contour
(``mask - erosion``, the detector's edge target) as ``E_mask``, so the table isolates the depth
stage. Metrics come from :mod:`transgrasp.evaluation.depth_metrics` over the transparent-mask
pixels with valid ground truth, per image then averaged (ClearGrasp/TransCG protocol).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any

import numpy as np

from transgrasp.core.errors import InputError

__all__ = ["METRIC_KEYS", "RAW", "evaluate_methods", "format_table"]

#: Keys of each method's entry (metres, percent, degrees), as ``transgrasp eval depth`` writes them.
METRIC_KEYS = ("rmse", "mae", "rel", "d105", "d110", "d125", "normal_mean_deg", "normal_median_deg")
#: Name of the "method" that returns the raw sensor depth.
RAW = "raw"

CompleterFn = Callable[[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None], np.ndarray]


def evaluate_methods(
    samples: Iterable[Any],
    methods: Mapping[str, CompleterFn | None],
    *,
    resize_to: tuple[int, int] | None = None,
    progress: Callable[[int], None] | None = None,
) -> dict[str, dict[str, float]]:
    """Depth and normal errors of each method inside the transparent masks.

    Args:
        samples: :class:`~transgrasp.datasets.Sample` objects with ``depth_raw_m``, ``depth_gt_m``,
            ``intrinsics`` and instance masks (samples without a transparent pixel are skipped).
        methods: name -> completer; ``None`` means the raw sensor depth.
        resize_to: evaluate depth errors at ``(width, height)`` (e.g. ClearGrasp's 256x144).
        progress: called with 1 after each sample.

    Returns:
        ``{method: {rmse, mae, rel, d105, d110, d125, normal_mean_deg, normal_median_deg, normal_11_25,
        normal_22_5, normal_30, n_images}}`` — metres, percent, degrees; the normal shares are the percent of
        pixels under 11.25 / 22.5 / 30 degrees (all per image, then averaged over images).
    """
    from transgrasp.datasets.sample import edge_map_from_masks
    from transgrasp.evaluation.depth_metrics import evaluate_depth, normal_errors_from_depth

    preds: dict[str, list[np.ndarray]] = {name: [] for name in methods}
    normals: dict[str, list[dict[str, float]]] = {name: [] for name in methods}
    gts, masks = [], []
    for s in samples:
        if s.depth_raw_m is None or s.depth_gt_m is None or s.intrinsics is None:
            raise InputError(
                f"sample {s.sample_id!r} lacks raw depth, ground-truth depth or intrinsics; "
                "depth evaluation needs all three (synthetic, ClearGrasp or TransCG layouts)"
            )
        obj_masks = s.masks[s.transparent] if len(s.masks) else s.masks
        region = s.transparent_mask & (s.depth_gt_m > 0)
        if not region.any():
            if progress:
                progress(1)
            continue
        edge = edge_map_from_masks(obj_masks, s.image_size)
        # rendered GT normals when the sample has them on the region, else normals of the GT depth
        has_normals = s.normals_gt is not None and np.isfinite(s.normals_gt[region]).all(axis=-1).any()
        gt_normals = s.normals_gt if has_normals else s.depth_gt_m
        for name, fn in methods.items():
            if fn is None:
                pred = s.depth_raw_m
            elif getattr(fn, "needs_intrinsics", False):  # e.g. the pipeline's one-view object models
                needs_k: Any = fn  # a completer that also takes the frame's intrinsics
                pred = needs_k(s.rgb, s.depth_raw_m, edge, obj_masks, intrinsics=s.intrinsics)
            else:
                pred = fn(s.rgb, s.depth_raw_m, edge, obj_masks)
            preds[name].append(pred)
            normals[name].append(normal_errors_from_depth(pred, gt_normals, s.intrinsics, region))
        gts.append(s.depth_gt_m)
        masks.append(region)
        if progress:
            progress(1)
    if not gts:
        raise InputError("no sample has transparent-object pixels with ground-truth depth; nothing to evaluate")
    out: dict[str, dict[str, float]] = {}
    for name in methods:
        d = evaluate_depth(preds[name], gts, masks, resize_to=resize_to)
        rows = [r for r in normals[name] if r["n_pixels"] > 0]
        entry = {k: float(d[k]) for k in METRIC_KEYS[:6]}
        for key in ("normal_mean_deg", "normal_median_deg", "normal_11_25", "normal_22_5", "normal_30"):
            entry[key] = float(np.mean([r[key] for r in rows])) if rows else float("nan")
        entry["n_images"] = float(d.get("n_images", len(gts)))
        out[name] = entry
    return out


def format_table(results: Mapping[str, Mapping[str, float]], title: str = "Depth completion inside transparent masks"):
    """A ``rich`` table of :func:`evaluate_methods` output (RMSE/MAE in metres, δ in percent, normals in degrees)."""
    from rich.table import Table

    table = Table(title=title)
    for col in ("Method", "RMSE (m)", "MAE (m)", "REL", "δ<1.05", "δ<1.10", "δ<1.25", "Normal mean (°)",
                "Normal median (°)", "images"):
        table.add_column(col, justify="left" if col == "Method" else "right")
    for name, r in results.items():
        table.add_row(
            name,
            f"{r['rmse']:.4f}",
            f"{r['mae']:.4f}",
            f"{r['rel']:.3f}",
            f"{r['d105']:.1f}",
            f"{r['d110']:.1f}",
            f"{r['d125']:.1f}",
            f"{r['normal_mean_deg']:.1f}",
            f"{r['normal_median_deg']:.1f}",
            f"{int(r.get('n_images', 0))}",
        )
    return table
