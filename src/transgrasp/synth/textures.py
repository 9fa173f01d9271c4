"""Procedural bench textures (numpy): plain, wood, tiles, printed patterns, cloth.

Every texture is an (S, S, 3) float32 sRGB image in [0, 1] drawn from a generator, so a
scene's look depends only on its seed. They are hand-written rather than loaded so
nothing has to be downloaded; each one mimics a surface a lab bench really has, and
each has enough texture for a stereo sensor to match on (the sensor model measures that
texture on the rendered image, it is not assumed).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

__all__ = ["BENCH_KINDS", "TEXTURE_KINDS", "make_bench_texture", "make_texture", "smooth_noise"]

TEXTURE_KINDS = ("plain", "wood", "tiles", "printed", "cloth")
#: Lab bench tops (:func:`make_bench_texture`).
BENCH_KINDS = ("laminate", "white", "epoxy", "steel", "wood")


def smooth_noise(rng: np.random.Generator, shape: tuple[int, int], sigma_px: float) -> np.ndarray:
    """Gaussian-filtered white noise, normalised to zero mean and unit std, (H, W) float32."""
    field = ndimage.gaussian_filter(rng.standard_normal(shape), sigma_px, mode="wrap")
    field -= field.mean()
    return (field / (field.std() + 1e-12)).astype(np.float32)


def _colour(rng: np.random.Generator, lo: float = 0.1, hi: float = 0.9) -> np.ndarray:
    return rng.uniform(lo, hi, 3).astype(np.float32)


def make_texture(kind: str, rng: np.random.Generator, size: int = 256) -> np.ndarray:
    """One texture of ``kind`` (one of :data:`TEXTURE_KINDS`), (size, size, 3) float32 sRGB."""
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32) / size
    if kind == "plain":
        base = _colour(rng, 0.15, 0.85)
        img = base[None, None, :] * (1.0 + 0.04 * smooth_noise(rng, (size, size), 2.0))[..., None]
    elif kind == "wood":
        light, dark = _colour(rng, 0.45, 0.8) * [1.0, 0.75, 0.5], _colour(rng, 0.2, 0.45) * [1.0, 0.7, 0.45]
        warp = 0.08 * smooth_noise(rng, (size, size), size / 16)
        rings = np.sin(2 * np.pi * (rng.uniform(6, 14) * (yy + warp) + 0.3 * smooth_noise(rng, (size, size), 3)))
        t = (0.5 + 0.5 * rings)[..., None]
        img = light * t + dark * (1 - t)
    elif kind == "tiles":
        n = int(rng.integers(3, 9))
        tile, grout = _colour(rng, 0.5, 0.95), _colour(rng, 0.1, 0.5)
        gw = rng.uniform(0.03, 0.08)
        fx, fy = (xx * n) % 1.0, (yy * n) % 1.0
        is_grout = (fx < gw) | (fy < gw)
        per_tile = rng.uniform(0.9, 1.1, (n, n)).astype(np.float32)
        shade = per_tile[(yy * n).astype(int) % n, (xx * n).astype(int) % n]
        img = np.where(is_grout[..., None], grout, tile * shade[..., None])
        img = img * (1.0 + 0.05 * smooth_noise(rng, (size, size), 1.5))[..., None]
    elif kind == "printed":
        bg = _colour(rng, 0.6, 0.95)
        img = np.broadcast_to(bg, (size, size, 3)).copy()
        for _ in range(int(rng.integers(30, 80))):  # printed shapes: discs and bars of ink
            c = _colour(rng, 0.0, 0.8)
            cx, cy, r = rng.uniform(0, 1), rng.uniform(0, 1), rng.uniform(0.01, 0.08)
            if rng.random() < 0.5:
                m = (xx - cx) ** 2 + (yy - cy) ** 2 < r**2
            else:
                m = (np.abs(xx - cx) < r * rng.uniform(0.3, 3)) & (np.abs(yy - cy) < r * rng.uniform(0.1, 1))
            img[m] = c
    elif kind == "cloth":
        a, b = _colour(rng, 0.2, 0.8), _colour(rng, 0.2, 0.8)
        freq = rng.uniform(40, 90)
        weave = (np.sin(2 * np.pi * freq * xx) * np.sin(2 * np.pi * freq * yy) > 0)[..., None]
        check = ((np.floor(xx * rng.integers(4, 12)) + np.floor(yy * rng.integers(4, 12))) % 2)[..., None]
        img = np.where(check > 0, a, b) * np.where(weave, 1.0, 0.8)
        img = img * (1.0 + 0.08 * smooth_noise(rng, (size, size), 1.0))[..., None]
    else:
        from transgrasp.core.errors import InputError

        raise InputError(f"unknown texture kind {kind!r}; use one of {TEXTURE_KINDS}")
    return np.clip(img, 0.0, 1.0).astype(np.float32)


def make_bench_texture(kind: str, rng: np.random.Generator, size: int, level: float) -> np.ndarray:
    """A lab bench top of ``kind`` (one of :data:`BENCH_KINDS`) around the sRGB grey ``level``, (S, S, 3) float32.

    Laminate: a faint tint, fine grain and broad mottling; white: the same, paler; epoxy: dark
    with a fine speckle; steel: streaks along one axis (brushing); wood: :func:`make_texture`'s
    wood (``level`` unused).
    """
    if kind == "wood":
        return make_texture("wood", rng, size)
    if kind not in BENCH_KINDS:
        from transgrasp.core.errors import InputError

        raise InputError(f"unknown bench kind {kind!r}; use one of {BENCH_KINDS}")
    tint = 1.0 + rng.uniform(-0.04, 0.04, 3)
    if kind == "steel":
        streak = ndimage.gaussian_filter(rng.standard_normal((size, size)), (0.6, size / 6), mode="wrap")
        streak = (streak - streak.mean()) / (streak.std() + 1e-12)
        shade = 1.0 + 0.05 * streak + 0.03 * smooth_noise(rng, (size, size), size / 8)
    else:
        grain = {"laminate": 0.03, "white": 0.02, "epoxy": 0.18}[kind] * float(rng.uniform(0.5, 1.5))
        shade = 1.0 + grain * smooth_noise(rng, (size, size), 0.8) + 0.03 * smooth_noise(rng, (size, size), size / 6)
    img = float(level) * tint[None, None, :] * shade[..., None]
    return np.clip(img, 0.0, 1.0).astype(np.float32)
