"""The robot protocol: what a driver (the MuJoCo twin, or a real arm) implements to run a :class:`Plan`.

Putting a real robot behind it
------------------------------
Write a class with the four methods of :class:`Robot`; no base class is needed (``typing.Protocol``):

* ``move_to(T_base_tool, duration_s=...)``: a blocking straight-line Cartesian move of the TCP,
  e.g. UR RTDE ``moveL(pose, speed, acceleration)`` with the TCP set to ``ToolConfig.flange_to_tcp_m``,
  or a Franka Cartesian motion generator. Drivers that command the flange use
  ``frames.flange_pose(T_base_tool, flange_to_tcp_m)``. Convert the rotation to the driver's format
  (``T.axis_angle`` for a UR rotation vector, ``T.quaternion`` (w, x, y, z) for most others).
* ``open_gripper(width_m=None)`` / ``close_gripper(force_n)``: blocking gripper calls (Robotiq, Franka hand, ...).
* ``read_state()``: the current TCP pose and gripper state as :class:`RobotState`.

:func:`execute_plan` then walks the plan: one ``move_to`` per segment end with the segment's
planned duration (a dwell is a ``move_to`` to the same pose for its duration), gripper commands at
the start of their segments. A driver that can stream the dense trajectory (a servo loop at the
controller rate, or a simulator stepping physics) also implements :class:`PlanExecutor`
(``execute(plan)``) and :func:`execute_plan` hands it the whole plan instead; sample it with
``plan.sample(t)`` or ``plan.dense(dt_s)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform
from transgrasp.execution.plan import Plan

__all__ = ["PlanExecutor", "Robot", "RobotState", "execute_plan"]


@dataclass(frozen=True)
class RobotState:
    """A snapshot of the robot.

    Attributes:
        time_s: the driver's clock, s.
        T_base_tool: TCP pose (``tool`` → ``base``).
        tool_velocity_mps: (3,) TCP linear velocity in the base frame, m/s.
        gripper_width_m: finger opening, m.
        gripper_force_n: grip force measured or commanded, N.
        holding: whether the gripper reports an object between the fingers (None if unknown).
    """

    time_s: float
    T_base_tool: RigidTransform
    tool_velocity_mps: np.ndarray = field(default_factory=lambda: np.zeros(3))
    gripper_width_m: float = 0.0
    gripper_force_n: float = 0.0
    holding: bool | None = None


@runtime_checkable
class Robot(Protocol):
    """Minimal arm + parallel gripper interface (TCP poses in the base frame, SI units)."""

    def read_state(self) -> RobotState:
        """The current state."""
        ...

    def move_to(self, T_base_tool: RigidTransform, *, duration_s: float | None = None) -> None:
        """Move the TCP in a straight line to ``T_base_tool`` and return when there (None: driver's own timing)."""
        ...

    def open_gripper(self, width_m: float | None = None) -> None:
        """Open to ``width_m`` (None: fully)."""
        ...

    def close_gripper(self, force_n: float) -> None:
        """Close until the fingers stall at ``force_n``."""
        ...


@runtime_checkable
class PlanExecutor(Protocol):
    """A driver that follows a whole plan itself (streams ``plan.dense`` / ``plan.sample``)."""

    def execute(self, plan: Plan) -> None: ...


def execute_plan(robot: Robot, plan: Plan) -> None:
    """Run ``plan`` on ``robot``: ``robot.execute(plan)`` if it has one, else segment by segment.

    Segment by segment: gripper commands first (at the start of their segment), then
    ``move_to(segment end, duration_s=segment duration)``.
    """
    if isinstance(robot, PlanExecutor):
        robot.execute(plan)
        return
    if not isinstance(robot, Robot):
        raise InputError(
            f"{type(robot).__name__} is not a Robot: it needs read_state, move_to, open_gripper and close_gripper"
        )
    for seg in plan.segments:
        for cmd in plan.gripper_commands:
            if cmd.segment != seg.name:
                continue
            if cmd.action == "open":
                robot.open_gripper(cmd.width_m)
            else:
                robot.close_gripper(float(cmd.force_n if cmd.force_n is not None else plan.config.plan.grip_force_n))
        robot.move_to(seg.T_base_tool_end, duration_s=seg.duration_s)
