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

__all__ = ["METRIC_KEYS", "RAW", "evaluate_methods", "format_table", "object_rows"]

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
    per_object: list[dict[str, Any]] | None = None,
) -> dict[str, dict[str, float]]:
    """Depth and normal errors of each method inside the transparent masks.

    Args:
        samples: :class:`~transgrasp.datasets.Sample` objects with ``depth_raw_m``, ``depth_gt_m``,
            ``intrinsics`` and instance masks (samples without a transparent pixel are skipped).
        methods: name -> completer; ``None`` means the raw sensor depth.
        resize_to: evaluate depth errors at ``(width, height)`` (e.g. ClearGrasp's 256x144).
        progress: called with 1 after each sample.
        per_object: when a list, one row per method, sample and transparent object is appended to it (see
            :func:`object_rows`): which objects carry a method's error.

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
            if per_object is not None:
                names = np.asarray(s.label_names, dtype=object)[s.transparent] if len(s.masks) else []
                per_object.extend(object_rows(name, str(s.sample_id), pred, s.depth_gt_m, obj_masks, list(names)))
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


def object_rows(
    method: str, sample_id: str, pred: np.ndarray, gt: np.ndarray, masks: np.ndarray, names: list[str],
) -> list[dict[str, Any]]:
    """One row per object mask: ``method, sample, object`` (index among the sample's transparent objects),
    ``name``, ``n_pixels`` (with ground truth), ``rmse_m``, ``mae_m``, ``bias_m`` (median of prediction minus
    truth: positive = too far), ``missing`` (share of its pixels the method left at 0), ``sse_m2`` (its sum of
    squared errors over the predicted pixels, to rank objects by their share of a frame's error). Metres, at
    full resolution; objects with no ground-truth pixel are left out."""
    rows = []
    for k, m in enumerate(np.asarray(masks, dtype=bool)):
        sel = m & (gt > 0)
        n = int(sel.sum())
        if n == 0:
            continue
        p, g = pred[sel], gt[sel]
        ok = p > 0
        e = (p[ok] - g[ok]).astype(np.float64)
        rows.append({
            "method": method, "sample": sample_id, "object": k, "name": names[k] if k < len(names) else "",
            "n_pixels": n, "rmse_m": float(np.sqrt(np.mean(e * e))) if len(e) else None,
            "mae_m": float(np.mean(np.abs(e))) if len(e) else None,
            "bias_m": float(np.median(e)) if len(e) else None, "missing": float(1.0 - ok.mean()),
            "sse_m2": float(np.sum(e * e)),
        })
    return rows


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
