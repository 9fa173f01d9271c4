"""``geometry.projection``: hand-computed back-projection and projection, dtypes, masks and rejections."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from transgrasp.core import CameraIntrinsics, InputError, RGBDFrame
from transgrasp.geometry import projection
from transgrasp.geometry.projection import backproject, check_mask, checked_depth, pixel_grid, project

# non-square, fx != fy, so a swapped axis or focal length shows
K = CameraIntrinsics(fx=100.0, fy=50.0, cx=1.0, cy=0.5, width=4, height=2)


def test_pixel_grid_is_column_then_row() -> None:
    u, v = pixel_grid(2, 3)
    assert u.dtype == np.float64 and v.dtype == np.float64
    assert u.tolist() == [[0.0, 1.0, 2.0], [0.0, 1.0, 2.0]]
    assert v.tolist() == [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]


def test_check_mask() -> None:
    assert check_mask(None, (2, 4)) is None
    m = np.zeros((2, 4), bool)
    assert check_mask(m, (2, 4)) is m
    with pytest.raises(InputError, match=r"^mask has shape \(4, 2\) but the image is \(2, 4\)$"):
        check_mask(np.zeros((4, 2), bool), (2, 4))
    with pytest.raises(InputError, match=r"^obj must be bool, got uint8; use mask > 0 for an id or soft mask$"):
        check_mask(np.zeros((2, 4), np.uint8), (2, 4), name="obj")


def test_backproject_by_hand() -> None:
    depth = np.array([[0.5, 0.0, 1.0, 2.0], [1.0, 1.0, 0.0, 0.4]], np.float32)
    org = backproject(depth, K, organized=True)
    assert org.dtype == np.float32 and org.shape == (2, 4, 3)
    # pixel (u=3, v=0), z = 2: ((3 - 1) 2 / 100, (0 - 0.5) 2 / 50, 2)
    np.testing.assert_allclose(org[0, 3], [0.04, -0.02, 2.0], rtol=1e-6)
    # pixel (u=0, v=1), z = 1: ((0 - 1) / 100, (1 - 0.5) / 50, 1)
    np.testing.assert_allclose(org[1, 0], [-0.01, 0.01, 1.0], rtol=1e-6)
    assert np.isnan(org[0, 1]).all() and np.isnan(org[1, 2]).all()
    flat = backproject(depth, K)
    assert flat.dtype == np.float32 and flat.shape == (6, 3)
    # row-major order of the valid pixels: (0,0) (2,0) (3,0) (0,1) (1,1) (3,1)
    expected = [[-0.005, -0.005, 0.5], [0.01, -0.01, 1.0], [0.04, -0.02, 2.0], [-0.01, 0.01, 1.0],
                [0.0, 0.01, 1.0], [0.008, 0.004, 0.4]]
    np.testing.assert_allclose(flat, expected, rtol=1e-6, atol=1e-9)


def test_backproject_with_a_mask() -> None:
    depth = np.array([[0.5, 0.0, 1.0, 2.0], [1.0, 1.0, 0.0, 0.4]], np.float32)
    mask = np.zeros((2, 4), bool)
    mask[0, 3] = mask[0, 1] = mask[1, 3] = True
    flat = backproject(depth, K, mask=mask)
    np.testing.assert_allclose(flat, [[0.04, -0.02, 2.0], [0.008, 0.004, 0.4]], rtol=1e-6)
    org = backproject(depth, K, mask=mask, organized=True)
    assert np.isfinite(org[..., 2]).sum() == 2
    np.testing.assert_allclose(org[1, 3], [0.008, 0.004, 0.4], rtol=1e-6)
    assert np.isnan(org[0, 0]).all()  # valid depth but outside the mask
    # an organised cloud of a mask with no valid depth is all NaN, not an error
    none = np.zeros((2, 4), bool)
    none[0, 1] = True
    assert np.isnan(backproject(depth, K, mask=none, organized=True)).all()
    with pytest.raises(InputError, match=r"^the mask selects 1 pixels but none has valid depth; complete the depth "
                                         r"first or check that mask and depth are registered$"):
        backproject(depth, K, mask=none)
    # no mask and no valid depth: an empty flat cloud
    assert backproject(np.zeros((2, 4), np.float32), K).shape == (0, 3)


def test_backproject_rejects_a_size_mismatch_naming_width_x_height() -> None:
    with pytest.raises(InputError, match=r"^depth is 3x2 but intrinsics are for 4x2; scale the intrinsics with "
                                         r"\.scaled\(\)$"):
        backproject(np.ones((2, 3), np.float32), K)
    with pytest.raises(InputError, match=r"depth is 4x3 but intrinsics are for 4x2"):
        backproject(np.ones((3, 4), np.float32), K)
    with pytest.raises(InputError, match="mask has shape"):
        backproject(np.ones((2, 4), np.float32), K, mask=np.ones((2, 3), bool))


def test_project_by_hand_and_behind_the_camera() -> None:
    pts = np.array([[0.04, -0.02, 2.0], [0.0, 0.0, 0.0], [0.1, 0.1, -1.0], [-0.01, 0.01, 1.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # z = 0 must not warn (divide/invalid are silenced)
        uv = project(pts, K)
    assert uv.dtype == np.float64 and uv.shape == (4, 2)
    np.testing.assert_allclose(uv[0], [3.0, 0.0])
    np.testing.assert_allclose(uv[3], [0.0, 1.0])
    assert np.isnan(uv[1]).all() and np.isnan(uv[2]).all()
    # x = 0 at z = 0 is 0/0 (invalid), x != 0 at z = 0 is a divide: neither warns
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        uv0 = project(np.array([[1.0, 0.0, 0.0]]), K)
    assert np.isnan(uv0).all()
    np.testing.assert_allclose(project([[1, 1, 1]], K), [[101.0, 50.5]])  # integer input is fine


def test_project_round_trips_backproject() -> None:
    depth = np.array([[0.5, 0.7, 1.0, 2.0], [1.0, 1.0, 0.3, 0.4]], np.float32)
    uv = project(backproject(depth, K).astype(np.float64), K)
    u, v = pixel_grid(2, 4)
    np.testing.assert_allclose(uv, np.stack([u.ravel(), v.ravel()], 1), atol=1e-4)


@pytest.mark.parametrize("shape", [(3,), (2, 2), (1, 2, 3), (2, 4)])
def test_project_rejects_non_n_by_3(shape) -> None:
    with pytest.raises(InputError, match=r"^points must be \(N, 3\), got \("):
        project(np.zeros(shape), K)


# ------------------------------------------------------------------ a checked frame instead of depth + intrinsics
DEPTH = np.array([[0.5, 0.0, 1.0, 2.0], [1.0, 1.0, 0.0, 0.4]], np.float32)


def _frame(depth: np.ndarray = DEPTH) -> RGBDFrame:
    return RGBDFrame(np.zeros((2, 4, 3), np.uint8), depth, K)


def test_checked_depth_of_a_frame_is_its_own_depth_and_intrinsics(monkeypatch) -> None:
    frame = _frame()
    monkeypatch.setattr(projection, "validate_depth_m", lambda *a, **k: pytest.fail("a frame's depth checked again"))
    depth, intr = checked_depth(frame, None)
    assert depth is frame.depth_m and intr is frame.intrinsics
    # the same intrinsics given again (an equal value, not the same object) are fine
    same = CameraIntrinsics(fx=100.0, fy=50.0, cx=1.0, cy=0.5, width=4, height=2)
    depth, intr = checked_depth(frame, same)
    assert depth is frame.depth_m and intr is frame.intrinsics


def test_checked_depth_of_a_raw_array_is_validated() -> None:
    depth, intr = checked_depth(DEPTH.astype(np.float64), K)
    assert depth.dtype == np.float32 and intr is K
    np.testing.assert_array_equal(depth, DEPTH)
    with pytest.raises(InputError, match=r"^a bare depth array needs its intrinsics \(or pass an RGBDFrame\)$"):
        checked_depth(DEPTH, None)


@pytest.mark.parametrize("other", [CameraIntrinsics(fx=100.0, fy=50.0, cx=1.0, cy=0.75, width=4, height=2),
                                   CameraIntrinsics(fx=100.0, fy=50.0, cx=1.0, cy=0.5, width=2, height=4)])
def test_a_frame_refuses_other_intrinsics(other) -> None:
    with pytest.raises(InputError, match=r"^a frame carries its own intrinsics; pass frame\.with_depth\(\.\.\.\) or "
                                         r"frame\.cropped\(\.\.\.\) instead of other intrinsics$"):
        backproject(_frame(), other)


def test_backproject_of_a_frame_by_hand(monkeypatch) -> None:
    monkeypatch.setattr(projection, "validate_depth_m", lambda *a, **k: pytest.fail("a frame's depth checked again"))
    frame = _frame()
    # the same hand-computed points as from the bare depth and K (test_backproject_by_hand)
    expected = [[-0.005, -0.005, 0.5], [0.01, -0.01, 1.0], [0.04, -0.02, 2.0], [-0.01, 0.01, 1.0],
                [0.0, 0.01, 1.0], [0.008, 0.004, 0.4]]
    flat = backproject(frame)
    assert flat.dtype == np.float32 and flat.shape == (6, 3)
    np.testing.assert_allclose(flat, expected, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(backproject(frame, K), expected, rtol=1e-6, atol=1e-9)
    org = backproject(frame, organized=True)
    np.testing.assert_allclose(org[0, 3], [0.04, -0.02, 2.0], rtol=1e-6)
    assert np.isnan(org[0, 1]).all() and np.isnan(org[1, 2]).all()
    mask = np.zeros((2, 4), bool)
    mask[1, 3] = True
    np.testing.assert_allclose(backproject(frame, mask=mask), [[0.008, 0.004, 0.4]], rtol=1e-6)


def test_backproject_of_a_cropped_frame_by_hand() -> None:
    # window x0=2, y0=1, 2x1: pixels (2, 1) and (3, 1) of the image, depths 0 and 0.4; cx = 1 - 2, cy = 0.5 - 1
    crop = _frame().cropped(2, 1, 2, 1)
    assert crop.intrinsics == CameraIntrinsics(fx=100.0, fy=50.0, cx=-1.0, cy=-0.5, width=2, height=1)
    # crop pixel (1, 0), z = 0.4: ((1 + 1) 0.4 / 100, (0 + 0.5) 0.4 / 50, 0.4), as pixel (3, 1) of the image
    np.testing.assert_allclose(backproject(crop), [[0.008, 0.004, 0.4]], rtol=1e-6)
