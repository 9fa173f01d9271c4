"""Detector training examples: label selection, mask-consistent augmentation, tensors for Mask R-CNN.

An example is ``(rgb (H, W, 3) uint8, masks (N, H, W) bool, labels (N,) int64)`` plus, where the data has
them, the raw sensor depth and its intrinsics; every geometric augmentation is applied to the image, its
masks and its depth (and the intrinsics) together, so boxes (recomputed from the masks) and the depth
channels of the RGB-D variant stay consistent. Photometric augmentation touches the RGB only.

:func:`depth_channels` is the one place the RGB-D detector's extra input channels are computed from raw
depth, and :func:`model_input` the one place a network input is assembled, for training, evaluation and
inference alike.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import numpy as np
import torch
from torch import Tensor

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.core.frame import validate_depth_m, validate_rgb
from transgrasp.core.io import cv2
from transgrasp.geometry.fitting import fit_plane_ransac

__all__ = [
    "DEPTH_SCALE_M",
    "HEIGHT_SCALE_M",
    "PLANE_MAX_POINTS",
    "PLANE_MIN_PIXELS",
    "PLANE_THRESHOLD_M",
    "AugmentConfig",
    "DetExample",
    "augment_example",
    "boxes_from_masks",
    "depth_channels",
    "example_from_sample",
    "example_to_tensors",
    "image_to_tensor",
    "model_input",
]

DEPTH_SCALE_M = 2.0
"""Depth channel = ``clip(depth / DEPTH_SCALE_M, 0, 1)``: 0..2 m (a bench scene) spans [0, 1]."""
HEIGHT_SCALE_M = 0.25
"""Height channel = ``clip(height / HEIGHT_SCALE_M, -1, 1)``: +-25 cm above/below the plane spans [-1, 1]."""
PLANE_MIN_PIXELS = 200
"""Fewer valid depth pixels than this: no plane is fitted and the height channel is all 0."""
PLANE_THRESHOLD_M = 0.01
"""RANSAC inlier distance of the dominant-plane fit (sensor noise at a metre is several millimetres)."""
PLANE_MAX_POINTS = 5000
"""The plane is fitted on about this many valid pixels (a regular pixel grid over them, so it is deterministic)."""


class DetExample(NamedTuple):
    """One training image with its instances (and its raw depth, for the RGB-D variant)."""

    rgb: np.ndarray
    """(H, W, 3) uint8."""
    masks: np.ndarray
    """(N, H, W) bool."""
    labels: np.ndarray
    """(N,) int64 class ids >= 1."""
    depth: np.ndarray | None = None
    """(H, W) float32 metres of the raw sensor depth (0 = missing; never the ground truth), or None."""
    intrinsics: CameraIntrinsics | None = None
    """Intrinsics of ``rgb`` and ``depth`` (updated by every geometric augmentation), or None."""


@dataclass
class AugmentConfig:
    """Training-time augmentation: geometric steps move image, masks and depth together; photometric ones
    (colour jitter, white balance, blur, noise, JPEG) change the RGB only. Every draw comes from the given
    generator; a probability of 0 switches a step off."""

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
    white_balance_prob: float = 0.5
    """Probability of a white-balance error: one gain per RGB channel."""
    white_balance: float = 0.1
    """Each channel's gain is drawn from [1 - w, 1 + w]."""
    blur_prob: float = 0.2
    """Probability of a Gaussian blur (defocus, motion)."""
    blur_sigma: tuple[float, float] = (0.3, 1.0)
    """Blur standard deviation range, pixels."""
    noise_prob: float = 0.3
    """Probability of additive Gaussian sensor noise (independent per pixel and channel)."""
    noise_std: tuple[float, float] = (1.0, 4.0)
    """Noise standard deviation range, in 0..255 intensity levels."""
    jpeg_prob: float = 0.3
    """Probability of a JPEG re-compression (the last photometric step)."""
    jpeg_quality: tuple[int, int] = (50, 95)
    """JPEG quality range (inclusive)."""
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
    The example carries the sample's raw sensor depth (``depth_raw_m``, never ``depth_gt_m``) and
    intrinsics where it has them.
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
    depth = getattr(sample, "depth_raw_m", None)
    if depth is not None:
        depth, _ = validate_depth_m(depth, name="raw depth", nonfinite="zero")
        if depth.shape != rgb.shape[:2]:
            raise InputError(f"sample {getattr(sample, 'sample_id', '?')}: raw depth is {depth.shape}, "
                             f"rgb {rgb.shape[:2]}")
    return DetExample(rgb, masks[keep], labels[keep], depth, getattr(sample, "intrinsics", None))


def _flip(example: DetExample) -> DetExample:
    """Mirror left-right; the intrinsics become the mirrored camera's (``cx -> W - 1 - cx``)."""
    W = example.rgb.shape[1]
    depth = None if example.depth is None else np.ascontiguousarray(example.depth[:, ::-1])
    K = example.intrinsics
    if K is not None:
        K = CameraIntrinsics(K.fx, K.fy, W - 1 - K.cx, K.cy, K.width, K.height)
    return DetExample(np.ascontiguousarray(example.rgb[:, ::-1]), np.ascontiguousarray(example.masks[:, :, ::-1]),
                      example.labels, depth, K)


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
    out_depth = None
    if example.depth is not None:  # nearest neighbour: no depth mixed across an edge; padding = 0 = missing
        depth = cv.resize(example.depth, (w, h), interpolation=cv.INTER_NEAREST)
        out_depth = np.zeros((H, W), dtype=np.float32)
        out_depth[dy : dy + ch, dx : dx + cw] = depth[sy : sy + ch, sx : sx + cw]
    K = example.intrinsics
    if K is not None:  # a longer (shorter) lens, then the window: the principal point moves by the offsets
        Ks = K.scaled(w, h)
        K = CameraIntrinsics(Ks.fx, Ks.fy, Ks.cx - sx + dx, Ks.cy - sy + dy, W, H)
    return DetExample(out_rgb, out_masks, example.labels, out_depth, K)


def _colour(rgb: np.ndarray, cfg: AugmentConfig, rng: np.random.Generator) -> np.ndarray:
    x = rgb.astype(np.float32)
    x *= rng.uniform(1 - cfg.brightness, 1 + cfg.brightness)
    mean = x.mean()
    x = (x - mean) * rng.uniform(1 - cfg.contrast, 1 + cfg.contrast) + mean
    grey = x @ np.array([0.299, 0.587, 0.114], dtype=np.float32)
    x = (x - grey[..., None]) * rng.uniform(1 - cfg.saturation, 1 + cfg.saturation) + grey[..., None]
    return np.clip(np.rint(x), 0, 255).astype(np.uint8)


def _photometric(rgb: np.ndarray, cfg: AugmentConfig, rng: np.random.Generator) -> np.ndarray:
    """White balance, blur, sensor noise, JPEG, each with its probability (the camera's order)."""
    cv = cv2()
    if rng.random() < cfg.white_balance_prob:
        gains = rng.uniform(1 - cfg.white_balance, 1 + cfg.white_balance, size=3).astype(np.float32)
        rgb = np.clip(np.rint(rgb.astype(np.float32) * gains), 0, 255).astype(np.uint8)
    if rng.random() < cfg.blur_prob:
        sigma = float(rng.uniform(*cfg.blur_sigma))
        if sigma > 0:
            rgb = cv.GaussianBlur(rgb, (0, 0), sigmaX=sigma, sigmaY=sigma, borderType=cv.BORDER_REFLECT_101)
    if rng.random() < cfg.noise_prob:
        std = float(rng.uniform(*cfg.noise_std))
        noisy = rgb.astype(np.float32) + rng.normal(0.0, std, size=rgb.shape).astype(np.float32)
        rgb = np.clip(np.rint(noisy), 0, 255).astype(np.uint8)
    if rng.random() < cfg.jpeg_prob:
        lo, hi = cfg.jpeg_quality
        quality = int(rng.integers(int(lo), int(hi) + 1))
        ok, buf = cv.imencode(".jpg", np.ascontiguousarray(rgb[..., ::-1]), [cv.IMWRITE_JPEG_QUALITY, quality])
        if not ok:
            raise InputError(f"JPEG augmentation failed at quality {quality}")
        rgb = cv.imdecode(buf, cv.IMREAD_COLOR)[..., ::-1]
    return np.ascontiguousarray(rgb)


def _check_augment(cfg: AugmentConfig) -> None:
    probs = ("hflip_prob", "white_balance_prob", "blur_prob", "noise_prob", "jpeg_prob")
    for name in probs:
        if not 0.0 <= getattr(cfg, name) <= 1.0:
            raise InputError(f"data.augment.{name} must be in [0, 1], got {getattr(cfg, name)}")
    lo, hi = cfg.jpeg_quality
    if not 1 <= lo <= hi <= 100:
        raise InputError(f"data.augment.jpeg_quality must be 1 <= lo <= hi <= 100, got {list(cfg.jpeg_quality)}")
    if not 0.0 <= cfg.white_balance < 1.0:
        raise InputError(f"data.augment.white_balance must be in [0, 1), got {cfg.white_balance}")
    for name in ("blur_sigma", "noise_std", "scale_range"):
        lo_f, hi_f = getattr(cfg, name)
        if not 0.0 <= lo_f <= hi_f:
            raise InputError(f"data.augment.{name} must be 0 <= lo <= hi, got {list(getattr(cfg, name))}")


def augment_example(example: DetExample, cfg: AugmentConfig, rng: np.random.Generator) -> DetExample:
    """Random flip, zoom (crop/pad back to size), colour jitter and photometric noise; uses only ``rng``.

    Flip and zoom move the RGB, the masks and the depth together (depth resampled nearest-neighbour,
    0 = missing where zooming out pads) and update the intrinsics to match.
    """
    _check_augment(cfg)
    out = DetExample(*example)
    if rng.random() < cfg.hflip_prob:
        out = _flip(out)
    lo, hi = cfg.scale_range
    scale = float(rng.uniform(lo, hi))
    if abs(scale - 1.0) > 1e-3:
        out = _zoom(out, scale, rng)
    rgb = _photometric(_colour(out.rgb, cfg, rng), cfg, rng)
    keep = out.masks.sum(axis=(1, 2)) >= cfg.min_mask_pixels
    return DetExample(rgb, out.masks[keep], out.labels[keep], out.depth, out.intrinsics)


def image_to_tensor(rgb: np.ndarray) -> Tensor:
    """(H, W, 3) uint8 -> (3, H, W) float32 in [0, 1]."""
    rgb = validate_rgb(rgb)
    return torch.from_numpy(rgb).permute(2, 0, 1).float().div_(255.0)


def _as_intrinsics(K: CameraIntrinsics | np.ndarray, shape: tuple[int, int]) -> CameraIntrinsics:
    if isinstance(K, CameraIntrinsics):
        if K.shape != shape:
            raise InputError(
                f"the depth is {shape[1]}x{shape[0]} but the intrinsics are for {K.width}x{K.height}; "
                "scale them with .scaled() or crop them with .cropped()"
            )
        return K
    return CameraIntrinsics.from_K(np.asarray(K), shape[1], shape[0])


def depth_channels(depth_m: np.ndarray, K: CameraIntrinsics | np.ndarray) -> np.ndarray:
    """The RGB-D detector's three extra input channels from raw sensor depth: (3, H, W) float32.

    0. depth ``clip(depth / DEPTH_SCALE_M, 0, 1)`` (0 where missing);
    1. validity ``depth > 0`` as 0/1 (a D435 loses most glass pixels);
    2. height above the dominant plane (the bench) ``clip(height / HEIGHT_SCALE_M, -1, 1)``, 0 where
       depth is missing. The plane is a RANSAC fit (:func:`~transgrasp.geometry.fit_plane_ransac`, seed 0,
       :data:`PLANE_THRESHOLD_M`) to the back-projected valid pixels, oriented so the camera is above it.
       With fewer than :data:`PLANE_MIN_PIXELS` valid pixels, or no plane hypothesis at all, this channel
       is all 0 ("no height known").

    Args:
        depth_m: (H, W) float metres, 0 = missing (NaN/inf are taken as missing); the raw sensor depth.
        K: the depth image's :class:`~transgrasp.core.camera.CameraIntrinsics` (its size must match) or a
            3x3 camera matrix.
    """
    depth, _ = validate_depth_m(depth_m, name="depth_m", nonfinite="zero")
    H, W = depth.shape
    intr = _as_intrinsics(K, (H, W))
    valid = depth > 0
    out = np.zeros((3, H, W), dtype=np.float32)
    out[0] = np.clip(depth / DEPTH_SCALE_M, 0.0, 1.0)
    out[1] = valid
    n_valid = int(valid.sum())
    if n_valid < PLANE_MIN_PIXELS:
        return out
    step = max(1, int(np.sqrt(n_valid / PLANE_MAX_POINTS)))  # a regular pixel grid keeps about that many
    vs, us = np.nonzero(valid[::step, ::step])
    vs, us = vs * step, us * step
    if len(vs) < PLANE_MIN_PIXELS:  # valid pixels that dodge the grid: a stride over all of them instead
        vs, us = np.nonzero(valid)
        stride = -(-n_valid // PLANE_MAX_POINTS)
        vs, us = vs[::stride], us[::stride]
    z = depth[vs, us].astype(np.float64)
    pts = np.stack([(us - intr.cx) * z / intr.fx, (vs - intr.cy) * z / intr.fy, z], axis=-1)
    try:
        normal, offset, _ = fit_plane_ransac(pts, threshold_m=PLANE_THRESHOLD_M, seed=0)
    except InputError:  # collinear points (a single row of depth): no plane, no height
        return out
    if offset < 0:  # height(p) = normal . p + offset > 0 on the camera's side (the camera is at the origin)
        normal, offset = -normal, -offset
    # p = z r with r = ((u - cx) / fx, (v - cy) / fy, 1), so height = z (normal . r) + offset, separable in u and v
    cols = normal[0] * (np.arange(W) - intr.cx) / intr.fx
    rows = normal[1] * (np.arange(H) - intr.cy) / intr.fy + normal[2]
    ray = (rows[:, None] + cols[None, :]).astype(np.float32)
    height = depth * ray + np.float32(offset)
    out[2] = np.where(valid, np.clip(height / np.float32(HEIGHT_SCALE_M), -1.0, 1.0), 0.0)
    return out


def model_input(
    rgb: np.ndarray,
    depth_m: np.ndarray | None = None,
    K: CameraIntrinsics | np.ndarray | None = None,
    input_channels: str = "rgb",
) -> Tensor:
    """The network input of one image: (3, H, W) RGB in [0, 1], or for ``"rgbd"`` (6, H, W) with
    :func:`depth_channels` after the RGB. An RGB model ignores ``depth_m`` and ``K``.

    Raises:
        InputError: an ``rgbd`` input without depth or intrinsics, or a depth of another size than ``rgb``.
    """
    image = image_to_tensor(rgb)
    if input_channels == "rgb":
        return image
    if input_channels != "rgbd":
        raise InputError(f"input_channels must be 'rgb' or 'rgbd', got {input_channels!r}")
    if depth_m is None or K is None:
        raise InputError(
            "this detector was trained on RGB-D (model.input_channels=rgbd): give the raw sensor depth (metres) "
            "and the intrinsics with every image, e.g. segmenter(rgb, frame.depth_m, frame.intrinsics); "
            "or use an RGB detector"
        )
    depth = np.asarray(depth_m)
    if depth.shape[:2] != image.shape[1:]:
        raise InputError(f"depth is {depth.shape} but the image is {tuple(image.shape[1:])}; register them first")
    return torch.cat([image, torch.from_numpy(depth_channels(depth, K))], dim=0)


def example_to_tensors(example: DetExample, input_channels: str = "rgb") -> tuple[Tensor, dict[str, Tensor]]:
    """Image tensor (:func:`model_input`) and torchvision detection target (``boxes`` float32 xyxy,
    ``labels`` int64, ``masks`` uint8)."""
    masks = np.asarray(example.masks, dtype=bool)
    target = {
        "boxes": torch.from_numpy(boxes_from_masks(masks)).reshape(-1, 4),
        "labels": torch.from_numpy(np.asarray(example.labels, dtype=np.int64)).reshape(-1),
        "masks": torch.from_numpy(masks.astype(np.uint8)),
    }
    return model_input(example.rgb, example.depth, example.intrinsics, input_channels), target
