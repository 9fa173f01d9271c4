"""Sensor model physics and the calibration statistics, on hand-made arrays."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from transgrasp.core.errors import InputError
from transgrasp.synth.camera import d435_intrinsics
from transgrasp.synth.config import SensorConfig
from transgrasp.synth.sensor import (
    correlated_uniform,
    depth_error_statistics,
    fresnel_reflectance,
    simulate_d435_depth,
    stereo_occlusion_mask,
)

INTR = d435_intrinsics(160, 120)


def test_fresnel_normal_incidence_and_grazing() -> None:
    assert fresnel_reflectance(np.array(1.0), 1.5) == pytest.approx(((1.5 - 1) / 2.5) ** 2, rel=1e-9)  # 0.04
    assert fresnel_reflectance(np.array(1e-6), 1.5) > 0.99
    cos = np.cos(np.radians([0, 30, 60, 80]))
    assert np.all(np.diff(fresnel_reflectance(cos)) > 0)


def test_statistics_hand_computed() -> None:
    gt = np.full((4, 4), 1.0)
    glass = np.zeros((4, 4), bool)
    glass[:2, :2] = True  # 4 glass pixels
    raw = gt.copy()
    raw[0, 0] = 0.0  # missing
    raw[0, 1] = 1.05  # 5 cm behind
    raw[1, 0] = 1.02  # 2 cm behind
    raw[1, 1] = 1.0  # exact
    raw[3, 3] = 1.004  # off-glass errors: 11 pixels at 0 and one at 4 mm
    s = depth_error_statistics(raw, gt, glass, min_hole_px=1)
    assert s["glass_missing_fraction"] == pytest.approx(0.25)
    assert s["glass_behind_1cm_fraction"] == pytest.approx(2 / 3)
    assert s["glass_median_error_m"] == pytest.approx(0.02)
    assert s["glass_large_hole_fraction"] == pytest.approx(1.0)
    assert s["off_glass_median_abs_error_m"] == pytest.approx(0.0)
    assert s["off_glass_missing_fraction"] == pytest.approx(0.0)
    with pytest.raises(InputError):
        depth_error_statistics(raw, gt[:3], glass)


def test_correlated_field_makes_blobs_not_salt() -> None:
    rng = np.random.default_rng(0)
    u = correlated_uniform(rng, (120, 160), 4.0)
    assert abs(np.mean(u < 0.3) - 0.3) < 0.08  # marginal stays uniform
    blobs = ndimage.label(u < 0.3)[1]
    salt = ndimage.label(rng.random((120, 160)) < 0.3)[1]
    assert blobs * 10 < salt


def test_stereo_occlusion_shadows_left_of_foreground() -> None:
    depth = np.full((5, 40), 1.0)
    depth[:, 20:25] = 0.5  # a near bar; f b (1/0.5 - 1/1) = 100 * 0.05 * 1 = 5 px of shadow
    occ = stereo_occlusion_mask(depth, focal_px=100.0, baseline_m=0.05)
    assert occ[:, 15:20].all() and not occ[:, :14].any() and not occ[:, 20:].any()


def _flat_scene(z: float) -> tuple[np.ndarray, ...]:
    H, W = INTR.height, INTR.width
    depth = np.full((H, W), z)
    normals = np.zeros((H, W, 3))
    normals[..., 2] = -1.0
    return depth, normals


def test_noise_grows_with_depth_squared() -> None:
    cfg = SensorConfig(small_hole_rate=0.0)
    stds = []
    for z in (0.5, 1.0):
        depth, normals = _flat_scene(z)
        raw, _ = simulate_d435_depth(np.random.default_rng(1), depth, depth, normals, np.zeros(depth.shape, bool),
                                     np.full(depth.shape, 0.2), INTR, cfg)
        stds.append(np.std(raw[raw > 0] - z))
    assert stds[1] / stds[0] == pytest.approx(4.0, rel=0.25)  # sigma_z = z^2 sigma_d / (f b)
    assert 0.0005 < stds[0] < 0.003  # about 1 mm at 0.5 m like a D435


def test_glass_returns_see_through_and_holes_are_connected() -> None:
    depth, normals = _flat_scene(0.6)
    glass = np.zeros(depth.shape, bool)
    glass[30:90, 50:110] = True
    see = np.where(glass, 0.63, depth)  # the table 3 cm behind the glass
    raw, _ = simulate_d435_depth(np.random.default_rng(2), depth, see, normals, glass, np.full(depth.shape, 0.2),
                                 INTR, SensorConfig())
    stats = depth_error_statistics(raw, depth, glass)
    assert stats["glass_behind_1cm_fraction"] > 0.8  # returns land on the table behind
    assert 0.0 < stats["glass_missing_fraction"] < 1.0
    assert stats["glass_large_hole_fraction"] > 0.8
    assert stats["off_glass_median_abs_error_m"] < 0.003


def test_sensor_rejects_mismatched_shapes() -> None:
    depth, normals = _flat_scene(0.6)
    with pytest.raises(InputError, match="see_through_m"):
        simulate_d435_depth(np.random.default_rng(0), depth, depth[:5], normals, np.zeros(depth.shape, bool),
                            np.ones(depth.shape), INTR)
