"""``grasp.quality``: every score term by hand, S_anti and the friction-cone test at their boundaries, Q1 reasons.

Hand numbers: μ = 0.5 (β = atan 0.5 = 26.565 deg), two contacts at (0, ∓ρ, 0) with outward normals (0, ∓1, 0).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from transgrasp.core.errors import InputError
from transgrasp.grasp.quality import (
    Q1_REASONS,
    angle_score,
    antipodal_score,
    approach_angle,
    centroid_offsets,
    centroid_score,
    ferrari_canny_q1,
    line_in_friction_cones,
    q1_reference,
    q1_upper_bound,
    radial_distance,
    radial_score,
    soft_finger_wrenches,
)

MU = 0.5
BETA = np.arctan(MU)
RHO = 0.03
A = 0.006
GAMMA = (2.0 / 3.0) * MU * A / RHO  # soft-finger torsion per unit normal force, scaled by ρ: 0.0667


def _pair(angle0: float = 0.0, angle1: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Contacts at (0, ∓ρ, 0); outward normals turned by angle0/angle1 (rad) toward +z from (0, ∓1, 0)."""
    p = np.array([[[0.0, -RHO, 0.0], [0.0, RHO, 0.0]]])
    n = np.array([[[0.0, -np.cos(angle0), np.sin(angle0)], [0.0, np.cos(angle1), np.sin(angle1)]]])
    return p, n


def _wrenches(p, n, com=None, n_edges=4, mu=MU, hint=((0.0, 0.0, 1.0),)):
    com = np.zeros(3) if com is None else com
    return soft_finger_wrenches(p, n, com, mu=mu, n_edges=n_edges, torque_length_m=RHO, patch_radius_m=A,
                                tangent_hint=np.asarray(hint))


# ------------------------------------------------------------------ pose terms
def test_radial_terms_by_hand() -> None:
    centres = np.array([[0.003, 5.0, 0.004], [0.0, -1.0, 0.0]])
    d = radial_distance(centres, np.zeros(3), np.array([0.0, 2.0, 0.0]))  # axis is normalised
    np.testing.assert_allclose(d, [0.005, 0.0], atol=1e-15)
    np.testing.assert_allclose(radial_score(centres, np.zeros(3), np.array([0.0, 1.0, 0.0]), 0.01),
                               [np.exp(-(0.005**2) / (2 * 0.01**2)), 1.0], rtol=1e-12)
    d2 = radial_distance(np.array([[1.0, 1.0, 0.0]]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(d2, [1.0])


def test_approach_angle_and_score_by_hand() -> None:
    app = np.array([[0.0, 0.0, 2.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 1.0]])
    th = approach_angle(app, np.array([0.0, 0.0, 3.0]))
    np.testing.assert_allclose(th, [0.0, np.pi / 2, np.pi, np.pi / 4], atol=1e-7)
    # clipping: a dot product a hair above 1 from rounding is still angle 0, not NaN
    assert np.isfinite(approach_angle(np.array([[1.0, 1e-9, 0.0]]), np.array([1.0, 1e-9, 0.0]))).all()
    np.testing.assert_allclose(angle_score(np.array([0.5, 0.7]), 0.5, 0.1), [1.0, np.exp(-2.0)], rtol=1e-12)
    with pytest.raises(InputError, match=r"^approach vectors must be finite non-zero vectors$"):
        approach_angle(np.zeros((1, 3)), np.array([0.0, 0.0, 1.0]))
    with pytest.raises(InputError, match=r"^reference direction must be finite non-zero vectors$"):
        approach_angle(np.ones((1, 3)), np.array([0.0, np.nan, 1.0]))
    with pytest.raises(InputError, match=r"^axis must be finite non-zero vectors$"):
        radial_distance(np.zeros((1, 3)), np.zeros(3), np.array([0.0, 1e-13, 0.0]))
    # 1e-11 is a tiny but valid direction
    np.testing.assert_allclose(radial_distance(np.array([[1.0, 0, 0]]), np.zeros(3), np.array([0, 1e-11, 0])), [1.0])


def test_centroid_terms_by_hand() -> None:
    axial, lateral = centroid_offsets(np.array([[0.003, -0.004, 0.0], [0.0, 0.0, 0.0]]), np.array([0.0, 0.0, 0.0]),
                                      np.array([0.0, -2.0, 0.0]))
    np.testing.assert_allclose(axial, [0.004, 0.0], atol=1e-15)  # signed along the (normalised) axis
    np.testing.assert_allclose(lateral, [0.003, 0.0], atol=1e-15)
    np.testing.assert_allclose(centroid_score(np.array([0.003]), np.array([0.004]), 0.005), [np.exp(-0.5)])


# ------------------------------------------------------------------ S_anti
@pytest.mark.parametrize(("deg", "ok"), [(0.0, 1.0), (26.5, 1.0), (26.6, 0.0)])
def test_antipodal_score_at_the_cone_boundary(deg: float, ok: float) -> None:
    # both normals tilted by the same angle off the closing axis (y): θ_n = 180 − 2·deg
    _, n = _pair(np.radians(deg), np.radians(deg))
    anti, theta_n = antipodal_score(n, np.array([[0.0, 1.0, 0.0]]), MU)
    assert anti.tolist() == [ok] and anti.dtype == np.float64
    np.testing.assert_allclose(np.degrees(theta_n), [180.0 - 2 * deg], atol=1e-9)


def test_antipodal_score_needs_each_normal_near_the_push_direction() -> None:
    # opposite normals (θ_n = 180 deg) but both 30 deg off the closing axis: the pads slide
    _, n = _pair(np.radians(30.0), np.radians(-30.0))
    n[0, 1] = -n[0, 0]
    anti, theta_n = antipodal_score(n, np.array([[0.0, 1.0, 0.0]]), MU)
    assert np.degrees(theta_n[0]) == pytest.approx(180.0) and anti[0] == 0.0
    # one normal exactly on the axis, the other 26.5 deg off: each side's own test
    for a0, a1, ok in ((0.0, 26.5, 1.0), (26.5, 0.0, 1.0), (0.0, 26.6, 0.0), (26.6, 0.0, 0.0)):
        _, n = _pair(np.radians(a0), np.radians(a1))
        assert antipodal_score(n, np.array([[0.0, 1.0, 0.0]]), MU)[0][0] == ok, (a0, a1)
    # the closing axis sign matters: reversed, both pads push the wrong way
    _, n = _pair()
    assert antipodal_score(n, np.array([[0.0, -1.0, 0.0]]), MU)[0][0] == 0.0


def test_antipodal_score_missing_contacts() -> None:
    _, n = _pair()
    n[0, 1] = np.nan
    anti, theta_n = antipodal_score(n, np.array([[0.0, 1.0, 0.0]]), MU)
    assert anti[0] == 0.0 and np.isnan(theta_n[0])


# ------------------------------------------------------------------ friction cones
@pytest.mark.parametrize(("deg0", "deg1", "inside"), [(26.5, 0.0, True), (26.6, 0.0, False), (0.0, 26.5, True),
                                                      (0.0, 26.6, False), (0.0, 0.0, True)])
def test_line_in_friction_cones_at_the_boundary(deg0: float, deg1: float, inside: bool) -> None:
    p, n = _pair(np.radians(deg0), np.radians(deg1))
    assert line_in_friction_cones(p, n, MU).tolist() == [inside]


def test_line_in_friction_cones_direction_and_degenerate_lines() -> None:
    p, n = _pair()
    assert line_in_friction_cones(p[:, ::-1], n[:, ::-1], MU).tolist() == [True]  # symmetric in the contacts
    assert line_in_friction_cones(p, -n, MU).tolist() == [False]  # normals facing each other's outside
    same = np.array([[[0.0, 0.0, 0.0], [0.0, 5e-10, 0.0]]])
    assert line_in_friction_cones(same, n, MU).tolist() == [False]  # contacts at one spot: no line
    near = np.array([[[0.0, 0.0, 0.0], [0.0, 2e-9, 0.0]]])
    assert line_in_friction_cones(near, n, MU).tolist() == [True]
    nan = p.copy()
    nan[0, 1, 0] = np.nan
    assert line_in_friction_cones(nan, n, MU).tolist() == [False]
    # a larger μ widens the cone: 30 deg passes at μ = 0.6 (31 deg), not at 0.5
    p30, n30 = _pair(np.radians(30.0))
    assert line_in_friction_cones(p30, n30, 0.6).tolist() == [True]
    assert line_in_friction_cones(p30, n30, 0.5).tolist() == [False]


# ------------------------------------------------------------------ wrenches
def test_soft_finger_wrenches_by_hand() -> None:
    p, n = _pair()
    w = _wrenches(p, n)
    assert w.shape == (1, 2 * (4 + 2), 6)
    m = MU
    expected0 = [[0, 1, m, -m, 0, 0], [m, 1, 0, 0, 0, m], [0, 1, -m, m, 0, 0], [-m, 1, 0, 0, 0, -m],
                 [0, 1, 0, 0, GAMMA, 0], [0, 1, 0, 0, -GAMMA, 0]]
    expected1 = [[0, -1, m, m, 0, 0], [-m, -1, 0, 0, 0, m], [0, -1, -m, -m, 0, 0], [m, -1, 0, 0, 0, -m],
                 [0, -1, 0, 0, -GAMMA, 0], [0, -1, 0, 0, GAMMA, 0]]
    np.testing.assert_allclose(w[0, :6], expected0, atol=1e-15)
    np.testing.assert_allclose(w[0, 6:], expected1, atol=1e-15)


def test_soft_finger_torques_are_about_the_given_com() -> None:
    p, n = _pair()
    com = np.array([0.0, 0.0, 0.03])  # ρ above the contacts' midpoint
    w = _wrenches(p, n, com=com)
    # normal force (0, 1, 0) at r = (0, -ρ, -ρ): τ/ρ = r × f / ρ = (ρ, 0, 0) / ρ
    np.testing.assert_allclose(w[0, 4, 3:], [1.0, GAMMA, 0.0], atol=1e-15)
    np.testing.assert_allclose(w[0, 5, 3:], [1.0, -GAMMA, 0.0], atol=1e-15)
    per_grasp = _wrenches(np.repeat(p, 2, 0), np.repeat(n, 2, 0), com=np.stack([np.zeros(3), com]),
                          hint=((0.0, 0.0, 1.0), (0.0, 0.0, 1.0)))
    np.testing.assert_allclose(per_grasp[1], w[0], atol=1e-15)
    np.testing.assert_allclose(per_grasp[0], _wrenches(p, n)[0], atol=1e-15)


def test_cone_edges_follow_the_hint_and_survive_a_parallel_one() -> None:
    p, n = _pair()
    w = _wrenches(p, n, hint=((1.0, 0.0, 0.0),))  # first edge tangent along +x now
    np.testing.assert_allclose(w[0, 0, :3], [MU, 1.0, 0.0], atol=1e-15)
    # a hint along the normal has no tangential part: a fixed helper axis is used, edges stay unit-normal
    w2 = _wrenches(p, n, hint=((0.0, 1.0, 0.0),))
    assert np.all(np.isfinite(w2))
    t = w2[0, :4, :3] - np.array([0.0, 1.0, 0.0])
    np.testing.assert_allclose(np.linalg.norm(t, axis=1), MU, atol=1e-12)
    np.testing.assert_allclose(t[:, 1], 0.0, atol=1e-12)  # tangential: no component along the normal
    np.testing.assert_allclose(t[0], [MU, 0.0, 0.0], atol=1e-12)  # helper = x for a normal without much x
    # a normal mostly along x takes the y helper
    px = np.array([[[-RHO, 0.0, 0.0], [RHO, 0.0, 0.0]]])
    nx = np.array([[[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]])
    w3 = soft_finger_wrenches(px, nx, np.zeros(3), mu=MU, n_edges=4, torque_length_m=RHO, patch_radius_m=A,
                              tangent_hint=np.array([[1.0, 0.0, 0.0]]))
    np.testing.assert_allclose(w3[0, 0, :3], [1.0, MU, 0.0], atol=1e-12)


def test_wrench_argument_checks() -> None:
    p, n = _pair()
    with pytest.raises(InputError, match=r"^n_edges must be >= 3 to span a friction cone, got 2$"):
        _wrenches(p, n, n_edges=2)
    assert _wrenches(p, n, n_edges=3).shape == (1, 10, 6)
    for rho in (0.0, -1.0, float("nan")):
        with pytest.raises(InputError, match=r"^torque_length_m must be > 0, got"):
            soft_finger_wrenches(p, n, np.zeros(3), mu=MU, torque_length_m=rho, patch_radius_m=A,
                                 tangent_hint=np.array([[0.0, 0.0, 1.0]]))
    default = soft_finger_wrenches(p, n, np.zeros(3), mu=MU, torque_length_m=RHO, patch_radius_m=A,
                                   tangent_hint=np.array([[0.0, 0.0, 1.0]]))
    assert default.shape == (1, 20, 6)  # n_edges defaults to 8


# ------------------------------------------------------------------ Q1
def _q1_by_scipy(points: np.ndarray) -> float:
    return float((-ConvexHull(points).equations[:, -1]).min())


def test_ferrari_canny_q1_equals_an_independent_hull() -> None:
    p, n = _pair()
    w = _wrenches(p, n, n_edges=8)
    q, reasons = ferrari_canny_q1(w)
    assert reasons.tolist() == ["ok"] and Q1_REASONS[0] == "ok"
    assert q[0] == pytest.approx(_q1_by_scipy(w[0]), rel=1e-9)
    assert 0 < q[0] <= q1_upper_bound(w)[0] + 1e-12
    assert q1_reference(mu=MU, n_edges=8, torque_length_m=RHO, patch_radius_m=A) == pytest.approx(q[0], rel=1e-12)


def test_q1_reasons() -> None:
    p, n = _pair()
    good = _wrenches(p, n, n_edges=8)[0]
    outside = good + np.array([5.0, 0, 0, 0, 0, 0])  # every force pushes +x: origin outside
    flat = good.copy()
    flat[:, 5] = 0.0  # no τz: a 5-D set, no 6-D hull
    nan = good.copy()
    nan[3, 2] = np.nan
    corner = np.array([[0.0] * 6] + [list(r) for r in np.eye(6)] + [[1.0] * 6])  # origin is a vertex: distance 0
    q, reasons = ferrari_canny_q1(np.stack([good, outside, flat, nan]))
    assert reasons.tolist() == ["ok", "origin_outside_hull", "degenerate_hull", "no_contact"]
    assert q[0] > 0 and q[1:].tolist() == [0.0, 0.0, 0.0]
    qc, rc = ferrari_canny_q1(corner[None])
    assert rc.tolist() == ["origin_outside_hull"] and qc.tolist() == [0.0]
    with pytest.raises(InputError, match=r"^wrenches must be \(N, K, 6\), got \(3, 6\)$"):
        ferrari_canny_q1(np.zeros((3, 6)))
    with pytest.raises(InputError, match=r"wrenches must be \(N, K, 6\), got \(1, 3, 5\)"):
        ferrari_canny_q1(np.zeros((1, 3, 5)))


def test_q1_hull_falls_back_to_default_qhull_options() -> None:
    # near-coplanar generators that need qhull's pre-merging: the retry without Q0 still gives a positive ball
    p, n = _pair()
    w = _wrenches(p, n, n_edges=8)[0]
    q, reasons = ferrari_canny_q1(w[None])
    assert reasons[0] == "ok" and q[0] == pytest.approx(_q1_by_scipy(w), rel=1e-9)


def test_q1_upper_bound_by_hand() -> None:
    p, n = _pair()
    w = _wrenches(p, n)
    # supports: ±fx, ±fz, ±τx, ±τz = μ; ±fy = 1; ±τy = γ; along the contact line (y): force 1, torsion γ
    np.testing.assert_allclose(q1_upper_bound(w), [min(MU, 1.0, GAMMA)], rtol=1e-12)
    low = _wrenches(p, n, mu=0.05)  # γ scales with μ: 0.00667
    np.testing.assert_allclose(q1_upper_bound(low), [GAMMA * 0.1], rtol=1e-12)
    shifted = w + np.array([5.0, 0, 0, 0, 0, 0])  # support along -x is negative: bound clipped to 0
    assert q1_upper_bound(shifted).tolist() == [0.0]
    bad = w.copy()
    bad[0, 2, 3] = np.inf
    assert q1_upper_bound(bad).tolist() == [0.0]


def test_q1_upper_bound_uses_the_contact_line_directions() -> None:
    # a set whose only small support is along the contact line's torsion: axis supports all 1, line torsion 0.2
    k = 6
    w = np.zeros((1, 2 * k, 6))
    for i in range(6):
        w[0, i, i] = 1.0
        w[0, k + i, i] = -1.0
    w[0, 0] = [1.0, 0.0, 0.0, 0.2, 0.0, 0.0]  # first generator of contact 0
    w[0, k] = [-1.0, 0.0, 0.0, -0.2, 0.0, 0.0]  # first generator of contact 1: line along x
    w[0, 3] = [0.0, 0.0, 0.0, 0.2, 0.0, 0.0]
    w[0, k + 3] = [0.0, 0.0, 0.0, -0.2, 0.0, 0.0]
    np.testing.assert_allclose(q1_upper_bound(w), [0.2], rtol=1e-12)
    diag = w.copy()
    diag[0, :, 3] = 0.0
    diag[0, 3] = [0.0, 0.0, 0.0, 0.0, 0.3, 0.3]
    diag[0, k + 3] = [0.0, 0.0, 0.0, 0.0, -0.3, -0.3]
    # τx support is 0 in every direction now: bound 0
    assert q1_upper_bound(diag).tolist() == [0.0]
    # identical first generators: no line, its directions are zero vectors (support 0 -> bound 0)
    same = w.copy()
    same[0, k] = same[0, 0]
    assert q1_upper_bound(same).tolist() == [0.0]


def test_q1_reference_depends_on_every_parameter() -> None:
    base = q1_reference(mu=MU, n_edges=8, torque_length_m=RHO, patch_radius_m=A)
    for kw in ({"mu": 0.8}, {"n_edges": 4}, {"torque_length_m": 0.05}, {"patch_radius_m": 0.002}):
        args = {"mu": MU, "n_edges": 8, "torque_length_m": RHO, "patch_radius_m": A, **kw}
        assert q1_reference(**args) != pytest.approx(base, rel=1e-6), kw


# ------------------------------------------------------------------ rounding at the edges of arccos and the cones
UNIT_111 = np.ones(3) / np.sqrt(3.0)  # its dot with itself rounds to 1 + 2.2e-16


def test_angles_clip_rounding_beyond_plus_minus_one() -> None:
    assert UNIT_111 @ UNIT_111 > 1.0  # the rounding this guards against
    with np.errstate(invalid="raise"):
        assert approach_angle(UNIT_111[None], UNIT_111).tolist() == [0.0]
        assert approach_angle(-UNIT_111[None], UNIT_111).tolist() == [np.pi]
        _, theta_n = antipodal_score(np.stack([UNIT_111, UNIT_111])[None], UNIT_111[None], MU)
    assert theta_n.tolist() == [0.0]


def test_centroid_offsets_name_a_bad_axis() -> None:
    with pytest.raises(InputError, match=r"^axis must be finite non-zero vectors$"):
        centroid_offsets(np.zeros((1, 3)), np.zeros(3), np.zeros(3))


def test_line_in_friction_cones_exact_boundaries() -> None:
    # μ = 0.75: cos(atan μ) = 0.8 exactly; a normal at exactly that angle is inside (>=), on both sides
    n = np.array([[[0.0, -0.8, 0.6], [0.0, 0.8, 0.6]]])
    p = np.array([[[0.0, -RHO, 0.0], [0.0, RHO, 0.0]]])
    assert np.cos(np.arctan(0.75)) == 0.8
    assert line_in_friction_cones(p, n, 0.75).tolist() == [True]
    one = n.copy()
    one[0, 1] = [0.0, 1.0, 0.0]
    assert line_in_friction_cones(p, one, 0.75).tolist() == [True]
    other = n.copy()
    other[0, 0] = [0.0, -1.0, 0.0]
    assert line_in_friction_cones(p, other, 0.75).tolist() == [True]
    # contacts exactly 1 nm apart: not a line (> 1e-9 needed)
    nm = np.array([[[0.0, 0.0, 0.0], [0.0, 1e-9, 0.0]]])
    assert line_in_friction_cones(nm, n, 0.75).tolist() == [False]
    # a contact at infinity is no contact, even though its direction lies in both cones
    far = np.array([[[0.0, 0.0, 0.0], [0.0, np.inf, 0.0]]])
    straight = np.array([[[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]]])
    assert line_in_friction_cones(far, straight, MU).tolist() == [False]


def test_antipodal_score_exact_boundaries_and_batches() -> None:
    # μ = 0.75: each normal exactly at cos β = 0.8 from its pad's push direction is still antipodal (>=)
    c = np.array([[0.0, 1.0, 0.0]])
    both = np.array([[[0.0, -0.8, 0.6], [0.0, 0.8, 0.6]]])
    assert antipodal_score(both, c, 0.75)[0].tolist() == [1.0]
    first = np.array([[[0.0, -0.8, 0.6], [0.0, 1.0, 0.0]]])
    second = np.array([[[0.0, -1.0, 0.0], [0.0, 0.8, 0.6]]])
    assert antipodal_score(first, c, 0.75)[0].tolist() == [1.0]
    assert antipodal_score(second, c, 0.75)[0].tolist() == [1.0]
    # one grasp without a contact does not zero the others
    _, good = _pair()
    bad = good.copy()
    bad[0, 0] = np.nan
    anti, theta_n = antipodal_score(np.concatenate([good, bad]), np.repeat(c, 2, 0), MU)
    assert anti.tolist() == [1.0, 0.0]
    assert theta_n[0] == pytest.approx(np.pi) and np.isnan(theta_n[1])


def test_unit_accepts_a_norm_of_exactly_1e_12() -> None:
    d = radial_distance(np.array([[1.0, 0.0, 0.0]]), np.zeros(3), np.array([0.0, 1e-12, 0.0]))
    np.testing.assert_allclose(d, [1.0])


def test_q1_threshold_is_inclusive_at_1e_12() -> None:
    import itertools

    cube = np.array(list(itertools.product([-1e-12, 1e-12], repeat=6)))  # every facet exactly 1e-12 from the origin
    q, reasons = ferrari_canny_q1(cube[None])
    assert reasons.tolist() == ["origin_outside_hull"] and q.tolist() == [0.0]
    q2, r2 = ferrari_canny_q1(2 * cube[None])
    assert r2.tolist() == ["ok"] and q2[0] == pytest.approx(2e-12, rel=1e-9)


def test_q1_reasons_for_each_grasp_of_a_batch() -> None:
    p, n = _pair()
    good = _wrenches(p, n, n_edges=8)[0]
    nan = good.copy()
    nan[0, 0] = np.nan
    flat = good.copy()
    flat[:, 5] = 0.0
    outside = good + np.array([5.0, 0, 0, 0, 0, 0])
    q, reasons = ferrari_canny_q1(np.stack([nan, flat, outside, good, nan]))
    assert reasons.tolist() == ["no_contact", "degenerate_hull", "origin_outside_hull", "ok", "no_contact"]
    assert q[3] > 0 and q[[0, 1, 2, 4]].tolist() == [0.0] * 4


def test_hull_retries_without_q0(monkeypatch) -> None:
    import transgrasp.grasp.quality as quality

    real = quality.ConvexHull
    calls: list[object] = []

    def picky(points, qhull_options=None):
        calls.append(qhull_options)
        if qhull_options == "Q0":
            raise quality.QhullError("QH6271 precision error (simulated)")
        return real(points, qhull_options=qhull_options)

    monkeypatch.setattr(quality, "ConvexHull", picky)
    p, n = _pair()
    w = _wrenches(p, n, n_edges=8)
    q, reasons = ferrari_canny_q1(w)
    assert calls == ["Q0", None] and reasons.tolist() == ["ok"]
    assert q[0] == pytest.approx(_q1_by_scipy(w[0]), rel=1e-9)


def _first_edge(n_in: np.ndarray, hint: np.ndarray, mu: float = MU) -> np.ndarray:
    """Tangential part of the first friction-cone edge of contact 0 (= μ t1)."""
    p = np.array([[[0.0, 0.0, 0.0], [0.0, 0.05, 0.0]]])
    n_out = np.stack([-n_in, n_in])[None]
    w = soft_finger_wrenches(p, n_out, np.zeros(3), mu=mu, n_edges=4, torque_length_m=RHO, patch_radius_m=A,
                             tangent_hint=hint[None])
    return (w[0, 0, :3] - n_in) / mu


def test_tangent_frame_edge_cases_by_hand() -> None:
    y = np.array([0.0, 1.0, 0.0])
    # a hint that is not a unit vector is projected and normalised
    np.testing.assert_allclose(_first_edge(y, np.array([0.0, 0.0, 2.0])), [0.0, 0.0, 1.0], atol=1e-15)
    # tangential part of exactly 1e-6 is still used (only < 1e-6 counts as parallel)
    np.testing.assert_allclose(_first_edge(y, np.array([-1e-6, 1.0, 0.0])), [-1.0, 0.0, 0.0], atol=1e-9)
    # parallel hints: x helper when |n_x| < 0.9, else y helper, each projected onto the tangent plane
    z = np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(_first_edge(z, z), [1.0, 0.0, 0.0], atol=1e-15)
    tilted = np.array([0.1, np.sqrt(1 - 0.01), 0.0])
    expected = np.array([1.0, 0.0, 0.0]) - 0.1 * tilted
    np.testing.assert_allclose(_first_edge(tilted, tilted), expected / np.linalg.norm(expected), atol=1e-12)
    at09 = np.array([0.9, np.sqrt(1 - 0.81), 0.0])  # |n_x| = 0.9 exactly: the y helper
    e_y = np.array([0.0, 1.0, 0.0]) - at09[1] * at09
    np.testing.assert_allclose(_first_edge(at09, at09), e_y / np.linalg.norm(e_y), atol=1e-12)
    mostly_x = np.array([0.95, 0.2, 0.24]) / np.linalg.norm([0.95, 0.2, 0.24])  # off the xy plane: a 2-D tangent plane
    e_y2 = np.array([0.0, 1.0, 0.0]) - mostly_x[1] * mostly_x
    np.testing.assert_allclose(_first_edge(mostly_x, mostly_x), e_y2 / np.linalg.norm(e_y2), atol=1e-12)


def test_tangent_frames_are_per_contact() -> None:
    # grasp 0's hint is parallel to its normals, grasp 1's is not: each gets its own frame
    p = np.array([[[0.0, -RHO, 0.0], [0.0, RHO, 0.0]]] * 2)
    n = np.array([[[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]]] * 2)
    w = soft_finger_wrenches(p, n, np.zeros(3), mu=MU, n_edges=4, torque_length_m=RHO, patch_radius_m=A,
                             tangent_hint=np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]))
    assert np.all(np.isfinite(w))
    np.testing.assert_allclose(w[0, 0, :3], [MU, 1.0, 0.0], atol=1e-15)  # x helper
    np.testing.assert_allclose(w[1, 0, :3], [0.0, 1.0, MU], atol=1e-15)  # the hint


def _bound_by_definition(w: np.ndarray) -> float:
    """Q1's cheap bound for one grasp (K, 6), from the docstring: min over the 12 signed axes and the signed
    contact-line force and torsion directions of max_k w_k·u (line = first generator of each contact's force)."""
    line = w[0, :3] - w[len(w) // 2, :3]
    line = line / np.linalg.norm(line) if np.linalg.norm(line) > 1e-12 else np.zeros(3)
    dirs = [*np.eye(6), *-np.eye(6)]
    for s in (1.0, -1.0):
        dirs += [np.concatenate([s * line, np.zeros(3)]), np.concatenate([np.zeros(3), s * line])]
    return max(0.0, min(float((w @ u).max()) for u in dirs))


def _turned_soft_finger_set(plus: float = 1.0, minus: float = 1.0, seed: int = 0) -> np.ndarray:
    """The canonical two-contact set with its torsion generators scaled (+γ by ``plus``, −γ by ``minus``), the
    whole grasp turned by a seeded rotation: only the contact-line torsion directions can be its minimum."""
    p, n = _pair()
    w = _wrenches(p, n, n_edges=8)[0].copy()
    # torsion along +line (the contact line is +y here): contact 0's +γ and contact 1's −γ generator
    w[8, 3:] *= plus
    w[19, 3:] *= plus
    w[9, 3:] *= minus
    w[18, 3:] *= minus
    rng = np.random.default_rng(seed)
    q = rng.normal(size=4)
    from transgrasp.core.transform import quat_to_matrix

    Rm = quat_to_matrix(q / np.linalg.norm(q))
    return np.concatenate([w[:, :3] @ Rm.T, w[:, 3:] @ Rm.T], axis=1)


@pytest.mark.parametrize(("plus", "minus"), [(1.0, 1.0), (1.0, 2.0), (2.0, 1.0)])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_q1_upper_bound_equals_its_definition_on_turned_grasps(plus: float, minus: float, seed: int) -> None:
    w = _turned_soft_finger_set(plus, minus, seed)
    expected = _bound_by_definition(w)
    got = q1_upper_bound(w[None])[0]
    assert got == pytest.approx(expected, rel=1e-12)
    # the contact-line torsion is the binding direction here (γ times the smaller scale), so a wrong line or sign
    # shows
    assert expected == pytest.approx(GAMMA * min(plus, minus), rel=1e-9)


def test_q1_upper_bound_line_shorter_than_one_and_batches() -> None:
    w = _turned_soft_finger_set(1.0, 2.0, seed=3)
    short = w.copy()
    short[:, :3] *= 0.25  # force differences of norm 0.5: still normalised to a unit direction
    assert q1_upper_bound(short[None])[0] == pytest.approx(_bound_by_definition(short), rel=1e-12)
    nan = w.copy()
    nan[4, 4] = np.nan
    out = q1_upper_bound(np.stack([w, nan, w]))
    assert out[0] == pytest.approx(_bound_by_definition(w)) and out[1] == 0.0 and out[2] == out[0]


def test_q1_upper_bound_without_a_contact_line() -> None:
    w = _turned_soft_finger_set(1.0, 1.0, seed=4)
    same = w.copy()
    same[10, :3] = same[0, :3]  # both contacts' first edges equal: no line, its directions are zero vectors
    assert q1_upper_bound(same[None])[0] == pytest.approx(_bound_by_definition(same), rel=1e-12)
    assert _bound_by_definition(same) == 0.0  # a zero direction's support is 0
