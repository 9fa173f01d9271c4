"""Depth-completion and surface-normal metrics (the ClearGrasp / TransCG protocol).

Per image, over the evaluation pixels ``mask & (gt > 0) & finite(gt)`` (by default the
transparent-object mask; pixels without ground truth are always ignored):

- ``rmse = sqrt(mean((pred - gt)^2))`` [m], ``mae = mean(|pred - gt|)`` [m], ``rel = mean(|pred - gt| / gt)``;
- ``d105``, ``d110``, ``d125``: percent of pixels with ``max(pred / gt, gt / pred) < 1.05 / 1.10 / 1.25``.

A prediction of 0 (missing, e.g. raw sensor depth) is *kept* and counts with its full error
(``|0 - gt| = gt``, never inside a δ threshold), as TransCG's metrics do: a method is not rewarded
for leaving holes. Non-finite predictions are an error. Each image gives one value per metric and
the dataset value is the mean over images that have at least one evaluation pixel.

Optionally every image is first resized to ClearGrasp's 256x144 with nearest-neighbour sampling
for depth and mask alike (interpolating depth would blend valid pixels with holes).

Normals: angular error ``acos(clip(n_pred . n_gt, -1, 1))`` in degrees over pixels where both
normals are defined and the mask holds; mean, median and percent under 11.25 / 22.5 / 30 degrees.
Normals from depth come from :func:`transgrasp.geometry.normals_from_depth`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError

__all__ = [
    "CLEARGRASP_EVAL_SIZE",
    "DEPTH_KEYS",
    "NORMAL_KEYS",
    "depth_errors",
    "evaluate_depth",
    "evaluate_normals",
    "normal_errors",
    "normal_errors_from_depth",
    "resize_nearest",
]

#: ClearGrasp's evaluation resolution (width, height).
CLEARGRASP_EVAL_SIZE = (256, 144)
DEPTH_KEYS = ("rmse", "mae", "rel", "d105", "d110", "d125")
NORMAL_KEYS = ("normal_mean_deg", "normal_median_deg", "normal_11_25", "normal_22_5", "normal_30")


def _as_depth(depth: np.ndarray, name: str) -> np.ndarray:
    d = np.asarray(depth)
    if d.ndim != 2:
        raise InputError(f"{name} must be (H, W) metres, got shape {d.shape}")
    if not np.issubdtype(d.dtype, np.floating):
        raise InputError(f"{name} has integer dtype {d.dtype}: convert sensor units to metres first (e.g. / 1000)")
    return d.astype(np.float64)


def resize_nearest(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Nearest-neighbour resize of an (H, W) or (H, W, C) array to ``size = (width, height)``.

    Sample ``j`` of the output reads input ``floor((j + 0.5) * W_in / W_out)`` (pixel centres aligned).
    """
    arr = np.asarray(image)
    w, h = int(size[0]), int(size[1])
    if w <= 0 or h <= 0:
        raise InputError(f"resize size must be positive (width, height), got {size}")
    H, W = arr.shape[:2]
    rows = np.minimum(((np.arange(h) + 0.5) * H / h).astype(np.int64), H - 1)
    cols = np.minimum(((np.arange(w) + 0.5) * W / w).astype(np.int64), W - 1)
    return arr[rows][:, cols]


def depth_errors(pred_m: np.ndarray, gt_m: np.ndarray, mask: np.ndarray | None = None) -> dict[str, float]:
    """Depth metrics of one image.

    Args:
        pred_m: (H, W) predicted depth, metres (0 = missing; counted with its error).
        gt_m: (H, W) ground truth, metres (0 or non-finite = no GT: ignored).
        mask: (H, W) bool evaluation region (e.g. transparent objects); None = every pixel with GT.

    Returns:
        ``{"rmse", "mae" (m), "rel", "d105", "d110", "d125" (%), "n_pixels"}``; with no evaluation
        pixel the metrics are NaN and ``n_pixels`` is 0.
    """
    pred = _as_depth(pred_m, "pred_m")
    gt = _as_depth(gt_m, "gt_m")
    if pred.shape != gt.shape:
        raise InputError(f"prediction is {pred.shape} but ground truth is {gt.shape}; resize to one size first")
    valid = np.isfinite(gt) & (gt > 0)
    if mask is not None:
        m = np.asarray(mask, dtype=bool)
        if m.shape != gt.shape:
            raise InputError(f"mask is {m.shape} but depth is {gt.shape}")
        valid &= m
    n = int(valid.sum())
    if n == 0:
        return {**dict.fromkeys(DEPTH_KEYS, float("nan")), "n_pixels": 0.0}
    p, g = pred[valid], gt[valid]
    if not np.all(np.isfinite(p)):
        raise InputError(f"prediction has {int((~np.isfinite(p)).sum())} NaN/inf pixels inside the evaluation mask; "
                         "mark missing depth with 0")
    if np.any(p < 0):
        raise InputError("prediction has negative depth; depth must be >= 0 (0 = missing)")
    err = p - g
    with np.errstate(divide="ignore"):
        ratio = np.maximum(p / g, np.where(p > 0, g / np.where(p > 0, p, 1.0), np.inf))
    return {
        "rmse": float(np.sqrt(np.mean(err**2))),
        "mae": float(np.mean(np.abs(err))),
        "rel": float(np.mean(np.abs(err) / g)),
        "d105": float(100.0 * np.mean(ratio < 1.05)),
        "d110": float(100.0 * np.mean(ratio < 1.10)),
        "d125": float(100.0 * np.mean(ratio < 1.25)),
        "n_pixels": float(n),
    }


def _mean_over_images(per_image: list[dict[str, float]], keys: Sequence[str]) -> dict[str, float]:
    used = [r for r in per_image if r["n_pixels"] > 0]
    out = {k: (float(np.mean([r[k] for r in used])) if used else float("nan")) for k in keys}
    out["n_images"] = float(len(used))
    out["n_images_skipped"] = float(len(per_image) - len(used))
    return out


def evaluate_depth(
    preds_m: Sequence[np.ndarray],
    gts_m: Sequence[np.ndarray],
    masks: Sequence[np.ndarray | None] | None = None,
    resize_to: tuple[int, int] | None = None,
) -> dict[str, float]:
    """Per-image depth metrics averaged over images (ClearGrasp/TransCG protocol).

    Args:
        preds_m, gts_m: per image (H, W) metres.
        masks: per image (H, W) bool evaluation region (None entries or None = all GT pixels).
        resize_to: ``(width, height)``, e.g. :data:`CLEARGRASP_EVAL_SIZE`, nearest-neighbour.

    Returns:
        mean ``rmse, mae, rel, d105, d110, d125`` plus ``n_images`` (with evaluation pixels) and
        ``n_images_skipped``.
    """
    if len(preds_m) != len(gts_m):
        raise InputError(f"{len(preds_m)} predictions but {len(gts_m)} ground-truth images")
    if masks is not None and len(masks) != len(gts_m):
        raise InputError(f"{len(masks)} masks but {len(gts_m)} ground-truth images")
    if not len(gts_m):
        raise InputError("no images to evaluate")
    per_image = []
    for k, (p, g) in enumerate(zip(preds_m, gts_m)):
        m = masks[k] if masks is not None else None
        if resize_to is not None:
            p, g = resize_nearest(p, resize_to), resize_nearest(g, resize_to)
            m = resize_nearest(m, resize_to) if m is not None else None
        per_image.append(depth_errors(p, g, m))
    return _mean_over_images(per_image, DEPTH_KEYS)


def _as_normals(normals: np.ndarray, name: str) -> np.ndarray:
    n = np.asarray(normals, dtype=np.float64)
    if n.ndim != 3 or n.shape[2] != 3:
        raise InputError(f"{name} must be (H, W, 3), got shape {n.shape}")
    return n


def normal_errors(pred_normals: np.ndarray, gt_normals: np.ndarray, mask: np.ndarray | None = None) -> dict[str, float]:
    """Angular error of one image's normals (degrees).

    Args:
        pred_normals, gt_normals: (H, W, 3) camera-frame normals; NaN or zero-length = undefined (ignored).
            They are normalised here, so unnormalised predictions are fine.
        mask: (H, W) bool evaluation region or None.

    Returns:
        ``{"normal_mean_deg", "normal_median_deg", "normal_11_25", "normal_22_5", "normal_30" (%), "n_pixels"}``.
    """
    p = _as_normals(pred_normals, "pred_normals")
    g = _as_normals(gt_normals, "gt_normals")
    if p.shape != g.shape:
        raise InputError(f"predicted normals are {p.shape} but ground truth is {g.shape}")
    lp = np.linalg.norm(np.nan_to_num(p), axis=2)
    lg = np.linalg.norm(np.nan_to_num(g), axis=2)
    valid = np.isfinite(p).all(axis=2) & np.isfinite(g).all(axis=2) & (lp > 1e-9) & (lg > 1e-9)
    if mask is not None:
        m = np.asarray(mask, dtype=bool)
        if m.shape != p.shape[:2]:
            raise InputError(f"mask is {m.shape} but normals are {p.shape[:2]}")
        valid &= m
    n = int(valid.sum())
    if n == 0:
        return {**dict.fromkeys(NORMAL_KEYS, float("nan")), "n_pixels": 0.0}
    cos = np.einsum("ij,ij->i", p[valid] / lp[valid, None], g[valid] / lg[valid, None])
    ang = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    return {
        "normal_mean_deg": float(np.mean(ang)),
        "normal_median_deg": float(np.median(ang)),
        "normal_11_25": float(100.0 * np.mean(ang < 11.25)),
        "normal_22_5": float(100.0 * np.mean(ang < 22.5)),
        "normal_30": float(100.0 * np.mean(ang < 30.0)),
        "n_pixels": float(n),
    }


def normal_errors_from_depth(
    pred_m: np.ndarray, gt: np.ndarray, intrinsics: CameraIntrinsics, mask: np.ndarray | None = None,
    max_depth_jump_m: float = 0.02,
) -> dict[str, float]:
    """Normal errors of a predicted depth: normals of ``pred_m`` against ``gt``.

    ``gt`` is a GT depth (H, W) metres (its normals are computed the same way) or GT normals (H, W, 3).
    """
    from transgrasp.geometry import normals_from_depth

    pred_d = _as_depth(pred_m, "pred_m").astype(np.float32)
    pred_n = normals_from_depth(pred_d, intrinsics, max_depth_jump_m=max_depth_jump_m)
    gt_arr = np.asarray(gt)
    if gt_arr.ndim == 2:
        gt_d = _as_depth(gt_arr, "gt").astype(np.float32)
        gt_d = np.where(np.isfinite(gt_d), gt_d, 0.0).astype(np.float32)
        gt_n = normals_from_depth(gt_d, intrinsics, max_depth_jump_m=max_depth_jump_m)
    else:
        gt_n = _as_normals(gt_arr, "gt")
    return normal_errors(pred_n, gt_n, mask)


def evaluate_normals(
    pred_normals: Sequence[np.ndarray], gt_normals: Sequence[np.ndarray], masks: Sequence[Any] | None = None
) -> dict[str, float]:
    """Per-image normal errors averaged over images (mean of per-image mean / median / shares)."""
    if len(pred_normals) != len(gt_normals):
        raise InputError(f"{len(pred_normals)} predicted normal maps but {len(gt_normals)} ground-truth maps")
    if not len(gt_normals):
        raise InputError("no images to evaluate")
    per_image = [normal_errors(p, g, masks[k] if masks is not None else None)
                 for k, (p, g) in enumerate(zip(pred_normals, gt_normals))]
    return _mean_over_images(per_image, NORMAL_KEYS)
