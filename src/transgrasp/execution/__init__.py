"""Execution: grasp → base frame → tool pose, timed pick–transport–place plans, liquid slosh, the robot protocol.

See :mod:`transgrasp.execution.frames` for the frame conventions (tool z = approach), :mod:`.plan`
for the plan, :mod:`.slosh` for the liquid model and :mod:`.robot` for putting a driver behind it.
"""

from transgrasp.execution.config import (
    ExecutionConfig,
    HandEyeConfig,
    MotionLimits,
    PlanConfig,
    SloshConfig,
    ToolConfig,
    WorkspaceConfig,
)
from transgrasp.execution.frames import (
    T_base_grasp_eye_in_hand,
    T_base_grasp_fixed_camera,
    T_grasp_tool,
    base_grasp,
    flange_pose,
    grasp_to_tool,
    tool_to_grasp,
)
from transgrasp.execution.plan import (
    SEGMENT_NAMES,
    GripperCommand,
    LiquidSpec,
    Plan,
    PlanSamples,
    Segment,
    UnreachablePlanError,
    plan_pick_and_place,
)
from transgrasp.execution.robot import PlanExecutor, Robot, RobotState, execute_plan
from transgrasp.execution.slosh import (
    SloshCheck,
    SloshResponse,
    check_spill,
    check_vessel_spill,
    max_safe_acceleration,
    simulate_slosh,
    slosh_natural_frequency,
    spill_acceleration,
    transport_slosh,
    vessel_max_safe_acceleration,
    vessel_slosh_geometry,
)

__all__ = [
    "SEGMENT_NAMES",
    "ExecutionConfig",
    "GripperCommand",
    "HandEyeConfig",
    "LiquidSpec",
    "MotionLimits",
    "Plan",
    "PlanConfig",
    "PlanExecutor",
    "PlanSamples",
    "Robot",
    "RobotState",
    "Segment",
    "SloshCheck",
    "SloshConfig",
    "SloshResponse",
    "T_base_grasp_eye_in_hand",
    "T_base_grasp_fixed_camera",
    "T_grasp_tool",
    "ToolConfig",
    "UnreachablePlanError",
    "WorkspaceConfig",
    "base_grasp",
    "check_spill",
    "check_vessel_spill",
    "execute_plan",
    "flange_pose",
    "grasp_to_tool",
    "max_safe_acceleration",
    "plan_pick_and_place",
    "simulate_slosh",
    "slosh_natural_frequency",
    "spill_acceleration",
    "tool_to_grasp",
    "transport_slosh",
    "vessel_max_safe_acceleration",
    "vessel_slosh_geometry",
]
