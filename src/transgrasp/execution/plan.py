"""Pick–lift–hold–transport–place plans for the tool (TCP): named, timed Cartesian segments.

Convention
----------
All poses are ``T_base_tool`` (tool frame as in :mod:`transgrasp.execution.frames`: z = approach,
y = closing axis). Base z is up. Each segment is a straight line between two tool poses, traversed
rest to rest under the path limits of :class:`~transgrasp.execution.config.MotionLimits`
(velocity, acceleration, jerk along the line; the angular limits bound the slerp rate). The
orientation is interpolated (slerp, in step with the position) only on ``pre_grasp`` (from the
robot's start pose) and ``approach``; from ``close`` to ``retreat`` the tool keeps the grasp
orientation exactly, so an upright vessel is carried upright.

Segments, in order: ``pre_grasp`` (move from ``start`` to the pre-grasp pose, or a settle dwell
there), ``approach`` (along the approach to the grasp pose, at most ``plan.approach_velocity_mps``),
``close`` (dwell, close command), ``lift`` (base +z), ``hold`` (dwell), ``transport`` (horizontal),
``lower`` (base −z, to the place height), ``release`` (dwell, open command), ``retreat`` (along −approach).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform, matrix_to_axis_angle
from transgrasp.execution.config import ExecutionConfig, MotionLimits
from transgrasp.execution.frames import grasp_to_tool
from transgrasp.execution.slosh import SloshCheck, VesselLike, check_spill, largest_safe_value, vessel_slosh_geometry
from transgrasp.execution.trajectory import PiecewiseProfile, dwell, ruckig_rest_to_rest, trapezoid_rest_to_rest

__all__ = [
    "SEGMENT_NAMES",
    "GripperCommand",
    "LiquidSpec",
    "Plan",
    "PlanSamples",
    "Segment",
    "UnreachablePlanError",
    "plan_pick_and_place",
    "rotations_slerp",
    "rotations_to_quats",
]

SEGMENT_NAMES = ("pre_grasp", "approach", "close", "lift", "hold", "transport", "lower", "release", "retreat")
HELD_SEGMENTS = ("lift", "hold", "transport", "lower")
"""Segments during which the vessel moves with the tool (between the close and the open command)."""

Profile = Literal["ruckig", "trapezoid"]


class UnreachablePlanError(InputError):
    """A plan leaves the workspace (below the table, out of reach); the message names the segment and the fix."""


def _rodrigues(axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations about one unit ``axis`` by ``angles`` (N,)."""
    k = axis / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    s = np.sin(angles)[:, None, None]
    c = np.cos(angles)[:, None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def _rotation_angle_axis(R0: np.ndarray, R1: np.ndarray) -> tuple[np.ndarray, float]:
    """Axis (in R0's frame) and angle of ``R0ᵀ R1``; ``(+z, 0)`` for equal orientations.

    Through the quaternion (:func:`transgrasp.core.transform.matrix_to_axis_angle`), which stays
    exact near 0 and π where ``arccos`` of the trace loses the axis.
    """
    axis, angle = matrix_to_axis_angle(R0.T @ R1)
    if angle < 1e-9:
        return np.array([0.0, 0.0, 1.0]), 0.0
    return axis, angle


def rotations_slerp(R0: np.ndarray, R1: np.ndarray, fractions: np.ndarray) -> np.ndarray:
    """Geodesic interpolation (slerp) ``R0 exp(f log(R0ᵀ R1))`` for fractions (N,) in [0, 1] -> (N, 3, 3)."""
    f = np.asarray(fractions, dtype=np.float64).reshape(-1)
    axis, angle = _rotation_angle_axis(R0, R1)
    if angle == 0.0:
        return np.broadcast_to(R0, (f.size, 3, 3)).copy()
    return R0 @ _rodrigues(axis, f * angle)


def rotations_to_quats(R: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations -> (N, 4) quaternions (w, x, y, z) with w >= 0 (vectorised Shepperd's method).

    Same result as ``core.transform.matrix_to_quat`` row by row, without a Python loop over N.
    """
    R = np.asarray(R, dtype=np.float64).reshape(-1, 3, 3)
    m00, m11, m22 = R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]
    trace = m00 + m11 + m22
    case = np.argmax(np.stack([trace, m00, m11, m22], axis=1), axis=1)
    q = np.zeros((R.shape[0], 4))
    # Each case divides by the largest of 4w², 4x², 4y², 4z², so no branch divides by a small number.
    for k in range(4):
        sel = case == k
        if not np.any(sel):
            continue
        r = R[sel]
        if k == 0:
            s = 2.0 * np.sqrt(1.0 + trace[sel])
            q[sel] = np.stack([0.25 * s, (r[:, 2, 1] - r[:, 1, 2]) / s, (r[:, 0, 2] - r[:, 2, 0]) / s,
                               (r[:, 1, 0] - r[:, 0, 1]) / s], axis=1)
        elif k == 1:
            s = 2.0 * np.sqrt(np.maximum(1.0 + r[:, 0, 0] - r[:, 1, 1] - r[:, 2, 2], 1e-300))
            q[sel] = np.stack([(r[:, 2, 1] - r[:, 1, 2]) / s, 0.25 * s, (r[:, 0, 1] + r[:, 1, 0]) / s,
                               (r[:, 0, 2] + r[:, 2, 0]) / s], axis=1)
        elif k == 2:
            s = 2.0 * np.sqrt(np.maximum(1.0 + r[:, 1, 1] - r[:, 0, 0] - r[:, 2, 2], 1e-300))
            q[sel] = np.stack([(r[:, 0, 2] - r[:, 2, 0]) / s, (r[:, 0, 1] + r[:, 1, 0]) / s, 0.25 * s,
                               (r[:, 1, 2] + r[:, 2, 1]) / s], axis=1)
        else:
            s = 2.0 * np.sqrt(np.maximum(1.0 + r[:, 2, 2] - r[:, 0, 0] - r[:, 1, 1], 1e-300))
            q[sel] = np.stack([(r[:, 1, 0] - r[:, 0, 1]) / s, (r[:, 0, 2] + r[:, 2, 0]) / s,
                               (r[:, 1, 2] + r[:, 2, 1]) / s, 0.25 * s], axis=1)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return np.where(q[:, :1] < 0, -q, q)


@dataclass(frozen=True)
class Segment:
    """One named piece of a plan: a straight tool motion (or a dwell) with its time law.

    Attributes:
        name: one of :data:`SEGMENT_NAMES`.
        t_start_s: start time within the plan, s.
        T_base_tool_start, T_base_tool_end: tool poses at its ends.
        law: time law of the fraction ``u`` from 0 to 1 (a dwell stays at 0).
        kind: "move" or "dwell".
        limits: the limits this segment was timed with (the transport's may be lowered for the liquid).
    """

    name: str
    t_start_s: float
    T_base_tool_start: RigidTransform
    T_base_tool_end: RigidTransform
    law: PiecewiseProfile
    kind: Literal["move", "dwell"]
    limits: MotionLimits

    @property
    def duration_s(self) -> float:
        return self.law.duration_s

    @property
    def t_end_s(self) -> float:
        return self.t_start_s + self.law.duration_s

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(self.T_base_tool_end.translation - self.T_base_tool_start.translation))

    def evaluate(self, t_local_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Positions (N,3), velocities (N,3), accelerations (N,3), jerks (N,3) and rotations (N,3,3) at local times."""
        t = np.asarray(t_local_s, dtype=np.float64).reshape(-1)
        p0 = self.T_base_tool_start.translation
        d = self.T_base_tool_end.translation - p0
        u, du, ddu, dddu = self.law.evaluate(t)
        if self.kind == "dwell":
            u = np.zeros_like(t)
            du, ddu, dddu = u, u, u
        pos = p0 + u[:, None] * d
        rot = rotations_slerp(self.T_base_tool_start.rotation, self.T_base_tool_end.rotation, u)
        return pos, du[:, None] * d, ddu[:, None] * d, dddu[:, None] * d, rot


@dataclass(frozen=True)
class GripperCommand:
    """A gripper command at ``time_s`` (plan time); ``segment`` is the segment it starts."""

    time_s: float
    action: Literal["open", "close"]
    segment: str
    force_n: float | None = None
    width_m: float | None = None


@dataclass(frozen=True)
class PlanSamples:
    """A plan sampled at a fixed step.

    Attributes:
        times_s: (N,) from 0 to the plan's duration (last sample exactly at the end).
        positions_m: (N, 3) TCP positions, base frame.
        velocities_mps, accelerations_mps2, jerks_mps3: (N, 3) TCP derivatives, base frame.
        rotations: (N, 3, 3) ``R_base_tool``; ``quaternions_wxyz``: (N, 4) the same, w >= 0.
        segment_index: (N,) index into ``segment_names`` of the segment each sample lies in.
        segment_names: the plan's segment names.
    """

    times_s: np.ndarray
    positions_m: np.ndarray
    velocities_mps: np.ndarray
    accelerations_mps2: np.ndarray
    jerks_mps3: np.ndarray
    rotations: np.ndarray
    segment_index: np.ndarray
    segment_names: tuple[str, ...]

    @property
    def quaternions_wxyz(self) -> np.ndarray:
        """(N, 4) unit quaternions (w, x, y, z), w >= 0, of ``rotations``."""
        return rotations_to_quats(self.rotations)

    @property
    def orientations(self) -> np.ndarray:
        """Alias of ``rotations`` (N, 3, 3)."""
        return self.rotations

    def in_segments(self, names: tuple[str, ...] | list[str]) -> np.ndarray:
        """(N,) bool: samples inside any of the named segments."""
        idx = [self.segment_names.index(n) for n in names if n in self.segment_names]
        return np.isin(self.segment_index, idx)


@dataclass(frozen=True)
class LiquidSpec:
    """The liquid the planner must not spill: surface radius, depth and freeboard (metres)."""

    radius_m: float
    fill_height_m: float
    freeboard_m: float

    @classmethod
    def from_vessel(cls, vessel: VesselLike, fill: float) -> LiquidSpec:
        return cls(*vessel_slosh_geometry(vessel, fill))


@dataclass
class Plan:
    """A timed plan of the tool; see the module docstring for the segments and conventions."""

    segments: list[Segment]
    gripper_commands: list[GripperCommand]
    T_base_grasp: RigidTransform
    profile: str
    config: ExecutionConfig
    slosh: SloshCheck | None = None
    requested_transport_acceleration_mps2: float | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def duration_s(self) -> float:
        return self.segments[-1].t_end_s

    @property
    def segment_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.segments)

    def segment(self, name: str) -> Segment:
        for s in self.segments:
            if s.name == name:
                return s
        raise InputError(f"plan has no segment {name!r}; segments are {list(self.segment_names)}")

    @property
    def waypoints(self) -> dict[str, RigidTransform]:
        """Tool pose at the end of each segment, by segment name."""
        return {s.name: s.T_base_tool_end for s in self.segments}

    @property
    def transport_acceleration_mps2(self) -> float:
        return self.segment("transport").limits.max_acceleration_mps2

    def _locate(self, t: np.ndarray) -> np.ndarray:
        starts = np.array([s.t_start_s for s in self.segments])
        return np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.segments) - 1)

    def sample(self, t_s: float) -> tuple[RigidTransform, np.ndarray, np.ndarray]:
        """``(T_base_tool, linear velocity (3,) m/s, linear acceleration (3,) m/s²)`` at plan time ``t_s``.

        Times before 0 or after the end give the first or last pose at rest.
        """
        if not np.isfinite(t_s):
            raise InputError(f"plan time must be finite, got {t_s!r}")
        t = float(np.clip(t_s, 0.0, self.duration_s))
        seg = self.segments[int(self._locate(np.array([t]))[0])]
        pos, vel, acc, _, rot = seg.evaluate(np.array([t - seg.t_start_s]))
        if t_s > self.duration_s:
            vel, acc = np.zeros_like(vel), np.zeros_like(acc)
        return RigidTransform(rot[0], pos[0], from_frame="tool", to_frame="base"), vel[0], acc[0]

    def dense(self, dt_s: float = 0.002) -> PlanSamples:
        """The plan sampled every ``dt_s`` seconds (plus a final sample at the exact end)."""
        if not np.isfinite(dt_s) or dt_s <= 0:
            raise InputError(f"dt_s must be > 0 s, got {dt_s!r}")
        n = int(np.floor(self.duration_s / dt_s + 1e-9)) + 1
        t = dt_s * np.arange(n)
        if self.duration_s - t[-1] > 1e-9:
            t = np.append(t, self.duration_s)
        seg_idx = self._locate(t)
        N = t.size
        pos, vel, acc, jerk = (np.zeros((N, 3)) for _ in range(4))
        rot = np.zeros((N, 3, 3))
        for i, seg in enumerate(self.segments):
            sel = seg_idx == i
            if not np.any(sel):
                continue
            p, v, a, j, r = seg.evaluate(t[sel] - seg.t_start_s)
            pos[sel], vel[sel], acc[sel], jerk[sel], rot[sel] = p, v, a, j, r
        return PlanSamples(t, pos, vel, acc, jerk, rot, seg_idx, self.segment_names)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary: segments with times and end poses, gripper commands, slosh verdict."""
        return {
            "profile": self.profile,
            "duration_s": self.duration_s,
            "T_base_grasp": self.T_base_grasp.to_dict(),
            "segments": [
                {
                    "name": s.name,
                    "kind": s.kind,
                    "t_start_s": s.t_start_s,
                    "duration_s": s.duration_s,
                    "length_m": s.length_m,
                    "max_velocity_mps": s.limits.max_velocity_mps,
                    "max_acceleration_mps2": s.limits.max_acceleration_mps2,
                    "max_jerk_mps3": s.limits.max_jerk_mps3,
                    "T_base_tool_end": s.T_base_tool_end.matrix.tolist(),
                }
                for s in self.segments
            ],
            "gripper_commands": [
                {"time_s": c.time_s, "action": c.action, "segment": c.segment, "force_n": c.force_n,
                 "width_m": c.width_m}
                for c in self.gripper_commands
            ],
            "requested_transport_acceleration_mps2": self.requested_transport_acceleration_mps2,
            "transport_acceleration_mps2": self.transport_acceleration_mps2,
            "slosh": None if self.slosh is None else self.slosh.to_dict(),
            "notes": list(self.notes),
        }


# --------------------------------------------------------------------------- building


def _time_law(
    T0: RigidTransform, T1: RigidTransform, limits: MotionLimits, profile: Profile
) -> tuple[PiecewiseProfile, Literal["move", "dwell"]]:
    """Law of the fraction u ∈ [0, 1] for a straight move with slerp in step, under path and angular limits."""
    length = float(np.linalg.norm(T1.translation - T0.translation))
    _, angle = _rotation_angle_axis(T0.rotation, T1.rotation)
    if length < 1e-9 and angle < 1e-9:
        return dwell(0.0), "dwell"
    # Scale each limit to the fraction u: |dp/dt| = L du/dt <= v, |dθ/dt| = Θ du/dt <= ω, and so on.
    def bound(lin: float, ang: float) -> float:
        return min(lin / length if length > 1e-9 else np.inf, ang / angle if angle > 1e-9 else np.inf)

    v = bound(limits.max_velocity_mps, limits.max_angular_velocity_radps)
    a = bound(limits.max_acceleration_mps2, limits.max_angular_acceleration_radps2)
    if profile == "ruckig":
        j = bound(limits.max_jerk_mps3, limits.max_angular_jerk_radps3)
        return ruckig_rest_to_rest(1.0, v, a, j), "move"
    return trapezoid_rest_to_rest(1.0, v, a), "move"


def _translated(T: RigidTransform, offset: np.ndarray) -> RigidTransform:
    return RigidTransform(T.rotation, T.translation + offset, from_frame=T.from_frame, to_frame=T.to_frame)


def _check_workspace(samples: PlanSamples, cfg: ExecutionConfig, grasp_depth_m: float) -> None:
    ws = cfg.workspace
    names = samples.segment_names
    fingertips = samples.positions_m + grasp_depth_m * samples.rotations[:, :, 2]
    low = fingertips[:, 2] - (ws.table_height_m + ws.min_clearance_m)
    if low.min() < -1e-6:
        i = int(np.argmin(low))
        raise UnreachablePlanError(
            f"segment {names[samples.segment_index[i]]!r} at t={samples.times_s[i]:.2f} s puts the fingertips "
            f"{-low[i] * 1e3:.1f} mm below the table (z={fingertips[i, 2]:.3f} m, table {ws.table_height_m:.3f} m "
            f"+ clearance {ws.min_clearance_m:.3f} m); check T_base_grasp (is the grasp below the table?), "
            "workspace.table_height_m or plan.place_clearance_m"
        )
    rel = samples.positions_m - np.asarray(ws.base_position_m, dtype=float)
    reach = np.linalg.norm(rel, axis=1)
    if reach.max() > ws.max_reach_m + 1e-9:
        i = int(np.argmax(reach))
        raise UnreachablePlanError(
            f"segment {names[samples.segment_index[i]]!r} at t={samples.times_s[i]:.2f} s needs the TCP "
            f"{reach[i]:.3f} m from the shoulder, beyond workspace.max_reach_m={ws.max_reach_m:.3f} m; "
            "pick a closer object, shorten plan.lift_m / plan.transport_m, or change its direction"
        )
    radial = np.linalg.norm(rel[:, :2], axis=1)
    if radial.min() < ws.min_reach_m - 1e-9:
        i = int(np.argmin(radial))
        raise UnreachablePlanError(
            f"segment {names[samples.segment_index[i]]!r} at t={samples.times_s[i]:.2f} s passes "
            f"{radial[i]:.3f} m from the arm's base axis, inside workspace.min_reach_m={ws.min_reach_m:.3f} m; "
            "change plan.transport_direction_base or the place position"
        )


def _build(
    T_base_tool_grasp: RigidTransform,
    cfg: ExecutionConfig,
    start: RigidTransform | None,
    profile: Profile,
    place_position_base: np.ndarray | None,
    transport_limits: MotionLimits,
) -> tuple[list[Segment], list[GripperCommand]]:
    pc = cfg.plan
    approach = T_base_tool_grasp.rotation[:, 2]
    T_pre = _translated(T_base_tool_grasp, -pc.pregrasp_distance_m * approach)
    T_top = _translated(T_base_tool_grasp, np.array([0.0, 0.0, pc.lift_m]))
    if place_position_base is None:
        d = np.asarray(pc.transport_direction_base, dtype=float)
        d = d / np.linalg.norm(d)
        offset = pc.transport_m * np.array([d[0], d[1], 0.0])
        T_over = _translated(T_top, offset)
        T_place = _translated(T_base_tool_grasp, offset + np.array([0.0, 0.0, pc.place_clearance_m]))
    else:
        place = np.asarray(place_position_base, dtype=float)
        T_over = RigidTransform(T_top.rotation, np.array([place[0], place[1], T_top.translation[2]]), "tool", "base")
        T_place = RigidTransform(T_top.rotation, place + np.array([0.0, 0.0, pc.place_clearance_m]), "tool", "base")
        if place[2] + pc.place_clearance_m > T_top.translation[2]:
            raise UnreachablePlanError(
                f"place height {place[2]:.3f} m is above the lift height {T_top.translation[2]:.3f} m; "
                "raise plan.lift_m or lower the place position"
            )
    T_retreat = _translated(T_place, -pc.retreat_m * approach)

    segments: list[Segment] = []
    t = 0.0

    def add(name: str, T0: RigidTransform, T1: RigidTransform, dwell_s: float | None = None,
            limits: MotionLimits = cfg.limits) -> None:
        nonlocal t
        if dwell_s is None:
            law, kind = _time_law(T0, T1, limits, profile)
        else:
            law, kind = dwell(dwell_s), "dwell"
        segments.append(Segment(name, t, T0, T1, law, kind, limits))
        t += law.duration_s

    if start is None:
        add("pre_grasp", T_pre, T_pre, dwell_s=pc.settle_s)
    else:
        add("pre_grasp", start, T_pre)
    approach_limits = replace(
        cfg.limits, max_velocity_mps=min(cfg.limits.max_velocity_mps, pc.approach_velocity_mps)
    )
    add("approach", T_pre, T_base_tool_grasp, limits=approach_limits)
    add("close", T_base_tool_grasp, T_base_tool_grasp, dwell_s=pc.close_s)
    add("lift", T_base_tool_grasp, T_top)
    add("hold", T_top, T_top, dwell_s=pc.hold_s)
    add("transport", T_top, T_over, limits=transport_limits)
    add("lower", T_over, T_place)
    add("release", T_place, T_place, dwell_s=pc.release_s)
    add("retreat", T_place, T_retreat)

    by_name = {s.name: s for s in segments}
    commands = [
        GripperCommand(0.0, "open", "pre_grasp", width_m=pc.open_width_m),
        GripperCommand(by_name["close"].t_start_s, "close", "close", force_n=pc.grip_force_n),
        GripperCommand(by_name["release"].t_start_s, "open", "release", width_m=pc.open_width_m),
    ]
    return segments, commands


def _plan_slosh(plan: Plan, liquid: LiquidSpec, dt_s: float = 0.002) -> SloshCheck:
    """Slosh along the planned trajectory: the vessel moves with the tool from close to release, upright at the pick."""
    samples = plan.dense(dt_s)
    held = samples.in_segments(HELD_SEGMENTS)
    accel = np.where(held[:, None], samples.accelerations_mps2, 0.0)
    # The vessel stands upright at the pick: its axis is base z at the close, carried by the tool's rotation.
    R_close = plan.segment("close").T_base_tool_end.rotation
    axis_tool = R_close.T @ np.array([0.0, 0.0, 1.0])
    axis_base = np.einsum("nij,j->ni", samples.rotations, axis_tool)
    axis_base[~held] = np.array([0.0, 0.0, 1.0])
    sc = plan.config.slosh
    return check_spill(
        samples.times_s, accel, liquid.radius_m, liquid.fill_height_m, liquid.freeboard_m,
        container_axis_base=axis_base, damping_ratio=sc.damping_ratio, settle_s=sc.settle_s,
        required_margin_m=sc.margin_m,
    )


def plan_pick_and_place(
    T_base_grasp: RigidTransform,
    cfg: ExecutionConfig | None = None,
    *,
    start: RigidTransform | None = None,
    profile: Profile = "ruckig",
    grasp_depth_m: float = 0.02,
    place_position_base: np.ndarray | None = None,
    vessel: VesselLike | None = None,
    fill: float | None = None,
    liquid: LiquidSpec | None = None,
) -> Plan:
    """Plan pre-grasp → approach → close → lift → hold → transport → lower → release → retreat.

    Args:
        T_base_grasp: the grasp pose in the base frame (``from_frame="grasp"``, ``to_frame="base"``),
            e.g. from :func:`transgrasp.execution.frames.base_grasp`.
        cfg: limits, distances, workspace, slosh settings; defaults to ``ExecutionConfig()``.
        start: current tool pose ``T_base_tool``; given, ``pre_grasp`` moves from it (with slerp);
            otherwise ``pre_grasp`` is a settle dwell at the pre-grasp pose.
        profile: "ruckig" (jerk-limited, time-optimal) or "trapezoid" (velocity/acceleration only).
        grasp_depth_m: finger depth beyond the grasp centre along the approach (``Grasp.depth``), used
            to keep the fingertips above the table.
        place_position_base: (3,) TCP position at the end of ``lower`` (before the clearance is added);
            default: the pick position moved ``plan.transport_m`` along ``plan.transport_direction_base``.
        vessel, fill: a vessel (``inner_radius_at``, ``liquid_height_m``, ``height_m``) and its fill
            fraction; or ``liquid``: the same as a :class:`LiquidSpec`. Given either, the plan is
            slosh-checked and, if ``cfg.slosh.limit_acceleration``, the transport acceleration (and its
            jerk, in proportion) is lowered until the wall wave keeps ``cfg.slosh.margin_m`` below the rim.
            The vessel is taken to stand upright at the pick and to move with the tool from the end
            of ``close`` to the start of ``release`` (vertical motion does not excite the slosh mode).

    Returns:
        :class:`Plan`.

    Raises:
        InputError: bad limits/config, wrong frames of ``T_base_grasp``/``start``, a liquid whose
            freeboard is below the margin even at rest.
        UnreachablePlanError: a sample of the plan puts the fingertips below the table or the TCP
            outside the reach annulus of ``cfg.workspace``.
    """
    cfg = ExecutionConfig() if cfg is None else cfg
    cfg.validate()
    if profile not in ("ruckig", "trapezoid"):
        raise InputError(f"profile must be 'ruckig' or 'trapezoid', got {profile!r}")
    if not isinstance(T_base_grasp, RigidTransform):
        raise InputError(f"T_base_grasp must be a RigidTransform, got {type(T_base_grasp).__name__}")
    if (T_base_grasp.from_frame, T_base_grasp.to_frame) != ("grasp", "base"):
        raise InputError(
            f"T_base_grasp must map 'grasp' to 'base', got {T_base_grasp.name}; "
            "compose it with frames.base_grasp / T_base_grasp_eye_in_hand first"
        )
    if start is not None and (start.from_frame, start.to_frame) != ("tool", "base"):
        raise InputError(f"start must be a T_base_tool pose, got {start.name}")
    if not np.isfinite(grasp_depth_m) or grasp_depth_m < 0:
        raise InputError(f"grasp_depth_m must be >= 0, got {grasp_depth_m!r}")
    if place_position_base is not None:
        place = np.asarray(place_position_base, dtype=float)
        if place.shape != (3,) or not np.all(np.isfinite(place)):
            raise InputError(f"place_position_base must be a finite (3,) point in the base frame, got {place!r}")
    if vessel is not None:
        if fill is None:
            raise InputError("a vessel was given without its fill fraction; pass fill=0..1")
        if liquid is not None:
            raise InputError("give either vessel+fill or liquid, not both")
        liquid = LiquidSpec.from_vessel(vessel, fill)

    T_base_tool_grasp = grasp_to_tool(T_base_grasp)

    def build(transport_limits: MotionLimits) -> Plan:
        segments, commands = _build(T_base_tool_grasp, cfg, start, profile, place_position_base, transport_limits)
        return Plan(segments, commands, T_base_grasp, profile, cfg,
                    requested_transport_acceleration_mps2=cfg.limits.max_acceleration_mps2)

    plan = build(cfg.limits)
    _check_workspace(plan.dense(0.01), cfg, grasp_depth_m)
    if liquid is None:
        return plan

    if liquid.freeboard_m < cfg.slosh.margin_m:
        raise InputError(
            f"the liquid surface is {liquid.freeboard_m * 1e3:.1f} mm below the rim, less than the required "
            f"slosh margin {cfg.slosh.margin_m * 1e3:.1f} mm: the vessel is too full to carry; "
            "lower the fill or slosh.margin_m"
        )
    check = _plan_slosh(plan, liquid)
    if check.keeps_margin or not cfg.slosh.limit_acceleration:
        plan.slosh = check
        return plan

    a0 = cfg.limits.max_acceleration_mps2

    def limited(a: float) -> MotionLimits:
        # Lower the jerk in proportion so the acceleration ramp time stays the same.
        return replace(cfg.limits, max_acceleration_mps2=a, max_jerk_mps3=cfg.limits.max_jerk_mps3 * a / a0)

    def margin(a: float) -> float:
        return _plan_slosh(build(limited(a)), liquid).margin_m

    a_safe = largest_safe_value(margin, a0, cfg.slosh.margin_m)
    if a_safe <= 0.0:
        raise InputError(
            f"no transport acceleration down to {a0 * 1e-3:.4f} m/s^2 keeps the slosh margin "
            f"{cfg.slosh.margin_m * 1e3:.1f} mm (the lift/lower alone disturb the surface); lower the fill"
        )
    plan = build(limited(a_safe))
    plan.slosh = _plan_slosh(plan, liquid)
    plan.notes.append(
        f"transport acceleration lowered from {a0:.3f} to {a_safe:.3f} m/s^2 to keep the slosh margin "
        f"{cfg.slosh.margin_m * 1e3:.1f} mm (margin now {plan.slosh.margin_m * 1e3:.1f} mm)"
    )
    return plan
