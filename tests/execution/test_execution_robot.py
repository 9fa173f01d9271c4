"""The Robot protocol: a recording driver shows what execute_plan sends."""

import numpy as np
import pytest

from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform
from transgrasp.execution import PlanExecutor, Robot, RobotState, execute_plan, plan_pick_and_place

T_GRASP = RigidTransform(np.eye(3), [0.5, 0.0, 0.05], "grasp", "base")


class RecordingRobot:
    """A minimal driver: follows move_to instantly and records every call."""

    def __init__(self):
        self.calls = []
        self.pose = RigidTransform(np.eye(3), [0.3, 0.0, 0.4], "tool", "base")
        self.clock = 0.0
        self.width = 0.0

    def read_state(self):
        return RobotState(self.clock, self.pose, gripper_width_m=self.width)

    def move_to(self, T_base_tool, *, duration_s=None):
        self.calls.append(("move_to", T_base_tool.translation.copy(), duration_s))
        self.pose = T_base_tool
        self.clock += duration_s or 0.0

    def open_gripper(self, width_m=None):
        self.calls.append(("open", width_m, None))
        self.width = 0.09 if width_m is None else width_m

    def close_gripper(self, force_n):
        self.calls.append(("close", force_n, None))
        self.width = 0.05


class StreamingRobot(RecordingRobot):
    def execute(self, plan):
        self.calls.append(("execute", plan.duration_s, None))


def test_execute_plan_walks_segments_with_planned_durations():
    robot = RecordingRobot()
    assert isinstance(robot, Robot) and not isinstance(robot, PlanExecutor)
    plan = plan_pick_and_place(T_GRASP, start=robot.read_state().T_base_tool)
    execute_plan(robot, plan)
    kinds = [c[0] for c in robot.calls]
    assert kinds == ["open", "move_to", "move_to", "close", "move_to", "move_to", "move_to", "move_to", "move_to",
                     "open", "move_to", "move_to"]
    moves = [c for c in robot.calls if c[0] == "move_to"]
    assert len(moves) == len(plan.segments)
    assert [c[2] for c in moves] == pytest.approx([s.duration_s for s in plan.segments])
    assert robot.read_state().time_s == pytest.approx(plan.duration_s)
    np.testing.assert_allclose(robot.read_state().T_base_tool.translation, plan.waypoints["retreat"].translation)
    assert robot.calls[3][1] == 20.0  # the close carries the planned grip force


def test_streaming_driver_gets_the_whole_plan():
    robot = StreamingRobot()
    plan = plan_pick_and_place(T_GRASP)
    execute_plan(robot, plan)
    assert robot.calls == [("execute", plan.duration_s, None)]


def test_not_a_robot():
    class Half:
        def move_to(self, T_base_tool, *, duration_s=None):
            pass

    with pytest.raises(InputError, match="not a Robot"):
        execute_plan(Half(), plan_pick_and_place(T_GRASP))
