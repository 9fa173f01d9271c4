"""Depth and normal metrics on tiny arrays with hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.evaluation.depth_metrics import (
    CLEARGRASP_EVAL_SIZE,
    depth_errors,
    evaluate_depth,
    evaluate_normals,
    normal_errors,
    normal_errors_from_depth,
    resize_nearest,
)


def test_depth_errors_hand_values() -> None:
    gt = np.ones((2, 2), np.float32)
    pred = np.array([[1.0, 1.08], [0.85, 0.0]], np.float32)  # the last pixel is a hole in the prediction
    r = depth_errors(pred, gt)
    # errors 0, 0.08, -0.15, -1 (a hole counts with its full error)
    assert r["rmse"] == pytest.approx(math.sqrt((0.08**2 + 0.15**2 + 1.0) / 4), rel=1e-6)
    assert r["mae"] == pytest.approx((0.08 + 0.15 + 1.0) / 4, rel=1e-6)
    assert r["rel"] == pytest.approx((0.08 + 0.15 + 1.0) / 4, rel=1e-6)
    # max(p/g, g/p): 1, 1.08, 1.176, inf
    assert (r["d105"], r["d110"], r["d125"]) == (25.0, 50.0, 75.0)
    assert r["n_pixels"] == 4


def test_pixels_without_gt_and_outside_the_mask_are_ignored() -> None:
    gt = np.array([[0.5, 0.5, 0.0, np.nan]], np.float32)
    pred = np.array([[0.51, 0.49, 9.0, 9.0]], np.float32)
    r = depth_errors(pred, gt)
    assert r["n_pixels"] == 2
    assert r["rmse"] == pytest.approx(0.01, rel=1e-5) and r["mae"] == pytest.approx(0.01, rel=1e-5)
    assert r["rel"] == pytest.approx(0.02, rel=1e-5) and r["d105"] == 100.0
    masked = depth_errors(pred, gt, mask=np.array([[True, False, True, True]]))
    assert masked["n_pixels"] == 1 and masked["mae"] == pytest.approx(0.01, rel=1e-5)
    empty = depth_errors(pred, gt, mask=np.zeros((1, 4), bool))
    assert empty["n_pixels"] == 0 and math.isnan(empty["rmse"])


def test_evaluate_depth_averages_per_image() -> None:
    gt_a = np.full((1, 1), 1.0, np.float32)
    gt_b = np.full((10, 10), 1.0, np.float32)
    preds = [gt_a + 0.01, gt_b + 0.03, np.ones((2, 2), np.float32)]
    gts = [gt_a, gt_b, np.zeros((2, 2), np.float32)]  # the third image has no GT at all
    r = evaluate_depth(preds, gts)
    assert r["rmse"] == pytest.approx(0.02, rel=1e-5)  # (0.01 + 0.03) / 2, not pixel-weighted (0.0298)
    assert r["n_images"] == 2 and r["n_images_skipped"] == 1


def test_resize_to_cleargrasp_size_is_nearest() -> None:
    a = np.arange(16, dtype=np.float32).reshape(4, 4)
    np.testing.assert_array_equal(resize_nearest(a, (2, 2)), [[5, 7], [13, 15]])  # rows/cols 1 and 3
    gt = np.zeros((288, 512), np.float32)
    gt[1::2] = 1.0  # alternate rows with/without GT: nearest picks rows 2j+1 and never blends them
    pred = np.full_like(gt, 1.1)
    r = evaluate_depth([pred], [gt], resize_to=CLEARGRASP_EVAL_SIZE)
    assert r["mae"] == pytest.approx(0.1, rel=1e-5) and r["d110"] == 0.0


def test_depth_bad_input() -> None:
    gt = np.ones((2, 2), np.float32)
    with pytest.raises(InputError, match="integer dtype"):
        depth_errors(np.ones((2, 2), np.uint16), gt)
    with pytest.raises(InputError, match="resize"):
        depth_errors(np.ones((3, 2), np.float32), gt)
    with pytest.raises(InputError, match="NaN"):
        depth_errors(np.full((2, 2), np.nan, np.float32), gt)
    with pytest.raises(InputError, match="no images"):
        evaluate_depth([], [])


def _rot_y(deg: float) -> np.ndarray:
    t = math.radians(deg)
    return np.array([math.sin(t), 0.0, -math.cos(t)])


def test_normal_errors_hand_values() -> None:
    gt = np.zeros((1, 3, 3))
    gt[..., 2] = -1.0
    pred = np.stack([_rot_y(10.0), 3.0 * _rot_y(40.0), np.full(3, np.nan)])[None]  # unnormalised, undefined
    r = normal_errors(pred, gt)
    assert r["n_pixels"] == 2
    assert r["normal_mean_deg"] == pytest.approx(25.0) and r["normal_median_deg"] == pytest.approx(25.0)
    assert (r["normal_11_25"], r["normal_22_5"], r["normal_30"]) == (50.0, 50.0, 50.0)
    m = evaluate_normals([pred, gt], [gt, gt])
    assert m["normal_mean_deg"] == pytest.approx(12.5) and m["n_images"] == 2


def test_normal_errors_from_depth_of_a_tilted_plane() -> None:
    intr = CameraIntrinsics(fx=40.0, fy=40.0, cx=15.5, cy=11.5, width=32, height=24)
    u = np.arange(32)[None, :].repeat(24, 0)
    tilt = math.radians(20.0)
    # plane z = 0.5 + tan(20 deg) x  =>  z(u) = 0.5 / (1 - tan(20 deg) (u - cx) / fx)
    tilted = (0.5 / (1 - math.tan(tilt) * (u - intr.cx) / intr.fx)).astype(np.float32)
    flat = np.full((24, 32), 0.5, np.float32)
    r = normal_errors_from_depth(tilted, flat, intr)
    assert r["normal_mean_deg"] == pytest.approx(20.0, abs=0.05)
    assert r["normal_median_deg"] == pytest.approx(20.0, abs=0.05)
    assert normal_errors_from_depth(flat, flat, intr)["normal_mean_deg"] == pytest.approx(0.0, abs=1e-3)
    holes = flat.copy()
    holes[:, :16] = 0.0  # no GT on the left half: only the right half is scored
    assert normal_errors_from_depth(tilted, holes, intr)["n_pixels"] == 24 * 16


def test_object_rows_hand_values() -> None:
    from transgrasp.evaluation.depth import object_rows

    gt = np.full((4, 6), 1.0, np.float32)
    gt[0, 0] = 0.0  # no ground truth: not counted
    pred = gt.copy()
    a = np.zeros((4, 6), bool)
    a[:, :3] = True
    b = np.zeros((4, 6), bool)
    b[:, 3:] = True
    pred[a] += 0.01  # 1 cm too far on object a
    pred[b] -= 0.03  # 3 cm too near on object b ...
    pred[0, 5] = 0.0  # ... and one of its pixels left missing
    empty = np.zeros_like(a)
    rows = object_rows("m", "s1", pred, gt, np.stack([a, b, empty]), ["beaker", "flask"])
    assert [r["object"] for r in rows] == [0, 1]  # the empty mask has no row
    ra, rb = rows
    assert ra["name"] == "beaker" and ra["n_pixels"] == 11 and ra["missing"] == 0.0
    np.testing.assert_allclose([ra["rmse_m"], ra["mae_m"], ra["bias_m"]], [0.01, 0.01, 0.01], atol=1e-6)
    np.testing.assert_allclose(ra["sse_m2"], 11 * 0.01**2, rtol=1e-4)
    assert rb["n_pixels"] == 12 and abs(rb["missing"] - 1 / 12) < 1e-9
    np.testing.assert_allclose([rb["rmse_m"], rb["bias_m"]], [0.03, -0.03], atol=1e-6)
    np.testing.assert_allclose(rb["sse_m2"], 11 * 0.03**2, rtol=1e-4)
