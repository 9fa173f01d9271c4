"""Camera image formation after the renderer: exposure, white balance, noise, blur, JPEG.

Domain randomisation aimed at real cameras; every draw is returned so it can be recorded
in ``meta.json``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import ndimage

from transgrasp.core.errors import InputError
from transgrasp.core.io import cv2
from transgrasp.synth.config import CameraEffectsConfig

__all__ = ["denoise_where", "form_image", "linear_to_srgb", "luminance", "remove_fireflies"]


def luminance(rgb_linear: np.ndarray) -> np.ndarray:
    """Rec. 709 luminance of a linear RGB image, (H, W) float."""
    return rgb_linear @ np.array([0.2126, 0.7152, 0.0722], dtype=rgb_linear.dtype)


#: The 8-neighbourhood of a pixel (3x3 without its centre).
_RING = np.array([[1, 1, 1], [1, 0, 1], [1, 1, 1]], dtype=bool)


def remove_fireflies(rgb_linear: np.ndarray, ratio: float = 4.0, floor: float = 0.05) -> tuple[np.ndarray, int]:
    """Replace isolated outlier pixels of a path-traced image by the median of their 8 neighbours.

    A firefly is one rare path of huge weight (typically diffuse → glass → light panel, which
    emitter sampling cannot find through the glass) landing in one pixel. A pixel is replaced
    when its luminance exceeds ``ratio`` times its neighbours' median luminance (plus ``floor``
    times the image's mean luminance, so dark noise is left alone) *and* none of its neighbours
    exceeds half that threshold: the end of a thin highlight line or a bright patch has bright
    neighbours and is kept (two fireflies side by side, rare as a square, are kept too). Only
    those pixels change, so a smooth image is returned unchanged.

    Args:
        rgb_linear: (H, W, 3) float linear radiance.
        ratio: how many times brighter than its neighbourhood a pixel must be (> 1).
        floor: absolute margin as a fraction of the mean luminance (>= 0).

    Returns:
        The filtered image (float32) and the number of pixels replaced.
    """
    img = np.asarray(rgb_linear, dtype=np.float32)
    if img.ndim != 3 or img.shape[2] != 3:
        raise InputError(f"remove_fireflies needs an (H, W, 3) image, got shape {img.shape}")
    if not ratio > 1.0 or not floor >= 0.0:
        raise InputError(f"remove_fireflies: need ratio > 1 and floor >= 0, got ratio={ratio}, floor={floor}")
    lum = luminance(img).astype(np.float64)
    around = ndimage.median_filter(lum, footprint=_RING, mode="reflect")
    threshold = ratio * (around + floor * max(float(lum.mean()), 1e-12))
    bright_neighbours = _count_neighbours_above(lum, 0.5 * threshold)
    fire = (lum > threshold) & (bright_neighbours == 0)
    n = int(fire.sum())
    if n == 0:
        return img, 0
    out = img.copy()
    for c in range(3):
        med = ndimage.median_filter(img[..., c], footprint=_RING, mode="reflect")
        out[..., c][fire] = med[fire]
    return out, n


def _count_neighbours_above(lum: np.ndarray, level: np.ndarray) -> np.ndarray:
    """For each pixel, how many of its 8 neighbours exceed that pixel's ``level``."""
    H, W = lum.shape
    padded = np.pad(lum, 1, mode="edge")
    count = np.zeros((H, W), dtype=np.int32)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            if dy or dx:
                count += padded[1 + dy : 1 + dy + H, 1 + dx : 1 + dx + W] > level
    return count


def denoise_where(rgb_linear: np.ndarray, mask: np.ndarray, strength: float, margin_px: float = 2.0) -> np.ndarray:
    """Non-local-means denoising (``cv2.fastNlMeansDenoisingColored``) of a linear image inside ``mask`` only.

    Path-traced glass is speckled at low spp; a network should not learn "speckle = glass". The
    image is normalised to its mean luminance, sRGB-encoded to 8 bits for OpenCV, denoised with
    ``h = strength``, decoded, and blended in on the mask grown by ``margin_px`` pixels (feathered);
    pixels brighter than the 8-bit range keep their rendered value, the rest of the image is unchanged.
    """
    img = np.asarray(rgb_linear, dtype=np.float32)
    if strength <= 0 or not mask.any():
        return img
    scale = 0.18 / max(float(np.mean(luminance(img))), 1e-6)
    x = img * scale
    srgb8 = (linear_to_srgb(x) * 255.0 + 0.5).astype(np.uint8)
    den = cv2().fastNlMeansDenoisingColored(np.ascontiguousarray(srgb8), None, float(strength), float(strength), 5, 15)
    d = den.astype(np.float32) / 255.0
    lin = np.where(d <= 0.04045, d / 12.92, ((d + 0.055) / 1.055) ** 2.4) / scale
    grown = ndimage.distance_transform_edt(~mask) <= max(float(margin_px), 0.0)
    w = ndimage.gaussian_filter(grown.astype(np.float32), 1.0)
    w = np.where(x.max(axis=-1) < 1.0, w, 0.0)[..., None]
    return (img * (1.0 - w) + lin * w).astype(np.float32)


def linear_to_srgb(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)


def form_image(rng: np.random.Generator, rgb_linear: np.ndarray, cfg: CameraEffectsConfig
               ) -> tuple[np.ndarray, float, dict[str, Any]]:
    """Linear radiance (H, W, 3) -> 8-bit sRGB image, the exposure gain used, and the draws.

    Auto-exposure scales the mean luminance to ``auto_exposure_target`` before an EV offset;
    then white-balance gains, saturation, photon + read noise, Gaussian blur, sRGB encoding, JPEG round trip.
    """
    ev = float(rng.uniform(*cfg.exposure_ev_range))
    wb = rng.uniform(*cfg.white_balance_range, 2)
    shot = float(rng.uniform(*cfg.shot_noise_range))
    read = float(rng.uniform(*cfg.read_noise_range))
    blur = float(rng.uniform(*cfg.blur_sigma_px_range))
    use_jpeg = bool(rng.random() < cfg.jpeg_probability)
    quality = int(rng.integers(cfg.jpeg_quality_range[0], cfg.jpeg_quality_range[1] + 1))
    saturation = float(rng.uniform(*cfg.saturation_range))
    mean_lum = float(np.mean(luminance(rgb_linear)))
    gain = cfg.auto_exposure_target / max(mean_lum, 1e-6) * 2.0**ev
    img = rgb_linear.astype(np.float64) * gain * np.array([wb[0], 1.0, wb[1]])
    if saturation != 1.0:
        grey = luminance(img)[..., None]
        img = np.clip(grey + saturation * (img - grey), 0.0, None)
    img = img + rng.standard_normal(img.shape) * np.sqrt(np.clip(img, 0, None)) * shot
    img = img + rng.standard_normal(img.shape) * read
    if blur > 0.05:
        img = cv2().GaussianBlur(img, (0, 0), blur)
    out = (linear_to_srgb(img) * 255.0 + 0.5).astype(np.uint8)
    if use_jpeg:
        ok, buf = cv2().imencode(".jpg", np.ascontiguousarray(out[..., ::-1]), [cv2().IMWRITE_JPEG_QUALITY, quality])
        if ok:
            out = np.ascontiguousarray(cv2().imdecode(buf, cv2().IMREAD_COLOR)[..., ::-1])
    record = {"exposure_ev": ev, "exposure_gain": gain, "white_balance_rb": wb.tolist(), "shot_noise": shot,
              "read_noise": read, "blur_sigma_px": blur, "jpeg_quality": quality if use_jpeg else None,
              "saturation": saturation}
    return out, gain, record
