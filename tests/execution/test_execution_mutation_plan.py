"""``execution.plan``: segment times and poses by hand, workspace limits at their boundaries, every rejection.

Rest-to-rest times (limits reached): ruckig ``L/v + v/a + a/j``, trapezoid ``L/v + v/a``; the defaults are
v = 0.5 m/s, a = 1 m/s², j = 10 m/s³ and ω = 1 rad/s, α = 2 rad/s², angular jerk 10 rad/s³.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform, axis_angle_to_matrix
from transgrasp.execution import (
    ExecutionConfig,
    LiquidSpec,
    MotionLimits,
    PlanConfig,
    UnreachablePlanError,
    WorkspaceConfig,
    plan_pick_and_place,
)
from transgrasp.execution.config import SloshConfig
from transgrasp.execution.plan import HELD_SEGMENTS, SEGMENT_NAMES, rotations_slerp, rotations_to_quats

T_GRASP = RigidTransform(np.eye(3), [0.5, 0.0, 0.05], "grasp", "base")  # approach +x, closing +y
R_TOOL = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # tool z = approach = +x
RZ90 = axis_angle_to_matrix([0, 0, 1], np.pi / 2)


# ------------------------------------------------------------------ rotations
def test_slerp_by_hand() -> None:
    half = rotations_slerp(np.eye(3), RZ90, np.array([0.0, 0.5, 1.0]))
    np.testing.assert_allclose(half[0], np.eye(3), atol=1e-15)
    np.testing.assert_allclose(half[1], axis_angle_to_matrix([0, 0, 1], np.pi / 4), atol=1e-15)
    np.testing.assert_allclose(half[2], RZ90, atol=1e-15)
    # from a rotated start: R0 exp(f log(R0^T R1)), the axis is in R0's frame
    R0 = axis_angle_to_matrix([1, 0, 0], np.pi / 2)
    out = rotations_slerp(R0, R0 @ RZ90, np.array([0.5]))
    np.testing.assert_allclose(out[0], R0 @ axis_angle_to_matrix([0, 0, 1], np.pi / 4), atol=1e-15)
    same = rotations_slerp(R0, R0, np.array([0.2, 0.7]))
    assert same.shape == (2, 3, 3) and same.flags.writeable
    np.testing.assert_allclose(same, np.broadcast_to(R0, (2, 3, 3)), atol=1e-15)
    for axis in ([0, 1, 0], [1, 0, 0], [1, -2, 0.5]):  # every entry of the cross-product matrix matters
        R1 = axis_angle_to_matrix(axis, 1.2)
        np.testing.assert_allclose(rotations_slerp(np.eye(3), R1, np.array([0.25]))[0],
                                   axis_angle_to_matrix(axis, 0.3), atol=1e-14)
    tiny = rotations_slerp(np.eye(3), axis_angle_to_matrix([1, 0, 0], 1e-10), np.array([1.0]))
    np.testing.assert_allclose(tiny[0], np.eye(3), atol=1e-15)  # below 1e-9 rad: treated as equal


@pytest.mark.parametrize(
    ("R", "q"),
    [(np.eye(3), [1.0, 0, 0, 0]), (np.diag([1.0, -1, -1]), [0, 1.0, 0, 0]), (np.diag([-1.0, 1, -1]), [0, 0, 1.0, 0]),
     (np.diag([-1.0, -1, 1]), [0, 0, 0, 1.0]), (RZ90, [np.sqrt(0.5), 0, 0, np.sqrt(0.5)])],
)
def test_rotations_to_quats_each_case(R, q) -> None:
    np.testing.assert_allclose(rotations_to_quats(R[None]), [q], atol=1e-15)


def test_rotations_to_quats_off_diagonal_signs_and_w_flip() -> None:
    for axis in ([1, 2, 3], [-2, 1, 0.5], [0.3, -1, 2], [1, 1, -3]):
        k = np.asarray(axis, float) / np.linalg.norm(axis)
        for ang in (0.4, 2.5, 3.1):
            q = np.concatenate([[np.cos(ang / 2)], np.sin(ang / 2) * k])
            np.testing.assert_allclose(rotations_to_quats(axis_angle_to_matrix(k, ang)), [q], atol=1e-12)
            # the same rotation from the other side of the sphere still has w >= 0
            np.testing.assert_allclose(rotations_to_quats(axis_angle_to_matrix(-k, 2 * np.pi - ang)), [q],
                                       atol=1e-12)
    stack = np.stack([np.eye(3), np.diag([1.0, -1, -1]), RZ90])
    assert rotations_to_quats(stack).shape == (3, 4)


# ------------------------------------------------------------------ segments and times
def test_segment_times_by_hand() -> None:
    plan = plan_pick_and_place(T_GRASP)
    d = {s.name: s.duration_s for s in plan.segments}
    assert d["pre_grasp"] == pytest.approx(0.2)  # settle dwell
    assert d["close"] == pytest.approx(0.5) and d["release"] == pytest.approx(0.5) and d["hold"] == pytest.approx(3.0)
    assert d["transport"] == pytest.approx(0.2 / 0.5 + 0.5 / 1.0 + 1.0 / 10.0, abs=1e-9)
    kinds = {s.name: s.kind for s in plan.segments}
    assert [k for k, v in kinds.items() if v == "dwell"] == ["pre_grasp", "close", "hold", "release"]
    assert plan.segment_names == SEGMENT_NAMES
    assert HELD_SEGMENTS == ("lift", "hold", "transport", "lower")
    t = plan_pick_and_place(T_GRASP, profile="trapezoid")
    # trapezoid: v = 0.5 needs v^2/a = 0.25 m > 0.2 m, so a triangle: 2 sqrt(L/a)
    assert t.segment("transport").duration_s == pytest.approx(2 * np.sqrt(0.2 / 1.0), abs=1e-9)
    assert t.segment("lift").duration_s == pytest.approx(0.3 / 0.5 + 0.5 / 1.0, abs=1e-9)
    assert t.profile == "trapezoid" and plan.profile == "ruckig"
    cfg = ExecutionConfig(plan=PlanConfig(settle_s=0.7, close_s=0.25, release_s=0.4, hold_s=1.5))
    p2 = plan_pick_and_place(T_GRASP, cfg)
    assert [p2.segment(n).duration_s for n in ("pre_grasp", "close", "hold", "release")] == pytest.approx(
        [0.7, 0.25, 1.5, 0.4])


def test_approach_speed_is_the_smaller_limit() -> None:
    slow = ExecutionConfig(limits=MotionLimits(max_velocity_mps=0.05))
    p = plan_pick_and_place(T_GRASP, slow)  # 0.05 < approach 0.1: the general limit wins
    assert p.segment("approach").limits.max_velocity_mps == 0.05
    # v = 0.05 is reached before a = 1 (a^2 / j = 0.1 > v): L/v + 2 sqrt(v/j)
    assert p.segment("approach").duration_s == pytest.approx(0.1 / 0.05 + 2 * np.sqrt(0.05 / 10.0), abs=1e-9)
    assert plan_pick_and_place(T_GRASP).segment("approach").limits.max_velocity_mps == 0.1
    assert plan_pick_and_place(T_GRASP).segment("lift").limits.max_velocity_mps == 0.5


def test_pure_rotation_is_timed_by_the_angular_limits() -> None:
    T_pre = RigidTransform(R_TOOL, [0.4, 0.0, 0.05], "tool", "base")
    start = RigidTransform(R_TOOL @ RZ90, [0.4, 0.0, 0.05], "tool", "base")  # same place, 90 deg about tool z
    p = plan_pick_and_place(T_GRASP, start=start)
    pre = p.segment("pre_grasp")
    assert pre.kind == "move" and pre.length_m == 0.0
    assert pre.duration_s == pytest.approx(np.pi / 2 / 1.0 + 1.0 / 2.0 + 2.0 / 10.0, abs=1e-9)
    np.testing.assert_allclose(pre.T_base_tool_end.matrix, T_pre.matrix, atol=1e-15)
    # already there: a zero-length, zero-angle move is a dwell of 0 s
    p0 = plan_pick_and_place(T_GRASP, start=T_pre)
    assert p0.segment("pre_grasp").kind == "dwell" and p0.segment("pre_grasp").duration_s == 0.0
    # a move with both: the slower of the two bounds (0.3 m at 0.5 m/s vs 90 deg at 1 rad/s)
    both = RigidTransform(R_TOOL @ RZ90, [0.4, 0.0, 0.35], "tool", "base")
    pb = plan_pick_and_place(T_GRASP, start=both)
    assert pb.segment("pre_grasp").duration_s == pytest.approx(np.pi / 2 + 0.5 + 0.2, abs=1e-9)
    fast = ExecutionConfig(limits=MotionLimits(max_angular_velocity_radps=10.0, max_angular_acceleration_radps2=50.0,
                                               max_angular_jerk_radps3=500.0))
    pf = plan_pick_and_place(T_GRASP, fast, start=both)
    assert pf.segment("pre_grasp").duration_s == pytest.approx(0.3 / 0.5 + 0.5 + 0.1, abs=1e-9)
    pt = plan_pick_and_place(T_GRASP, fast, start=both, profile="trapezoid")
    assert pt.segment("pre_grasp").duration_s == pytest.approx(0.3 / 0.5 + 0.5, abs=1e-9)


def test_waypoints_by_hand_for_other_directions() -> None:
    cfg = ExecutionConfig(plan=PlanConfig(transport_direction_base=(3.0, -4.0), transport_m=0.1, lift_m=0.2,
                                          place_clearance_m=0.01, retreat_m=0.05, pregrasp_distance_m=0.08))
    w = {k: v.translation for k, v in plan_pick_and_place(T_GRASP, cfg).waypoints.items()}
    np.testing.assert_allclose(w["pre_grasp"], [0.42, 0.0, 0.05], atol=1e-15)
    np.testing.assert_allclose(w["lift"], [0.5, 0.0, 0.25], atol=1e-15)
    np.testing.assert_allclose(w["transport"], [0.56, -0.08, 0.25], atol=1e-15)
    np.testing.assert_allclose(w["lower"], [0.56, -0.08, 0.06], atol=1e-15)
    np.testing.assert_allclose(w["retreat"], [0.51, -0.08, 0.06], atol=1e-15)
    plan = plan_pick_and_place(T_GRASP, place_position_base=np.array([0.3, 0.4, 0.1]))
    np.testing.assert_allclose(plan.waypoints["transport"].translation, [0.3, 0.4, 0.35])
    np.testing.assert_allclose(plan.waypoints["lower"].translation, [0.3, 0.4, 0.103])
    np.testing.assert_allclose(plan.waypoints["retreat"].translation, [0.2, 0.4, 0.103])
    for name in ("transport", "lower", "retreat"):
        T = plan.waypoints[name]
        assert (T.from_frame, T.to_frame) == ("tool", "base")
        np.testing.assert_allclose(T.rotation, R_TOOL, atol=1e-15)
    assert plan_pick_and_place(T_GRASP, place_position_base=np.array([0.3, 0.4, 0.347])).duration_s > 0
    with pytest.raises(UnreachablePlanError, match=r"place height 0\.348 m is above the lift height 0\.350 m"):
        plan_pick_and_place(T_GRASP, place_position_base=np.array([0.3, 0.4, 0.348]))


def test_gripper_commands() -> None:
    cfg = ExecutionConfig(plan=PlanConfig(open_width_m=0.08, grip_force_n=15.0))
    p = plan_pick_and_place(T_GRASP, cfg)
    c = p.gripper_commands
    assert [(x.action, x.segment, x.force_n, x.width_m) for x in c] == [
        ("open", "pre_grasp", None, 0.08), ("close", "close", 15.0, None), ("open", "release", None, 0.08)]
    assert c[0].time_s == 0.0
    assert c[1].time_s == pytest.approx(p.segment("close").t_start_s)
    assert c[2].time_s == pytest.approx(p.segment("release").t_start_s)


# ------------------------------------------------------------------ sampling
def test_sample_and_dense_edges() -> None:
    p = plan_pick_and_place(T_GRASP)
    T0, _, _ = p.sample(-1.0)
    np.testing.assert_allclose(T0.translation, [0.4, 0.0, 0.05])
    assert (T0.from_frame, T0.to_frame) == ("tool", "base")
    Te, ve, ae = p.sample(p.duration_s + 5.0)
    np.testing.assert_allclose(Te.translation, [0.4, 0.2, 0.053], atol=1e-12)
    assert ve.tolist() == [0.0, 0.0, 0.0] and ae.tolist() == [0.0, 0.0, 0.0]
    lift = p.segment("lift")
    _, vm, _ = p.sample(lift.t_start_s + lift.duration_s / 2)
    np.testing.assert_allclose(vm, [0.0, 0.0, 0.5], atol=1e-9)  # cruising up at v_max
    _, vh, ah = p.sample(p.segment("hold").t_start_s + 1.0)
    assert vh.tolist() == [0.0, 0.0, 0.0] and ah.tolist() == [0.0, 0.0, 0.0]
    for bad in (np.nan, np.inf):
        with pytest.raises(InputError, match=r"^plan time must be finite, got"):
            p.sample(bad)
    d = p.dense(0.25)
    n = int(np.floor(p.duration_s / 0.25 + 1e-9)) + 1
    assert d.times_s.size in (n, n + 1) and d.times_s[-1] == pytest.approx(p.duration_s)
    np.testing.assert_allclose(d.times_s[:n], 0.25 * np.arange(n))
    assert d.segment_names == SEGMENT_NAMES and d.orientations is d.rotations
    np.testing.assert_allclose(d.quaternions_wxyz[0], [np.sqrt(0.5), 0, np.sqrt(0.5), 0], atol=1e-12)
    assert d.in_segments(["nope"]).sum() == 0
    assert d.in_segments(["hold", "nope"]).sum() == (d.segment_index == SEGMENT_NAMES.index("hold")).sum() > 0
    for bad in (0.0, -0.1, np.nan):
        with pytest.raises(InputError, match=r"^dt_s must be > 0 s, got"):
            p.dense(bad)
    exact = dataclasses.replace(p)
    dd = exact.dense(p.duration_s / 4)
    assert dd.times_s.size == 5  # the end falls on the grid: no extra sample


def test_plan_accessors_and_dict() -> None:
    p = plan_pick_and_place(T_GRASP)
    with pytest.raises(InputError, match=r"^plan has no segment 'fly'; segments are \['pre_grasp', 'approach'"):
        p.segment("fly")
    assert p.transport_acceleration_mps2 == 1.0
    d = p.to_dict()
    assert d["profile"] == "ruckig" and d["duration_s"] == p.duration_s
    assert d["T_base_grasp"] == T_GRASP.to_dict()
    assert [s["name"] for s in d["segments"]] == list(SEGMENT_NAMES)
    lift = d["segments"][3]
    assert lift == {"name": "lift", "kind": "move", "t_start_s": p.segment("lift").t_start_s,
                    "duration_s": p.segment("lift").duration_s, "length_m": pytest.approx(0.3),
                    "max_velocity_mps": 0.5, "max_acceleration_mps2": 1.0, "max_jerk_mps3": 10.0,
                    "T_base_tool_end": p.segment("lift").T_base_tool_end.matrix.tolist()}
    assert d["gripper_commands"][1] == {"time_s": p.gripper_commands[1].time_s, "action": "close", "segment": "close",
                                        "force_n": 20.0, "width_m": None}
    assert d["requested_transport_acceleration_mps2"] == 1.0 and d["transport_acceleration_mps2"] == 1.0
    assert d["slosh"] is None and d["notes"] == []


# ------------------------------------------------------------------ workspace
def test_table_clearance_boundary() -> None:
    ws = WorkspaceConfig(table_height_m=0.0, min_clearance_m=0.01)
    # side grasp: the fingertips are at the TCP height; the pick (z = 0.05) and place (0.053) are above 0.01
    plan_pick_and_place(T_GRASP, ExecutionConfig(workspace=ws))
    low = RigidTransform(np.eye(3), [0.5, 0.0, 0.01], "grasp", "base")
    plan_pick_and_place(low, ExecutionConfig(workspace=ws))  # exactly at table + clearance
    lower = RigidTransform(np.eye(3), [0.5, 0.0, 0.0089], "grasp", "base")
    with pytest.raises(UnreachablePlanError, match=r"segment 'pre_grasp' at t=0\.00 s puts the fingertips 1\.1 mm "
                                                   r"below the table \(z=0\.009 m, table 0\.000 m \+ clearance "
                                                   r"0\.010 m\)"):
        plan_pick_and_place(lower, ExecutionConfig(workspace=ws))
    R_down = np.stack([[0, 0, -1.0], [0, 1.0, 0], [1.0, 0, 0]], axis=1)  # approach -z
    top = RigidTransform(R_down, [0.5, 0.0, 0.03], "grasp", "base")
    plan_pick_and_place(top, grasp_depth_m=0.03)  # fingertips exactly on the table
    with pytest.raises(UnreachablePlanError, match=r"segment 'close' .* puts the fingertips 0\.1 mm below"):
        plan_pick_and_place(top, grasp_depth_m=0.0301)


def test_reach_boundaries() -> None:
    # the farthest point of the default plan is the transport's end at (0.5, 0.2, 0.35): |.| = 0.6423
    far = float(np.linalg.norm([0.5, 0.2, 0.35]))
    plan_pick_and_place(T_GRASP, ExecutionConfig(workspace=WorkspaceConfig(max_reach_m=far + 1e-10)))
    with pytest.raises(UnreachablePlanError, match=r"needs the TCP 0\.642 m from the shoulder, beyond "
                                                   r"workspace\.max_reach_m=0\.642 m"):
        plan_pick_and_place(T_GRASP, ExecutionConfig(workspace=WorkspaceConfig(max_reach_m=far - 1e-4)))
    # the closest horizontal distance is the pre-grasp / retreat at x = 0.4 on the y = 0 line
    plan_pick_and_place(T_GRASP, ExecutionConfig(workspace=WorkspaceConfig(min_reach_m=0.4 - 1e-10)))
    with pytest.raises(UnreachablePlanError, match=r"passes 0\.400 m from the arm's base axis, inside "
                                                   r"workspace\.min_reach_m=0\.401 m"):
        plan_pick_and_place(T_GRASP, ExecutionConfig(workspace=WorkspaceConfig(min_reach_m=0.401)))
    shifted = WorkspaceConfig(base_position_m=(0.3, 0.0, 0.0), min_reach_m=0.05)
    with pytest.raises(UnreachablePlanError, match="min_reach_m"):
        plan_pick_and_place(T_GRASP, ExecutionConfig(workspace=dataclasses.replace(shifted, min_reach_m=0.11)))
    plan_pick_and_place(T_GRASP, ExecutionConfig(workspace=shifted))


# ------------------------------------------------------------------ arguments
def test_argument_checks() -> None:
    with pytest.raises(InputError, match=r"^T_base_grasp must be a RigidTransform, got ndarray$"):
        plan_pick_and_place(np.eye(4))  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"T_base_grasp must map 'grasp' to 'base', got T_base_tool"):
        plan_pick_and_place(RigidTransform(np.eye(3), [0.5, 0, 0.05], "tool", "base"))
    with pytest.raises(InputError, match=r"^start must be a T_base_tool pose, got T_base_grasp$"):
        plan_pick_and_place(T_GRASP, start=T_GRASP)
    with pytest.raises(InputError, match=r"start must be a T_base_tool pose, got T_world_tool"):
        plan_pick_and_place(T_GRASP, start=RigidTransform(R_TOOL, [0.4, 0, 0.05], "tool", "world"))
    for depth in (-0.01, np.nan):
        with pytest.raises(InputError, match=r"^grasp_depth_m must be >= 0, got"):
            plan_pick_and_place(T_GRASP, grasp_depth_m=depth)
    plan_pick_and_place(T_GRASP, grasp_depth_m=0.0)
    for place in (np.array([0.3, 0.3]), np.array([0.3, np.nan, 0.1])):
        with pytest.raises(InputError, match="place_position_base must be a finite"):
            plan_pick_and_place(T_GRASP, place_position_base=place)
    with pytest.raises(InputError, match=r"^profile must be 'ruckig' or 'trapezoid', got 'cubic'$"):
        plan_pick_and_place(T_GRASP, profile="cubic")  # type: ignore[arg-type]


class _Vessel:
    height_m = 0.10

    def inner_radius_at(self, z_m):
        return 0.03

    def liquid_height_m(self, fill):
        return 0.08 * fill


def test_vessel_and_liquid_arguments() -> None:
    with pytest.raises(InputError, match=r"^a vessel was given without its fill fraction; pass fill=0\.\.1$"):
        plan_pick_and_place(T_GRASP, vessel=_Vessel())
    with pytest.raises(InputError, match=r"^give either vessel\+fill or liquid, not both$"):
        plan_pick_and_place(T_GRASP, vessel=_Vessel(), fill=0.5, liquid=LiquidSpec(0.03, 0.04, 0.06))
    p = plan_pick_and_place(T_GRASP, vessel=_Vessel(), fill=0.5)
    assert p.to_dict()["slosh"] == p.slosh.to_dict()
    ref = plan_pick_and_place(T_GRASP, liquid=LiquidSpec(0.03, 0.04, 0.06))
    assert p.slosh is not None and p.slosh.margin_m == pytest.approx(ref.slosh.margin_m)
    spec = LiquidSpec.from_vessel(_Vessel(), 0.5)
    assert (spec.radius_m, spec.fill_height_m, spec.freeboard_m) == pytest.approx((0.03, 0.04, 0.06))
    assert p.notes == [] and p.transport_acceleration_mps2 == 1.0
    with pytest.raises(InputError, match=r"the liquid surface is 4\.0 mm below the rim, less than the required slosh "
                                         r"margin 5\.0 mm"):
        plan_pick_and_place(T_GRASP, liquid=LiquidSpec(0.03, 0.04, 0.004))
    keep = ExecutionConfig(slosh=SloshConfig(limit_acceleration=False))
    at = plan_pick_and_place(T_GRASP, keep, liquid=LiquidSpec(0.03, 0.04, 0.005))  # freeboard == margin: allowed
    assert at.slosh is not None and at.slosh.freeboard_m == 0.005


def test_slosh_is_driven_by_the_held_segments_only() -> None:
    liquid = LiquidSpec(0.03, 0.04, 0.06)
    base = plan_pick_and_place(T_GRASP, liquid=liquid)
    # a longer approach (before the close: the vessel stands on the table) changes nothing
    longer = plan_pick_and_place(T_GRASP, ExecutionConfig(plan=PlanConfig(pregrasp_distance_m=0.2)), liquid=liquid)
    assert longer.slosh.max_elevation_m == pytest.approx(base.slosh.max_elevation_m, rel=1e-9)
    # a longer transport (held) does
    farther = plan_pick_and_place(T_GRASP, ExecutionConfig(plan=PlanConfig(transport_m=0.05)), liquid=liquid)
    assert farther.slosh.max_elevation_m != pytest.approx(base.slosh.max_elevation_m, rel=1e-6)
    s = base.slosh
    assert s.required_margin_m == 0.005 and s.response.damping_ratio == 0.03
    cfg = ExecutionConfig(slosh=SloshConfig(damping_ratio=0.1, margin_m=0.002, settle_s=0.5))
    s2 = plan_pick_and_place(T_GRASP, cfg, liquid=liquid).slosh
    assert s2.required_margin_m == 0.002 and s2.response.damping_ratio == 0.1
    # the check runs on for settle_s after the plan ends (2 s by default)
    end = plan_pick_and_place(T_GRASP, cfg, liquid=liquid).duration_s
    assert s2.response.times_s[-1] == pytest.approx(end + 0.5, abs=0.0021)
    assert s.response.times_s[-1] == pytest.approx(base.duration_s + 2.0, abs=0.0021)


def test_lowered_transport_scales_the_jerk_and_says_so() -> None:
    limits = MotionLimits(max_velocity_mps=0.5, max_acceleration_mps2=5.0, max_jerk_mps3=50.0)
    cfg = ExecutionConfig(limits=limits, plan=PlanConfig(transport_m=0.30))
    liquid = LiquidSpec(radius_m=0.024, fill_height_m=0.09, freeboard_m=0.01)
    plan = plan_pick_and_place(T_GRASP, cfg, liquid=liquid)
    tl = plan.segment("transport").limits
    a = tl.max_acceleration_mps2
    assert 0 < a < 5.0 and tl.max_jerk_mps3 == pytest.approx(50.0 * a / 5.0, rel=1e-12)
    assert tl.max_velocity_mps == 0.5
    assert len(plan.notes) == 1 and plan.notes[0].startswith(f"transport acceleration lowered from 5.000 to {a:.3f} "
                                                             "m/s^2 to keep the slosh margin 5.0 mm (margin now ")
    assert plan.slosh.keeps_margin
    off = dataclasses.replace(cfg, slosh=SloshConfig(limit_acceleration=False))
    kept = plan_pick_and_place(T_GRASP, off, liquid=liquid)
    assert kept.transport_acceleration_mps2 == 5.0 and kept.notes == [] and not kept.slosh.keeps_margin


# ------------------------------------------------------------------ small rotations, defaults, the lowering branch
def test_rotations_under_one_radian_are_interpolated_and_timed() -> None:
    R05 = axis_angle_to_matrix([0, 0, 1], 0.5)
    np.testing.assert_allclose(rotations_slerp(np.eye(3), R05, np.array([1.0]))[0], R05, atol=1e-15)
    np.testing.assert_allclose(rotations_slerp(np.eye(3), R05, 0.5)[0], axis_angle_to_matrix([0, 0, 1], 0.25),
                               atol=1e-15)  # a scalar fraction works too
    T_pre = RigidTransform(R_TOOL, [0.4, 0.0, 0.05], "tool", "base")
    turned = RigidTransform(R_TOOL @ R05, [0.4, 0.0, 0.05], "tool", "base")
    pre = plan_pick_and_place(T_GRASP, start=turned).segment("pre_grasp")
    assert pre.kind == "move" and pre.duration_s > 0.5  # at least 0.5 rad / (1 rad/s)
    # with a slow angular limit the rotation, not the 0.3 m, sets the time of a combined move
    slow = ExecutionConfig(limits=MotionLimits(max_angular_velocity_radps=0.2))
    both = RigidTransform(R_TOOL @ R05, [0.4, 0.0, 0.35], "tool", "base")
    assert plan_pick_and_place(T_GRASP, slow, start=both).segment("pre_grasp").duration_s >= 0.5 / 0.2
    assert plan_pick_and_place(T_GRASP, start=T_pre).segment("pre_grasp").kind == "dwell"
    # a rotation of exactly 1 rad (as matrix_to_axis_angle computes it for this axis) is interpolated too
    R1 = axis_angle_to_matrix([1, 2, 3], 1.0)
    np.testing.assert_allclose(rotations_slerp(np.eye(3), R1, np.array([0.5]))[0],
                               axis_angle_to_matrix([1, 2, 3], 0.5), atol=1e-14)


def test_segment_kinds_and_scalar_times() -> None:
    for profile in ("ruckig", "trapezoid"):
        d = plan_pick_and_place(T_GRASP, profile=profile).to_dict()
        assert [s["kind"] for s in d["segments"]] == ["dwell", "move", "dwell", "move", "dwell", "move", "move",
                                                     "dwell", "move"], profile
    seg = plan_pick_and_place(T_GRASP).segment("lift")
    pos, vel, _, _, rot = seg.evaluate(0.6)
    assert pos.shape == (1, 3) and rot.shape == (1, 3, 3)
    np.testing.assert_allclose(vel[0], [0.0, 0.0, 0.5], atol=1e-9)


def test_defaults_of_dense_and_grasp_depth() -> None:
    p = plan_pick_and_place(T_GRASP)
    np.testing.assert_allclose(np.diff(p.dense().times_s)[:5], 0.002)
    R_down = np.stack([[0, 0, -1.0], [0, 1.0, 0], [1.0, 0, 0]], axis=1)
    top = RigidTransform(R_down, [0.5, 0.0, 0.02], "grasp", "base")
    plan_pick_and_place(top)  # the fingertips reach 2 cm lower by default: onto the table, not into it


def test_too_full_and_unliftable_messages() -> None:
    cfg = ExecutionConfig(slosh=SloshConfig(margin_m=0.4))
    with pytest.raises(InputError, match=r"^the liquid surface is 300\.0 mm below the rim, less than the required "
                                         r"slosh margin 400\.0 mm: the vessel is too full to carry; lower the fill "
                                         r"or slosh\.margin_m$"):
        plan_pick_and_place(T_GRASP, cfg, liquid=LiquidSpec(0.03, 0.04, 0.3))
    with pytest.raises(InputError, match=r"compose it with frames\.base_grasp / T_base_grasp_eye_in_hand first$"):
        plan_pick_and_place(RigidTransform(np.eye(3), [0.5, 0, 0.05], "grasp", "cam"))
    # freeboard exactly the margin: any wave breaks it, so no transport acceleration is safe
    exact = ExecutionConfig(slosh=SloshConfig(margin_m=0.1))
    with pytest.raises(InputError, match=r"^no transport acceleration down to 0\.0010 m/s\^2 keeps the slosh margin "
                                         r"100\.0 mm \(the lift/lower alone disturb the surface\); lower the fill$"):
        plan_pick_and_place(T_GRASP, exact, liquid=LiquidSpec(0.03, 0.04, 0.1))


def test_lowered_below_one_mps2_and_its_note() -> None:
    # a narrow, nearly full vessel: the safe transport acceleration is well under 1 m/s^2
    cfg = ExecutionConfig(slosh=SloshConfig(margin_m=0.1))
    liquid = LiquidSpec(radius_m=0.3, fill_height_m=0.2, freeboard_m=0.101)
    plan = plan_pick_and_place(T_GRASP, cfg, liquid=liquid)
    a = plan.transport_acceleration_mps2
    assert 0.0 < a < 1.0
    assert plan.notes == [f"transport acceleration lowered from 1.000 to {a:.3f} m/s^2 to keep the slosh margin "
                          f"100.0 mm (margin now {plan.slosh.margin_m * 1e3:.1f} mm)"]
    assert plan.slosh.margin_m >= 0.1


def test_workspace_messages_end_with_the_fix() -> None:
    with pytest.raises(UnreachablePlanError, match=r"raise plan\.lift_m or lower the place position$"):
        plan_pick_and_place(T_GRASP, place_position_base=np.array([0.3, 0.4, 0.5]))
    deep = RigidTransform(np.eye(3), [0.5, 0.0, -0.3], "grasp", "base")
    with pytest.raises(UnreachablePlanError,
                       match=r"puts the fingertips 300\.0 mm below the table .*check T_base_grasp \(is the grasp below "
                             r"the table\?\), workspace\.table_height_m or plan\.place_clearance_m$"):
        plan_pick_and_place(deep)
    with pytest.raises(UnreachablePlanError,
                       match=r"pick a closer object, shorten plan\.lift_m / plan\.transport_m, or change its "
                             r"direction$"):
        plan_pick_and_place(T_GRASP, ExecutionConfig(workspace=WorkspaceConfig(max_reach_m=0.6)))
    # the sample closest to the base axis is named, not the first one: placing next to the base
    with pytest.raises(UnreachablePlanError, match=r"segment '(transport|lower|release|retreat)' at t=[1-9].* change "
                                                   r"plan\.transport_direction_base or the place position$"):
        plan_pick_and_place(T_GRASP, place_position_base=np.array([0.05, 0.0, 0.05]))
