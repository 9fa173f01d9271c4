"""``RevolutionModel`` geometry on exact scenes (mutation tests of ``shape/model.py``).

Expected numbers are computed by hand (the quadratic of a cylinder or a cone solved on paper, the centroid of a
frustum by formula, the image of a rim point projected) or independently of the model's own code (the first point
of a ray inside the solid, found by marching and bisection on the membership test alone). Most scenes use binary
fractions (0.5, 0.25, 0.0625, ...) so that boundaries are met exactly in floating point.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from transgrasp.core.camera import CameraIntrinsics
from transgrasp.core.errors import InputError
from transgrasp.shape.model import NoModel, RevolutionModel, orthonormal_pair

AWAY = np.array([0.0, 0.0, 1.0])  # the axis pointing away from the camera: the bottom disk faces it
TOWARD = np.array([0.0, 0.0, -1.0])  # the axis pointing at the camera: the top disk (or the opening) faces it
UP = np.array([0.0, -1.0, 0.0])  # image up (OpenCV y down): a vessel seen from the side
# orthonormal_pair by hand: helper x for these (|a_x| < 0.9); e1 = x cross a, e2 = a cross e1
E_AWAY = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
E_UP = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])


def model(axis, foot, heights, radii, **kw) -> RevolutionModel:
    return RevolutionModel(axis=np.asarray(axis, float), foot=np.asarray(foot, float),
                           heights_m=np.asarray(heights, float), radii_m=np.asarray(radii, float), **kw)


def end_on(radii=(0.03, 0.03), heights=(0.0, 0.1), **kw) -> RevolutionModel:
    """Axis along the optical axis, pointing away, foot 0.5 m ahead: z in [0.5, 0.5 + H], rho = t |(x, y)|."""
    return model(AWAY, [0.0, 0.0, 0.5], heights, radii, **kw)


def ray(x: float, y: float) -> np.ndarray:
    return np.array([[x, y, 1.0]])


def first_inside(m: RevolutionModel, d: np.ndarray, t_max: float = 3.0) -> float:
    """Where the ray ``t d`` first enters the solid, from the membership test only (marching + bisection)."""
    def inside(t: np.ndarray) -> np.ndarray:
        p = np.outer(t, d) - m.foot
        h = p @ m.axis
        rho = np.linalg.norm(p - np.outer(h, m.axis), axis=1)
        prof = np.interp(h, m.heights_m, m.radii_m)
        return (h >= m.heights_m[0]) & (h <= m.heights_m[-1]) & (rho <= prof)

    ts = np.linspace(1e-6, t_max, 20001)
    ins = inside(ts)
    if not ins.any():
        return math.inf
    k = int(np.argmax(ins))
    lo, hi = ts[k - 1], ts[k]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if inside(np.array([mid]))[0]:
            hi = mid
        else:
            lo = mid
    return hi


# ------------------------------------------------------------------ orthonormal_pair
def test_orthonormal_pair_by_hand_for_both_helpers() -> None:
    np.testing.assert_array_equal(orthonormal_pair(AWAY), E_AWAY)
    np.testing.assert_array_equal(orthonormal_pair(UP), E_UP)
    # |a_x| >= 0.9 switches the helper to z: e1 = z cross x = y, e2 = x cross y = z
    np.testing.assert_array_equal(orthonormal_pair(np.array([1.0, 0.0, 0.0])), [[0, 1, 0], [0, 0, 1]])
    np.testing.assert_array_equal(orthonormal_pair(np.array([-1.0, 0.0, 0.0])), [[0, -1, 0], [0, 0, 1]])


def test_orthonormal_pair_helper_switch_at_exactly_0_9() -> None:
    s = math.sqrt(1 - 0.81)
    E = orthonormal_pair(np.array([0.9, s, 0.0]))  # helper z: e1 = z cross a = (-a_y, a_x, 0)
    np.testing.assert_allclose(E[0], [-s, 0.9, 0.0], atol=1e-15)
    np.testing.assert_allclose(E[1], [0.0, 0.0, 1.0], atol=1e-15)
    E = orthonormal_pair(np.array([-0.9, s, 0.0]))  # |a_x| = 0.9 again: helper z
    np.testing.assert_allclose(E[0], [-s, -0.9, 0.0], atol=1e-15)
    a = np.array([0.6, 0.0, 0.8])  # helper x: e1 = x cross a = (0, -0.8, 0), normalised
    E = orthonormal_pair(a)
    np.testing.assert_allclose(E[0], [0.0, -1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(E[1], np.cross(a, [0.0, -1.0, 0.0]), atol=1e-15)  # (0.8, 0, -0.6)
    np.testing.assert_allclose(E[1], [0.8, 0.0, -0.6], atol=1e-15)
    # a helper that is not along x: e1 = x cross a = (0, -a_z, a_y) for a = (0.3, 0.4, 0.5)
    E = orthonormal_pair(np.array([0.3, 0.4, 0.5]))
    np.testing.assert_allclose(E[0], np.array([0.0, -0.5, 0.4]) / math.hypot(0.5, 0.4), atol=1e-15)


# ------------------------------------------------------------------ construction and summaries
@pytest.mark.parametrize(("kw", "msg"), [
    ({"axis": [0.0, 1.0]}, r"^RevolutionModel axis and foot must be finite 3-vectors$"),
    ({"foot": [0.0, 1.0]}, r"^RevolutionModel axis and foot must be finite 3-vectors$"),
    ({"axis": [0.0, np.nan, 1.0]}, r"^RevolutionModel axis and foot must be finite 3-vectors$"),
    ({"foot": [0.0, np.inf, 1.0]}, r"^RevolutionModel axis and foot must be finite 3-vectors$"),
    ({"axis": [0.0, 1e-10, 0.0]}, r"^RevolutionModel axis must be non-zero$"),
    ({"heights": [0.0, 0.1, 0.2]},
     r"^RevolutionModel needs >= 2 profile samples of equal length, got \(3,\), \(2,\)$"),
    ({"heights": [0.0], "radii": [0.1]},
     r"^RevolutionModel needs >= 2 profile samples of equal length, got \(1,\), \(1,\)$"),
    ({"heights": [0.0, 0.0]}, r"^RevolutionModel heights must increase and radii must be finite and >= 0$"),
    ({"heights": [0.1, 0.0]}, r"^RevolutionModel heights must increase and radii must be finite and >= 0$"),
    ({"heights": [0.0, np.nan]}, r"^RevolutionModel heights must increase and radii must be finite and >= 0$"),
    ({"radii": [0.0, np.inf]}, r"^RevolutionModel heights must increase and radii must be finite and >= 0$"),
    ({"radii": [0.0, -1e-12]}, r"^RevolutionModel heights must increase and radii must be finite and >= 0$"),
])
def test_construction_refuses_bad_inputs(kw, msg) -> None:
    args = {"axis": [0.0, 0.0, 1.0], "foot": [0.0, 0.0, 0.5], "heights": [0.0, 0.1], "radii": [0.02, 0.02]} | kw
    with pytest.raises(InputError, match=msg):
        model(args["axis"], args["foot"], args["heights"], args["radii"])


def test_construction_accepts_the_boundaries_and_normalises() -> None:
    m = model([0.0, 2e-9, 0.0], [1, 2, 3], [0, 1], [0.0, 0.0])  # |axis| = 2e-9 >= 1e-9, zero radii allowed
    np.testing.assert_array_equal(m.axis, [0.0, 1.0, 0.0])
    assert model([0.0, 1e-9, 0.0], [1, 2, 3], [0, 1], [0.0, 0.0]).axis[1] == 1.0  # exactly 1e-9 is accepted
    # integer columns and lists: reshaped to flat float64 arrays and stored (not the inputs themselves)
    m = RevolutionModel(axis=np.array([[0], [0], [-4]]), foot=np.array([[1], [2], [3]]),
                        heights_m=np.array([[0], [1]]), radii_m=np.array([[1], [2]]))
    np.testing.assert_array_equal(m.axis, [0.0, 0.0, -1.0])
    for v, want in ((m.foot, [1.0, 2.0, 3.0]), (m.heights_m, [0.0, 1.0]), (m.radii_m, [1.0, 2.0])):
        assert isinstance(v, np.ndarray) and v.dtype == np.float64 and v.shape == (len(want),)
        np.testing.assert_array_equal(v, want)
    m = RevolutionModel(axis=[0, 0, 1], foot=[1, 2, 3], heights_m=[0, 1], radii_m=[1, 2])
    for v in (m.axis, m.foot, m.heights_m, m.radii_m):
        assert isinstance(v, np.ndarray) and v.dtype == np.float64


def test_summaries_with_a_raised_first_height() -> None:
    m = model(UP, [0.1, 0.2, 0.5], [0.25, 0.5, 1.25], [0.125, 0.5, 0.25])
    assert m.height_m == 1.0
    assert m.max_radius_m == 0.5
    np.testing.assert_array_equal(m.centre, [0.1, 0.2 - 0.75, 0.5])  # foot + axis (0.25 + 1.25) / 2
    assert m.pose == "standing" and m.open_top is False and m.frame == "cam" and m.scale == 1.0
    assert m.n_agree == 0 and m.quality == "good" and m.notes == ()
    assert math.isnan(m.iou) and math.isnan(m.residual_m)


def test_body_radius_is_the_median_over_the_middle_60_percent_inclusive() -> None:
    # heights 0, 0.25, 0.5, 0.75, 1 -> the middle is [0.2, 0.8]: radii 1, 2, 4 -> median 2
    m = model(AWAY, [0, 0, 0], [0.0, 0.25, 0.5, 0.75, 1.0], [5.0, 1.0, 2.0, 4.0, 9.0])
    assert m.body_radius_m == 2.0
    # samples exactly at 0.2 H and 0.8 H are inside: H = 1.25 from 0.5: bounds 0.75 and 1.5 (exact)
    m = model(AWAY, [0, 0, 0], [0.5, 0.75, 1.0, 1.5, 1.75], [5.0, 1.0, 2.0, 4.0, 9.0])
    assert m.body_radius_m == 2.0
    m = model(AWAY, [0, 0, 0], [0.5, 0.625, 1.0, 1.625, 1.75], [5.0, 1.0, 2.0, 4.0, 9.0])  # only 1.0 inside
    assert m.body_radius_m == 2.0
    m = model(AWAY, [0, 0, 0], [0.5, 0.625, 0.75, 1.625, 1.75], [5.0, 1.0, 3.0, 4.0, 9.0])
    assert m.body_radius_m == 3.0
    # nothing in the middle (two samples): the largest radius
    assert model(AWAY, [0, 0, 0], [0.0, 1.0], [0.25, 0.5]).body_radius_m == 0.5
    assert isinstance(model(AWAY, [0, 0, 0], [0.0, 1.0], [0.25, 0.5]).body_radius_m, float)


def test_radius_at_inside_at_the_ends_and_outside() -> None:
    m = model(AWAY, [0, 0, 0], [0.25, 0.5, 1.25], [0.125, 0.5, 0.25])
    got = m.radius_at(np.array([0.0, 0.25 - 1e-12, 0.25, 0.375, 0.5, 0.875, 1.25, 1.25 + 1e-12, 2.0]))
    np.testing.assert_allclose(got, [0, 0, 0.125, 0.3125, 0.5, 0.375, 0.25, 0, 0], rtol=0, atol=1e-15)
    assert float(m.radius_at(1.0)) == pytest.approx(0.5 - 0.25 * 0.5 / 0.75, abs=1e-15)
    assert np.asarray(m.radius_at(0.5)).shape == ()


def test_volume_and_scaling_about_the_camera() -> None:
    cyl = end_on((0.25, 0.25), (0.0, 0.5))
    assert cyl.volume_m3() == pytest.approx(math.pi * 0.0625 * 0.5, rel=1e-14)
    cone = end_on((0.5, 0.0), (0.0, 0.75))
    assert cone.volume_m3() == pytest.approx(math.pi * 0.25 * 0.75 / 3, rel=1e-14)
    frusta = end_on((0.25, 0.5, 0.0), (0.0, 0.5, 1.0))  # frustum pi h/3 (a^2 + ab + b^2) + cone
    assert frusta.volume_m3() == pytest.approx(math.pi * 0.5 / 3 * (0.0625 + 0.125 + 0.25) + math.pi * 0.25 / 6,
                                               rel=1e-14)
    assert isinstance(frusta.volume_m3(), float)
    three = end_on((0.25, 0.5, 0.125), (0.0, 0.5, 1.0))
    assert three.volume_m3() == pytest.approx(
        math.pi * 0.5 / 3 * (0.0625 + 0.125 + 0.25) + math.pi * 0.5 / 3 * (0.25 + 0.0625 + 0.015625), rel=1e-14)
    m = model(UP, [0.1, 0.2, 0.5], [0.0, 0.1], [0.03, 0.02], scale=2.0, iou=0.5)
    s = m.scaled_about_camera(3.0)
    np.testing.assert_allclose(s.foot, [0.3, 0.6, 1.5], rtol=1e-15)
    np.testing.assert_allclose(s.heights_m, [0.0, 0.3], rtol=1e-15)
    np.testing.assert_allclose(s.radii_m, [0.09, 0.06], rtol=1e-15)
    assert s.scale == 6.0 and s.iou == 0.5
    np.testing.assert_array_equal(s.axis, UP)


# ------------------------------------------------------------------ volume_centroid
def test_volume_centroid_of_a_cylinder_and_of_cones_both_ways_up() -> None:
    foot = np.array([0.1, 0.2, 0.5])
    np.testing.assert_allclose(model(UP, foot, [0, 0.1], [0.03, 0.03]).volume_centroid(), foot + 0.05 * UP,
                               atol=1e-15)
    # a cone of height H: H/4 above its base; upside down 3H/4
    np.testing.assert_allclose(model(UP, foot, [0, 0.08], [0.04, 0.0]).volume_centroid(), foot + 0.02 * UP,
                               atol=1e-15)
    np.testing.assert_allclose(model(UP, foot, [0, 0.08], [0.0, 0.04]).volume_centroid(), foot + 0.06 * UP,
                               atol=1e-15)


def test_volume_centroid_of_a_frustum_by_formula_and_a_stack_by_integration() -> None:
    # frustum radii a -> b over H: z = H (a^2 + 2ab + 3b^2) / (4 (a^2 + ab + b^2)); a = 1, b = 2, H = 1: 17/28
    m = model(AWAY, [0, 0, 0], [0.5, 1.5], [1.0, 2.0])
    np.testing.assert_allclose(m.volume_centroid(), [0, 0, 0.5 + 17 / 28], atol=1e-15)
    # a stack with a zero-radius piece at the top: integral of r^2 h dh / integral of r^2 dh (midpoint rule)
    m = model(AWAY, [0.0, 0.0, 0.25], [0.0, 0.25, 0.5, 0.75, 1.0], [0.25, 0.5, 0.125, 0.0, 0.0])
    h = (np.arange(200000) + 0.5) / 200000
    r2 = np.interp(h, m.heights_m, m.radii_m) ** 2
    np.testing.assert_allclose(m.volume_centroid(), [0, 0, 0.25 + (r2 * h).sum() / r2.sum()], atol=1e-9)
    # unequal heights: a cylinder r = 1 over [0, 1] and one r = 0.5 over [1, 2] (joined by a 1e-12 step):
    # V = pi, pi / 4 at heights 0.5 and 1.5 -> (0.5 + 1.5 / 4) / 1.25 = 0.7
    m = model(AWAY, [0, 0, 0], [0.0, 1.0, 1.0 + 1e-12, 2.0], [1.0, 1.0, 0.5, 0.5])
    np.testing.assert_allclose(m.volume_centroid(), [0, 0, 0.7], atol=1e-9)
    # no volume at all: the mid-height point
    np.testing.assert_array_equal(model(UP, [0.1, 0.2, 0.5], [0.25, 1.25], [0.0, 0.0]).volume_centroid(),
                                  [0.1, 0.2 - 0.75, 0.5])


# ------------------------------------------------------------------ to_geometry / to_dict
def test_to_geometry_fields() -> None:
    m = model(UP, [0.1, 0.2, 0.5], [0.25, 0.5, 0.75, 1.0, 1.25], [0.5, 0.125, 0.25, 0.375, 0.0], frame="base")
    g = m.to_geometry()
    np.testing.assert_array_equal(g.centroid, [0.1, 0.2 - 0.75, 0.5])
    np.testing.assert_array_equal(g.axis, UP)
    assert g.axis is not m.axis
    assert g.radius == 0.25 and g.height == 1.0
    np.testing.assert_array_equal(g.extents, [1.0, 1.0, 1.0])
    assert g.frame == "base" and g.axis_method == "model" and g.n_points == 0
    assert math.isnan(g.circle_rms_m)
    np.testing.assert_array_equal(g.cross_axes, E_UP)
    np.testing.assert_array_equal(end_on((0.25, 0.125), (0.0, 1.5)).to_geometry().extents, [1.5, 0.5, 0.5])


def test_to_dict_every_key() -> None:
    m = model(UP, [0.1, 0.2, 0.5], [0.0, 0.1], [0.03, 0.03], pose="lying", open_top=True, iou=0.75, scale=2.0,
              n_agree=7, residual_m=0.001, quality="fair", placed=False, notes=("a", "b"))
    d = m.to_dict()
    assert list(d) == ["model", "pose", "open_top", "frame", "axis", "foot_m", "centre_m", "volume_centroid_m",
                       "height_m", "body_radius_m", "max_radius_m", "volume_ml", "iou", "scale", "n_agree",
                       "residual_m", "quality", "placed", "profile", "notes"]
    assert d["model"] == "revolution" and d["pose"] == "lying" and d["open_top"] is True and d["frame"] == "cam"
    assert d["axis"] == [0.0, -1.0, 0.0] and d["foot_m"] == [0.1, 0.2, 0.5]
    assert d["centre_m"] == pytest.approx([0.1, 0.15, 0.5], abs=1e-15)
    assert d["volume_centroid_m"] == pytest.approx([0.1, 0.15, 0.5], abs=1e-15)
    assert d["height_m"] == 0.1 and d["body_radius_m"] == 0.03 and d["max_radius_m"] == 0.03
    assert d["volume_ml"] == pytest.approx(math.pi * 0.03**2 * 0.1 * 1e6, rel=1e-12)
    assert (d["iou"], d["scale"], d["n_agree"], d["residual_m"], d["quality"]) == (0.75, 2.0, 7, 0.001, "fair")
    assert d["notes"] == ["a", "b"] and d["placed"] is False
    m = model(UP, [0, 0, 0.5], [0.0, 0.123456789], [0.0312345, 0.02])
    d = m.to_dict()
    assert d["residual_m"] is None and d["notes"] == [] and d["placed"] is True
    assert d["pose"] == "standing" and d["open_top"] is False
    assert d["profile"] == {"heights_m": [0.0, 0.12346], "radii_m": [0.03123, 0.02]}
    assert NoModel("no plane", code="no_plane").to_dict() == {"model": None, "code": "no_plane", "reason": "no plane"}
    assert NoModel("x").code == "no_model"


# ------------------------------------------------------------------ surface
def _rings(m: RevolutionModel, E: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """The sampling the docstring describes, built by hand for a single frustum: wall rings then the end disks."""
    (h0, h1), (r0, r1) = m.heights_m, m.radii_m
    s = (r1 - r0) / (h1 - h0)
    n_h = max(math.ceil((h1 - h0) / step) + 1, 2)
    pts, nrm = [], []
    for i in range(n_h):
        h = h0 + (h1 - h0) * i / (n_h - 1)
        r = float(np.interp(h, (h0, h1), (r0, r1)))
        if r < 1e-4:
            continue
        n = max(math.ceil(2 * math.pi * r / step), 8)
        for k in range(n):
            u = math.cos(2 * math.pi * k / n) * E[0] + math.sin(2 * math.pi * k / n) * E[1]
            pts.append(m.foot + h * m.axis + r * u)
            nrm.append((u - s * m.axis) / math.sqrt(1 + s * s))
    for h, r, sign in ((h0, r0, -1.0),) + (() if m.open_top else ((h1, r1, 1.0),)):
        if r < step:
            continue
        rr_all = [0.0] + [step * j for j in range(1, 1000) if step * j < r]
        for rr in rr_all:
            n = 1 if rr == 0 else max(math.ceil(2 * math.pi * rr / step), 6)
            for k in range(n):
                u = math.cos(2 * math.pi * k / n) * E[0] + math.sin(2 * math.pi * k / n) * E[1]
                pts.append(m.foot + h * m.axis + rr * u)
                nrm.append(sign * m.axis)
    return np.array(pts), np.array(nrm)


@pytest.mark.parametrize("open_top", [False, True])
def test_surface_of_a_cylinder_point_by_point(open_top: bool) -> None:
    m = model(UP, [0.0625, 0.125, 0.5], [0.0, 0.125], [0.0625, 0.0625], open_top=open_top)
    pts, nrm = m.surface(step_m=0.015625)
    # 9 rings of ceil(8 pi) = 26 points; disks: centre + rings at 1/64, 2/64, 3/64 of 7, 13, 19 points each
    assert len(pts) == 9 * 26 + (1 if open_top else 2) * (1 + 7 + 13 + 19)
    want_p, want_n = _rings(m, E_UP, 0.015625)
    np.testing.assert_allclose(pts, want_p, atol=1e-15)
    np.testing.assert_allclose(nrm, want_n, atol=1e-15)


def test_surface_of_a_cone_with_small_ends() -> None:
    # radius 0.02 -> 1e-4 over 0.1 m (slope -0.199): the top ring (r = 1e-4, not < 1e-4) has the minimum 8 points,
    # the top disk (r < step) is skipped and the bottom disk keeps its centre and rings
    m = end_on((0.02, 1e-4), (0.0, 0.1))
    pts, nrm = m.surface(step_m=0.01)
    want_p, want_n = _rings(m, E_AWAY, 0.01)
    assert len(pts) == len(want_p)
    np.testing.assert_allclose(pts, want_p, atol=1e-15)
    np.testing.assert_allclose(nrm, want_n, atol=1e-15)
    top = pts[np.isclose(pts[:, 2], 0.6)]
    assert len(top) == 8
    np.testing.assert_allclose(np.linalg.norm(top[:, :2], axis=1), 1e-4, rtol=1e-9)
    s = -0.0199 / 0.1
    np.testing.assert_allclose(nrm[0], np.array([0.0, -1.0, -s]) / math.sqrt(1 + s * s), atol=1e-15)


def test_surface_ring_count_floor_and_disk_radius_equal_to_the_step() -> None:
    # height below the step: still the two end rings; a disk whose radius is exactly the step keeps its centre only
    m = end_on((0.25, 0.25), (0.0, 0.125))
    pts, nrm = m.surface(step_m=0.25)
    assert len(pts) == 2 * 8 + 2  # ceil(2 pi) = 7 -> 8 points per ring, one centre per disk
    np.testing.assert_array_equal(pts[-2:], [[0.0, 0.0, 0.5], [0.0, 0.0, 0.625]])
    np.testing.assert_array_equal(nrm[-2:], [[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(pts[:8, 2], 0.5)
    np.testing.assert_allclose(pts[8:16, 2], 0.625)
    # a ring of radius below 1e-4 (the apex) holds no points; default step 2 mm
    cone = end_on((0.004, 0.0), (0.0, 0.004))
    pts, _ = cone.surface()
    want_p, _ = _rings(cone, E_AWAY, 0.002)
    np.testing.assert_allclose(pts, want_p, atol=1e-15)
    assert len(pts) == 13 + 8 + 1 + 7  # rings r = 4, 2 mm (13, 7 -> 8 points), apex none; bottom disk centre + 7


def test_surface_of_an_inverted_cone_on_a_raised_base_and_an_open_cone() -> None:
    # radius 0 at the bottom (h = 0.25): the apex ring and the bottom disk are empty, the rest is sampled
    m = end_on((0.0, 0.25), (0.25, 0.75))
    pts, nrm = m.surface(step_m=0.125)
    want_p, want_n = _rings(m, E_AWAY, 0.125)
    assert len(pts) == len(want_p) == 8 + 8 + 10 + 13 + (1 + 7)  # rings r = 1/16 .. 1/4, top disk
    np.testing.assert_allclose(pts, want_p, atol=1e-15)
    np.testing.assert_allclose(nrm, want_n, atol=1e-15)
    # an open cone: only the bottom disk, of the bottom radius
    m = end_on((0.25, 0.125), (0.0, 0.25), open_top=True)
    pts, nrm = m.surface(step_m=0.125)
    want_p, want_n = _rings(m, E_AWAY, 0.125)
    assert len(pts) == len(want_p) == 13 + 10 + 8 + (1 + 7)
    np.testing.assert_allclose(pts, want_p, atol=1e-15)
    np.testing.assert_allclose(nrm, want_n, atol=1e-15)


@pytest.mark.parametrize("step", [0.0, -0.001])
def test_surface_refuses_a_non_positive_step(step: float) -> None:
    with pytest.raises(InputError, match=rf"^step_m must be positive, got {step}$"):
        end_on().surface(step_m=step)


def test_surface_of_a_profile_uses_the_gradient_slope() -> None:
    m = end_on((0.25, 0.5, 0.25), (0.0, 0.25, 0.5))
    pts, nrm = m.surface(step_m=0.25)
    # rings at h = 0, 0.25, 0.5; slopes by np.gradient: 1 (one-sided), 0 (centred), -1 (one-sided)
    # ceil(2 pi r / 0.25): 7 -> 8 points at r = 0.25, 13 at r = 0.5; each ring's first point at th = 0
    np.testing.assert_allclose(nrm[0], np.array([0.0, -1.0, -1.0]) / math.sqrt(2), atol=1e-15)
    np.testing.assert_allclose(nrm[8], [0.0, -1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(nrm[8 + 13], np.array([0.0, -1.0, 1.0]) / math.sqrt(2), atol=1e-15)
    np.testing.assert_allclose(pts[8], [0.0, -0.5, 0.75], atol=1e-15)
    assert len(pts) == 8 + 13 + 8 + 2 * 1  # disks of radius = step: centre only


# ------------------------------------------------------------------ segment_hits / intersect
def test_end_on_cylinder_wall_disks_and_misses() -> None:
    m = end_on((0.03, 0.03), (0.0, 0.1))
    rays = np.array([[0.055, 0.0, 1.0], [0.0, -0.045, 1.0], [0.07, 0.0, 1.0], [0.0, 0.0, 1.0]])
    seg, bottom, top = m.segment_hits(rays)
    assert seg.shape == (4, 1)
    # wall: t q = r -> t = 0.03 / q inside [0.5, 0.6] for q = 0.055 only; q = 0.045 gives 0.667 > 0.6
    np.testing.assert_allclose(seg[:, 0], [0.03 / 0.055, np.inf, np.inf, np.inf], rtol=1e-14)
    # bottom disk t = 0.5 where 0.5 q <= 0.03; top disk t = 0.6 where 0.6 q <= 0.03
    np.testing.assert_allclose(bottom, [0.5, 0.5, np.inf, 0.5], rtol=1e-14)
    np.testing.assert_allclose(top, [np.inf, 0.6, np.inf, 0.6], rtol=1e-14)
    t, n = m.intersect(rays)
    np.testing.assert_allclose(t, [0.5, 0.5, np.inf, 0.5], rtol=1e-14)
    np.testing.assert_array_equal(n[[0, 1, 3]], [[0.0, 0.0, -1.0]] * 3)
    assert np.isnan(n[2]).all()


def test_end_on_with_the_foot_off_the_optical_axis() -> None:
    # foot (0.25, -0.125, 0.5), axis z, r = 0.125: the camera is outside the radius and sees the wall; the ray
    # t d meets it where (t dx - 0.25)^2 + (t dy + 0.125)^2 = r^2 (the near root)
    m = model(AWAY, [0.25, -0.125, 0.5], [0.0, 0.5], [0.125, 0.125])
    fx_, fy_ = 0.25, -0.125
    for d in (np.array([0.25, -0.0625, 1.0]), np.array([0.2, -0.15, 1.0])):
        a = d[0] ** 2 + d[1] ** 2
        b = -2 * (d[0] * fx_ + d[1] * fy_)
        c = fx_**2 + fy_**2 - 0.125**2
        t_near = (-b - math.sqrt(b * b - 4 * a * c)) / (2 * a)
        assert 0.5 < t_near < 1.0
        seg, bottom, _ = m.segment_hits(d)
        assert seg[0, 0] == pytest.approx(t_near, abs=1e-14) and bottom[0] == np.inf
        t, n = m.intersect(d[None])
        assert t[0] == pytest.approx(t_near, abs=1e-14)
        assert t[0] == pytest.approx(first_inside(m, d), abs=1e-8)
        p = t_near * d - m.foot
        np.testing.assert_allclose(n[0], [p[0] / 0.125, p[1] / 0.125, 0.0], atol=1e-12)
    # the centre of the bottom disk: t = 0.5 exactly
    t, n = m.intersect(np.array([[0.5, -0.25, 1.0]]))
    assert t[0] == 0.5
    np.testing.assert_array_equal(n[0], [0.0, 0.0, -1.0])


def test_from_above_through_the_top_disk_the_wall_keeps_its_far_root() -> None:
    # axis up, foot (0, 0.25, 0.5), H = 0.125, r = 0.0625: the camera is 0.125 above the top. The ray (0, 0.25, 1)
    # has h = 0.25 - t / 4 and rho = |t - 0.5|: wall roots 0.4375 (h = 0.140625, above the top: rejected) and
    # 0.5625 (h = 0.109375); the top disk at t = 0.5 (h = 0.125, rho = 0)
    m = model(UP, [0.0, 0.25, 0.5], [0.0, 0.125], [0.0625, 0.0625])
    seg, bottom, top = m.segment_hits(ray(0.0, 0.25))
    assert seg[0, 0] == 0.5625 and bottom[0] == np.inf and top[0] == 0.5
    t, n = m.intersect(ray(0.0, 0.25))
    assert t[0] == 0.5
    np.testing.assert_array_equal(n[0], UP)


def test_rim_hit_is_the_wall_and_the_disk_includes_its_rim() -> None:
    # r = 0.25 at z = 0.5, ray (0.5, 0, 1): the wall root and the disk both give t = 0.5 exactly; the wall wins
    # (a disk must be strictly nearer), and the disk counts its rim (rho^2 = r^2)
    m = end_on((0.25, 0.25), (0.0, 0.5))
    seg, bottom, _ = m.segment_hits(np.array([[0.5, 0.0, 1.0], [0.0, 0.5, 1.0]]))
    np.testing.assert_array_equal(seg[:, 0], [0.5, 0.5])
    np.testing.assert_array_equal(bottom, [0.5, 0.5])
    t, n = m.intersect(np.array([[0.5, 0.0, 1.0], [0.0, 0.5, 1.0]]))
    np.testing.assert_array_equal(t, [0.5, 0.5])
    np.testing.assert_allclose(n, [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], atol=1e-15)
    # the top rim: z = 1, rho = 0.25 for the ray (0.25, 0, 1); wall root 1.0 too; top disk hit exactly there
    seg, _, top = m.segment_hits(np.array([[0.25, 0.0, 1.0], [0.25 + 1e-9, 0.0, 1.0]]))
    assert top[0] == 1.0 and top[1] == np.inf
    assert seg[0, 0] == 1.0  # the wall root at h = 0.5 = the top height exactly


def test_open_top_sees_the_inside_wall_and_floor() -> None:
    # axis toward the camera, foot at z = 0.6: the top disk (h = 0.1) is at z = 0.5, facing the camera
    closed = model(TOWARD, [0.0, 0.0, 0.6], [0.0, 0.1], [0.03, 0.03])
    opened = model(TOWARD, [0.0, 0.0, 0.6], [0.0, 0.1], [0.03, 0.03], open_top=True)
    rays = np.array([[0.055, 0.0, 1.0], [0.0, 0.04, 1.0]])
    t, n = closed.intersect(rays)
    np.testing.assert_allclose(t, [0.5, 0.5], rtol=1e-14)
    np.testing.assert_array_equal(n, [[0.0, 0.0, -1.0]] * 2)
    # open: the first ray meets the inside of the wall at t = 0.03 / 0.055 (far root), the second the floor at 0.6
    t, n = opened.intersect(rays)
    np.testing.assert_allclose(t, [0.03 / 0.055, 0.6], rtol=1e-14)
    np.testing.assert_allclose(n[0], [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_array_equal(n[1], [0.0, 0.0, 1.0])  # the floor's outward normal: -axis
    _, bottom, top = opened.segment_hits(rays)  # segment_hits itself keeps the top disk
    np.testing.assert_allclose(top, [0.5, 0.5], rtol=1e-14)
    np.testing.assert_allclose(bottom, [np.inf, 0.6], rtol=1e-14)


def test_end_on_cone_wall_normal_and_the_other_nappe() -> None:
    # r = 0.02 -> 0.04 over z 0.5 -> 0.6 (slope 0.2): r(t) = 0.2 t - 0.08 and rho = t q -> t = 0.08 / (0.2 - q)
    m = end_on((0.02, 0.04), (0.0, 0.1))
    t, n = m.intersect(ray(0.05, 0.0))
    assert t[0] == pytest.approx(0.08 / 0.15, abs=1e-14)
    # outward normal of rho - r(h) = 0: (radial - slope axis) / |.| = ((1, 0, 0) - 0.2 (0, 0, 1)) / sqrt(1.04)
    np.testing.assert_allclose(n[0], np.array([1.0, 0.0, -0.2]) / math.sqrt(1.04), atol=1e-12)
    # the other root t = 0.08 / (0.2 + q) = 0.32 has h < 0 and r < 0: rejected; beyond q = 0.2/3 nothing
    seg, bottom, top = m.segment_hits(np.array([[0.05, 0.0, 1.0], [0.0, 0.07, 1.0]]))
    np.testing.assert_allclose(seg[:, 0], [0.08 / 0.15, np.inf], rtol=1e-14)
    np.testing.assert_allclose(top, [0.6, np.inf], rtol=1e-14)  # seen from inside: 0.6 q <= 0.04
    assert np.isinf(bottom).all()
    # a narrowing cone: the wall lies behind the bottom disk; the wall root t = 0.14 / (q + 0.2)
    m = end_on((0.04, 0.02), (0.0, 0.1))
    seg, bottom, _ = m.segment_hits(ray(0.0, 0.05))
    assert seg[0, 0] == pytest.approx(0.14 / 0.25, abs=1e-14) and bottom[0] == 0.5


def test_two_frusta_each_with_its_own_slope() -> None:
    # radii 0.01 -> 0.02 -> 0.04 at h = 0, 0.05, 0.1 (slopes 0.2, 0.4)
    m = end_on((0.01, 0.02, 0.04), (0.0, 0.05, 0.1))
    rays = np.array([[0.03, 0.0, 1.0], [0.0, 0.05, 1.0]])
    seg, _, _ = m.segment_hits(rays)
    # segment 0: t q = 0.2 t - 0.09 -> t = 0.09 / (0.2 - q); segment 1: t q = 0.4 t - 0.2 -> t = 0.2 / (0.4 - q)
    np.testing.assert_allclose(seg, [[0.09 / 0.17, np.inf], [np.inf, 0.2 / 0.35]], rtol=1e-14)
    t, n = m.intersect(rays)
    np.testing.assert_allclose(t, [0.09 / 0.17, 0.2 / 0.35], rtol=1e-14)
    np.testing.assert_allclose(n[0], np.array([1.0, 0.0, -0.2]) / math.sqrt(1.04), atol=1e-12)
    np.testing.assert_allclose(n[1], np.array([0.0, 1.0, -0.4]) / math.sqrt(1.16), atol=1e-12)


def test_side_view_cylinder_wall_quadratic_and_above_the_top() -> None:
    # axis up (-y), foot (0, 0.05, 0.5): (t x)^2 + (t - 0.5)^2 = r^2 (the near root), h = 0.05 - t y
    m = model(UP, [0.0, 0.05, 0.5], [0.0, 0.1], [0.03, 0.03])
    x = 0.02
    a, b, c = x * x + 1, -1.0, 0.25 - 0.03**2
    t_near = (-b - math.sqrt(b * b - 4 * a * c)) / (2 * a)
    t_far = (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)
    t, n = m.intersect(np.array([[x, 0.0, 1.0], [0.0, -0.11, 1.0], [0.0, 0.0, 1.0]]))
    assert t[0] == pytest.approx(t_near, abs=1e-14)
    np.testing.assert_allclose(n[0], [t_near * x / 0.03, 0.0, (t_near - 0.5) / 0.03], atol=1e-12)
    # y = -0.11: the wall roots are above the top (h = 0.05 + 0.47 * 0.11 > 0.1), the top disk too far out
    assert t[1] == np.inf and np.isnan(n[1]).all()
    assert t[2] == pytest.approx(0.47, abs=1e-14)
    # a ray that reaches the top plane inside the rim (from below, at t = 0.52) meets the wall first, at 0.47
    y = -0.05 / 0.52
    seg, bottom, top = m.segment_hits(ray(0.0, y))
    assert top[0] == pytest.approx(0.52, abs=1e-14) and bottom[0] == np.inf
    assert seg[0, 0] == pytest.approx(0.47, abs=1e-14)
    assert t_far > t_near


def test_camera_inside_the_solid_takes_the_root_ahead() -> None:
    # a cylinder r = 0.25 around the camera, axis up: the roots are +-0.25, only t > 0 counts
    m = model(UP, [0.0, 0.5, 0.0], [0.0, 1.0], [0.25, 0.25])
    seg, bottom, top = m.segment_hits(ray(0.0, 0.0))
    assert seg[0, 0] == 0.25 and bottom[0] == np.inf and top[0] == np.inf
    # along the axis: the bottom disk is behind (t = -0.5), the top disk ahead at t = 0.5
    m = model(AWAY, [0.0, 0.0, -0.5], [0.0, 1.0], [0.25, 0.25])
    seg, bottom, top = m.segment_hits(ray(0.0, 0.0))
    assert seg[0, 0] == np.inf and bottom[0] == np.inf and top[0] == 0.5
    t, n = m.intersect(ray(0.0, 0.0))
    assert t[0] == 0.5
    np.testing.assert_array_equal(n[0], [0.0, 0.0, 1.0])


def test_a_root_at_the_camera_centre_is_not_a_hit() -> None:
    # the camera lies on the wall (axis up through x = 0.25, r = 0.25): rho^2 = t^2 + (t - 0.25)^2 -> t = 0, 0.25
    m = model(UP, [0.25, 0.5, 0.0], [0.0, 1.0], [0.25, 0.25])
    seg, _, _ = m.segment_hits(ray(1.0, 0.0))
    assert seg[0, 0] == 0.25
    # the camera lies in the plane of the bottom disk (z = 0): that disk is at t = 0, not a hit
    m = model(AWAY, [0.0, 0.0, 0.0], [0.0, 1.0], [0.25, 0.25])
    _, bottom, top = m.segment_hits(ray(0.125, 0.0))
    assert bottom[0] == np.inf and top[0] == 1.0


def test_a_ray_through_the_apex_of_a_cone() -> None:
    # a cone pointing at the camera, apex at z = 0.5 on the optical axis: the principal ray touches the apex
    # (a double root: disc = c1^2 - 4 c2 c0 = 0.0625 - 0.0625 = 0, radius 0 there) and then the base at z = 1
    m = model(TOWARD, [0.0, 0.0, 1.0], [0.0, 0.5], [0.25, 0.0])
    seg, bottom, top = m.segment_hits(ray(0.0, 0.0))
    assert seg[0, 0] == 0.5 and bottom[0] == 1.0 and top[0] == 0.5  # the top disk has radius 0: its centre
    t, _ = m.intersect(ray(0.0, 0.0))
    assert t[0] == 0.5


def test_ray_parallel_to_the_cone_generator_uses_the_linear_root() -> None:
    # axis up, r = 0.25 - 0.5 h over h in [0, 0.5], foot 1 m above the camera's height (y = -1), z = 0.5; the ray
    # (0, -2, 1) is parallel to the front generator (c2 = 1 - (2 * 0.5)^2 = 0): h = 2 t - 1, rho = |t - 0.5|,
    # r = 0.75 - t; rho^2 - r^2 = 0.5 t - 0.3125 is linear: the wall at t = 0.625 (h = 0.25, r = rho = 0.125),
    # after the ray entered through the centre of the bottom disk at t = 0.5
    m = model(UP, [0.0, -1.0, 0.5], [0.0, 0.5], [0.25, 0.0])
    seg, bottom, top = m.segment_hits(ray(0.0, -2.0))
    assert seg[0, 0] == pytest.approx(0.625, abs=1e-14) and bottom[0] == 0.5 and top[0] == np.inf
    t, n = m.intersect(ray(0.0, -2.0))
    assert t[0] == 0.5
    np.testing.assert_array_equal(n[0], [0.0, 1.0, 0.0])


@pytest.mark.parametrize("axis", [[0.3, -0.9, -0.3], [-0.2, -0.7, 0.6], [0.95, -0.3, 0.1]])
def test_oblique_models_agree_with_marching_on_the_membership_test(axis) -> None:
    m = model(axis, [0.02, 0.04, 0.45], [0.0, 0.03, 0.07, 0.1], [0.035, 0.045, 0.025, 0.02])
    c = m.centre / m.centre[2]
    rays = np.array([[c[0] + u, c[1] + v, 1.0] for u in np.linspace(-0.1, 0.1, 7) for v in np.linspace(-0.12, 0.12, 7)])
    t, n = m.intersect(rays)
    want = np.array([first_inside(m, d) for d in rays])
    assert np.isfinite(want).sum() > 12 and np.isinf(want).sum() > 5
    np.testing.assert_allclose(t, want, atol=2e-9, rtol=0)
    hit = np.isfinite(t)
    assert np.isnan(n[~hit]).all()
    np.testing.assert_allclose(np.linalg.norm(n[hit], axis=1), 1.0, atol=1e-12)
    # outward: a small step along the normal leaves the solid, a step against it enters
    for d, tt, nn in zip(rays[hit], t[hit], n[hit]):
        p = tt * d
        assert first_inside_point(m, p + 1e-6 * nn) is False
        assert first_inside_point(m, p - 1e-6 * nn) is True
    # the normal of a wall hit is the gradient of rho - r(h) (radial - slope axis), of a disk hit -+ axis
    for d, tt, nn in zip(rays[hit], t[hit], n[hit]):
        q = tt * d - m.foot
        h = float(q @ m.axis)
        if h < 1e-9:
            np.testing.assert_allclose(nn, -m.axis, atol=1e-12)
        elif h > 0.1 - 1e-9:
            np.testing.assert_allclose(nn, m.axis, atol=1e-12)
        else:
            k = int(np.searchsorted(m.heights_m, h)) - 1
            s = (m.radii_m[k + 1] - m.radii_m[k]) / (m.heights_m[k + 1] - m.heights_m[k])
            radial = q - h * m.axis
            g = radial / np.linalg.norm(radial) - s * m.axis
            np.testing.assert_allclose(nn, g / np.linalg.norm(g), atol=1e-9)


def first_inside_point(m: RevolutionModel, p: np.ndarray) -> bool:
    q = p - m.foot
    h = float(q @ m.axis)
    rho = float(np.linalg.norm(q - h * m.axis))
    return bool(m.heights_m[0] <= h <= m.heights_m[-1] and rho <= np.interp(h, m.heights_m, m.radii_m))


def test_intersect_accepts_a_single_ray_and_returns_one_row_per_ray() -> None:
    m = end_on()
    t, n = m.intersect([0.0, 0.0, 1.0])
    assert t.shape == (1,) and n.shape == (1, 3) and t[0] == 0.5


# ------------------------------------------------------------------ observed
def test_observed_front_back_behind_and_tolerance() -> None:
    m = model(UP, [0.0, 0.05, 0.5], [0.0, 0.1], [0.03, 0.03])
    front = np.array([0.0, 0.0, 0.47])
    back = np.array([0.0, 0.0, 0.53])
    got = m.observed(np.array([front, back, front * [1, 1, -1], [0.0, 0.0, 0.0], front + np.array([0, 0, 0.01])]))
    np.testing.assert_array_equal(got, [True, False, False, False, False])
    # off the optical axis: a front point at 60 degrees from the camera direction, and the same point's mirror
    # behind (z = 0.5 + 0.015): each is tested along its own ray
    off = np.array([0.03 * math.sin(math.pi / 3), -0.01, 0.5 - 0.03 * math.cos(math.pi / 3)])
    mirror = off * np.array([1.0, 1.0, 0.0]) + np.array([0.0, 0.0, 0.5 + 0.015])
    np.testing.assert_array_equal(m.observed(np.array([off, mirror])), [True, False])
    np.testing.assert_array_equal(m.observed(np.array([off, front, [0.0, 0.0, -0.5]])), [True, True, False])
    # the default tolerance is 3 mm: a point 2.5 mm behind the front surface counts
    assert m.observed(front + np.array([0, 0, 0.0025])).tolist() == [True]
    # exact tolerance on a disk at z = 0.5 (end on): |t - z| <= tol counts
    e = end_on()
    np.testing.assert_array_equal(e.observed(np.array([[0.0, 0.0, 0.75], [0.0, 0.0, 0.25]]), tol_m=0.25),
                                  [True, True])
    np.testing.assert_array_equal(e.observed(np.array([[0.0, 0.0, 0.75]]), tol_m=0.25 - 1e-12), [False])
    # a point near the camera plane is never observed, even with a huge tolerance
    np.testing.assert_array_equal(e.observed(np.array([[0.0, 0.0, 1e-6], [0.0, 0.0, 2e-6]]), tol_m=1.0),
                                  [False, True])


# ------------------------------------------------------------------ project_bbox / render
K = CameraIntrinsics(fx=500.0, fy=400.0, cx=50.25, cy=40.75, width=101, height=81)


def test_project_bbox_of_an_end_on_cylinder_from_its_extreme_points() -> None:
    # r = 1/32 at z = 0.5 (the near disk's rim is the extreme): step r/4 -> the rim ring has ceil(8 pi) = 26 points
    # at 2 pi k / 26 with u = (sin th, -cos th, 0): x extremes at k = 6, 20 (sin = 0.99271), y at k = 0, 13 (exact)
    m = end_on((0.03125, 0.03125), (0.0, 0.25))
    sx = math.sin(2 * math.pi * 6 / 26) * 0.0625  # x / z at the rim
    u_min, u_max = 50.25 - 500 * sx, 50.25 + 500 * sx  # 19.23, 81.27
    v_min, v_max = 40.75 - 400 * 0.0625, 40.75 + 400 * 0.0625  # 15.75, 65.75
    assert (math.floor(u_min), math.ceil(u_max), math.floor(v_min), math.ceil(v_max)) == (19, 82, 15, 66)
    assert m.project_bbox(K) == (19 - 2, 15 - 2, 82 + 2 + 1, 66 + 2 + 1)
    assert m.project_bbox(K, margin_px=0) == (19, 15, 83, 67)
    assert m.project_bbox(K, margin_px=30) == (0, 0, 101, 81)  # clipped on every side
    # twice the radius: u from -11.8 to 112.3 and v from -9.25 to 90.75, clipped to the image
    assert end_on((0.0625, 0.0625), (0.0, 0.25)).project_bbox(K, margin_px=0) == (0, 0, 101, 81)
    # the same at z = 1 .. 1.25: half the image size
    far = model(AWAY, [0.0, 0.0, 1.0], [0.0, 0.25], [0.03125, 0.03125])
    assert far.project_bbox(K, margin_px=0) == (math.floor(50.25 - 250 * sx), math.floor(40.75 - 12.5),
                                                math.ceil(50.25 + 250 * sx) + 1, math.ceil(40.75 + 12.5) + 1)
    assert far.project_bbox(K, margin_px=0) == (34, 28, 67, 55)


def test_project_bbox_samples_the_rim_at_a_quarter_of_the_radius() -> None:
    # with cx = 50.1 the 26-point rim gives u min = 50.1 - 500 * 0.0625 * 0.99271 = 19.08 (floor 19), while the true
    # circle (or a rim of 8 or 32 points) reaches 50.1 - 31.25 = 18.85 (floor 18)
    K2 = CameraIntrinsics(fx=500.0, fy=400.0, cx=50.1, cy=40.75, width=101, height=81)
    m = end_on((0.03125, 0.03125), (0.0, 0.25))
    assert math.floor(50.1 - 500 * math.sin(2 * math.pi * 6 / 26) * 0.0625) == 19
    assert m.project_bbox(K2, margin_px=0) == (19, 15, 83, 67)
    # below the image: the top of the far disk (z = 0.75, y = 0.12453 - 1/32) at v = 90.5: floor 90; a margin of
    # 9 puts y0 on the image height (empty: None), one of 10 just inside
    y_c = 49.75 * 0.75 / 400 + 0.03125
    low = model(AWAY, [0.0, y_c, 0.5], [0.0, 0.25], [0.03125, 0.03125])
    assert low.project_bbox(K2, margin_px=9) is None
    box = low.project_bbox(K2, margin_px=10)
    assert box is not None and (box[1], box[3]) == (80, 81)


def test_project_bbox_out_of_view_and_near_the_camera_plane() -> None:
    # a cylinder whose image starts exactly 2 px past the right edge: x0 = floor(u min) - 2 = 101 = x1 -> None
    # r = 0.0625 at z 1 .. 1.25, axis along -y (side view): u min = cx + fx (x_c - 0.0625) / z over the points
    m = model(UP, [0.0, 0.0, 1.0], [0.0, 0.125], [0.0625, 0.0625])
    pts, _ = m.surface(step_m=0.015625)
    ratio = float((pts[:, 0] / pts[:, 2]).min())  # the left-most point of the model at x_c = 0
    x_c = (103.0 + 0.5 - 50.25) / 500 - ratio  # shift so that u min = 103.5
    shifted = model(UP, [x_c, 0.0, 1.0], [0.0, 0.125], [0.0625, 0.0625])
    assert shifted.project_bbox(K) is None
    nearly = model(UP, [x_c - 1 / 500, 0.0, 1.0], [0.0, 0.125], [0.0625, 0.0625])  # u min = 102.5: x0 = 100
    box = nearly.project_bbox(K)
    assert box is not None and (box[0], box[2]) == (100, 101)
    below = model(UP, [0.0, 1.0, 1.0], [0.0, 0.125], [0.0625, 0.0625])  # v min = 40.75 + 400 * 0.875 / 1.06
    assert below.project_bbox(K) is None
    # a point at z <= 1 mm: the whole image, even though the model lies to the right of it
    right = model(AWAY, [0.5, 0.0, 0.001], [0.0, 0.1], [0.03, 0.03])
    assert right.project_bbox(K) == (0, 0, 101, 81)
    assert model(AWAY, [0.5, 0.0, 0.0011], [0.0, 0.1], [0.03, 0.03]).project_bbox(K) is None


def test_render_depth_and_normals_inside_and_outside_the_box() -> None:
    m = model(UP, [0.0, 0.05, 0.5], [0.0, 0.1], [0.03, 0.03])
    depth, normals = m.render(K)
    assert depth.shape == (81, 101) and depth.dtype == np.float32
    assert normals.shape == (81, 101, 3) and normals.dtype == np.float32
    for u, v in ((50, 40), (60, 30), (44, 55)):
        x, y = (u - 50.25) / 500, (v - 40.75) / 400
        t, n = m.intersect(ray(x, y))
        a, b, c = x * x + 1, -1.0, 0.25 - 0.03**2  # the wall's quadratic (independent of y)
        assert t[0] == pytest.approx((-b - math.sqrt(b * b - 4 * a * c)) / (2 * a), abs=1e-14)
        assert depth[v, u] == np.float32(t[0])
        np.testing.assert_array_equal(normals[v, u], n[0].astype(np.float32))
    box = m.project_bbox(K)
    x0, y0, x1, y1 = box
    inside = np.zeros((81, 101), bool)
    inside[y0:y1, x0:x1] = True
    assert (depth[~inside] == 0).all() and np.isnan(normals[~inside]).all()
    assert depth[y0, x0] == 0 and np.isnan(normals[y0, x0]).all()  # a corner of the box: a miss
    # every pixel: the ray's first entry into the solid (marching), 0 where it misses
    for v in range(2, 81, 13):
        for u in range(3, 101, 17):
            d = np.array([(u - 50.25) / 500, (v - 40.75) / 400, 1.0])
            w = first_inside(m, d, t_max=1.0)
            assert depth[v, u] == (np.float32(w) if np.isfinite(w) else 0) or abs(depth[v, u] - w) < 1e-6


def test_render_within_a_given_box_and_out_of_view() -> None:
    m = model(UP, [0.0, 0.05, 0.5], [0.0, 0.1], [0.03, 0.03])
    full, _ = m.render(K)
    part, pn = m.render(K, bbox=(45, 35, 55, 45))
    assert (part[35:45, 45:55] == full[35:45, 45:55]).all() and (part[35:45, 45:55] > 0).all()
    part[35:45, 45:55] = 0
    assert (part == 0).all()
    assert np.isnan(pn[:35]).all() and not np.isnan(pn[35:45, 45:55]).any()
    gone = model(UP, [5.0, 0.05, 0.5], [0.0, 0.1], [0.03, 0.03])
    d, n = gone.render(K)
    assert d.shape == (81, 101) and (d == 0).all() and np.isnan(n).all() and n.dtype == np.float32
