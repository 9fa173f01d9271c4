"""Acceptance of the twin's pick–transport–place trials (issue 5, simulator section)."""

from __future__ import annotations

import numpy as np
import pytest

from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform, axis_angle_to_matrix
from transgrasp.sim import cup_body
from transgrasp.sim.criteria import STAGES
from transgrasp.sim.labware_adapter import vessel_body
from transgrasp.sim.trial import TrialConfig, run_trial

MU_PAD = 0.8
G = 9.81


def _beaker(object_id: int = 1, xy=(0.0, 0.0)):
    """The catalogue 100 ml beaker (labware), half filled, upright at ``xy``."""
    return vessel_body("beaker_100ml", object_id, fill_fraction=0.5, xy_m=xy)


BEAKER_WIDTH_M = 0.052  # outer diameter of the 100 ml beaker at its CoM height (51.8 mm)
GENTLE_N = 5.0  # a gentle grip on glass, well above m(g+a)/(2μ) ≈ 0.65 N for this beaker


def _side_grasp(centre, tilt_deg: float = 0.0) -> RigidTransform:
    """Horizontal approach along +x, closing along y, height up; tilted about the approach axis."""
    R = axis_angle_to_matrix([1, 0, 0], np.radians(tilt_deg))
    return RigidTransform(R, centre, "grasp", "base")


@pytest.fixture(scope="module")
def centred():
    cup = _beaker()
    return cup, run_trial([cup], 1, _side_grasp([0, 0, cup.com_obj[2]]), width_m=BEAKER_WIDTH_M, grip_force_n=GENTLE_N)


def test_centred_upright_grasp_on_half_filled_beaker_succeeds(centred) -> None:
    _cup, out = centred
    assert out.success, out.evaluation.to_dict()
    assert out.warnings == {}
    assert [s.stage for s in out.evaluation.stages] == list(STAGES)
    assert out.evaluation.slip_mm < 1.0
    assert out.evaluation.max_tilt_deg < 1.0
    assert out.evaluation.spill_margin_m is not None and out.evaluation.spill_margin_m > 0
    grasp = out.evaluation.stages[1].values
    assert grasp["rise_m"] == pytest.approx(0.30, abs=0.01)  # the plan lifts 30 cm
    assert out.log is not None and max(out.log.grip_force_n) == pytest.approx(GENTLE_N, rel=1e-3)
    # The beaker ends 20 cm along +y (the plan's transport), upright.
    final = np.asarray(out.log.body_pos_m[-1][0])
    assert final[1] == pytest.approx(0.20, abs=0.01)


def test_grip_force_below_the_friction_limit_drops_and_names_the_grasp_stage() -> None:
    cup = _beaker()
    a_lift = 1.0  # the plan's acceleration limit (m/s^2)
    f_min = cup.mass_kg * (G + a_lift) / (2 * MU_PAD)
    grasp = _side_grasp([0, 0, cup.com_obj[2]])
    low = run_trial([cup], 1, grasp, width_m=BEAKER_WIDTH_M, grip_force_n=0.85 * f_min)
    assert not low.success
    assert low.evaluation.failed_stage == "grasp"
    assert "dropped" in low.evaluation.reason or "slip" in low.evaluation.reason
    high = run_trial([cup], 1, grasp, width_m=BEAKER_WIDTH_M, grip_force_n=1.15 * f_min)
    assert high.evaluation.stages[1].ok, high.evaluation.reason


def test_off_centre_tilted_grasp_slips_and_tilts_more_than_centred(centred) -> None:
    cup, good = centred
    off = run_trial(
        [cup],
        1,
        _side_grasp([0, 0, cup.com_obj[2] + 0.03], tilt_deg=20.0),
        width_m=BEAKER_WIDTH_M,
        grip_force_n=GENTLE_N,
    )
    assert off.warnings == {}
    # Gravity's torque m g (3 cm) about the pads turns the beaker in the hand: mm of slip, degrees of tilt.
    assert off.evaluation.slip_mm > max(3 * good.evaluation.slip_mm, good.evaluation.slip_mm + 1.0)
    assert off.evaluation.max_tilt_deg > good.evaluation.max_tilt_deg + 1.0


def test_bad_inputs_give_reasons_not_hangs() -> None:
    cup = _beaker()
    grasp = _side_grasp([0, 0, cup.com_obj[2]])
    wide = run_trial([cup], 1, grasp, width_m=0.12)
    assert not wide.success and wide.evaluation.failed_stage == "grasp"
    assert "stroke" in wide.evaluation.reason
    with pytest.raises(InputError, match="not in the scene"):
        run_trial([cup], 7, grasp, width_m=0.05)
    below = run_trial([cup], 1, _side_grasp([0, 0, -0.05]), width_m=0.05)
    assert not below.success and "unreachable" in below.evaluation.reason
    far = run_trial([cup], 1, _side_grasp([2.0, 0, 0.03]), width_m=0.05)
    assert not far.success and "unreachable" in far.evaluation.reason
    # A neighbour standing where the palm is at the pre-grasp pose: a colliding plan.
    blocker = cup_body(
        "blocker", 2, fill_fraction=0.0, T_world_obj=RigidTransform(np.eye(3), [-0.15, 0.0, 0.0], "obj", "world")
    )
    hit = run_trial([cup, blocker], 1, grasp, width_m=BEAKER_WIDTH_M)
    assert not hit.success and "colliding" in hit.evaluation.reason
    short = run_trial([cup], 1, grasp, width_m=BEAKER_WIDTH_M, config=TrialConfig(max_sim_time_s=3.0))
    assert not short.success and "simulated-time bound" in short.evaluation.reason


def test_twin_is_an_execution_robot_and_tracks_the_plan_closely(centred) -> None:
    from transgrasp.execution import PlanExecutor, Robot, RobotState
    from transgrasp.sim.robot import MujocoRobot

    _, out = centred
    log = out.log.arrays()
    err = np.linalg.norm(log["tool_pos_m"] - log["target_pos_m"], axis=1)
    # The mocap weld (with velocity feed-forward) follows the Cartesian plan to well under a millimetre, loaded or not.
    assert err.max() < 5e-4
    robot = MujocoRobot([_beaker()])
    assert isinstance(robot, Robot) and isinstance(robot, PlanExecutor)
    state = robot.read_state()
    assert isinstance(state, RobotState)
    assert state.gripper_width_m == pytest.approx(0.09, abs=1e-6)  # starts fully open: the 90 mm stroke


def test_place_position_avoids_neighbours() -> None:
    from transgrasp.sim.trial import choose_place_position

    target = cup_body("t", 1, fill_fraction=0.0)
    # A neighbour right where the default transport (+y, 20 cm) would put the target.
    blocker = cup_body(
        "b", 2, fill_fraction=0.0, T_world_obj=RigidTransform(np.eye(3), [0.0, 0.2, 0.0], "obj", "world")
    )
    grasp = _side_grasp([0.0, 0.0, 0.03])
    place = choose_place_position([target, blocker], 1, grasp, 0.2)
    assert place is not None
    assert np.linalg.norm(place[:2]) == pytest.approx(0.2)
    assert np.linalg.norm(place[:2] - [0.0, 0.2]) > 2 * 0.0255 + 0.01  # clear of the blocker's footprint
    alone = choose_place_position([target], 1, grasp, 0.2)
    assert np.allclose(alone, [0.0, 0.2, 0.03])


def test_grasping_the_wrong_body_is_a_perception_failure() -> None:
    intended = _beaker(1, xy=(0.0, 0.12))
    other = _beaker(2, xy=(0.0, 0.0))
    # The grasp (say, from a wrong mask) lands on object 2 while object 1 was intended.
    out = run_trial([intended, other], 1, _side_grasp([0, 0, other.com_obj[2]]), width_m=BEAKER_WIDTH_M)
    assert out.evaluation.failed_stage == "perception"
    assert out.evaluation.held_object_id == 2
    assert "instead of object 1" in out.evaluation.reason


def test_keyframes_render_or_explain_what_is_missing(tmp_path) -> None:
    from transgrasp.core.io import read_rgb
    from transgrasp.sim.render import KeyframeUnavailableError, render_keyframes

    cup = cup_body("cup", 1, fill_fraction=0.3)
    out = run_trial([cup], 1, _side_grasp([0, 0, cup.com_obj[2]]), width_m=0.051, keep_robot=True)
    try:
        paths = render_keyframes(out.robot, tmp_path, target_id=1, width=160, height=120)
    except KeyframeUnavailableError as exc:
        assert "apt-get install" in str(exc)
        return
    assert [p.name for p in paths] == [
        "00_start.png",
        "01_grasped.png",
        "02_lifted.png",
        "03_transported.png",
        "04_released.png",
        "05_final.png",
        "strip.png",
    ]
    start, lifted = read_rgb(paths[0]), read_rgb(paths[2])
    assert start.shape == (120, 160, 3) and read_rgb(paths[-1]).shape == (120, 6 * 160, 3)
    assert np.abs(start.astype(int) - lifted.astype(int)).mean() > 1.0  # the scene changed between keyframes
