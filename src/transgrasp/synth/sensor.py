"""RealSense D435-like raw depth from ground truth, and the statistics that calibrate it.

Physics modelled (each a named step in :func:`simulate_d435_depth`):

1. **Stereo disparity noise.** Depth comes from disparity ``d = f b / z``; sub-pixel
   matching error ``sigma_d`` gives ``sigma_z = z^2 sigma_d / (f b)`` (Intel's RMS-error
   formula). The error field is spatially correlated over the correlation window.
2. **Stereo occlusion.** The right imager, ``b`` to the side, cannot see the background
   just left of a foreground edge: those pixels get no match (shadow bands).
3. **Weak texture.** Where the local contrast of the scene seen by the imagers is below a
   threshold (dark, uniform, specular surfaces), matching fails.
4. **Transparent surfaces.** The IR dot pattern mostly passes through glass: a return
   that survives lands on what is *behind* the glass (the see-through depth, the GT of the
   scene with the glass and clear liquids removed); a few land on the glass itself.
   Returns are lost where the dots reflect specularly away (Fresnel reflectance at the
   incidence angle from the GT normal), where the incidence is grazing, and where the
   two imagers' views through the curved glass disagree (left/right check) — more so the
   farther the background lies behind the glass, since refraction shifts the dots it sees
   by an amount that grows with that distance and differs between the imagers. These
   failures are spatially correlated: a thresholded Gaussian random field whose marginal
   drop probability is the physical one, so holes are blobs, not salt.
5. **Flying pixels.** At depth edges the correlation window straddles both sides and
   the depth is a mix of the two.
6. **Small holes and range limits** off glass (dust, IR saturation; min/max range).

:func:`depth_error_statistics` computes exactly the figures the real D435 captures give in
``ARCHITECTURE.md``, so the model is calibrated against them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import ndimage
from scipy.special import ndtr

from transgrasp.core.errors import InputError
from transgrasp.synth.config import SensorConfig

__all__ = [
    "REAL_D435_GLASS",
    "correlated_uniform",
    "depth_error_statistics",
    "fresnel_reflectance",
    "incidence_angle",
    "local_contrast",
    "simulate_d435_depth",
    "stereo_occlusion_mask",
]

#: Ranges measured on real D435 captures of glass (ARCHITECTURE.md; glass missing mean 0.54), for comparison.
REAL_D435_GLASS: dict[str, tuple[float, float]] = {
    "glass_missing_fraction": (0.29, 0.77),
    "glass_behind_1cm_fraction": (0.53, 0.89),
    "glass_median_error_m": (0.01, 0.05),
    "off_glass_median_abs_error_m": (0.001, 0.002),
}


def fresnel_reflectance(cos_i: np.ndarray, n: float = 1.5) -> np.ndarray:
    """Unpolarised Fresnel reflectance of an air→dielectric interface, given ``cos`` of the incidence angle."""
    cos_i = np.clip(np.abs(np.asarray(cos_i, dtype=np.float64)), 0.0, 1.0)
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos_i**2)) / n
    cos_t = np.sqrt(np.maximum(0.0, 1.0 - sin_t**2))
    rs = (cos_i - n * cos_t) / (cos_i + n * cos_t + 1e-12)
    rp = (n * cos_i - cos_t) / (n * cos_i + cos_t + 1e-12)
    return 0.5 * (rs**2 + rp**2)


def incidence_angle(normals_cam: np.ndarray, fx: float, fy: float, cx: float, cy: float) -> np.ndarray:
    """Angle (rad) between each pixel's viewing ray and the surface normal, (H, W)."""
    H, W = normals_cam.shape[:2]
    u = (np.arange(W) - cx) / fx
    v = (np.arange(H) - cy) / fy
    rays = np.stack(np.broadcast_arrays(u[None, :], v[:, None], np.ones((1, 1))), axis=-1)
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    cos = np.abs(np.sum(rays * normals_cam, axis=-1))
    return np.arccos(np.clip(cos, 0.0, 1.0))


def correlated_uniform(rng: np.random.Generator, shape: tuple[int, int], sigma_px: float) -> np.ndarray:
    """A spatially correlated field with uniform [0, 1] marginals (Gaussian field through its CDF).

    Thresholding it at ``p`` selects a fraction ``p`` of pixels in blobs of size ~``sigma_px``.
    """
    g = ndimage.gaussian_filter(rng.standard_normal(shape), max(sigma_px, 1e-3), mode="reflect")
    g = (g - g.mean()) / (g.std() + 1e-12)
    return ndtr(g)


def stereo_occlusion_mask(depth_m: np.ndarray, focal_px: float, baseline_m: float) -> np.ndarray:
    """Pixels the second imager (``baseline_m`` to the right) cannot see, (H, W) bool.

    A pixel at depth z is hidden when a nearer pixel at depth z' lies to its right within
    the disparity difference ``f b (1/z' - 1/z)``.
    """
    z = np.where(depth_m > 0, depth_m, np.inf)
    disp = np.where(np.isfinite(z), focal_px * baseline_m / z, 0.0)
    occluded = np.zeros(depth_m.shape, dtype=bool)
    max_shift = int(np.ceil(disp.max(initial=0.0) - disp[disp > 0].min(initial=0.0))) if (disp > 0).any() else 0
    for s in range(1, max_shift + 1):
        right = np.full_like(disp, 0.0)
        right[:, :-s] = disp[:, s:]
        occluded |= (right - disp) >= s
    return occluded & (depth_m > 0)


def local_contrast(luminance: np.ndarray, window_px: int) -> np.ndarray:
    """Std of log-luminance in a ``window_px`` box: the texture a correlation window can match on."""
    L = np.log(np.maximum(np.asarray(luminance, dtype=np.float64), 1e-4))
    mean = ndimage.uniform_filter(L, window_px, mode="reflect")
    sq = ndimage.uniform_filter(L * L, window_px, mode="reflect")
    return np.sqrt(np.maximum(sq - mean * mean, 0.0))


def simulate_d435_depth(
    rng: np.random.Generator,
    depth_gt_m: np.ndarray,
    see_through_m: np.ndarray,
    normals_cam: np.ndarray,
    transparent_mask: np.ndarray,
    luminance: np.ndarray,
    intrinsics: Any,
    cfg: SensorConfig | None = None,
) -> tuple[np.ndarray, dict[str, Any]]:
    """Raw D435-like depth (H, W) float32 metres, 0 = no return, and the per-image draws.

    Args:
        rng: generator (the only source of randomness).
        depth_gt_m: (H, W) planar GT depth including glass, 0 = nothing.
        see_through_m: (H, W) planar GT depth of the scene without glass / clear liquid.
        normals_cam: (H, W, 3) GT unit normals (camera frame, facing the camera).
        transparent_mask: (H, W) bool, pixels whose first surface is glass.
        luminance: (H, W) linear luminance of the rendered image (texture for matching).
        intrinsics: ``CameraIntrinsics`` of the images.
        cfg: sensor parameters.
    """
    cfg = cfg or SensorConfig()
    depth_gt_m = np.asarray(depth_gt_m, dtype=np.float64)
    H, W = depth_gt_m.shape
    for name, arr in (("see_through_m", see_through_m), ("transparent_mask", transparent_mask),
                      ("luminance", luminance)):
        if np.shape(arr) != (H, W):
            raise InputError(f"{name} has shape {np.shape(arr)}, expected {(H, W)} like depth_gt_m")
    if np.shape(normals_cam) != (H, W, 3):
        raise InputError(f"normals_cam has shape {np.shape(normals_cam)}, expected {(H, W, 3)}")
    glass = np.asarray(transparent_mask, dtype=bool) & (depth_gt_m > 0)
    scale = W / 640.0  # parameters are stated at 640x480
    f_ir = cfg.focal_px_640 * scale
    fb = f_ir * cfg.baseline_m
    corr = max(cfg.correlation_px_640 * scale, 0.5)

    # Per-capture conditions (laser power, ambient IR, exposure) vary between frames.
    projector = float(np.exp(rng.normal(0.0, cfg.capture_variation)))
    see_through_w = float(np.clip(cfg.see_through_weight + rng.normal(0.0, 0.1 * cfg.capture_variation), 0.3, 0.98))

    # 4. transparent surfaces: what the sensor sees on glass
    theta = incidence_angle(normals_cam, intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy)
    R = fresnel_reflectance(np.cos(theta))
    grazing = ndtr((np.degrees(theta) - cfg.grazing_deg) / cfg.grazing_width_deg)
    # Left/right consistency: the two imagers look through the curved wall at slightly different
    # angles; where the normal turns fast (|grad n| per 640-px pixel), the refracted views disagree.
    n_grad = sum(np.hypot(*np.gradient(normals_cam[..., k])) for k in range(3)) * scale
    lr_fail = np.clip(cfg.lr_gain * n_grad, 0.0, cfg.lr_max)
    p_drop = np.clip((cfg.glass_drop_base + cfg.fresnel_gain * R) / projector + grazing + lr_fail, 0.0, 1.0)
    drop_field = correlated_uniform(rng, (H, W), corr)
    glass_lost = glass & (drop_field < p_drop)
    mode_field = correlated_uniform(rng, (H, W), corr * 1.5)
    through = glass & ~glass_lost & (mode_field < see_through_w) & (see_through_m > 0)
    # Refraction displaces the dots seen through the wall in proportion to how far behind the glass
    # the background is, differently for the two imagers: far backgrounds fail the left/right check.
    behind_m = np.clip(see_through_m - depth_gt_m, 0.0, None)
    survive = np.exp(-behind_m / cfg.refraction_decorrelation_m)
    through_lost = through & (correlated_uniform(rng, (H, W), corr) >= survive)
    glass_lost |= through_lost
    through &= ~through_lost
    on_surface = glass & ~glass_lost & ~through & (mode_field >= see_through_w)

    target = np.where(through, see_through_m, depth_gt_m)
    target = np.where(glass & ~through & ~on_surface, 0.0, target)
    target = np.where(glass_lost, 0.0, target)

    # 1. disparity noise (spatially correlated, larger on weak texture)
    contrast = local_contrast(luminance, max(3, round(7 * scale) | 1))
    # the projector's dots give every lit surface texture; scene texture only helps a little more
    texture_factor = 1.0 + cfg.weak_texture_noise_gain * np.clip(1.0 - contrast / (4 * cfg.min_texture), 0.0, 1.0)
    noise = ndimage.gaussian_filter(rng.standard_normal((H, W)), 1.0 * max(scale, 0.5))
    noise /= noise.std() + 1e-12
    disp = np.where(target > 0, fb / np.maximum(target, 1e-6), 0.0)
    # sub-pixel error is stated in 640-px pixels; in this image's pixels it scales with the width
    disp_noisy = disp + cfg.subpixel_std * scale * texture_factor * noise
    disp_noisy = np.where(on_surface, fb / np.maximum(depth_gt_m + rng.normal(0, cfg.wall_return_std_m, (H, W)), 1e-3),
                          disp_noisy)
    raw = np.where((target > 0) & (disp_noisy > 0), fb / np.maximum(disp_noisy, 1e-9), 0.0)

    # 2. stereo occlusion shadows (computed on what the imagers see)
    occluded = stereo_occlusion_mask(np.where(glass, see_through_m, depth_gt_m), f_ir, cfg.baseline_m)
    raw[occluded & ~glass] = 0.0

    # 3. weak texture off glass (the projector adds dots, so only very flat dark regions fail)
    weak = (contrast < cfg.min_texture) & (luminance < 0.02) & ~glass
    raw[weak] = 0.0

    # 5. flying pixels at depth edges
    zmax = ndimage.maximum_filter(np.where(depth_gt_m > 0, depth_gt_m, 0.0), 3)
    zmin = -ndimage.maximum_filter(-np.where(depth_gt_m > 0, depth_gt_m, np.inf), 3)
    edge = (zmax - zmin > cfg.edge_jump_m) & np.isfinite(zmin) & (raw > 0) & ~glass
    fly = edge & (rng.random((H, W)) < cfg.edge_flying_prob)
    lam = rng.random((H, W))
    raw = np.where(fly, lam * zmin + (1 - lam) * zmax, raw)

    # 6. small holes off glass and range limits
    seeds = (rng.random((H, W)) < cfg.small_hole_rate) & ~glass
    holes = ndimage.binary_dilation(seeds, iterations=max(1, round(1.5 * scale)))
    raw[holes] = 0.0
    raw[(raw < cfg.min_range_m) | (raw > cfg.max_range_m)] = 0.0
    raw[~np.isfinite(raw)] = 0.0
    draws = {"projector_strength": projector, "see_through_weight": see_through_w}
    return raw.astype(np.float32), draws


def depth_error_statistics(raw_m: np.ndarray, gt_m: np.ndarray, glass_mask: np.ndarray,
                           behind_threshold_m: float = 0.01, min_hole_px: int | None = None) -> dict[str, float]:
    """The real-D435 glass figures for one image (NaN where a figure has no pixels).

    Returns a dict:
        ``glass_pixels``; ``glass_missing_fraction`` (share of glass pixels with GT but no return);
        ``glass_behind_1cm_fraction`` (of glass returns, share more than ``behind_threshold_m`` behind the GT);
        ``glass_median_error_m`` (median of raw − GT over glass returns);
        ``glass_large_hole_fraction`` (share of missing glass pixels in connected holes of at least
        ``min_hole_px`` pixels, default 0.1% of the image — near 0 for salt-and-pepper, near 1 for blobs);
        ``off_glass_median_abs_error_m`` and ``off_glass_missing_fraction`` on pixels with GT outside the mask.
    """
    raw = np.asarray(raw_m, dtype=np.float64)
    gt = np.asarray(gt_m, dtype=np.float64)
    glass_mask = np.asarray(glass_mask, dtype=bool)
    if raw.shape != gt.shape or glass_mask.shape != gt.shape:
        raise InputError(f"raw {raw.shape}, gt {gt.shape} and glass mask {glass_mask.shape} must have one shape")
    valid = gt > 0
    glass = glass_mask & valid
    off = ~glass_mask & valid
    n_glass = int(glass.sum())
    nan = float("nan")
    out: dict[str, float] = {"glass_pixels": float(n_glass)}
    if n_glass:
        missing = glass & (raw <= 0)
        returned = glass & (raw > 0)
        err = raw[returned] - gt[returned]
        out["glass_missing_fraction"] = float(missing.sum() / n_glass)
        out["glass_behind_1cm_fraction"] = float((err > behind_threshold_m).mean()) if err.size else nan
        out["glass_median_error_m"] = float(np.median(err)) if err.size else nan
        min_px = min_hole_px if min_hole_px is not None else max(4, round(1e-3 * gt.size))
        labels, n = ndimage.label(missing)
        if n and missing.any():
            sizes = np.bincount(labels.ravel())[1:]
            out["glass_large_hole_fraction"] = float(sizes[sizes >= min_px].sum() / missing.sum())
        else:
            out["glass_large_hole_fraction"] = nan
    else:
        for k in ("glass_missing_fraction", "glass_behind_1cm_fraction", "glass_median_error_m",
                  "glass_large_hole_fraction"):
            out[k] = nan
    if off.any():
        ret = off & (raw > 0)
        out["off_glass_missing_fraction"] = float(1.0 - ret.sum() / off.sum())
        out["off_glass_median_abs_error_m"] = float(np.median(np.abs(raw[ret] - gt[ret]))) if ret.any() else nan
    else:
        out["off_glass_missing_fraction"] = nan
        out["off_glass_median_abs_error_m"] = nan
    return out
