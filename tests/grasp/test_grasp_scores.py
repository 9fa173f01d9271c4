"""Acceptance tests of the score components on an analytic half-cylinder (values computed by hand)."""

from __future__ import annotations

import numpy as np
from grasp_toys import given_only, side_grasp, stack

from transgrasp.grasp.analytic import cylinder_scene
from transgrasp.grasp.quality import (
    antipodal_score,
    ferrari_canny_q1,
    q1_reference,
    q1_upper_bound,
    soft_finger_wrenches,
)
from transgrasp.grasp.refine import score_grasps


def _score(cyl, geo, grasps, **cfg):
    return score_grasps(grasps, cyl.cloud, geo, given_only(top_k=None, **cfg), scene_points=cyl.scene_points,
                        table=cyl.table)


def test_centred_grasp_scores_highest_and_has_q1(cyl, cyl_geometry) -> None:
    centred = side_grasp(cyl.centre)
    s = _score(cyl, cyl_geometry, centred)
    c = s.components
    assert c["radial"][0] > 0.999 and c["centroid"][0] > 0.999
    assert c["anti"][0] == 1.0
    assert c["q1"][0] > 0 and s.q1_reason[0] == "ok"
    # the contacts are the silhouette points at x = ±R (hand geometry)
    np.testing.assert_allclose(np.sort(s.contacts[0, :, 0]), [-0.03, 0.03], atol=1.5e-3)
    assert c["tilt_deg"][0] < 1e-6
    assert list(s.order) == [0]


def test_off_axis_and_up_the_wall_lower_scores_monotonically(cyl, cyl_geometry) -> None:
    toward_cam = np.array([0.0, 0.0, -1.0])
    up = cyl.axis
    off = stack([side_grasp(cyl.centre + d * toward_cam) for d in (0.0, 0.004, 0.008, 0.012)])
    upw = stack([side_grasp(cyl.centre + h * up) for h in (0.0, 0.01, 0.02, 0.03)])
    so, su = _score(cyl, cyl_geometry, off), _score(cyl, cyl_geometry, upw)
    assert np.all(np.diff(so.components["radial"]) < 0)
    assert np.all(np.diff(so.components["centroid"]) < 0)
    assert np.all(np.diff(su.components["centroid"]) < 0)
    # sliding along the axis keeps the centre on the axis: S_radial stays 1
    np.testing.assert_allclose(su.components["radial"], 1.0, atol=1e-3)
    # hand value: 20 mm up with σ_c = 15 mm -> exp(-0.02² / (2·0.015²))
    np.testing.assert_allclose(su.components["centroid"][2], np.exp(-(0.02**2) / (2 * 0.015**2)), rtol=0.05)
    assert so.components["final"][0] == so.components["final"].max()
    assert su.components["final"][0] == su.components["final"].max()


def test_closing_outside_friction_cone_has_zero_anti_and_q1() -> None:
    short = cylinder_scene(radius_m=0.02, height_m=0.04, n_theta=40, n_axial=30)
    from transgrasp.geometry import fit_object_frame

    geo = fit_object_frame(short.cloud, up_hint=short.table.normal)
    # closing axis 60° out of the horizontal, in the x–(up) plane: pads touch opposite rims
    tilted = (np.cos(np.radians(60)), -np.sin(np.radians(60)), 0.0)
    g = side_grasp(short.centre, closing=tilted, width_m=0.085)
    s = score_grasps(g, short.cloud, geo, given_only(top_k=None), scene_points=short.scene_points, table=short.table)
    assert s.components["anti"][0] == 0.0
    assert s.components["q1"][0] == 0.0
    assert s.failures["q1_zero"][0]
    # independent check: the exact hull also has the origin outside
    w = soft_finger_wrenches(s.contacts[:1], s.contact_normals[:1], short.centre, mu=0.5, n_edges=8,
                             torque_length_m=0.02, patch_radius_m=0.005, tangent_hint=g.rotations[:, :, 2])
    q, reason = ferrari_canny_q1(w)
    assert q[0] == 0.0 and reason[0] in ("origin_outside_hull", "degenerate_hull")


def test_paper_antipodal_condition_by_hand() -> None:
    # normals opposite and along the closing axis: S_anti = 1, θ_n = π
    n = np.array([[[-1.0, 0, 0], [1.0, 0, 0]]])
    s, th = antipodal_score(n, np.array([[1.0, 0, 0]]), mu=0.5)
    assert s[0] == 1.0 and np.isclose(th[0], np.pi)
    # each normal 30° off the closing axis (> atan 0.5 = 26.6°): fails
    a = np.radians(30)
    n2 = np.array([[[-np.cos(a), np.sin(a), 0], [np.cos(a), np.sin(a), 0]]])
    assert antipodal_score(n2, np.array([[1.0, 0, 0]]), mu=0.5)[0][0] == 0.0
    # 20° off: passes
    a = np.radians(20)
    n3 = np.array([[[-np.cos(a), np.sin(a), 0], [np.cos(a), -np.sin(a), 0]]])
    assert antipodal_score(n3, np.array([[1.0, 0, 0]]), mu=0.5)[0][0] == 1.0


def test_q1_reference_bounded_by_soft_finger_torsion() -> None:
    # the ideal pair is limited by torsion: Q1 <= γ = (2/3) μ a / ρ, and close to it
    rho, mu, a = 0.03, 0.5, 0.005
    q = q1_reference(mu=mu, n_edges=8, torque_length_m=rho, patch_radius_m=a)
    gamma = 2 / 3 * mu * a / rho
    assert 0.9 * gamma < q <= gamma + 1e-12


def test_q1_upper_bound_holds_on_random_grasps() -> None:
    rng = np.random.default_rng(3)
    n = 40
    contacts = np.stack([np.array([-0.03, 0, 0]) + rng.normal(0, 0.005, (n, 3)),
                         np.array([0.03, 0, 0]) + rng.normal(0, 0.005, (n, 3))], axis=1)
    normals = np.stack([np.array([-1.0, 0, 0]) + rng.normal(0, 0.2, (n, 3)),
                        np.array([1.0, 0, 0]) + rng.normal(0, 0.2, (n, 3))], axis=1)
    normals /= np.linalg.norm(normals, axis=2, keepdims=True)
    w = soft_finger_wrenches(contacts, normals, np.zeros(3), mu=0.5, n_edges=8, torque_length_m=0.03,
                             patch_radius_m=0.005, tangent_hint=np.tile([0.0, 0, 1], (n, 1)))
    q, _ = ferrari_canny_q1(w)
    assert np.all(q <= q1_upper_bound(w) + 1e-12)
    assert (q > 0).sum() > 5


def test_degenerate_wrenches_give_zero_with_reason() -> None:
    w = np.zeros((2, 20, 6))
    w[1, :, :3] = np.random.default_rng(0).normal(size=(20, 3))  # rank-3 set in 6-D
    q, reason = ferrari_canny_q1(w)
    assert np.all(q == 0) and set(reason) == {"degenerate_hull"}
