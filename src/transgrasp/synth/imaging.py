"""Camera image formation after the renderer: exposure, white balance, noise, blur, JPEG.

Domain randomisation aimed at real cameras; every draw is returned so it can be recorded
in ``meta.json``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from transgrasp.core.io import cv2
from transgrasp.synth.config import CameraEffectsConfig

__all__ = ["form_image", "linear_to_srgb", "luminance"]


def luminance(rgb_linear: np.ndarray) -> np.ndarray:
    """Rec. 709 luminance of a linear RGB image, (H, W) float."""
    return rgb_linear @ np.array([0.2126, 0.7152, 0.0722], dtype=rgb_linear.dtype)


def linear_to_srgb(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)


def form_image(rng: np.random.Generator, rgb_linear: np.ndarray, cfg: CameraEffectsConfig
               ) -> tuple[np.ndarray, float, dict[str, Any]]:
    """Linear radiance (H, W, 3) -> 8-bit sRGB image, the exposure gain used, and the draws.

    Auto-exposure scales the mean luminance to ``auto_exposure_target`` before an EV offset;
    then white-balance gains, photon + read noise, Gaussian blur, sRGB encoding, JPEG round trip.
    """
    ev = float(rng.uniform(*cfg.exposure_ev_range))
    wb = rng.uniform(*cfg.white_balance_range, 2)
    shot = float(rng.uniform(*cfg.shot_noise_range))
    read = float(rng.uniform(*cfg.read_noise_range))
    blur = float(rng.uniform(*cfg.blur_sigma_px_range))
    use_jpeg = bool(rng.random() < cfg.jpeg_probability)
    quality = int(rng.integers(cfg.jpeg_quality_range[0], cfg.jpeg_quality_range[1] + 1))
    mean_lum = float(np.mean(luminance(rgb_linear)))
    gain = cfg.auto_exposure_target / max(mean_lum, 1e-6) * 2.0**ev
    img = rgb_linear.astype(np.float64) * gain * np.array([wb[0], 1.0, wb[1]])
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
              "read_noise": read, "blur_sigma_px": blur, "jpeg_quality": quality if use_jpeg else None}
    return out, gain, record
