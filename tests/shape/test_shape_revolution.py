"""One-view solids of revolution: rendering conventions (hand-computed) and fits from a rendered silhouette."""

from __future__ import annotations

import numpy as np
import pytest

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.geometry import TablePlane
from transgrasp.shape import NoModel, RevolutionModel, ShapeConfig, fit_standing_revolution

K = CameraIntrinsics(fx=600.0, fy=600.0, cx=319.5, cy=239.5, width=640, height=480)
K_D435 = CameraIntrinsics(fx=906.3, fy=905.1, cx=625.7, cy=355.5, width=1280, height=720)  # the product's sensor


def bench_view(pitch_deg: float, cam_height_m: float, roll_deg: float = 0.0):
    """Up direction in a camera pitched ``pitch_deg`` down (and rolled), and the bench point on the optical axis."""
    p, r = np.radians(pitch_deg), np.radians(roll_deg)
    up = np.array([0.0, -np.cos(p), -np.sin(p)])
    Rz = np.array([[np.cos(r), -np.sin(r), 0], [np.sin(r), np.cos(r), 0], [0, 0, 1]])
    up = Rz @ up
    centre = np.array([0.0, 0.0, cam_height_m / np.sin(p)])
    return up, TablePlane(up, cam_height_m), centre


def standing(up, foot, heights, radii):
    return RevolutionModel(axis=up, foot=foot, heights_m=np.asarray(heights, float), radii_m=np.asarray(radii, float))


def test_convention_render_cylinder_front_depth_and_normal():
    # axis along -y (up in the image), 0.5 m in front of the camera: the ray through the principal point
    # meets the wall at z = 0.5 - r, with the outward normal pointing back at the camera (-z)
    m = standing(np.array([0.0, -1.0, 0.0]), np.array([0.0, 0.05, 0.5]), [0.0, 0.1], [0.03, 0.03])
    depth, normals = m.render(K)
    v, u = 240, 320  # pixel centre (320, 240) is 0.5 px right/below the principal point
    x = (u - K.cx) / K.fx
    # wall: (t x)^2 + (t - 0.5)^2 = r^2 -> the nearer root
    a, b, c = x * x + 1, -1.0, 0.25 - 0.03**2
    t = (-b - np.sqrt(b * b - 4 * a * c)) / (2 * a)
    assert depth[v, u] == pytest.approx(t, abs=1e-6)
    n = np.array([t * x, 0.0, t - 0.5]) / 0.03
    np.testing.assert_allclose(normals[v, u], n, atol=1e-5)
    # above the top (h > 0.1: y < -0.05) and beside the radius nothing is hit
    y_top = int(np.floor(K.cy + K.fy * (-0.05 - 1e-3) / (0.5 - 0.03)))
    assert depth[y_top - 2, u] == 0
    assert depth[v, int(K.cx + K.fx * 0.035 / 0.5)] == 0


def test_convention_cone_normal_and_volume():
    # a cone frustum r = 0.04 -> 0.02 over 0.1 m: outward normal tilts up by atan(0.2); exact volume
    m = standing(np.array([0.0, -1.0, 0.0]), np.array([0.0, 0.05, 0.5]), [0.0, 0.1], [0.04, 0.02])
    assert m.volume_m3() == pytest.approx(np.pi * 0.1 / 3 * (0.04**2 + 0.04 * 0.02 + 0.02**2), rel=1e-12)
    t, n = m.intersect(np.array([[0.0, 0.0, 1.0]]))  # the principal ray meets the wall at h = 0.05, r = 0.03
    assert t[0] == pytest.approx(0.5 - 0.03, abs=1e-9)
    # n = (radial - slope * axis) / |.|, radial = (0, 0, -1), axis = (0, -1, 0), slope = -0.2: up (-y) and back (-z)
    np.testing.assert_allclose(n[0], np.array([0.0, -0.2, -1.0]) / np.hypot(1, 0.2), atol=1e-9)


def test_surface_points_lie_on_the_model_with_outward_normals():
    m = standing(np.array([0.0, 0.0, 1.0]), np.zeros(3), [0.0, 0.05, 0.1], [0.03, 0.03, 0.02])
    pts, nrm = m.surface(step_m=0.003)
    h = pts @ m.axis
    rho = np.linalg.norm(pts - np.outer(h, m.axis), axis=1)
    wall = np.abs(nrm @ m.axis) < 0.99
    np.testing.assert_allclose(rho[wall], m.radius_at(h[wall]), atol=1e-9)
    assert np.all((nrm[wall] * (pts[wall] - np.outer(h[wall], m.axis))).sum(1) > 0)  # outward
    assert (h.min(), h.max()) == (pytest.approx(0.0), pytest.approx(0.1))


@pytest.mark.parametrize(
    ("name", "heights", "radii"),
    [("cylinder", [0.0, 0.12], [0.028, 0.028]), ("cone", [0.0, 0.10], [0.040, 0.022])],
)
@pytest.mark.parametrize("pitch", [25.0, 50.0])
def test_fit_recovers_known_solid_within_1mm(name, heights, radii, pitch):
    up, plane, centre = bench_view(pitch, 0.40)
    side = np.cross(up, [0, 0, 1.0])
    foot = centre + 0.04 * side / np.linalg.norm(side)
    true = standing(up, foot, heights, radii)
    mask = true.render(K_D435)[0] > 0
    fit = fit_standing_revolution(mask, K_D435, plane)
    assert isinstance(fit, RevolutionModel), fit
    assert np.degrees(np.arccos(np.clip(fit.axis @ up, -1, 1))) < 1.0
    assert np.linalg.norm(fit.foot - foot) < 1e-3
    h_mid = 0.5 * heights[-1]
    assert abs(fit.radius_at(h_mid) - true.radius_at(h_mid)) < 1e-3
    assert fit.iou > 0.9 and fit.quality == "good"


def test_fit_height_is_exact_from_a_low_view_and_an_upper_bound_from_above():
    # from above, one view cannot tell a flat top from a cone on it (the visual hull): the fitted height is
    # an upper bound; seen from near the top's height it is exact
    for pitch, tol_lo, tol_hi in ((8.0, -2.5e-3, 2.5e-3), (45.0, -2.5e-3, 0.03)):
        up, plane, centre = bench_view(pitch, 0.13)
        true = standing(up, centre, [0.0, 0.12], [0.028, 0.028])
        fit = fit_standing_revolution(true.render(K)[0] > 0, K, plane)
        assert isinstance(fit, RevolutionModel)
        assert tol_lo <= fit.height_m - 0.12 <= tol_hi, (pitch, fit.height_m)


def test_fit_on_a_tilted_table_and_rolled_camera():
    up, plane, centre = bench_view(35.0, 0.45, roll_deg=20.0)
    true = standing(up, centre, [0.0, 0.1], [0.03, 0.03])
    fit = fit_standing_revolution(true.render(K)[0] > 0, K, plane)
    assert isinstance(fit, RevolutionModel)
    assert np.linalg.norm(fit.foot - centre) < 1e-3
    assert abs(fit.body_radius_m - 0.03) < 1e-3


def test_fit_with_the_silhouette_cut_by_the_image_border():
    up, plane, centre = bench_view(40.0, 0.40)
    true = standing(up, centre, [0.0, 0.1], [0.03, 0.03])
    depth = true.render(K)[0]
    cols = np.flatnonzero((depth > 0).any(axis=0))
    shift = int(cols[0] + (cols[-1] - cols[0]) * 0.3)  # cut 30% of the width at the left border
    K_cut = CameraIntrinsics(K.fx, K.fy, K.cx - shift, K.cy, K.width - shift, K.height)
    mask = depth[:, shift:] > 0
    fit = fit_standing_revolution(mask, K_cut, plane)
    assert isinstance(fit, RevolutionModel)
    assert abs(fit.body_radius_m - 0.03) < 1.5e-3
    assert np.linalg.norm(fit.foot - centre) < 2e-3


def test_fit_with_another_object_in_front():
    # a second vessel hides part of the first; the boundary next to it must not carve
    up, plane, centre = bench_view(40.0, 0.40)
    side = np.cross(up, [0, 0, 1.0])
    side /= np.linalg.norm(side)
    back = standing(up, centre, [0.0, 0.12], [0.03, 0.03])
    toward_cam = -(centre - (centre @ up) * up)
    toward_cam /= np.linalg.norm(toward_cam)
    front = standing(up, centre + 0.08 * toward_cam + 0.035 * side, [0.0, 0.10], [0.025, 0.025])
    d_back, d_front = back.render(K)[0], front.render(K)[0]
    front_mask = d_front > 0
    back_mask = (d_back > 0) & ~(front_mask & ((d_front < d_back) | (d_back == 0)))
    assert (d_back > 0).sum() - back_mask.sum() > 300  # really occluded
    fit = fit_standing_revolution(back_mask, K, plane, occluders=front_mask)
    assert isinstance(fit, RevolutionModel)
    assert abs(fit.radius_at(0.09) - 0.03) < 1e-3
    assert np.linalg.norm(fit.foot - centre) < 3e-3
    carved_blind = fit_standing_revolution(back_mask, K, plane)  # without the occluder: the hidden side carves
    assert isinstance(carved_blind, NoModel) or carved_blind.radius_at(0.02) < fit.radius_at(0.02) - 2e-3


def test_depth_returns_fix_the_scale_with_see_through_returns_behind():
    up, _plane, centre = bench_view(30.0, 0.40)
    true = standing(up, centre, [0.0, 0.12], [0.03, 0.03])
    depth, _ = true.render(K)
    mask = depth > 0
    # the silhouette model stands on a plane 6 mm too low: it comes out too far and too big (1% at 0.78 m)
    wrong_plane = TablePlane(up, 0.40 * 1.01)
    rng = np.random.default_rng(0)
    raw = np.zeros_like(depth)
    v, u = np.nonzero(mask)
    kind = rng.random(len(v))
    good = kind < 0.15  # a few returns on the surface (within 1 mm)
    behind = (kind >= 0.15) & (kind < 0.6)  # most returns see through: 2-6 cm behind
    raw[v[good], u[good]] = depth[v[good], u[good]] + rng.normal(0, 5e-4, good.sum())
    raw[v[behind], u[behind]] = depth[v[behind], u[behind]] + rng.uniform(0.02, 0.06, behind.sum())
    no_depth = fit_standing_revolution(mask, K, wrong_plane)
    with_depth = fit_standing_revolution(mask, K, wrong_plane, depth_m=raw)
    assert isinstance(no_depth, RevolutionModel) and isinstance(with_depth, RevolutionModel)
    assert np.linalg.norm(no_depth.foot - centre) > 5e-3
    assert np.linalg.norm(with_depth.foot - centre) < 2e-3
    assert with_depth.n_agree >= 30 and with_depth.scale < 1.0


def test_no_model_reasons():
    up, plane, centre = bench_view(40.0, 0.40)
    tiny = np.zeros((K.height, K.width), bool)
    tiny[100:105, 100:105] = True
    assert fit_standing_revolution(tiny, K, plane).code == "too_small"
    below = TablePlane(-up, -0.40)  # the camera under the plane
    mask = standing(up, centre, [0.0, 0.1], [0.03, 0.03]).render(K)[0] > 0
    assert fit_standing_revolution(mask, K, below).code == "no_plane"
    # a vessel-free blob: a thin horizontal bar far above the bench is no solid standing on it
    bar = np.zeros_like(mask)
    bar[40:46, 100:540] = True
    res = fit_standing_revolution(bar, K, plane)
    assert isinstance(res, NoModel) and res.code in ("poor_fit", "implausible_size", "not_on_plane", "too_small")


def test_bad_inputs_raise_input_error():
    up, plane, _ = bench_view(40.0, 0.40)
    with pytest.raises(InputError, match="bool"):
        fit_standing_revolution(np.zeros((K.height, K.width), np.uint8), K, plane)
    with pytest.raises(InputError, match="depth_m"):
        fit_standing_revolution(np.zeros((K.height, K.width), bool), K, plane, depth_m=np.zeros((2, 2)))
    with pytest.raises(InputError, match="increase"):
        RevolutionModel(axis=up, foot=np.zeros(3), heights_m=np.array([0.1, 0.0]), radii_m=np.array([0.01, 0.01]))
    with pytest.raises(InputError):
        ShapeConfig()  # constructing is fine ...
        RevolutionModel(axis=np.zeros(3), foot=np.zeros(3), heights_m=np.array([0, 1.0]), radii_m=np.ones(2))


def _returns(depth: np.ndarray, share: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    keep = (depth > 0) & (rng.random(depth.shape) < share)
    return np.where(keep, depth + rng.normal(0, 1e-3, depth.shape), 0).astype(np.float32)


def test_open_top_is_chosen_when_the_returns_see_the_inside():
    # a beaker seen from above: one view cannot tell its rim from the hull's cone, the returns from inside can
    up, plane, centre = bench_view(55.0, 0.40)
    beaker = RevolutionModel(axis=up, foot=centre, heights_m=np.array([0.0, 0.08]), radii_m=np.array([0.03, 0.03]),
                             open_top=True)
    depth, _ = beaker.render(K)
    mask = depth > 0
    fit = fit_standing_revolution(mask, K, plane, depth_m=_returns(depth, 0.3, 1))
    assert isinstance(fit, RevolutionModel)
    assert fit.open_top and abs(fit.height_m - 0.08) < 5e-3
    # without returns: closed, cut at the rim (the hull's cone above it projects inside the rim; before the cut
    # the model rose to ~100 mm here)
    hull = fit_standing_revolution(mask, K, plane)
    assert isinstance(hull, RevolutionModel) and not hull.open_top and abs(hull.height_m - 0.08) < 5e-3
    assert any("flat top" in n for n in hull.notes)
    # a closed can of the same outline: its cap returns keep the model closed
    can = RevolutionModel(axis=up, foot=centre, heights_m=np.array([0.0, 0.08]), radii_m=np.array([0.03, 0.03]))
    closed = fit_standing_revolution(can.render(K)[0] > 0, K, plane, depth_m=_returns(can.render(K)[0], 0.3, 2))
    assert isinstance(closed, RevolutionModel) and not closed.open_top


@pytest.mark.parametrize("yaw_deg", [0.0, 35.0])
def test_lying_cylinder_is_fitted_lying(yaw_deg):
    from transgrasp.shape import fit_lying_revolution, fit_object_model

    up, plane, centre = bench_view(40.0, 0.45)
    e1 = np.cross(up, [0, 0, 1.0])
    e1 /= np.linalg.norm(e1)
    a = np.cos(np.radians(yaw_deg)) * e1 + np.sin(np.radians(yaw_deg)) * np.cross(e1, up)
    r, length = 0.02, 0.12
    true = RevolutionModel(axis=a, foot=centre - 0.5 * length * a + r * up, heights_m=np.array([0.0, length]),
                           radii_m=np.array([r, r]), pose="lying")
    mask = true.render(K_D435)[0] > 0
    fit = fit_lying_revolution(mask, K_D435, plane)
    assert isinstance(fit, RevolutionModel) and fit.pose == "lying"
    assert np.degrees(np.arccos(abs(fit.axis @ a))) < 3.0
    q = fit.centre - true.centre
    assert np.linalg.norm(q - (q @ a) * a) < 3e-3  # the axis line, across it
    assert abs(fit.body_radius_m - r) < 2e-3
    best = fit_object_model(mask, K_D435, plane)
    assert isinstance(best, RevolutionModel) and best.pose == "lying"


def test_volume_centroid_hand_computed():
    axis = np.array([0.0, 0.0, 1.0])
    cyl = RevolutionModel(axis=axis, foot=np.zeros(3), heights_m=np.array([0.0, 0.1]), radii_m=np.array([0.03, 0.03]))
    np.testing.assert_allclose(cyl.volume_centroid(), [0, 0, 0.05], atol=1e-12)
    # a cone of height H with its base down: the centroid is H/4 above the base
    cone = RevolutionModel(axis=axis, foot=np.zeros(3), heights_m=np.array([0.0, 0.08]), radii_m=np.array([0.04, 0.0]))
    np.testing.assert_allclose(cone.volume_centroid(), [0, 0, 0.02], atol=1e-12)
    # cylinder 0.1 m + cone 0.03 m on top (the hull over an unseen top): (V1 z1 + V2 z2) / (V1 + V2)
    hull = RevolutionModel(axis=axis, foot=np.zeros(3), heights_m=np.array([0.0, 0.1, 0.13]),
                           radii_m=np.array([0.03, 0.03, 0.0]))
    v1, v2 = np.pi * 0.03**2 * 0.1, np.pi * 0.03**2 * 0.03 / 3
    expected = (v1 * 0.05 + v2 * (0.1 + 0.03 / 4)) / (v1 + v2)
    assert hull.volume_centroid()[2] == pytest.approx(expected, abs=1e-12)
    assert hull.to_geometry().centroid[2] == pytest.approx(0.065, abs=1e-12)  # the frame's centroid: mid-height
