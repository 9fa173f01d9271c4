import numpy as np
import pytest

from transgrasp.core import CameraIntrinsics, InputError
from transgrasp.geometry import backproject, knn_normals, normals_from_depth, project

K = CameraIntrinsics(fx=500.0, fy=400.0, cx=15.5, cy=11.5, width=32, height=24)


def test_convention_principal_point_backprojects_onto_axis():
    K2 = CameraIntrinsics(fx=500.0, fy=400.0, cx=16.0, cy=12.0, width=32, height=24)
    d = np.full((24, 32), 0.5, np.float32)
    P = backproject(d, K2, organized=True)
    np.testing.assert_allclose(P[12, 16], [0.0, 0.0, 0.5])
    # one pixel right and two down at 0.5 m: x = 1 * 0.5 / 500, y = 2 * 0.5 / 400
    np.testing.assert_allclose(P[14, 17], [0.001, 0.0025, 0.5], rtol=1e-6)


def test_flat_backprojection_skips_missing_and_respects_mask():
    d = np.full((24, 32), 0.8, np.float32)
    d[0, 0] = 0
    assert backproject(d, K).shape == (24 * 32 - 1, 3)
    m = np.zeros((24, 32), bool)
    m[5:7, 3:6] = True
    assert backproject(d, K, mask=m).shape == (6, 3)


def test_project_inverts_backproject(rng):
    d = rng.uniform(0.3, 1.2, size=(24, 32)).astype(np.float32)
    pts = backproject(d, K)
    uv = project(pts, K)
    v, u = np.mgrid[0:24, 0:32]
    np.testing.assert_allclose(uv, np.column_stack([u.ravel(), v.ravel()]), atol=1e-3)
    assert np.isnan(project(np.array([[0.0, 0.0, -1.0]]), K)).all()


def test_convention_fronto_parallel_plane_normal_faces_camera():
    d = np.full((24, 32), 0.5, np.float32)
    n = normals_from_depth(d, K)
    np.testing.assert_allclose(n.reshape(-1, 3), np.tile([0.0, 0.0, -1.0], (24 * 32, 1)), atol=1e-6)


def test_tilted_plane_normal_matches_hand_value():
    # plane z = 0.5 + 0.5 * y (tilted 26.57 deg about x): normal ∝ (0, 0.5, -1) toward the camera
    _u, v = np.meshgrid(np.arange(32.0), np.arange(24.0))
    # solve z = 0.5 + 0.5 * (v - cy) z / fy  ->  z = 0.5 / (1 - 0.5 (v - cy) / fy)
    z = 0.5 / (1 - 0.5 * (v - K.cy) / K.fy)
    n = normals_from_depth(z.astype(np.float32), K)
    expected = np.array([0.0, 0.5, -1.0]) / np.linalg.norm([0.0, 0.5, -1.0])
    np.testing.assert_allclose(n[12, 16], expected, atol=2e-3)


def test_normals_at_depth_edge_use_one_side_and_missing_is_nan():
    d = np.full((24, 32), 0.5, np.float32)
    d[:, 16:] = 0.9  # a step: both sides are planes facing the camera
    d[0, 0] = 0
    n = normals_from_depth(d, K)
    np.testing.assert_allclose(n[10, 15], [0, 0, -1], atol=1e-6)
    np.testing.assert_allclose(n[10, 16], [0, 0, -1], atol=1e-6)
    assert np.isnan(n[0, 0]).all()


def test_knn_normals_on_sphere_point_outward_toward_camera(rng):
    # front cap of a sphere centred at (0, 0, 1) seen from the origin
    dirs = rng.normal(size=(600, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    dirs = dirs[dirs[:, 2] < -0.3]
    pts = np.array([0, 0, 1.0]) + 0.1 * dirs
    n = knn_normals(pts, k=12)
    cos = np.einsum("ij,ij->i", n, dirs)
    assert np.median(cos) > 0.99


def test_bad_geometry_input():
    d = np.full((24, 32), 0.5, np.float32)
    with pytest.raises(InputError, match="scale the intrinsics"):
        backproject(d[:10], K)
    with pytest.raises(InputError, match="bool"):
        backproject(d, K, mask=np.ones((24, 32), np.uint8))
    with pytest.raises(InputError, match="none has valid depth"):
        backproject(np.zeros((24, 32), np.float32), K, mask=np.ones((24, 32), bool))
    with pytest.raises(InputError, match="NaN"):
        knn_normals(np.array([[0, 0, np.nan]] * 20))
    with pytest.raises(InputError, match="at least k"):
        knn_normals(np.zeros((5, 3)), k=16)


def test_a_checked_frame_backprojects_without_a_second_check(monkeypatch, rng):
    from transgrasp.core import RGBDFrame
    from transgrasp.geometry import projection

    d = rng.uniform(0.3, 1.2, size=(24, 32)).astype(np.float32)
    expected, expected_normals = backproject(d, K), normals_from_depth(d, K)
    frame = RGBDFrame(np.zeros((24, 32, 3), np.uint8), d, K)
    monkeypatch.setattr(projection, "validate_depth_m", lambda *a, **k: pytest.fail("depth checked twice"))
    np.testing.assert_array_equal(backproject(frame), expected)
    np.testing.assert_array_equal(normals_from_depth(frame), expected_normals)
    # a window of the frame gives the same camera-frame points as the whole image
    m = np.zeros((24, 32), bool)
    m[5:9, 10:20] = True
    np.testing.assert_array_equal(backproject(frame.cropped(8, 3, 14, 8), mask=m[3:11, 8:22]),
                                  backproject(frame, mask=m))


def test_backproject_of_a_frame_refuses_other_intrinsics_and_a_bare_array_needs_them():
    from transgrasp.core import RGBDFrame

    frame = RGBDFrame(np.zeros((24, 32, 3), np.uint8), np.full((24, 32), 0.5, np.float32), K)
    with pytest.raises(InputError, match="carries its own intrinsics"):
        backproject(frame, CameraIntrinsics(fx=400.0, fy=400.0, cx=15.5, cy=11.5, width=32, height=24))
    with pytest.raises(InputError, match="needs its intrinsics"):
        backproject(frame.depth_m)
    with pytest.raises(InputError, match="looks like millimetres"):
        backproject(np.full((24, 32), 500.0, np.float32), K)  # a raw array is still checked
