"""Every safety gate of ``grasp.refine`` on a constructed case just past its threshold and just before it.

Written against mutation testing (``make mutate``): each test pins one behaviour a one-line bug could
switch off. The scene is the analytic half-cylinder (R = 30 mm, H = 100 mm, camera frame, axis up = −y) with
an exact object frame, so tilt, offsets and widths are the numbers the test sets.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from grasp_toys import given_only, side_grasp, stack

from transgrasp.core.errors import FrameMismatchError, InputError
from transgrasp.core.grasp import Grasp, GraspGroup
from transgrasp.geometry import ObjectGeometry, PointCloud
from transgrasp.grasp import (
    COMPONENTS,
    GATES,
    GateConfig,
    GraspRefiner,
    RefineConfig,
    Refusal,
    ScoreWeights,
    TablePlane,
    cylinder_scene,
    normalise_scores,
    score_grasps,
)
from transgrasp.grasp.gripper import GripperConfig
from transgrasp.grasp.quality import q1_reference

R_M = 0.03


@pytest.fixture(scope="module")
def sc():
    return cylinder_scene(radius_m=R_M, height_m=0.10, n_theta=181, n_axial=41)


@pytest.fixture(scope="module")
def geo(sc):
    return ObjectGeometry(centroid=sc.centre.copy(), axis=sc.axis.copy(), radius=R_M, height=0.10,
                          extents=np.array([0.10, 0.06, 0.06]), axis_method="normals")


def _score(sc, geo, g, cfg=None, scene=None, **kw):
    return score_grasps(g, sc.cloud, geo, cfg or given_only(top_k=None),
                        scene_points=sc.scene_points if scene is None else scene, table=sc.table, **kw)


def _failed(s, i=0):
    return {k for k in GATES if s.failures[k][i]}


def _tilted(sc, deg: float, **kw) -> GraspGroup:
    """Side grasp at the centre whose approach leans ``deg`` toward the table normal's opposite (palm stays up)."""
    a = np.radians(deg)
    return side_grasp(sc.centre, approach=(0.0, np.sin(a), np.cos(a)), **kw)


BOTH_MODES = pytest.mark.parametrize("top_k", [None, 10], ids=["exhaustive", "branch_and_bound"])


# ---------------------------------------------------------------- tilt (survivor 1)
@BOTH_MODES
def test_tilt_gate_refuses_a_grasp_tilted_just_past_the_limit(sc, geo, top_k) -> None:
    """Regression (mutation survivor): switching the tilt gate off passed every test."""
    cfg = given_only(top_k=top_k, gates=GateConfig(max_tilt_deg=10.0))
    before = _score(sc, geo, _tilted(sc, 9.9), cfg)
    past = _score(sc, geo, _tilted(sc, 10.1), cfg)
    assert before.components["tilt_deg"][0] == pytest.approx(9.9, abs=1e-9)
    assert past.components["tilt_deg"][0] == pytest.approx(10.1, abs=1e-9)
    assert isinstance(before.choose(), Grasp) and _failed(before) == set()
    r = past.choose()
    assert isinstance(r, Refusal)
    assert r.reasons == {"tilt": 1} and r.n_candidates == 1
    assert r.message == "all 1 candidates failed the safety gates (tilt: 1)"
    assert not past.passed[0] and before.passed[0]


def test_tilt_gate_uses_the_configured_limit_and_the_angle_score(sc, geo) -> None:
    g = _tilted(sc, 9.9)
    s = _score(sc, geo, g, given_only(top_k=None, gates=GateConfig(max_tilt_deg=9.8)))
    assert _failed(s) == {"tilt"}
    # S_angle = exp(-(9.9 deg)^2 / (2 (12 deg)^2)), by hand
    ok = _score(sc, geo, g)
    assert ok.components["angle"][0] == pytest.approx(np.exp(-0.5 * (9.9 / 12.0) ** 2), rel=1e-9)
    wider = _score(sc, geo, g, given_only(top_k=None, sigma_angle_deg=6.0))
    assert wider.components["angle"][0] == pytest.approx(np.exp(-0.5 * (9.9 / 6.0) ** 2), rel=1e-9)


def test_tilt_is_measured_from_the_configured_side_ideal(sc, geo) -> None:
    # with θ_ideal = 80 deg, an approach at θ = 90 + 9.9 deg is 19.9 deg off
    s = _score(sc, geo, _tilted(sc, 9.9), given_only(top_k=None, side_theta_ideal_deg=80.0))
    assert s.components["tilt_deg"][0] == pytest.approx(19.9, abs=1e-9)
    assert s.ideal_mode == "side"


def test_top_mode_measures_tilt_from_straight_down(sc, geo) -> None:
    # 'top': reference = table up (-y), θ_ideal = 180 deg; a side approach (θ = 90 deg) is 90 deg off
    s = _score(sc, geo, side_grasp(sc.centre), given_only(top_k=None, ideal="top"))
    assert s.ideal_mode == "top"
    assert s.components["tilt_deg"][0] == pytest.approx(90.0, abs=1e-9)
    assert _failed(s) >= {"tilt"}
    down = side_grasp(sc.centre, approach=(0.0, 1.0, 0.0))  # straight down (+y in the camera frame)
    s2 = _score(sc, geo, down, given_only(top_k=None, ideal="top", top_theta_ideal_deg=170.0))
    assert s2.components["tilt_deg"][0] == pytest.approx(10.0, abs=1e-9)


@pytest.mark.parametrize(("lean_deg", "tol_deg", "mode"), [(29.0, 30.0, "side"), (31.0, 30.0, "top"),
                                                            (30.0, 30.0, "side"), (10.0, 9.0, "top")])
def test_auto_ideal_switches_at_the_upright_tolerance(sc, lean_deg, tol_deg, mode) -> None:
    a = np.radians(lean_deg)
    axis = np.array([np.sin(a), -np.cos(a), 0.0])  # leans from up (-y) toward +x by lean_deg
    geo = ObjectGeometry(centroid=sc.centre.copy(), axis=axis, radius=R_M, height=0.10,
                         extents=np.array([0.10, 0.06, 0.06]), axis_method="pca")
    s = _score(sc, geo, side_grasp(sc.centre), given_only(top_k=None, upright_tol_deg=tol_deg))
    assert s.ideal_mode == mode


def test_without_a_table_up_is_the_object_axis(sc, geo) -> None:
    s = score_grasps(_tilted(sc, 9.9), sc.cloud, geo, given_only(top_k=None, ideal="top"))
    # reference = axis (-y) itself: approach (0, sin, cos) makes θ = 90 + 9.9 deg, ideal 180 deg
    assert s.components["tilt_deg"][0] == pytest.approx(180.0 - 99.9, abs=1e-9)


# ---------------------------------------------------------------- centroid offset
@BOTH_MODES
@pytest.mark.parametrize("direction", ["axial", "lateral"])
def test_centroid_gate_fires_just_past_its_limit(sc, geo, top_k, direction) -> None:
    step = sc.axis if direction == "axial" else np.array([1.0, 0.0, 0.0])
    cfg = given_only(top_k=top_k, gates=GateConfig(max_centroid_offset_m=0.004))
    before = _score(sc, geo, side_grasp(sc.centre + 0.0039 * step, width_m=0.08), cfg)
    past = _score(sc, geo, side_grasp(sc.centre + 0.0041 * step, width_m=0.08), cfg)
    assert _failed(before) == set() and isinstance(before.choose(), Grasp)
    assert _failed(past) == {"centroid_offset"}
    r = past.choose()
    assert isinstance(r, Refusal) and r.reasons == {"centroid_offset": 1}


def test_centroid_gate_combines_axial_and_lateral_offsets(sc, geo) -> None:
    # 3 mm along the axis and 3 mm across: hypot = 4.24 mm > 4 mm, although each alone is below
    cfg = given_only(top_k=None, gates=GateConfig(max_centroid_offset_m=0.004))
    s = _score(sc, geo, side_grasp(sc.centre + 0.003 * sc.axis + np.array([0.003, 0.0, 0.0]), width_m=0.08), cfg)
    assert s.components["axial_offset_m"][0] == pytest.approx(0.003, abs=1e-12)
    assert s.components["lateral_offset_m"][0] == pytest.approx(0.003, abs=1e-12)
    assert _failed(s) == {"centroid_offset"}


def test_centroid_gate_uses_the_given_centre_of_mass(sc, geo) -> None:
    g = side_grasp(sc.centre)
    cfg = given_only(top_k=None, gates=GateConfig(max_centroid_offset_m=0.004))
    assert _failed(_score(sc, geo, g, cfg, com=sc.centre + 0.0039 * sc.axis)) == set()
    s = _score(sc, geo, g, cfg, com=sc.centre + 0.0041 * sc.axis)
    assert _failed(s) == {"centroid_offset"}
    assert s.components["axial_offset_m"][0] == pytest.approx(-0.0041, abs=1e-12)


def test_pose_scores_by_hand(sc, geo) -> None:
    # grasp 3 mm up the axis and 2 mm across (+x): d_axis = 2 mm, Δ = (3, 2) mm
    g = side_grasp(sc.centre + 0.003 * sc.axis + np.array([0.002, 0.0, 0.0]), score=0.8, width_m=0.08)
    s = _score(sc, geo, g)
    c = s.components
    assert c["raw"][0] == pytest.approx(0.8)
    assert c["radial_dist_m"][0] == pytest.approx(0.002, abs=1e-12)
    assert c["radial"][0] == pytest.approx(np.exp(-(0.002**2) / (2 * 0.010**2)), rel=1e-9)
    assert c["centroid"][0] == pytest.approx(np.exp(-(0.003**2 + 0.002**2) / (2 * 0.015**2)), rel=1e-9)
    assert c["angle"][0] == pytest.approx(1.0)
    assert c["anti"][0] == 1.0 and c["theta_n_deg"][0] == pytest.approx(180.0, abs=0.5)
    s2 = _score(sc, geo, g, given_only(top_k=None, sigma_radial_m=0.004, sigma_centroid_m=0.005))
    assert s2.components["radial"][0] == pytest.approx(np.exp(-(0.002**2) / (2 * 0.004**2)), rel=1e-9)
    assert s2.components["centroid"][0] == pytest.approx(np.exp(-(0.003**2 + 0.002**2) / (2 * 0.005**2)), rel=1e-9)
    w = ScoreWeights()
    rho = R_M  # torque length = the object's radius
    q_ref = q1_reference(mu=0.5, n_edges=8, torque_length_m=rho, patch_radius_m=0.005)
    assert c["q"][0] == pytest.approx(min(c["q1"][0] / q_ref, 1.0), rel=1e-12)
    expected = (w.raw * c["raw"][0] + w.radial * c["radial"][0] + w.angle * c["angle"][0]
                + w.centroid * c["centroid"][0] + w.anti * c["anti"][0] + w.q * c["q"][0])
    assert c["final"][0] == pytest.approx(expected, rel=1e-12)
    best = s.choose()
    assert isinstance(best, Grasp) and best.score == pytest.approx(expected, rel=1e-12)


def test_torque_length_is_the_radius_unless_given_and_at_least_5_mm(sc, geo) -> None:
    g = side_grasp(sc.centre)
    base = _score(sc, geo, g)
    given = _score(sc, geo, g, given_only(top_k=None, torque_length_m=R_M))
    assert given.components["q1"][0] == pytest.approx(base.components["q1"][0], rel=1e-12)
    other = _score(sc, geo, g, given_only(top_k=None, torque_length_m=0.05))
    assert other.components["q1"][0] != pytest.approx(base.components["q1"][0], rel=1e-3)
    tiny = ObjectGeometry(centroid=geo.centroid, axis=geo.axis, radius=0.001, height=0.10, extents=geo.extents,
                          axis_method="normals")
    at5 = _score(sc, tiny, g)
    given5 = _score(sc, geo, g, given_only(top_k=None, torque_length_m=0.005))
    assert at5.components["q1"][0] == pytest.approx(given5.components["q1"][0], rel=1e-12)


# ---------------------------------------------------------------- width
@BOTH_MODES
def test_width_gate_fires_just_past_the_stroke_and_below_the_minimum(sc, geo, top_k) -> None:
    gr = GripperConfig(min_width_m=0.075)
    cfg = given_only(top_k=top_k, gripper=gr)
    for w, fails in ((0.090, False), (0.0901, True), (0.075, False), (0.0749, True)):
        s = _score(sc, geo, side_grasp(sc.centre, width_m=w), cfg)
        assert _failed(s) == ({"width"} if fails else set()), w
    r = _score(sc, geo, side_grasp(sc.centre, width_m=0.0901), cfg).choose()
    assert isinstance(r, Refusal) and r.reasons == {"width": 1}
    narrow = _score(sc, geo, side_grasp(sc.centre, width_m=0.085), given_only(top_k=top_k,
                                                                                  gripper=GripperConfig(stroke_m=0.08)))
    assert _failed(narrow) == {"width"}


# ---------------------------------------------------------------- collision
def _finger_obstacle(sc, n_points: int, back_m: float = 0.0) -> np.ndarray:
    """``n_points`` scene points (in distinct 3 mm voxels) inside the +x finger of ``side_grasp(centre)``
    retreated by ``back_m`` along its approach (+z)."""
    along = np.array([0.0, -0.02, -0.01])[:n_points] - back_m  # local approach coordinate of each point
    pts = np.stack([np.full(n_points, 0.035 + 0.005), np.zeros(n_points), along], 1) + sc.centre
    return np.concatenate([sc.scene_points, pts])


@BOTH_MODES
def test_collision_gate_fires_at_the_minimum_point_count(sc, geo, top_k) -> None:
    cfg = given_only(top_k=top_k, isolated_min_neighbours=0)
    g = side_grasp(sc.centre)
    one = _score(sc, geo, g, cfg, scene=_finger_obstacle(sc, 1))
    two = _score(sc, geo, g, cfg, scene=_finger_obstacle(sc, 2))
    assert _failed(one) == set() and isinstance(one.choose(), Grasp)
    assert _failed(two) == {"collision"}
    r = two.choose()
    assert isinstance(r, Refusal) and r.reasons == {"collision": 1}
    three = _score(sc, geo, g, given_only(top_k=top_k, min_collision_points=3, isolated_min_neighbours=0),
                   scene=_finger_obstacle(sc, 2))
    assert _failed(three) == set()
    off = _score(sc, geo, g, given_only(top_k=top_k, gates=GateConfig(reject_collisions=False)),
                 scene=_finger_obstacle(sc, 2))
    assert _failed(off) == set() and isinstance(off.choose(), Grasp)


def test_collision_gate_covers_each_retreat_distance(sc, geo) -> None:
    g = side_grasp(sc.centre)
    # 0.21-0.22 m behind the grasp: only the palm of the gripper retreated by 0.10 m reaches there
    scene = _finger_obstacle(sc, 2, back_m=0.20)
    assert _failed(_score(sc, geo, g, given_only(top_k=None, isolated_min_neighbours=0), scene=scene)) == {"collision"}
    short = given_only(top_k=None, isolated_min_neighbours=0, gates=GateConfig(approach_path_m=(0.03, 0.06)))
    assert _failed(_score(sc, geo, g, short, scene=scene)) == set()
    # an obstacle hit at the first retreat is still counted when later ones are clear
    # 0.14-0.15 m behind: beyond the palm at the grasp pose (0.13 m), inside it 0.03 m back
    first = _finger_obstacle(sc, 2, back_m=0.13)
    one_step = given_only(top_k=None, isolated_min_neighbours=0, gates=GateConfig(approach_path_m=(0.03,)))
    assert _failed(_score(sc, geo, g, given_only(top_k=None, isolated_min_neighbours=0,
                                               gates=GateConfig(approach_path_m=())),
                          scene=first)) == set()
    assert _failed(_score(sc, geo, g, one_step, scene=first)) == {"collision"}


def test_table_points_do_not_count_but_the_table_plane_does(sc, geo) -> None:
    g = side_grasp(sc.centre)
    # a dense patch of points just under the fingertips, on the table plane: dropped (the plane test covers it)
    xs, zs = np.meshgrid(np.linspace(0.03, 0.05, 8), np.linspace(0.58, 0.62, 8))
    patch = np.stack([xs.ravel(), np.full(xs.size, 0.10 - 0.001), zs.ravel()], 1)
    s = _score(sc, geo, g, scene=np.concatenate([sc.scene_points, patch]))
    assert _failed(s) == set()
    # the same patch 5 mm above the table is an obstacle for a grasp low enough to reach it
    low = side_grasp(sc.centre + 0.042 * -sc.axis)
    raised = patch - np.array([0.0, 0.005, 0.0])
    assert "collision" in _failed(_score(sc, geo, low, scene=np.concatenate([sc.scene_points, raised])))


# ---------------------------------------------------------------- Q1 (survivor 2) and contacts
def _hull_zero_grasp(sc) -> GraspGroup:
    """Pads whose footprint ends 10 mm in front of the silhouette: contact normals 19.5-25 deg off the closing line,
    inside the circular friction cone (26.6 deg at μ = 0.5), outside a 3-edge polyhedral cone (16.1 deg there)."""
    return side_grasp(sc.centre + np.array([0.0, 0.0, -0.02]), depth_m=0.01)


@BOTH_MODES
def test_q1_zero_from_the_hull_step_is_refused(sc, geo, top_k) -> None:
    """Regression (mutation survivor): a Q1 = 0 from the hull (not the friction-cone shortcut) was not gated."""
    g = _hull_zero_grasp(sc)
    s = _score(sc, geo, g, given_only(top_k=top_k, cone_edges=3))
    assert s.q1_reason[0] == "origin_outside_hull"
    assert s.components["q1"][0] == 0.0
    assert _failed(s) == {"q1_zero"}
    r = s.choose()
    assert isinstance(r, Refusal) and r.reasons == {"q1_zero": 1}
    # the same contacts with 8 cone edges are force closure: Q1 > 0 and the grasp passes
    ok = _score(sc, geo, g, given_only(top_k=top_k, cone_edges=8))
    assert ok.q1_reason[0] == "ok" and ok.components["q1"][0] > 0 and _failed(ok) == set()
    assert isinstance(ok.choose(), Grasp)


@BOTH_MODES
def test_q1_zero_from_the_friction_cone_route_is_refused(sc, geo, top_k) -> None:
    g = side_grasp(sc.centre + np.array([0.0, 0.0, -0.025]), depth_m=0.01)  # normals 30-36 deg off the line
    s = _score(sc, geo, g, given_only(top_k=top_k))
    assert s.q1_reason[0] == "outside_friction_cone" and s.components["q1"][0] == 0.0
    assert _failed(s) == {"q1_zero"}
    r = s.choose()
    assert isinstance(r, Refusal) and r.reasons == {"q1_zero": 1}
    # a higher friction coefficient (cone half-angle 45 deg) takes it inside the cones
    grippy = _score(sc, geo, g, given_only(top_k=top_k, friction_mu=1.0))
    assert grippy.q1_reason[0] == "ok" and _failed(grippy) == set()


@BOTH_MODES
@pytest.mark.parametrize("route", ["hull", "cone"])
def test_q1_zero_passes_when_the_gate_is_off(sc, geo, top_k, route) -> None:
    g = _hull_zero_grasp(sc) if route == "hull" else side_grasp(sc.centre + np.array([0.0, 0.0, -0.025]), depth_m=0.01)
    s = _score(sc, geo, g, given_only(top_k=top_k, cone_edges=3, gates=GateConfig(reject_q1_zero=False)))
    assert s.components["q1"][0] == 0.0 and _failed(s) == set()
    best = s.choose()
    assert isinstance(best, Grasp)
    assert s.components["q"][0] == 0.0


@BOTH_MODES
def test_no_contact_gate_and_its_q1(sc, geo, top_k) -> None:
    far = side_grasp(sc.centre + np.array([0.2, 0.0, 0.0]))
    s = _score(sc, geo, far, given_only(top_k=top_k, gates=GateConfig(max_centroid_offset_m=1.0)))
    assert _failed(s) == {"no_contact", "q1_zero"}
    assert s.q1_reason[0] == "no_contact" and s.components["q1"][0] == 0.0
    assert np.isnan(s.contacts[0]).all()
    r = s.choose()
    assert isinstance(r, Refusal) and r.reasons == {"no_contact": 1, "q1_zero": 1}
    assert r.message == "all 1 candidates failed the safety gates (no_contact: 1, q1_zero: 1)"
    # without the Q1 gate the missing contact still refuses it
    s2 = _score(sc, geo, far, given_only(top_k=top_k, gates=GateConfig(max_centroid_offset_m=1.0,
                                                                           reject_q1_zero=False)))
    assert _failed(s2) == {"no_contact"}


# ---------------------------------------------------------------- observed-contact gate
def _observed_where(test):
    """A ``contact_observed`` callable from a per-point predicate; it also checks it is never handed NaN."""

    def observed(points: np.ndarray) -> np.ndarray:
        assert points.ndim == 2 and points.shape[1] == 3 and np.all(np.isfinite(points))
        return np.array([test(p) for p in points])

    return observed


PLUS_X = _observed_where(lambda p: p[0] > 0)  # only the +x (+closing) pad's contact lies on seen surface
NONE_SEEN = _observed_where(lambda p: False)
ALL_SEEN = _observed_where(lambda p: True)


@BOTH_MODES
def test_inferred_contacts_gate_fires_when_no_contact_was_observed(sc, geo, top_k) -> None:
    g = side_grasp(sc.centre)
    cfg = given_only(top_k=top_k)
    one = _score(sc, geo, g, cfg, contact_observed=PLUS_X, model_quality="fair")
    assert one.components["observed_contacts"][0] == 1.0 and _failed(one) == set()
    assert isinstance(one.choose(), Grasp)
    both = _score(sc, geo, g, cfg, contact_observed=ALL_SEEN, model_quality="fair")
    assert both.components["observed_contacts"][0] == 2.0 and _failed(both) == set()
    none = _score(sc, geo, g, cfg, contact_observed=NONE_SEEN, model_quality="fair")
    assert none.components["observed_contacts"][0] == 0.0
    assert _failed(none) == {"inferred_contacts"} and not none.passed[0]
    r = none.choose()
    assert isinstance(r, Refusal) and r.reasons == {"inferred_contacts": 1}
    assert r.message == "all 1 candidates failed the safety gates (inferred_contacts: 1)"
    assert GATES[-1] == "inferred_contacts"


@pytest.mark.parametrize(("mode", "quality", "gated"), [
    ("low_quality", "good", False), ("low_quality", "fair", True), ("low_quality", "poor", True),
    ("low_quality", None, True), ("always", "good", True), ("always", None, True), ("never", "poor", False),
])
def test_inferred_contacts_gate_modes(sc, geo, mode, quality, gated) -> None:
    cfg = given_only(top_k=None, gates=GateConfig(inferred_contacts=mode))
    s = _score(sc, geo, side_grasp(sc.centre), cfg, contact_observed=NONE_SEEN, model_quality=quality)
    assert _failed(s) == ({"inferred_contacts"} if gated else set())
    assert s.components["observed_contacts"][0] == 0.0  # counted whether or not it gates


def test_inferred_contacts_need_a_judge(sc, geo) -> None:
    s = _score(sc, geo, side_grasp(sc.centre), given_only(top_k=None, gates=GateConfig(inferred_contacts="always")))
    assert np.isnan(s.components["observed_contacts"][0]) and _failed(s) == set()


def test_inferred_contacts_are_judged_per_grasp_and_per_pad(sc, geo) -> None:
    # contact 0 is the -closing pad: a grasp closing along -x has its contact 0 at +x
    g = stack([side_grasp(sc.centre), side_grasp(sc.centre, closing=(-1.0, 0.0, 0.0)),
               side_grasp(sc.centre + np.array([0.2, 0.0, 0.0]))])
    minus_pad = _observed_where(lambda p: p[0] < 0)
    cfg = given_only(top_k=None, gates=GateConfig(inferred_contacts="always", max_centroid_offset_m=1.0))
    s = _score(sc, geo, g, cfg, contact_observed=minus_pad)
    assert s.components["observed_contacts"][:2].tolist() == [1.0, 1.0]
    assert s.components["observed_contacts"][2] == 0.0  # no contact at all: nothing observed (and NaN never passed)
    assert not s.failures["inferred_contacts"][2]  # the missing contact is its own gate
    assert s.failures["no_contact"][2]
    seen_pad = []

    def record(points: np.ndarray) -> np.ndarray:
        seen_pad.append(points.copy())
        return points[:, 0] < 0

    _score(sc, geo, side_grasp(sc.centre), cfg, contact_observed=record)
    assert len(seen_pad) == 1 and seen_pad[0].shape == (2, 3)
    assert seen_pad[0][0, 0] < 0 < seen_pad[0][1, 0]  # (grasp, pad) order: pad 0 then pad 1


def test_inferred_contacts_keep_a_grasp_out_of_the_ranking(sc, geo) -> None:
    g = stack([side_grasp(sc.centre), side_grasp(sc.centre + 0.01 * sc.axis)])
    first_only = _observed_where(lambda p: p[1] > sc.centre[1] - 0.005)  # grasp 1 is 10 mm higher (-y): unseen
    for top_k in (None, 1):
        cfg = given_only(top_k=top_k, gates=GateConfig(inferred_contacts="always"))
        s = _score(sc, geo, g, cfg, contact_observed=first_only)
        assert s.order.tolist() == [0]
        assert s.failures["inferred_contacts"].tolist() == [False, True]


# ---------------------------------------------------------------- refusal counting and ranking
def _mixed(sc) -> GraspGroup:
    return stack([
        side_grasp(sc.centre, width_m=0.0901),                       # width
        _tilted(sc, 10.1),                                           # tilt
        side_grasp(sc.centre + 0.0301 * sc.axis),                    # centroid_offset
        side_grasp(sc.centre + np.array([0.0, 0.0, -0.025]), depth_m=0.01),  # q1_zero (cone)
        side_grasp(sc.centre + np.array([0.2, 0.0, 0.0])),           # no_contact + centroid + q1_zero
    ])


@BOTH_MODES
def test_each_refusal_reason_is_counted(sc, geo, top_k) -> None:
    cfg = given_only(top_k=top_k, gates=GateConfig(max_tilt_deg=10.0))
    s = _score(sc, geo, _mixed(sc), cfg)
    r = s.choose()
    assert isinstance(r, Refusal)
    # stage A gates are known for all; stage B only for those that passed stage A
    if top_k is None:
        assert r.reasons == {"no_contact": 1, "width": 1, "centroid_offset": 2, "tilt": 1, "q1_zero": 2}
    else:
        assert r.reasons == {"width": 1, "tilt": 1, "centroid_offset": 2, "q1_zero": 1}
    assert list(r.reasons) == [g for g in GATES if g in r.reasons]
    assert r.n_candidates == 5
    assert r.to_dict() == {"status": "refused", "reasons": r.reasons, "n_candidates": 5, "message": r.message}
    assert r.message.startswith("all 5 candidates failed the safety gates (")
    assert s.passed.tolist() == [False] * 5 and len(s.ranked()) == 0 and s.records() == []


@BOTH_MODES
def test_only_the_passing_grasp_is_ranked_among_failures(sc, geo, top_k) -> None:
    cfg = given_only(top_k=top_k, gates=GateConfig(max_tilt_deg=10.0))
    good = side_grasp(sc.centre + 0.001 * sc.axis)
    g = stack([_mixed(sc), good])
    s = _score(sc, geo, g, cfg)
    assert s.order.tolist() == [5]
    assert s.passed.tolist() == [False] * 5 + [True]
    best = s.choose()
    assert isinstance(best, Grasp)
    np.testing.assert_allclose(best.translation, good.translations[0])
    rec = s.records()
    assert len(rec) == 1 and rec[0]["index"] == 5 and rec[0]["failed_gates"] == [] and rec[0]["q1_reason"] == "ok"
    assert s.record(0)["failed_gates"] == ["width"]
    assert s.record(1)["failed_gates"] == ["tilt"]
    bad = s.record(4)
    assert bad["components"]["final"] is None or top_k is None


def test_ranking_is_by_final_score_then_index(sc, geo) -> None:
    gs = stack([side_grasp(sc.centre + h * sc.axis) for h in (0.003, 0.0, 0.001, 0.0)])
    s = _score(sc, geo, gs)
    f = s.components["final"]
    assert f[1] == f[3]  # identical grasps tie ...
    assert s.order.tolist() == [1, 3, 2, 0]  # ... and keep input order; farther from the CoM ranks lower
    ranked = s.ranked()
    np.testing.assert_allclose(ranked.scores, f[[1, 3, 2, 0]])
    assert len(s.ranked(2)) == 2 and len(s.records(2)) == 2
    rec = s.record(2)
    assert rec["object_id"] == gs[2].object_id and rec["width_m"] == pytest.approx(0.07)
    assert rec["depth_m"] == pytest.approx(0.02)
    np.testing.assert_allclose(np.asarray(rec["T_cam_grasp"])[:3, 3], gs.translations[2])
    np.testing.assert_allclose(np.asarray(rec["T_cam_grasp"])[:3, :3], gs.rotations[2])
    assert np.asarray(rec["T_cam_grasp"])[3].tolist() == [0.0, 0.0, 0.0, 1.0]
    assert rec["components"]["final"] == pytest.approx(f[2])
    # the fast path computes the top k exactly and stops
    fast = _score(sc, geo, gs, given_only(top_k=1, q1_batch=1))
    assert fast.order[0] == 1
    assert fast.choose().score == pytest.approx(f[1])  # type: ignore[union-attr]


def test_zero_candidates_is_a_refusal_with_its_own_reason(sc, geo) -> None:
    for top_k in (None, 10):
        r = _score(sc, geo, GraspGroup(), given_only(top_k=top_k)).choose()
        assert isinstance(r, Refusal)
        assert r.reasons == {"no_candidates": 1} and r.n_candidates == 0
        assert r.message == "no grasp candidates to score"


def test_refiner_object_passes_everything_through(sc, geo) -> None:
    cfg = given_only(top_k=None, gates=GateConfig(max_centroid_offset_m=0.004))
    g = side_grasp(sc.centre + 0.0041 * sc.axis)
    s = GraspRefiner(cfg)(g, sc.cloud, geo, scene_points=sc.scene_points, table=sc.table, com=sc.centre)
    assert _failed(s) == {"centroid_offset"}
    s2 = GraspRefiner(cfg)(g, sc.cloud, geo, scene_points=sc.scene_points, table=sc.table,
                           com=sc.centre + 0.0041 * sc.axis)
    assert _failed(s2) == set()
    assert GraspRefiner().cfg == RefineConfig()
    # the scene and the table reach the gates
    exhaustive = GraspRefiner(given_only(top_k=None, isolated_min_neighbours=0))
    g0 = side_grasp(sc.centre)
    hit = exhaustive(g0, sc.cloud, geo, scene_points=_finger_obstacle(sc, 2), table=sc.table)
    assert _failed(hit) == {"collision"}
    through = TablePlane(sc.table.normal, -float(sc.table.normal @ sc.centre))  # a table at the grasp centre
    assert _failed(exhaustive(g0, sc.cloud, geo, table=through)) == {"collision"}
    assert _failed(exhaustive(g0, sc.cloud, geo)) == set()


def test_bad_inputs_name_the_problem(sc, geo) -> None:
    g = side_grasp(sc.centre)
    with pytest.raises(FrameMismatchError, match=r"grasps are in frame 'base' but the object cloud is in 'cam'"):
        score_grasps(GraspGroup(g.array, frame="base"), sc.cloud, geo)
    geo_b = ObjectGeometry(centroid=geo.centroid, axis=geo.axis, radius=R_M, height=0.1, extents=geo.extents,
                           frame="base")
    with pytest.raises(FrameMismatchError, match="geometry are in frame 'base'"):
        score_grasps(g, sc.cloud, geo_b)
    with pytest.raises(FrameMismatchError, match="table are in frame 'base'"):
        score_grasps(g, sc.cloud, geo, table=TablePlane(sc.table.normal, sc.table.offset_m, "base"))
    with pytest.raises(InputError, match=r"com must be a finite 3-vector in frame 'cam'"):
        score_grasps(g, sc.cloud, geo, com=np.zeros(2))
    with pytest.raises(InputError, match=r"^scene_points contain NaN/inf; drop invalid pixels first$"):
        score_grasps(g, sc.cloud, geo, scene_points=np.full((3, 3), np.inf))
    with pytest.raises(InputError, match="no normals"):
        score_grasps(g, PointCloud(sc.cloud.points), geo)


# ---------------------------------------------------------------- scores and weights
def test_normalise_scores_by_hand() -> None:
    np.testing.assert_array_equal(normalise_scores(np.array([-0.5, 0.25, 1.0])), [0.0, 0.25, 1.0])
    np.testing.assert_allclose(normalise_scores(np.array([-1.0, 2.0, 4.0])), [0.0, 0.5, 1.0])
    assert normalise_scores(np.array([])).size == 0
    with pytest.raises(InputError, match="NaN/inf"):
        normalise_scores(np.array([0.1, np.nan]))
    out = normalise_scores(np.array([1, 3]))
    assert out.dtype == np.float64 and out.tolist() == [1 / 3, 1.0]


def test_weights_order_and_json(tmp_path) -> None:
    w = ScoreWeights(raw=1.0, radial=2.0, angle=3.0, centroid=4.0, anti=5.0, q=6.0)
    assert w.as_array().tolist() == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    assert COMPONENTS == ("raw", "radial", "angle", "centroid", "anti", "q")
    p = tmp_path / "w.json"
    p.write_text(json.dumps({"weights": {"raw": 0.5, "q": 0.25}}))
    got = ScoreWeights.from_json(p)
    assert got.raw == 0.5 and got.q == 0.25 and got.angle == ScoreWeights().angle
    p.write_text(json.dumps({"anti": 0.75}))
    assert ScoreWeights.from_json(p).anti == 0.75
    with pytest.raises(InputError, match="weights file not found"):
        ScoreWeights.from_json(tmp_path / "none.json")
    p.write_text("{")
    with pytest.raises(InputError, match="not valid JSON"):
        ScoreWeights.from_json(p)
    p.write_text("[1, 2]")
    with pytest.raises(InputError, match="expected a mapping of weights"):
        ScoreWeights.from_json(p)


def test_weights_change_the_final_score_as_weighted(sc, geo) -> None:
    g = side_grasp(sc.centre + 0.003 * sc.axis, score=0.4)
    only_raw = ScoreWeights(raw=1.0, radial=0.0, angle=0.0, centroid=0.0, anti=0.0, q=0.0)
    s = _score(sc, geo, g, given_only(top_k=None, weights=only_raw))
    assert s.components["final"][0] == pytest.approx(0.4)
    only_q = ScoreWeights(raw=0.0, radial=0.0, angle=0.0, centroid=0.0, anti=0.0, q=2.0)
    s2 = _score(sc, geo, g, given_only(top_k=5, weights=only_q))
    assert s2.components["final"][0] == pytest.approx(2.0 * s2.components["q"][0])
    assert s2.weights == only_q
    # the upper bound holds S_anti = 1 and S_Q <= 1
    assert s2.components["upper_bound"][0] >= s2.components["final"][0]


# ---------------------------------------------------------------- branch and bound == exhaustive
@pytest.fixture(scope="module")
def many(sc):
    """40 grasps around the centre: offsets along and across the axis, tilts, widths; several fail gates."""
    rng = np.random.default_rng(7)
    out = []
    for _ in range(40):
        a = np.radians(rng.uniform(-12.0, 12.0))
        centre = sc.centre + rng.uniform(-0.02, 0.02) * sc.axis + np.array([rng.uniform(-0.004, 0.004), 0.0, 0.0])
        out.append(side_grasp(centre, approach=(0.0, np.sin(a), np.cos(a)), width_m=rng.uniform(0.075, 0.092),
                              score=rng.uniform(0.0, 1.0)))
    return stack(out)


@pytest.mark.parametrize(("top_k", "batch", "w_q"), [(1, 1, 0.15), (3, 2, 0.6), (5, 8, 0.05), (40, 8, 0.15)])
def test_branch_and_bound_top_k_equals_exhaustive(sc, geo, many, top_k, batch, w_q) -> None:
    weights = ScoreWeights(raw=0.2, radial=0.1, angle=0.1, centroid=0.1, anti=0.2, q=w_q)
    gates = GateConfig(max_tilt_deg=10.0, max_centroid_offset_m=0.015)
    fast = _score(sc, geo, many, given_only(top_k=top_k, q1_batch=batch, weights=weights, gates=gates))
    full = _score(sc, geo, many, given_only(top_k=None, weights=weights, gates=gates))
    k = min(top_k, len(full.order))
    assert 3 <= len(full.order) < len(many)  # some fail the gates, enough pass
    np.testing.assert_array_equal(fast.order[:k], full.order[:k])
    np.testing.assert_array_equal(fast.components["final"][fast.order[:k]], full.components["final"][full.order[:k]])
    for gate in ("width", "tilt", "centroid_offset"):  # stage A gates are computed for all in both modes
        np.testing.assert_array_equal(fast.failures[gate], full.failures[gate])
    known = np.isfinite(full.components["final"])
    assert np.all(full.components["final"][known] <= full.components["upper_bound"][known] + 1e-12)
    assert np.all(fast.components["upper_bound"] >= fast.components["final"] - 1e-12, where=np.isfinite(
        fast.components["final"]))
    if top_k < len(full.order):
        assert (fast.q1_reason == "not_computed").sum() > (full.q1_reason == "not_computed").sum()
    best = fast.choose()
    assert isinstance(best, Grasp) and best.score == pytest.approx(full.components["final"][full.order[0]])


# ---------------------------------------------------------------- exact thresholds, shapes, the revolution model
def test_gates_keep_a_value_exactly_at_the_limit(sc, geo) -> None:
    # width exactly stroke + 1e-9 (the rounding allowance) passes; a hair more fails
    at = _score(sc, geo, side_grasp(sc.centre, width_m=0.090 + 1e-9))
    assert _failed(at) == set()
    assert "width" in _failed(_score(sc, geo, side_grasp(sc.centre, width_m=0.090 + 2e-9)))
    # tilt exactly at the limit: a side approach is exactly 90 deg from straight down
    top = _score(sc, geo, side_grasp(sc.centre), given_only(top_k=None, ideal="top",
                                                              gates=GateConfig(max_tilt_deg=90.0)))
    assert top.components["tilt_deg"][0] == 90.0 and "tilt" not in _failed(top)
    # centroid offset exactly at the limit: 2^-8 m across the axis (exact in binary)
    off = 2.0**-8
    g = side_grasp(sc.centre + np.array([off, 0.0, 0.0]), width_m=0.08)
    s = _score(sc, geo, g, given_only(top_k=None, gates=GateConfig(max_centroid_offset_m=off)))
    assert s.components["lateral_offset_m"][0] == off and "centroid_offset" not in _failed(s)


def test_zero_candidates_give_empty_columns(sc, geo) -> None:
    s = _score(sc, geo, GraspGroup(), given_only(top_k=None))
    assert all(v.shape == (0,) for v in s.components.values()), {k: v.shape for k, v in s.components.items()}
    assert all(v.shape == (0,) for v in s.failures.values())


def test_com_may_be_given_as_a_row(sc, geo) -> None:
    g = side_grasp(sc.centre)
    row = _score(sc, geo, g, com=(sc.centre + 0.001 * sc.axis)[None])
    assert row.components["axial_offset_m"][0] == pytest.approx(-0.001, abs=1e-12)


def test_contacts_and_counts_are_recorded(sc, geo) -> None:
    g = stack([side_grasp(sc.centre), side_grasp(sc.centre, width_m=0.0901)])
    s = _score(sc, geo, g, given_only(top_k=10))
    # the first is scored: its pads' contacts at x = -R, +R, and object points between the pads are counted
    np.testing.assert_allclose(np.sort(s.contacts[0, :, 0]), [-R_M, R_M], atol=1e-3)
    np.testing.assert_allclose(s.contact_normals[0, :, 0], [-1.0, 1.0], atol=1e-3)
    assert s.components["n_between"][0] > 100
    # the second failed a stage-A gate and was never looked at: NaN contacts and components
    assert np.isnan(s.contacts[1]).all() and np.isnan(s.contact_normals[1]).all()
    assert np.isnan(s.components["n_between"][1]) and s.q1_reason[1] == "not_computed"


@pytest.mark.parametrize(("method", "model", "passes"), [("normals", "auto", True), ("normals", "off", False),
                                                         ("pca", "auto", False), ("pca", "off", False)])
def test_the_revolution_model_completes_the_back_for_revolution_fits_only(sc, method, model, passes) -> None:
    geo = ObjectGeometry(centroid=sc.centre.copy(), axis=sc.axis.copy(), radius=R_M, height=0.10,
                         extents=np.array([0.10, 0.06, 0.06]), axis_method=method)
    # closing front to back: the far pad needs the unseen back of the cylinder
    g = side_grasp(sc.centre, approach=(1.0, 0.0, 0.0), closing=(0.0, 0.0, 1.0))
    s = score_grasps(g, sc.cloud, geo, given_only(top_k=None, revolution_model=model), table=sc.table)
    if passes:
        assert _failed(s) == set() and s.contacts[0, 1, 2] == pytest.approx(sc.centre[2] + R_M, abs=1e-3)
    else:
        assert _failed(s) == {"q1_zero"} and s.q1_reason[0] == "outside_friction_cone"


def test_branch_and_bound_does_not_stop_before_a_better_late_candidate(sc, geo) -> None:
    """16 off-centre grasps rank first on the pose terms (raw score 1), a centred one last (raw 0) but wins on Q1:
    the search must look past the first batch while the bound says it could still win."""
    weights = ScoreWeights(raw=0.05, radial=0.0, angle=0.0, centroid=0.0, anti=1.0, q=1.0)
    off = [side_grasp(sc.centre + (0.02 + 0.0005 * i) * sc.axis, score=1.0) for i in range(16)]
    g = stack([*off, side_grasp(sc.centre, score=0.0)])
    cfg = given_only(top_k=1, q1_batch=1, weights=weights)
    fast = _score(sc, geo, g, cfg)
    full = _score(sc, geo, g, given_only(top_k=None, weights=weights))
    assert full.order[0] == 16
    assert fast.order[0] == 16
    assert fast.components["final"][16] == pytest.approx(full.components["final"][16])


def test_collision_margin_and_table_clearance(sc, geo) -> None:
    g = side_grasp(sc.centre)

    def with_points(gap_m: float) -> np.ndarray:  # two points gap_m outside the +x finger's outer face (x = 45 mm)
        pts = sc.centre + np.array([[0.045 + gap_m, 0.0, -0.01], [0.045 + gap_m, 0.0, -0.02]])
        return np.concatenate([sc.scene_points, pts])

    # the finger boxes grow by half a collision voxel's diagonal: 0.5 sqrt(3) 3 mm = 2.6 mm
    counted = given_only(top_k=None, isolated_min_neighbours=0)  # the two points are the obstacle, not stray returns
    assert _failed(_score(sc, geo, g, counted, scene=with_points(0.0015))) == {"collision"}
    assert _failed(_score(sc, geo, g, counted, scene=with_points(0.0028))) == set()
    # the palm's lowest corner 3 mm above the table: a collision only with a 5 mm table clearance
    low = side_grasp(sc.centre + 0.017 * -sc.axis)
    assert _failed(_score(sc, geo, low)) == set()
    assert _failed(_score(sc, geo, low, given_only(top_k=None, table_clearance_m=0.005))) == {"collision"}


def test_the_modelled_back_is_an_obstacle_for_a_given_scene(sc, geo) -> None:
    # approaching from behind: the fingers pass through the unseen back half, never near a visible point
    g = side_grasp(sc.centre + np.array([0.0, 0.0, 0.03]), approach=(0.0, 0.0, -1.0), width_m=0.05)
    cfg = given_only(top_k=None, gates=GateConfig(max_centroid_offset_m=0.05))
    assert "collision" in _failed(_score(sc, geo, g, cfg, scene=sc.cloud.points))
    assert "collision" in _failed(score_grasps(g, sc.cloud, geo, cfg, table=sc.table))


def test_normalise_scores_edges() -> None:
    np.testing.assert_allclose(normalise_scores(np.array([0.75, 1.5])), [0.5, 1.0])  # divided once the max passes 1
    out = normalise_scores(np.array([0, 1]))
    assert out.dtype == np.float64 and out.tolist() == [0.0, 1.0]
    with pytest.raises(InputError, match=r"^grasp scores contain NaN/inf$"):
        normalise_scores(np.array([np.inf]))


def test_ideal_mode_at_exact_alignment(sc) -> None:
    # axis exactly along the table normal: tilt 0, which is within a 0-degree tolerance (<=)
    geo0 = ObjectGeometry(centroid=sc.centre.copy(), axis=np.array([0.0, -1.0, 0.0]), radius=R_M, height=0.10,
                          extents=np.array([0.10, 0.06, 0.06]), axis_method="pca")
    s = _score(sc, geo0, side_grasp(sc.centre), given_only(top_k=None, upright_tol_deg=0.0))
    assert s.ideal_mode == "side"
    # |axis . up| rounding to 1 + 2e-16 is clipped, not NaN: (1, 1, 1)/sqrt(3) as both
    u = np.ones(3) / np.sqrt(3.0)
    geo1 = ObjectGeometry(centroid=sc.centre.copy(), axis=u, radius=R_M, height=0.10,
                          extents=np.array([0.10, 0.06, 0.06]), axis_method="pca")
    table = TablePlane(u, -float(u @ sc.centre) + 0.2)
    s1 = score_grasps(side_grasp(sc.centre), sc.cloud, geo1, given_only(top_k=None, upright_tol_deg=0.0),
                      table=table)
    assert s1.ideal_mode == "side"


def test_branch_and_bound_threshold_is_the_kth_best(sc, geo) -> None:
    """top 2 of three: the second-ranked on the bound (20 mm off the CoM, lower Q1) is beaten by the third."""
    weights = ScoreWeights(raw=0.3, radial=0.0, angle=0.0, centroid=0.0, anti=0.0, q=1.0)
    g = stack([side_grasp(sc.centre, score=1.0), side_grasp(sc.centre + 0.02 * sc.axis, score=0.9),
               side_grasp(sc.centre + 0.001 * sc.axis, score=0.5)])
    full = _score(sc, geo, g, given_only(top_k=None, weights=weights))
    fast = _score(sc, geo, g, given_only(top_k=2, q1_batch=1, weights=weights))
    assert full.order[:2].tolist() == [0, 2]
    assert fast.order[:2].tolist() == [0, 2]


def test_scene_coordinate_limit(sc, geo) -> None:
    from transgrasp.grasp.sampler import MAX_COORDINATE_M

    g = side_grasp(sc.centre)
    empty = _score(sc, geo, g, scene=np.zeros((0, 3)))  # only the modelled back is left as an obstacle
    assert not empty.failures["collision"][0]
    at = np.concatenate([sc.scene_points, [[MAX_COORDINATE_M, 0.0, 0.0]]])  # exactly at the limit is fine
    assert _failed(_score(sc, geo, g, scene=at)) == set()
    beyond = np.concatenate([sc.scene_points, [[0.0, -MAX_COORDINATE_M * 1.5, 0.0]]])
    with pytest.raises(InputError, match=r"^scene_points reach beyond .* m; they are metres \(millimetres\? divide by "
                                         r"1000\)$"):
        _score(sc, geo, g, scene=beyond)


def test_gated_candidates_never_reach_the_exact_q1(sc, geo) -> None:
    # exhaustive mode computes the hull only for candidates that passed every other gate
    cfg = given_only(top_k=None, isolated_min_neighbours=0,
                     gates=GateConfig(max_tilt_deg=10.0, inferred_contacts="always"))
    tilted = _score(sc, geo, _tilted(sc, 10.1), cfg)
    colliding = _score(sc, geo, side_grasp(sc.centre), cfg, scene=_finger_obstacle(sc, 2))
    inferred = _score(sc, geo, side_grasp(sc.centre), cfg, contact_observed=NONE_SEEN)
    for s in (tilted, colliding, inferred):
        assert s.q1_reason[0] == "not_computed" and np.isnan(s.components["q1"][0]), _failed(s)
    ok = _score(sc, geo, side_grasp(sc.centre), cfg)
    assert ok.q1_reason[0] == "ok" and ok.components["q1"][0] > 0


def test_a_non_antipodal_grasp_has_a_finite_final_score(sc, geo) -> None:
    g = side_grasp(sc.centre + np.array([0.0, 0.0, -0.025]), depth_m=0.01, score=0.6)  # outside the cones
    s = _score(sc, geo, g)
    c = s.components
    assert c["anti"][0] == 0.0 and c["q"][0] == 0.0
    w = ScoreWeights()
    expected = w.raw * c["raw"][0] + w.radial * c["radial"][0] + w.angle * c["angle"][0] + w.centroid * c["centroid"][0]
    assert c["final"][0] == pytest.approx(expected, rel=1e-12)


def test_refused_q1_zero_candidates_do_not_set_the_search_threshold(sc, geo) -> None:
    """top 2: A (raw 1, passes), B (raw 1, Q1 = 0 from the hull: refused), C (raw 0, passes). B's score must not
    count toward the threshold, or the search stops before C."""
    weights = ScoreWeights(raw=0.6, radial=0.0, angle=0.0, centroid=0.0, anti=0.0, q=0.5)
    g = stack([side_grasp(sc.centre, score=1.0), side_grasp(sc.centre + np.array([0.0, 0.0, -0.02]), depth_m=0.01,
                                                            score=1.0),
               side_grasp(sc.centre + 0.001 * sc.axis, score=0.0)])
    base = given_only(weights=weights, cone_edges=3, q1_batch=1)
    full = _score(sc, geo, g, dataclasses.replace(base, top_k=None))
    fast = _score(sc, geo, g, dataclasses.replace(base, top_k=2))
    assert full.q1_reason[1] == "origin_outside_hull"
    assert full.order.tolist() == [0, 2]
    assert fast.order.tolist() == [0, 2]


def test_branch_and_bound_walks_more_than_two_stage_b_batches(sc, geo) -> None:
    # 40 passing candidates and top_k = 40: the search must step through batches 0-15, 16-31 and 32-39
    g = stack([side_grasp(sc.centre + (0.0004 * i - 0.008) * sc.axis, score=0.5) for i in range(40)])
    fast = _score(sc, geo, g, given_only(top_k=40, q1_batch=1))
    full = _score(sc, geo, g, given_only(top_k=None))
    assert len(full.order) == 40
    np.testing.assert_array_equal(fast.order, full.order)
