"""Detector training examples: label selection, mask-consistent augmentation, tensors for Mask R-CNN.

An example is ``(rgb (H, W, 3) uint8, masks (N, H, W) bool, labels (N,) int64)``; every geometric
augmentation is applied to the image and its masks together, so boxes (recomputed from the masks)
stay consistent.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import numpy as np
import torch
from torch import Tensor

from transgrasp.core.errors import InputError
from transgrasp.core.frame import validate_rgb
from transgrasp.core.io import cv2

__all__ = [
    "AugmentConfig",
    "DetExample",
    "augment_example",
    "boxes_from_masks",
    "example_from_sample",
    "example_to_tensors",
    "image_to_tensor",
]


class DetExample(NamedTuple):
    """One training image with its instances."""

    rgb: np.ndarray
    """(H, W, 3) uint8."""
    masks: np.ndarray
    """(N, H, W) bool."""
    labels: np.ndarray
    """(N,) int64 class ids >= 1."""


@dataclass
class AugmentConfig:
    """Training-time augmentation (all applied to image and masks together)."""

    hflip_prob: float = 0.5
    """Probability of a horizontal flip."""
    scale_range: tuple[float, float] = (0.75, 1.25)
    """Zoom factor range; the zoomed image is cropped or zero-padded back to its size at a random offset."""
    brightness: float = 0.2
    """Brightness factor drawn from [1 - b, 1 + b]."""
    contrast: float = 0.2
    """Contrast factor drawn from [1 - c, 1 + c] (around the image mean)."""
    saturation: float = 0.2
    """Saturation factor drawn from [1 - s, 1 + s] (around the per-pixel grey value)."""
    min_mask_pixels: int = 4
    """Instances left with fewer pixels after cropping are dropped."""


def boxes_from_masks(masks: np.ndarray) -> np.ndarray:
    """(N, H, W) bool -> (N, 4) float32 ``[x1, y1, x2, y2]`` with x2, y2 one past the last pixel."""
    out = np.zeros((masks.shape[0], 4), dtype=np.float32)
    for i, m in enumerate(masks):
        ys = np.flatnonzero(m.any(axis=1))
        xs = np.flatnonzero(m.any(axis=0))
        if ys.size:
            out[i] = (xs[0], ys[0], xs[-1] + 1, ys[-1] + 1)
    return out


def example_from_sample(sample: Any, label_mode: Literal["transparent", "category"] = "transparent") -> DetExample:
    """Training targets from a :class:`transgrasp.datasets.Sample` (or anything with the same fields).

    ``label_mode="transparent"``: the transparent, non-crowd instances become class 1 (opaque
    distractors are background); ``"category"``: every non-crowd instance keeps its category id.
    Empty masks are dropped; an image without instances is a valid (all-background) example.
    """
    rgb = validate_rgb(sample.rgb, name=f"sample {getattr(sample, 'sample_id', '?')}: rgb")
    masks = np.asarray(sample.masks, dtype=bool).reshape(-1, *rgb.shape[:2])
    n = masks.shape[0]
    labels = np.asarray(sample.labels, dtype=np.int64).reshape(-1)
    crowd = np.asarray(getattr(sample, "iscrowd", np.zeros(n, bool)), dtype=bool).reshape(-1)
    if crowd.size != n:
        crowd = np.zeros(n, dtype=bool)
    keep = ~crowd & masks.any(axis=(1, 2))
    if label_mode == "transparent":
        transparent = np.asarray(getattr(sample, "transparent", np.ones(n, bool)), dtype=bool).reshape(-1)
        keep &= transparent
        labels = np.ones(n, dtype=np.int64)
    elif label_mode != "category":
        raise InputError(f"label_mode must be 'transparent' or 'category', got {label_mode!r}")
    return DetExample(rgb, masks[keep], labels[keep])


def _zoom(example: DetExample, scale: float, rng: np.random.Generator) -> DetExample:
    cv = cv2()
    H, W = example.rgb.shape[:2]
    h, w = max(round(H * scale), 1), max(round(W * scale), 1)
    rgb = cv.resize(example.rgb, (w, h), interpolation=cv.INTER_LINEAR)
    masks = np.zeros((0, h, w), np.uint8)
    if len(example.masks):
        masks = np.stack([cv.resize(m.astype(np.uint8), (w, h), interpolation=cv.INTER_NEAREST) for m in example.masks])
    out_rgb = np.zeros((H, W, 3), dtype=np.uint8)
    out_masks = np.zeros((masks.shape[0], H, W), dtype=bool)
    # source window (crop when zoomed in) and destination offset (pad when zoomed out)
    sy = int(rng.integers(0, h - H + 1)) if h > H else 0
    sx = int(rng.integers(0, w - W + 1)) if w > W else 0
    dy = int(rng.integers(0, H - h + 1)) if h < H else 0
    dx = int(rng.integers(0, W - w + 1)) if w < W else 0
    ch, cw = min(h, H), min(w, W)
    out_rgb[dy : dy + ch, dx : dx + cw] = rgb[sy : sy + ch, sx : sx + cw]
    out_masks[:, dy : dy + ch, dx : dx + cw] = masks[:, sy : sy + ch, sx : sx + cw] > 0
    return DetExample(out_rgb, out_masks, example.labels)


def _colour(rgb: np.ndarray, cfg: AugmentConfig, rng: np.random.Generator) -> np.ndarray:
    x = rgb.astype(np.float32)
    x *= rng.uniform(1 - cfg.brightness, 1 + cfg.brightness)
    mean = x.mean()
    x = (x - mean) * rng.uniform(1 - cfg.contrast, 1 + cfg.contrast) + mean
    grey = x @ np.array([0.299, 0.587, 0.114], dtype=np.float32)
    x = (x - grey[..., None]) * rng.uniform(1 - cfg.saturation, 1 + cfg.saturation) + grey[..., None]
    return np.clip(np.rint(x), 0, 255).astype(np.uint8)


def augment_example(example: DetExample, cfg: AugmentConfig, rng: np.random.Generator) -> DetExample:
    """Random flip, zoom (crop/pad back to size) and colour jitter; uses only ``rng``."""
    rgb, masks, labels = example
    if rng.random() < cfg.hflip_prob:
        rgb, masks = rgb[:, ::-1], masks[:, :, ::-1]
    out = DetExample(np.ascontiguousarray(rgb), np.ascontiguousarray(masks), labels)
    lo, hi = cfg.scale_range
    scale = float(rng.uniform(lo, hi))
    if abs(scale - 1.0) > 1e-3:
        out = _zoom(out, scale, rng)
    out = DetExample(_colour(out.rgb, cfg, rng), out.masks, out.labels)
    keep = out.masks.sum(axis=(1, 2)) >= cfg.min_mask_pixels
    return DetExample(out.rgb, out.masks[keep], out.labels[keep])


def image_to_tensor(rgb: np.ndarray) -> Tensor:
    """(H, W, 3) uint8 -> (3, H, W) float32 in [0, 1]."""
    rgb = validate_rgb(rgb)
    return torch.from_numpy(rgb).permute(2, 0, 1).float().div_(255.0)


def example_to_tensors(example: DetExample) -> tuple[Tensor, dict[str, Tensor]]:
    """Image tensor and torchvision detection target (``boxes`` float32 xyxy, ``labels`` int64, ``masks`` uint8)."""
    masks = np.asarray(example.masks, dtype=bool)
    target = {
        "boxes": torch.from_numpy(boxes_from_masks(masks)).reshape(-1, 4),
        "labels": torch.from_numpy(np.asarray(example.labels, dtype=np.int64)).reshape(-1),
        "masks": torch.from_numpy(masks.astype(np.uint8)),
    }
    return image_to_tensor(example.rgb), target
