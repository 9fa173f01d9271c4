"""Pick-and-place plans: named segments, hand-computed waypoints, limits on the dense arrays, bad plans."""

import dataclasses

import numpy as np
import pytest

from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform, axis_angle_to_matrix, matrix_to_quat
from transgrasp.execution import (
    SEGMENT_NAMES,
    ExecutionConfig,
    LiquidSpec,
    MotionLimits,
    PlanConfig,
    UnreachablePlanError,
    plan_pick_and_place,
    transport_slosh,
)
from transgrasp.execution.plan import rotations_slerp, rotations_to_quats

# side grasp of an upright vessel: approach +x, closing +y, height +z (grasp rotation = identity)
T_GRASP = RigidTransform(np.eye(3), [0.5, 0.0, 0.05], "grasp", "base")
R_TOOL = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # tool z = approach = +x


def _limits_ok(samples, v, a, j, sel=None):
    sel = np.ones(len(samples.times_s), bool) if sel is None else sel
    speed = np.linalg.norm(samples.velocities_mps[sel], axis=1)
    acc = np.linalg.norm(samples.accelerations_mps2[sel], axis=1)
    jerk = np.linalg.norm(samples.jerks_mps3[sel], axis=1)
    return speed.max() <= v * (1 + 1e-9), acc.max() <= a * (1 + 1e-9), jerk.max() <= j * (1 + 1e-9)


def test_segments_and_hand_computed_waypoints():
    plan = plan_pick_and_place(T_GRASP)
    assert plan.segment_names == SEGMENT_NAMES
    w = {k: v.translation for k, v in plan.waypoints.items()}
    np.testing.assert_allclose(w["pre_grasp"], [0.4, 0.0, 0.05])  # 0.10 m back along the approach
    np.testing.assert_allclose(w["approach"], [0.5, 0.0, 0.05])
    np.testing.assert_allclose(w["lift"], [0.5, 0.0, 0.35])  # +0.30 m
    np.testing.assert_allclose(w["transport"], [0.5, 0.2, 0.35])  # +0.20 m along base y
    np.testing.assert_allclose(w["lower"], [0.5, 0.2, 0.053])  # back down, 3 mm clearance
    np.testing.assert_allclose(w["retreat"], [0.4, 0.2, 0.053])
    assert plan.segment("hold").duration_s == pytest.approx(3.0)
    # lift of 0.30 m under v=0.5, a=1, j=10: 0.3/0.5 + 0.5/1 + 1/10 = 1.2 s
    assert plan.segment("lift").duration_s == pytest.approx(1.2, abs=1e-9)
    # approach 0.10 m at 0.1 m/s: 0.1/0.1 + 0.1/1 + 1/10 = 1.2 s
    assert plan.segment("approach").duration_s == pytest.approx(1.2, abs=1e-9)
    starts = [s.t_start_s for s in plan.segments]
    np.testing.assert_allclose(np.diff(starts), [s.duration_s for s in plan.segments[:-1]])
    cmds = [(c.action, c.segment) for c in plan.gripper_commands]
    assert cmds == [("open", "pre_grasp"), ("close", "close"), ("open", "release")]
    assert plan.gripper_commands[1].time_s == pytest.approx(plan.segment("close").t_start_s)
    assert plan.gripper_commands[1].force_n == 20.0
    assert plan.duration_s == pytest.approx(plan.segments[-1].t_end_s)


def test_dense_arrays_respect_limits_and_are_continuous():
    plan = plan_pick_and_place(T_GRASP)
    d = plan.dense(0.001)
    assert d.positions_m.shape == (len(d.times_s), 3) and d.rotations.shape == (len(d.times_s), 3, 3)
    assert d.times_s[-1] == pytest.approx(plan.duration_s)
    assert all(_limits_ok(d, 0.5, 1.0, 10.0))
    # the approach is slowed to 0.1 m/s
    assert np.linalg.norm(d.velocities_mps[d.in_segments(["approach"])], axis=1).max() <= 0.1 + 1e-9
    # velocities are the derivative of positions, across segment joints too
    dt = np.diff(d.times_s)
    fd = np.diff(d.positions_m, axis=0) / dt[:, None]
    mid = 0.5 * (d.velocities_mps[1:] + d.velocities_mps[:-1])
    assert np.abs(fd - mid).max() < 1e-4
    assert np.abs(np.diff(d.positions_m, axis=0)).max() < 0.5 * 0.001 + 1e-9
    # sample(t) equals the dense arrays
    for i in (0, 1234, 5000, len(d.times_s) - 1):
        T, v, a = plan.sample(d.times_s[i])
        np.testing.assert_allclose(T.translation, d.positions_m[i], atol=1e-12)
        np.testing.assert_allclose(v, d.velocities_mps[i], atol=1e-12)
        np.testing.assert_allclose(a, d.accelerations_mps2[i], atol=1e-12)


def test_orientation_held_fixed_after_close_and_slerp_on_the_way_in():
    R_start = R_TOOL @ axis_angle_to_matrix([1.0, 0.0, 0.0], np.radians(60))
    start = RigidTransform(R_start, [0.3, -0.2, 0.4], "tool", "base")
    plan = plan_pick_and_place(T_GRASP, start=start)
    d = plan.dense(0.005)
    held = d.in_segments(["close", "lift", "hold", "transport", "lower", "release", "retreat", "approach"])
    assert np.abs(d.rotations[held] - R_TOOL).max() < 1e-12
    pre = plan.segment("pre_grasp")
    np.testing.assert_allclose(plan.sample(0.0)[0].rotation, R_start, atol=1e-12)
    np.testing.assert_allclose(plan.sample(pre.t_end_s)[0].rotation, R_TOOL, atol=1e-12)
    # 60 deg re-orientation under 1 rad/s, 2 rad/s^2, 10 rad/s^3 takes at least the angular time-optimum
    assert pre.duration_s >= np.radians(60) / 1.0
    # halfway along the path the rotation is halfway along the geodesic (slerp in step with the position)
    ts = np.linspace(pre.t_start_s, pre.t_end_s, 201)
    pos = np.array([plan.sample(t)[0].translation for t in ts])
    frac = np.linalg.norm(pos - start.translation, axis=1) / pre.length_m
    k = int(np.argmin(np.abs(frac - 0.5)))
    R_mid = plan.sample(ts[k])[0].rotation
    expected = rotations_slerp(R_start, R_TOOL, np.array([frac[k]]))[0]
    np.testing.assert_allclose(R_mid, expected, atol=1e-9)
    ang = np.arccos((np.trace(R_start.T @ R_mid) - 1) / 2)
    assert ang == pytest.approx(np.radians(60) * frac[k], abs=1e-6)
    # the angular rate stays under its 1 rad/s limit (finite differences of the dense rotations)
    sel = d.in_segments(["pre_grasp"])
    Rs, ts_d = d.rotations[sel], d.times_s[sel]
    rel = np.einsum("nji,njk->nik", Rs[:-1], Rs[1:])
    rate = np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1)) / np.diff(ts_d)
    assert rate.max() <= 1.0 + 1e-6 and rate.max() > 0.5


def test_trapezoid_and_ruckig_reach_the_same_waypoints():
    p_r = plan_pick_and_place(T_GRASP, profile="ruckig")
    p_t = plan_pick_and_place(T_GRASP, profile="trapezoid")
    for s_r, s_t in zip(p_r.segments, p_t.segments, strict=True):
        assert s_r.name == s_t.name
        np.testing.assert_allclose(s_r.T_base_tool_end.matrix, s_t.T_base_tool_end.matrix, atol=1e-12)
        np.testing.assert_allclose(p_r.sample(s_r.t_end_s)[0].matrix, p_t.sample(s_t.t_end_s)[0].matrix, atol=1e-9)
        assert s_t.duration_s <= s_r.duration_s + 1e-12  # unlimited jerk is never slower
    # trapezoid lift: 0.3/0.5 + 0.5/1 = 1.1 s (ruckig adds a/j = 0.1 s)
    assert p_t.segment("lift").duration_s == pytest.approx(1.1)
    d = p_t.dense(0.001)
    ok_v, ok_a, _ = _limits_ok(d, 0.5, 1.0, np.inf)
    assert ok_v and ok_a


def test_liquid_transport_config_and_place_position():
    cfg = ExecutionConfig(plan=PlanConfig(transport_m=0.30, transport_direction_base=(1.0, 1.0)))
    plan = plan_pick_and_place(T_GRASP, cfg)
    np.testing.assert_allclose(plan.segment("transport").length_m, 0.30)
    np.testing.assert_allclose(plan.waypoints["transport"].translation[:2], [0.5 + 0.3 / np.sqrt(2), 0.3 / np.sqrt(2)])
    plan = plan_pick_and_place(T_GRASP, place_position_base=np.array([0.3, 0.3, 0.06]))
    np.testing.assert_allclose(plan.waypoints["lower"].translation, [0.3, 0.3, 0.063])


def test_planner_lowers_transport_acceleration_to_keep_the_slosh_margin():
    # 90% full 100 ml bottle (R 24 mm, 10 mm freeboard), asked to transport at 5 m/s^2 (jerk 50: 0.1 s ramp)
    limits = MotionLimits(max_velocity_mps=0.5, max_acceleration_mps2=5.0, max_jerk_mps3=50.0)
    cfg = ExecutionConfig(limits=limits, plan=PlanConfig(transport_m=0.30))
    liquid = LiquidSpec(radius_m=0.024, fill_height_m=0.09, freeboard_m=0.01)
    unlimited = plan_pick_and_place(T_GRASP, dataclasses.replace(cfg, slosh=dataclasses.replace(
        cfg.slosh, limit_acceleration=False)), liquid=liquid)
    assert unlimited.slosh.spilled and unlimited.transport_acceleration_mps2 == 5.0
    plan = plan_pick_and_place(T_GRASP, cfg, liquid=liquid)
    a = plan.transport_acceleration_mps2
    assert a < 5.0 and plan.requested_transport_acceleration_mps2 == 5.0 and plan.notes
    assert plan.slosh.margin_m >= 0.005 and not plan.slosh.spilled
    assert plan.segment("lift").limits.max_acceleration_mps2 == 5.0  # only the transport is slowed
    # independent check: the transport alone, simulated on its own, keeps the margin
    alone = transport_slosh(0.024, 0.09, 0.01, a, distance_m=0.30, max_velocity_mps=0.5, max_jerk_mps3=10.0 * a)
    assert alone.margin_m >= 0.005 - 2e-4
    d = plan.dense(0.001)
    assert np.linalg.norm(d.accelerations_mps2[d.in_segments(["transport"])], axis=1).max() <= a + 1e-9


def test_unreachable_plans_raise_clear_errors():
    below = RigidTransform(np.eye(3), [0.5, 0.0, -0.01], "grasp", "base")
    with pytest.raises(UnreachablePlanError, match="below the table"):
        plan_pick_and_place(below)
    # top-down grasp whose fingertips (2 cm beyond the centre) would dig into the table
    R_down = np.stack([[0, 0, -1.0], [0, 1.0, 0], [1.0, 0, 0]], axis=1)
    top_down = RigidTransform(R_down, [0.5, 0, 0.01], "grasp", "base")
    with pytest.raises(UnreachablePlanError, match="fingertips"):
        plan_pick_and_place(top_down, grasp_depth_m=0.02)
    far = RigidTransform(np.eye(3), [0.8, 0.0, 0.05], "grasp", "base")
    with pytest.raises(UnreachablePlanError, match="max_reach_m"):
        plan_pick_and_place(far)
    close = RigidTransform(np.eye(3), [0.05, -0.1, 0.05], "grasp", "base")
    with pytest.raises(UnreachablePlanError, match="min_reach_m"):
        plan_pick_and_place(close)
    assert issubclass(UnreachablePlanError, InputError)


def test_bad_input():
    with pytest.raises(InputError, match="max_velocity_mps"):
        plan_pick_and_place(T_GRASP, ExecutionConfig(limits=MotionLimits(max_velocity_mps=-0.5)))
    with pytest.raises(InputError, match="max_jerk_mps3"):
        plan_pick_and_place(T_GRASP, ExecutionConfig(limits=MotionLimits(max_jerk_mps3=0.0)))
    with pytest.raises(InputError, match="grasp' to 'base'"):
        plan_pick_and_place(RigidTransform(np.eye(3), [0.5, 0, 0.05], "grasp", "cam"))
    with pytest.raises(InputError, match="profile"):
        plan_pick_and_place(T_GRASP, profile="cubic")
    with pytest.raises(InputError, match="too full"):
        plan_pick_and_place(T_GRASP, liquid=LiquidSpec(0.024, 0.098, 0.002))
    with pytest.raises(InputError, match="transport_direction_base"):
        plan_pick_and_place(T_GRASP, ExecutionConfig(plan=PlanConfig(transport_direction_base=(0.0, 0.0))))
    with pytest.raises(InputError, match="dt_s"):
        plan_pick_and_place(T_GRASP).dense(0.0)


def test_vectorised_quaternions_match_core():
    rng = np.random.default_rng(3)
    Rs = [axis_angle_to_matrix(rng.normal(size=3), a) for a in rng.uniform(0, np.pi, 50)]
    Rs += [np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0]), np.eye(3)]
    np.testing.assert_allclose(rotations_to_quats(np.stack(Rs)), np.stack([matrix_to_quat(R) for R in Rs]),
                               atol=1e-12)
