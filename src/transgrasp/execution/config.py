"""Typed configuration tree of the execution room (motion limits, plan shape, workspace, tool, hand–eye, slosh).

Load presets with ``transgrasp.core.config.load_yaml(ExecutionConfig, "configs/execution_default.yaml")``;
every field is in SI units and named with them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform, quat_to_matrix

__all__ = [
    "ExecutionConfig",
    "HandEyeConfig",
    "MotionLimits",
    "PlanConfig",
    "SloshConfig",
    "ToolConfig",
    "WorkspaceConfig",
]


def _positive(name: str, value: float, *, allow_zero: bool = False) -> None:
    ok = value >= 0 if allow_zero else value > 0
    if not np.isfinite(value) or not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise InputError(f"{name} must be a finite number {bound}, got {value!r}; fix the execution config")


@dataclass
class MotionLimits:
    """Cartesian limits of the tool (TCP), applied along each straight segment."""

    max_velocity_mps: float = 0.5
    """Path speed limit of the TCP, m/s (the paper's liquid test: 0.5 m/s)."""
    max_acceleration_mps2: float = 1.0
    """Path acceleration limit, m/s² (the paper's liquid test: 1.0 m/s²)."""
    max_jerk_mps3: float = 10.0
    """Path jerk limit, m/s³: the acceleration ramps to 1 m/s² in 0.1 s, a common setting for
    liquid-carrying industrial arms (gentle on the slosh mode, ~2% slower than jerk-unlimited on 20 cm)."""
    max_angular_velocity_radps: float = 1.0
    """Limit on the rate of the slerp angle, rad/s (only moves that re-orient the tool use it)."""
    max_angular_acceleration_radps2: float = 2.0
    """Angular acceleration limit, rad/s²."""
    max_angular_jerk_radps3: float = 10.0
    """Angular jerk limit, rad/s³."""

    def validate(self) -> None:
        for name in (
            "max_velocity_mps",
            "max_acceleration_mps2",
            "max_jerk_mps3",
            "max_angular_velocity_radps",
            "max_angular_acceleration_radps2",
            "max_angular_jerk_radps3",
        ):
            _positive(f"limits.{name}", float(getattr(self, name)))


@dataclass
class PlanConfig:
    """Shape of the pick–transport–place plan (distances in metres, times in seconds)."""

    pregrasp_distance_m: float = 0.10
    """Pre-grasp pose: the grasp pose retreated this far along −approach."""
    lift_m: float = 0.30
    """Lift height along base +z after closing (the paper: 30 cm)."""
    hold_s: float = 3.0
    """Dwell at the top of the lift (the paper: hold 3 s without slip)."""
    transport_m: float = 0.20
    """Horizontal transport distance (the paper: 20 cm; 30 cm in the liquid test)."""
    transport_direction_base: tuple[float, float] = (0.0, 1.0)
    """Horizontal transport direction (x, y) in the base frame; normalised. Ignored when a place position is given."""
    place_clearance_m: float = 0.003
    """The lower segment stops this far above the pick height, so the vessel is set down, not pushed into the table."""
    retreat_m: float = 0.10
    """After release the tool backs out this far along −approach."""
    approach_velocity_mps: float = 0.1
    """Speed limit of the approach segment (the fingers slide around the glass), m/s; capped by limits."""
    close_s: float = 0.5
    """Dwell after the close command (fingers close and the grip force builds)."""
    release_s: float = 0.5
    """Dwell after the open command at the place pose."""
    settle_s: float = 0.2
    """Dwell at the pre-grasp pose with the gripper opening (whole pre_grasp segment when no start pose is given)."""
    grip_force_n: float = 20.0
    """Force sent with the close command, N."""
    open_width_m: float | None = None
    """Width sent with the open commands; None = fully open."""

    def validate(self) -> None:
        for name in ("pregrasp_distance_m", "lift_m", "hold_s", "transport_m", "place_clearance_m", "retreat_m",
                     "close_s", "release_s", "settle_s"):
            _positive(f"plan.{name}", float(getattr(self, name)), allow_zero=True)
        _positive("plan.grip_force_n", float(self.grip_force_n))
        _positive("plan.approach_velocity_mps", float(self.approach_velocity_mps))
        d = np.asarray(self.transport_direction_base, dtype=float)
        if d.shape != (2,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) < 1e-9:
            raise InputError(
                f"plan.transport_direction_base must be a non-zero (x, y) pair, got {self.transport_direction_base!r}"
            )
        if self.open_width_m is not None:
            _positive("plan.open_width_m", float(self.open_width_m))


@dataclass
class WorkspaceConfig:
    """Where the tool may go, in the base frame; plans leaving it raise UnreachablePlanError."""

    table_height_m: float = 0.0
    """Height of the table top in the base frame (base z up)."""
    min_clearance_m: float = 0.0
    """Fingertips (TCP + grasp depth along the approach) must stay at least this far above the table."""
    base_position_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Position of the arm's shoulder in the base frame: the centre of the reach sphere."""
    max_reach_m: float = 0.85
    """Largest TCP distance from the shoulder (e.g. UR5e 0.85 m, Franka 0.855 m)."""
    min_reach_m: float = 0.10
    """Smallest TCP distance from the shoulder axis (horizontal), to keep away from the base singularity."""

    def validate(self) -> None:
        _positive("workspace.max_reach_m", float(self.max_reach_m))
        _positive("workspace.min_reach_m", float(self.min_reach_m), allow_zero=True)
        _positive("workspace.min_clearance_m", float(self.min_clearance_m), allow_zero=True)
        if self.min_reach_m >= self.max_reach_m:
            raise InputError(
                f"workspace.min_reach_m ({self.min_reach_m}) must be below max_reach_m ({self.max_reach_m})"
            )


@dataclass
class ToolConfig:
    """The gripper mounted on the flange ("ee" frame)."""

    flange_to_tcp_m: float = 0.105
    """Distance from the flange to the TCP (centre between the finger pads) along tool z."""


@dataclass
class HandEyeConfig:
    """Camera mounting: eye-in-hand (``T_ee_cam``) or fixed (``T_base_cam``)."""

    mode: Literal["eye_in_hand", "fixed"] = "eye_in_hand"
    """eye_in_hand: the camera rides on the flange; fixed: the camera is bolted to the cell."""
    translation_m: tuple[float, float, float] = (0.0, -0.06, 0.03)
    """Translation of the camera in the ee frame (eye_in_hand) or base frame (fixed), metres.
    The default is a plausible D435 mount beside the flange; replace it with your hand–eye calibration."""
    quaternion_wxyz: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    """Rotation of the camera frame (OpenCV: x right, y down, z forward) in the ee or base frame, (w, x, y, z)."""

    def transform(self) -> RigidTransform:
        """``T_ee_cam`` (eye_in_hand) or ``T_base_cam`` (fixed)."""
        to_frame = "ee" if self.mode == "eye_in_hand" else "base"
        q = np.asarray(self.quaternion_wxyz, dtype=float)
        if q.shape != (4,) or not np.all(np.isfinite(q)) or abs(np.linalg.norm(q) - 1.0) > 1e-3:
            raise InputError(
                f"hand_eye.quaternion_wxyz must be a unit quaternion (w, x, y, z), got {self.quaternion_wxyz!r}"
            )
        return RigidTransform(quat_to_matrix(q), np.asarray(self.translation_m, float), "cam", to_frame)


@dataclass
class SloshConfig:
    """Liquid slosh check and the margin the planner keeps."""

    damping_ratio: float = 0.03
    """Damping ratio ζ of the first slosh mode (water in a small glass vessel: 0.5–5%)."""
    margin_m: float = 0.005
    """Required distance between the highest wall wave and the rim, metres."""
    limit_acceleration: bool = True
    """If the planned transport would break the margin, lower its acceleration (and jerk) until it keeps it."""
    settle_s: float = 2.0
    """Seconds of liquid motion simulated after the plan ends (the wave keeps moving after the arm stops)."""


@dataclass
class ExecutionConfig:
    """Everything the planner needs."""

    limits: MotionLimits = field(default_factory=MotionLimits)
    """Cartesian velocity/acceleration/jerk limits."""
    plan: PlanConfig = field(default_factory=PlanConfig)
    """Distances and dwell times of the plan."""
    workspace: WorkspaceConfig = field(default_factory=WorkspaceConfig)
    """Reachable region and table height."""
    tool: ToolConfig = field(default_factory=ToolConfig)
    """Gripper geometry on the flange."""
    hand_eye: HandEyeConfig = field(default_factory=HandEyeConfig)
    """Camera mounting."""
    slosh: SloshConfig = field(default_factory=SloshConfig)
    """Liquid spill check."""

    def validate(self) -> None:
        self.limits.validate()
        self.plan.validate()
        self.workspace.validate()
        _positive("slosh.damping_ratio", float(self.slosh.damping_ratio), allow_zero=True)
        _positive("slosh.margin_m", float(self.slosh.margin_m), allow_zero=True)
        _positive("slosh.settle_s", float(self.slosh.settle_s), allow_zero=True)
        _positive("tool.flange_to_tcp_m", float(self.tool.flange_to_tcp_m), allow_zero=True)
