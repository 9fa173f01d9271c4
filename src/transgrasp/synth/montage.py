"""Montage of one sample: RGB, raw depth, GT depth, error, instance masks, mask edges."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.core.io import cv2, write_rgb

__all__ = ["colorize_depth", "colorize_error", "montage"]


def colorize_depth(depth_m: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Depth -> RGB uint8 (turbo, near = blue); missing (0) is black."""
    from matplotlib import colormaps

    t = np.clip((depth_m - lo) / max(hi - lo, 1e-6), 0, 1)
    rgb = (colormaps["turbo"](t)[..., :3] * 255).astype(np.uint8)
    rgb[depth_m <= 0] = 0
    return rgb


def colorize_error(raw_m: np.ndarray, gt_m: np.ndarray, limit_m: float = 0.05) -> np.ndarray:
    """raw − GT -> RGB (red = behind the truth, blue = in front, ±``limit_m``); no return or no GT is black."""
    from matplotlib import colormaps

    err = np.where((raw_m > 0) & (gt_m > 0), raw_m - gt_m, 0.0)
    rgb = (colormaps["coolwarm"](np.clip(0.5 + err / (2 * limit_m), 0, 1))[..., :3] * 255).astype(np.uint8)
    rgb[(raw_m <= 0) | (gt_m <= 0)] = 0
    return rgb


def _label(img: np.ndarray, text: str) -> np.ndarray:
    img = img.copy()
    scale = max(0.35, img.shape[1] / 900)
    cv = cv2()
    cv.putText(img, text, (5, int(18 * scale / 0.5)), cv.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), 3, cv.LINE_AA)
    cv.putText(img, text, (5, int(18 * scale / 0.5)), cv.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 1, cv.LINE_AA)
    return img


def montage(root: str | Path, sample_id: str | None = None, out: str | Path | None = None) -> Path:
    """Write a 2x3 montage PNG of one sample (the first if ``sample_id`` is None); returns its path."""
    from scipy import ndimage

    from transgrasp.datasets.synthetic import list_samples, read_sample

    root = Path(root)
    if not root.is_dir():
        raise InputError(f"dataset folder not found: {root}")
    ids = list_samples(root)
    if not ids:
        raise InputError(f"no samples in {root}; generate some with: transgrasp synth --out {root}")
    sid = sample_id or ids[0]
    if sid not in ids:
        more = " ..." if len(ids) > 8 else ""
        raise InputError(f"sample {sid!r} not in {root}; available: {', '.join(ids[:8])}{more}")
    s = read_sample(root, sid)
    gt = s.depth_gt_m if s.depth_gt_m is not None else np.zeros(s.rgb.shape[:2], np.float32)
    raw = s.depth_raw_m if s.depth_raw_m is not None else np.zeros_like(gt)
    valid = gt[gt > 0]
    lo, hi = (float(np.percentile(valid, 1)), float(np.percentile(valid, 99))) if valid.size else (0.0, 1.0)
    glass = s.transparent_mask
    panels = [_label(s.rgb, "RGB"), _label(colorize_depth(raw, lo, hi), "raw depth (D435 model)"),
              _label(colorize_depth(gt, lo, hi), "GT depth"),
              _label(colorize_error(raw, gt), "raw - GT (red: behind, +-5 cm)")]
    overlay = s.rgb.astype(np.float64).copy()
    palette = np.random.default_rng(0).uniform(60, 255, (max(len(s.masks), 1) + 1, 3))
    for i, m in enumerate(s.masks):
        overlay[m] = 0.45 * overlay[m] + 0.55 * palette[i]
    panels.append(_label(overlay.astype(np.uint8), f"masks ({len(s.masks)}; {int(s.transparent.sum())} glass)"))
    edges = np.zeros(s.rgb.shape[:2], bool)
    for m in s.masks:
        edges |= m & ~ndimage.binary_erosion(m)
    edge_img = (0.35 * s.rgb).astype(np.uint8)
    edge_img[edges] = (255, 255, 255)
    edge_img[edges & glass] = (0, 255, 255)
    panels.append(_label(edge_img, "mask edges (cyan: glass)"))
    top, bottom = np.concatenate(panels[:3], axis=1), np.concatenate(panels[3:], axis=1)
    img = np.concatenate([top, bottom], axis=0)
    path = Path(out) if out is not None else root / f"montage_{sid}.png"
    write_rgb(path, img)
    return path
