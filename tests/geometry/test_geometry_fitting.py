import numpy as np
import pytest

from transgrasp.core import InputError, RigidTransform
from transgrasp.geometry import PointCloud, fit_object_frame


def _front_half_cylinder(centre, radius, height, n_theta=60, n_z=30, noise=0.0, rng=None):
    """Visible wall of an upright cylinder (axis along camera -y) seen from the origin."""
    th = np.linspace(np.pi / 2 + 0.15, 3 * np.pi / 2 - 0.15, n_theta)
    ys = np.linspace(-height / 2, height / 2, n_z)
    T, Y = np.meshgrid(th, ys)
    normals = np.stack([np.sin(T), 0 * T, np.cos(T)], -1).reshape(-1, 3)
    pts = np.asarray(centre) + np.stack([radius * np.sin(T), Y, radius * np.cos(T)], -1).reshape(-1, 3)
    if noise:
        pts = pts + rng.normal(scale=noise, size=pts.shape)
    return pts, normals


def test_one_sided_view_centroid_is_corrected_onto_the_axis():
    centre = np.array([0.05, -0.02, 0.6])
    pts, normals = _front_half_cylinder(centre, 0.035, 0.1)
    raw_mean = pts.mean(axis=0)
    # the visible-point mean sits ~2R/pi in front of the axis (hand value for a half circle)
    assert centre[2] - raw_mean[2] == pytest.approx(2 * 0.035 / np.pi, rel=0.1)
    g = fit_object_frame(pts, normals)
    assert g.axis_method == "normals"
    np.testing.assert_allclose(g.centroid, centre, atol=1e-6)
    np.testing.assert_allclose(g.axis, [0, -1, 0], atol=1e-6)
    assert g.radius == pytest.approx(0.035, rel=1e-3)
    assert g.height == pytest.approx(0.1, rel=1e-3)


def test_noisy_cloud_with_knn_normals(rng):
    centre = np.array([0.0, 0.0, 0.5])
    pts, _ = _front_half_cylinder(centre, 0.03, 0.08, noise=0.0005, rng=rng)
    g = fit_object_frame(pts)
    assert np.degrees(np.arccos(abs(g.axis @ [0, -1, 0]))) < 3.0
    assert np.linalg.norm(g.centroid - centre) < 0.004


def test_fit_is_equivariant_under_rigid_motion(rng):
    pts, normals = _front_half_cylinder([0.0, 0.0, 0.6], 0.03, 0.09)
    T = RigidTransform.from_axis_angle([1, 0.2, 0], 0.4, [0.1, -0.05, 0.02], "cam", "other")
    up = T.apply_vectors(np.array([0.0, -1.0, 0.0]))
    g0 = fit_object_frame(pts, normals)
    g1 = fit_object_frame(PointCloud(T.apply(pts), T.apply_vectors(normals), "other"), up_hint=up)
    np.testing.assert_allclose(g1.centroid, T.apply(g0.centroid), atol=1e-6)
    np.testing.assert_allclose(g1.axis, T.apply_vectors(g0.axis), atol=1e-6)
    assert g1.frame == "other"


def test_box_face_falls_back_to_pca(rng):
    # a flat face: all normals equal, no axis of revolution
    xy = rng.uniform(-1, 1, size=(400, 2)) * [0.02, 0.06]
    pts = np.column_stack([xy, np.full(400, 0.5)])
    normals = np.tile([0.0, 0.0, -1.0], (400, 1))
    g = fit_object_frame(pts, normals)
    assert g.axis_method == "pca"
    assert abs(g.axis @ [0, 1, 0]) > 0.99  # long side of the face


def test_bad_object_clouds():
    with pytest.raises(InputError, match="at least 30"):
        fit_object_frame(np.zeros((5, 3)))
    with pytest.raises(InputError, match="NaN"):
        fit_object_frame(np.full((40, 3), np.nan))
    with pytest.raises(InputError, match="normals must match"):
        PointCloud(np.zeros((40, 3)), np.zeros((39, 3)))


def _front_half_frustum(centre_bottom, r_bottom, r_top, height, n_theta=60, n_z=30):
    """Visible wall of an upright cone frustum (axis along camera -y, like an Erlenmeyer flask)."""
    th = np.linspace(np.pi / 2 + 0.15, 3 * np.pi / 2 - 0.15, n_theta)
    hs = np.linspace(0.0, height, n_z)
    T, Hh = np.meshgrid(th, hs)
    R = r_bottom + (r_top - r_bottom) * Hh / height
    slope = (r_bottom - r_top) / height  # radius shrinks going up
    # outward normal of the surface r(h): radial component 1, axial component slope (toward "up")
    radial = np.stack([np.sin(T), 0 * T, np.cos(T)], -1)
    up = np.array([0.0, -1.0, 0.0])
    normals = radial + slope * up
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    pts = np.asarray(centre_bottom) + radial * R[..., None] + Hh[..., None] * up
    return pts.reshape(-1, 3), normals.reshape(-1, 3)


def test_cone_wall_axis_and_centre_from_normal_lines():
    # a circle fit fails here (the radius changes with height); the normal lines still meet the axis
    base = np.array([0.03, 0.05, 0.6])
    pts, normals = _front_half_frustum(base, 0.032, 0.012, 0.07)
    g = fit_object_frame(pts, normals, up_hint=np.array([0.0, -1.0, 0.0]))
    assert g.axis_method == "normals"
    np.testing.assert_allclose(g.axis, [0, -1, 0], atol=1e-6)
    np.testing.assert_allclose(g.centroid, base + np.array([0, -0.035, 0]), atol=1e-6)
    assert 0.025 < g.radius <= 0.032


def test_sphere_bulb_uses_the_upright_axis(rng):
    # the normals of a sphere have no common orthogonal direction: with the table's "up" the bulb is still fitted
    centre = np.array([0.0, 0.0, 0.55])
    d = rng.normal(size=(3000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d = d[(d[:, 2] < -0.2) & (np.abs(d[:, 1]) < 0.8)]
    pts = centre + 0.04 * d
    g = fit_object_frame(pts, d, up_hint=np.array([0.0, -1.0, 0.0]))
    assert g.axis_method == "normals"
    np.testing.assert_allclose(g.axis, [0, -1, 0], atol=1e-9)
    np.testing.assert_allclose(g.centroid[[0, 2]], centre[[0, 2]], atol=1e-6)
