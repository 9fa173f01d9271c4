"""The MuJoCo twin as a robot: implements execution's ``Robot`` / ``PlanExecutor`` protocols.

:class:`MujocoRobot` holds one compiled world (table, bodies, gripper), drives the gripper's
mocap target along Cartesian tool poses, closes and opens the force-limited fingers, and
logs at a fixed rate the tool pose, every body's pose and velocity, the grip force, the
finger opening and which body each pad touches (:class:`SimLog`).

Convention
----------
Frame ``base`` of the plan = MuJoCo world (table top z = 0, +z up). ``T_base_tool`` is the
TCP in execution's convention (z = approach, y = closing axis, origin = grasp centre).
Simulated time is bounded (``max_sim_time_s``): nothing here can run forever.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from transgrasp.core.errors import InputError, TransGraspError
from transgrasp.core.transform import RigidTransform, matrix_to_quat, quat_to_matrix
from transgrasp.sim.bodies import SimBody
from transgrasp.sim.mjcf import (
    GRIP_ACTUATOR,
    GRIPPER_BODY,
    MOCAP_BODY,
    PAD_GEOMS,
    WorldConfig,
    build_world_xml,
    compile_world,
    warnings_of,
)

__all__ = ["MujocoRobot", "SimLog", "SimTimeExceededError", "min_jerk"]

GRIPPER_GEOMS = ("palm", "pad_left", "pad_right", "finger_left_plate", "finger_right_plate")


class SimTimeExceededError(TransGraspError):
    """The simulation reached its simulated-time bound (a plan or wait was too long)."""


def min_jerk(s: np.ndarray | float) -> np.ndarray:
    """Minimum-jerk time scaling ``10 s^3 - 15 s^4 + 6 s^5`` of ``s`` in [0, 1] (zero vel/acc at ends)."""
    s = np.clip(np.asarray(s, dtype=np.float64), 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def _slerp(q0: np.ndarray, q1: np.ndarray, u: float) -> np.ndarray:
    d = float(np.dot(q0, q1))
    if d < 0:
        q1, d = -q1, -d
    if d > 0.9995:
        q = q0 + u * (q1 - q0)
        return q / np.linalg.norm(q)
    th = np.arccos(d)
    return (np.sin((1 - u) * th) * q0 + np.sin(u * th) * q1) / np.sin(th)


def _quats_from_rotations(rotations: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations -> (N, 4) wxyz quaternions (MuJoCo's converter; fast, no validation)."""
    out = np.empty((len(rotations), 4))
    for i, R in enumerate(rotations):
        mujoco.mju_mat2Quat(out[i], np.ascontiguousarray(R).reshape(9))
    return out


@dataclass
class SimLog:
    """Time series recorded while the twin runs (one row per log tick).

    Attributes:
        times_s: (N,) simulated time.
        tool_pos_m / tool_quat: (N, 3) / (N, 4 wxyz) actual gripper TCP pose in world.
        target_pos_m: (N, 3) commanded TCP position (the plan's; the mocap target leads it by the feed-forward).
        body_pos_m / body_quat: (N, B, 3) / (N, B, 4) body-origin poses (``T_world_obj``), body order.
        com_vel_ms: (N, B, 3) world linear velocity of each body's centre of mass.
        body_angvel_rads: (N, B, 3) world angular velocity.
        grip_force_n: (N,) force of the grip actuator (= normal push of each pad once stalled).
        width_m: (N,) opening between the pad faces.
        pad_touch: (N, 2) object_id touched by (left, right) pad, -1 none, -2 table.
        gripper_table_force_n: (N,) normal force between gripper geoms and the table.
        segment: (N,) plan segment index active at each tick (-1 outside a plan).
        qpos: (N, nq) full MuJoCo state positions (for keyframe rendering).
        segment_names: plan segment names (index -> name).
        events: (time_s, text) notes (gripper commands, plan start/end).
    """

    object_ids: list[int]
    times_s: list[float] = field(default_factory=list)
    tool_pos_m: list[np.ndarray] = field(default_factory=list)
    tool_quat: list[np.ndarray] = field(default_factory=list)
    target_pos_m: list[np.ndarray] = field(default_factory=list)
    body_pos_m: list[np.ndarray] = field(default_factory=list)
    body_quat: list[np.ndarray] = field(default_factory=list)
    com_vel_ms: list[np.ndarray] = field(default_factory=list)
    body_angvel_rads: list[np.ndarray] = field(default_factory=list)
    grip_force_n: list[float] = field(default_factory=list)
    width_m: list[float] = field(default_factory=list)
    pad_touch: list[tuple[int, int]] = field(default_factory=list)
    gripper_table_force_n: list[float] = field(default_factory=list)
    segment: list[int] = field(default_factory=list)
    qpos: list[np.ndarray] = field(default_factory=list)
    segment_names: list[str] = field(default_factory=list)
    segment_times_s: list[tuple[float, float]] = field(default_factory=list)
    events: list[tuple[float, str]] = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        """The series as numpy arrays (keys as the attribute names)."""
        keys = (
            "times_s",
            "tool_pos_m",
            "tool_quat",
            "target_pos_m",
            "body_pos_m",
            "body_quat",
            "com_vel_ms",
            "body_angvel_rads",
            "grip_force_n",
            "width_m",
            "pad_touch",
            "gripper_table_force_n",
            "segment",
        )
        return {k: np.asarray(getattr(self, k)) for k in keys}

    def body_index(self, object_id: int) -> int:
        if object_id not in self.object_ids:
            raise InputError(f"object id {object_id} is not in the scene (ids: {self.object_ids})")
        return self.object_ids.index(object_id)

    def segment_window(self, name: str) -> tuple[float, float]:
        """(start, end) simulated time of a plan segment by name."""
        if name not in self.segment_names:
            raise InputError(f"segment {name!r} not in the executed plan ({self.segment_names})")
        return self.segment_times_s[self.segment_names.index(name)]


class MujocoRobot:
    """A gripper on a mocap-welded base over a table with free bodies (see :mod:`transgrasp.sim.mjcf`).

    Args:
        bodies: scene bodies at their poses.
        config: world settings (gripper stroke, pads, physics).
        log_every_steps: log one row every this many physics steps (10 -> 50 Hz at 2 ms).
        max_sim_time_s: hard bound on simulated time; exceeding it raises :class:`SimTimeExceededError`.
        close_duration_s: time a ``close_gripper`` call ramps the fingers over before holding.
        initial_tool: start pose of the TCP (fingers open); default 0.3 m above the origin pointing down.
    """

    def __init__(
        self,
        bodies: list[SimBody],
        config: WorldConfig | None = None,
        *,
        log_every_steps: int = 10,
        max_sim_time_s: float = 60.0,
        close_duration_s: float = 0.5,
        initial_tool: RigidTransform | None = None,
    ) -> None:
        self.config = config or WorldConfig()
        if not self.config.with_gripper:
            raise InputError("MujocoRobot needs a world with the gripper (WorldConfig.with_gripper=True)")
        self.bodies = list(bodies)
        self.xml = build_world_xml(self.bodies, self.config)
        self.model, self.data = compile_world(self.xml)
        m = self.model
        self.dt = float(m.opt.timestep)
        self.log_every_steps = int(log_every_steps)
        self.max_sim_time_s = float(max_sim_time_s)
        self.close_duration_s = float(close_duration_s)
        self.stroke_m = float(self.config.gripper.stroke_m)
        self.feedforward_s = 2.0 * float(self.config.gripper.weld_timeconst_s)
        self._mocap = int(m.body(MOCAP_BODY).mocapid[0])
        self._base = m.body(GRIPPER_BODY).id
        self._base_qpos = int(m.joint("gripper_free").qposadr[0])
        self._base_dof = int(m.joint("gripper_free").dofadr[0])
        self._grip = m.actuator(GRIP_ACTUATOR).id
        self._tendon = m.tendon("closure").id
        self._pads = [m.geom(n).id for n in PAD_GEOMS]
        self._gripper_geoms = {m.geom(n).id for n in GRIPPER_GEOMS}
        self._table = m.geom("table").id
        self._body_ids = [m.body(b.mjcf_name).id for b in self.bodies]
        self._geom_obj = np.full(m.ngeom, -1, dtype=np.int64)
        for b, bid in zip(self.bodies, self._body_ids, strict=True):
            self._geom_obj[m.geom_bodyid == bid] = int(b.object_id)
        self._is_gripper = np.zeros(m.ngeom, dtype=bool)
        self._is_gripper[list(self._gripper_geoms)] = True
        self.log = SimLog(object_ids=[int(b.object_id) for b in self.bodies])
        self._ramp: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
        self._segment = -1
        self._target: np.ndarray | None = None
        self._steps = 0
        self.set_grip_force(self.config.gripper.grip_force_n)
        T0 = initial_tool or RigidTransform(np.diag([1.0, -1.0, -1.0]), np.array([0.0, 0.0, 0.3]), "tool", "base")
        self.teleport_tool(T0)

    # ----------------------------------------------------------------- state
    @property
    def body_ids(self) -> list[int]:
        """MuJoCo body ids of the scene bodies (input order)."""
        return list(self._body_ids)

    @property
    def time_s(self) -> float:
        return float(self.data.time)

    def tool_pose(self) -> RigidTransform:
        """Actual ``T_base_tool`` of the gripper base (TCP)."""
        return RigidTransform(
            quat_to_matrix(self.data.xquat[self._base]), self.data.xpos[self._base].copy(), "tool", "base"
        )

    def width_m(self) -> float:
        """Current opening between the pad faces (m)."""
        return float(self.stroke_m - self.data.ten_length[self._tendon])

    def grip_force_n(self) -> float:
        """Current grip actuator force (N), >= 0 when squeezing."""
        return float(self.data.actuator_force[self._grip])

    def body_pose(self, object_id: int) -> RigidTransform:
        i = self.log.body_index(object_id)
        bid = self._body_ids[i]
        return RigidTransform(quat_to_matrix(self.data.xquat[bid]), self.data.xpos[bid].copy(), "obj", "world")

    def _contact_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        c = self.data.contact
        return c.geom, c.dist, c.efc_address

    def pad_contacts(self, contacts: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> tuple[int, int]:
        """Object id touched by (left, right) pad: -1 none, -2 table."""
        if self.data.ncon == 0:
            return -1, -1
        geom, dist, _ = contacts or self._contact_arrays()
        geom = geom[dist <= 0.0005]
        touch = [-1, -1]
        for side, pad in enumerate(self._pads):
            others = np.concatenate([geom[geom[:, 0] == pad, 1], geom[geom[:, 1] == pad, 0]])
            if others.size == 0:
                continue
            obj = self._geom_obj[others]
            hit = obj[obj >= 0]
            touch[side] = int(hit[0]) if hit.size else (-2 if np.any(others == self._table) else -1)
        return touch[0], touch[1]

    def held_object(self) -> int | None:
        """Object id squeezed between both pads, if any."""
        left, right = self.pad_contacts()
        return left if left >= 0 and left == right else None

    def _gripper_table_force(self, contacts: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> float:
        if self.data.ncon == 0:
            return 0.0
        geom, _, efc_address = contacts or self._contact_arrays()
        rows = ((geom[:, 0] == self._table) & self._is_gripper[geom[:, 1]]) | (
            (geom[:, 1] == self._table) & self._is_gripper[geom[:, 0]]
        )
        if not rows.any():
            return 0.0
        # With an elliptic cone the first row of each contact's constraint block is its normal force.
        return float(np.abs(self.data.efc_force[efc_address[rows]]).sum())

    def read_state(self) -> Any:
        """``transgrasp.execution.RobotState`` of the twin."""
        from transgrasp.execution import RobotState

        vel = self.data.qvel[self._base_dof : self._base_dof + 3].copy()
        held = self.held_object()
        return RobotState(
            time_s=self.time_s,
            T_base_tool=self.tool_pose(),
            tool_velocity_mps=vel,
            gripper_width_m=self.width_m(),
            gripper_force_n=self.grip_force_n(),
            holding=held is not None,
        )

    # --------------------------------------------------------------- control
    def set_grip_force(self, force_n: float) -> None:
        """Force limit of the grip actuator (N per pad)."""
        if not (np.isfinite(force_n) and force_n >= 0):
            raise InputError(f"grip force must be a finite number >= 0 N, got {force_n}")
        self.model.actuator_forcerange[self._grip] = (-float(force_n), float(force_n))

    def teleport_tool(self, T_base_tool: RigidTransform) -> None:
        """Place the gripper and its target at a pose instantly (before a plan starts)."""
        q = matrix_to_quat(T_base_tool.rotation)
        self.data.mocap_pos[self._mocap] = T_base_tool.translation
        self.data.mocap_quat[self._mocap] = q
        self.data.qpos[self._base_qpos : self._base_qpos + 3] = T_base_tool.translation
        self.data.qpos[self._base_qpos + 3 : self._base_qpos + 7] = q
        self.data.qvel[self._base_dof : self._base_dof + 6] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def gripper_contacts_at_rest(self) -> list[str]:
        """Names of non-gripper bodies/geoms the gripper currently penetrates (> 1 mm)."""
        hits = []
        for k in range(self.data.ncon):
            c = self.data.contact[k]
            pair = (int(c.geom1), int(c.geom2))
            if c.dist < -0.001 and (pair[0] in self._gripper_geoms) != (pair[1] in self._gripper_geoms):
                other = pair[1] if pair[0] in self._gripper_geoms else pair[0]
                hits.append(self.model.body(self.model.geom_bodyid[other]).name or self.model.geom(other).name)
        return sorted(set(hits))

    def _closure_ctrl(self) -> float:
        t0, c0, t1, c1 = self._ramp
        now = self.data.time
        if now >= t1 or t1 <= t0:
            return c1
        u = (now - t0) / (t1 - t0)
        return c0 + (c1 - c0) * (u * u * u * (10.0 - 15.0 * u + 6.0 * u * u))

    def _set_ramp(self, target_closure: float, duration_s: float) -> None:
        now = self.time_s
        self._ramp = (now, float(self.data.ten_length[self._tendon]), now + max(duration_s, self.dt), target_closure)

    def command_close(self, force_n: float, duration_s: float | None = None) -> None:
        """Start closing (non-blocking): fingers ramp shut over ``duration_s``, squeezing with ``force_n``."""
        self.set_grip_force(force_n)
        self._set_ramp(self.stroke_m, self.close_duration_s if duration_s is None else duration_s)
        self.log.events.append((self.time_s, f"close {force_n:.2f} N"))

    def command_open(self, width_m: float | None = None, duration_s: float | None = None) -> None:
        """Start opening (non-blocking) to ``width_m`` (default: the full stroke)."""
        width = self.stroke_m if width_m is None else float(width_m)
        if not 0.0 <= width <= self.stroke_m + 1e-9:
            raise InputError(
                f"gripper width {width * 1000:.1f} mm is outside the stroke 0..{self.stroke_m * 1000:.0f} mm"
            )
        self._set_ramp(self.stroke_m - width, self.close_duration_s if duration_s is None else duration_s)
        self.log.events.append((self.time_s, f"open {width * 1000:.0f} mm"))

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps, logging every ``log_every_steps``.

        While the fingers are not ramping the control is constant, so steps up to the next log tick run
        in one ``mj_step(nstep)`` call (same physics, no per-step Python).
        """
        left = int(n)
        while left > 0:
            if self.data.time >= self.max_sim_time_s:
                raise SimTimeExceededError(
                    f"simulated time reached its bound of {self.max_sim_time_s:.0f} s; "
                    "shorten the plan or raise max_sim_time_s"
                )
            ramping = self.data.time < self._ramp[2]
            self.data.ctrl[self._grip] = self._closure_ctrl()
            chunk = 1 if ramping else min(left, self.log_every_steps - self._steps % self.log_every_steps)
            mujoco.mj_step(self.model, self.data, chunk)
            self._steps += chunk
            left -= chunk
            if self._steps % self.log_every_steps == 0:
                self._log_row()

    def _log_row(self) -> None:
        d, log = self.data, self.log
        log.times_s.append(float(d.time))
        log.tool_pos_m.append(d.xpos[self._base].copy())
        log.tool_quat.append(d.xquat[self._base].copy())
        log.target_pos_m.append(np.array(self._target if self._target is not None else d.mocap_pos[self._mocap]))
        ids = self._body_ids
        log.body_pos_m.append(d.xpos[ids].copy())
        log.body_quat.append(d.xquat[ids].copy())
        # mjOBJ_BODY velocity is (angular, linear) at the body's centre of mass, world axes (flg_local=0).
        lin = np.empty((len(ids), 3))
        ang = np.empty((len(ids), 3))
        v6 = np.zeros(6)
        for i, bid in enumerate(ids):
            mujoco.mj_objectVelocity(self.model, d, mujoco.mjtObj.mjOBJ_BODY, bid, v6, 0)
            ang[i] = v6[:3]
            lin[i] = v6[3:]
        log.com_vel_ms.append(lin)
        log.body_angvel_rads.append(ang)
        log.grip_force_n.append(self.grip_force_n())
        log.width_m.append(self.width_m())
        contacts = self._contact_arrays() if d.ncon else None
        log.pad_touch.append(self.pad_contacts(contacts))
        log.gripper_table_force_n.append(self._gripper_table_force(contacts))
        log.segment.append(self._segment)
        log.qpos.append(d.qpos.copy())

    def wait(self, seconds: float) -> None:
        """Let the world run with the current commands for ``seconds``."""
        self.step(round(max(seconds, 0.0) / self.dt))

    def move_to(self, T_base_tool: RigidTransform, *, duration_s: float | None = None) -> None:
        """Straight-line Cartesian move (minimum-jerk timing, slerped orientation), blocking."""
        if T_base_tool.to_frame != "base":
            raise InputError(f"move_to needs T_base_tool (to_frame 'base'), got to_frame {T_base_tool.to_frame!r}")
        p0 = self.data.mocap_pos[self._mocap].copy()
        q0 = self.data.mocap_quat[self._mocap].copy()
        p1 = T_base_tool.translation
        q1 = matrix_to_quat(T_base_tool.rotation)
        if duration_s is None:
            ang = 2 * np.arccos(min(1.0, abs(float(np.dot(q0, q1)))))
            duration_s = max(0.2, float(np.linalg.norm(p1 - p0)) / 0.2, ang / 1.0)
        n = max(1, round(duration_s / self.dt))
        for k in range(1, n + 1):
            sk = k / n
            u = float(min_jerk(sk))
            du = 30.0 * sk * sk * (1.0 - sk) ** 2 / duration_s  # d(min_jerk)/dt
            self._target = p0 + u * (p1 - p0)
            self.data.mocap_pos[self._mocap] = self._target + self.feedforward_s * du * (p1 - p0)
            self.data.mocap_quat[self._mocap] = _slerp(q0, q1, u)
            self.step()
        self._target = None

    def open_gripper(self, width_m: float | None = None) -> None:
        """Open to ``width_m`` (default full stroke) and wait until done (blocking)."""
        self.command_open(width_m)
        self.wait(self.close_duration_s + 0.1)

    def close_gripper(self, force_n: float) -> None:
        """Close with the force limit ``force_n`` (N per pad) and wait until stalled (blocking)."""
        self.command_close(force_n)
        self.wait(self.close_duration_s + 0.2)

    # ------------------------------------------------------------------ plans
    def execute(self, plan: Any) -> None:
        """Follow an execution ``Plan``'s dense trajectory step by step, applying its gripper commands on time.

        The plan's t = 0 is mapped to the current simulated time; its first pose should be where
        the tool is (call :meth:`teleport_tool` with ``plan.sample(0)[0]`` before a trial).
        """
        samples = plan.dense(dt_s=self.dt)
        t_plan = np.asarray(samples.times_s, dtype=np.float64)
        if t_plan.size == 0:
            raise InputError("the plan has no samples")
        if self.time_s + float(t_plan[-1]) > self.max_sim_time_s:
            raise SimTimeExceededError(
                f"plan lasts {t_plan[-1]:.1f} s, more than the {self.max_sim_time_s:.0f} s simulated-time bound"
            )
        t0 = self.time_s
        log = self.log
        log.segment_names = [s.name for s in plan.segments]
        log.segment_times_s = [(t0 + s.t_start_s, t0 + s.t_start_s + s.duration_s) for s in plan.segments]
        log.events.append((t0, "plan start"))
        commands = sorted(plan.gripper_commands, key=lambda c: c.time_s)
        ci = 0
        seg_idx = np.asarray(samples.segment_index)
        rotations = np.array(samples.rotations, dtype=np.float64)
        seg_idx = np.asarray(samples.segment_index)
        bad = ~np.isfinite(rotations).all(axis=(1, 2))
        for k in np.unique(seg_idx[bad]):
            # A constant-orientation segment must give its own rotation; some planners return NaN there
            # (near-identity slerp); anything else non-finite is a broken plan.
            seg = plan.segments[int(k)]
            R0, R1 = seg.T_base_tool_start.rotation, seg.T_base_tool_end.rotation
            if not np.allclose(R0, R1, atol=1e-9):
                raise InputError(f"plan segment {seg.name!r} has non-finite tool rotations; the plan is broken")
            rotations[bad & (seg_idx == k)] = R0
        quats = _quats_from_rotations(rotations)
        # Velocity feed-forward: a weld of time constant τ (critically damped) trails a target moving at v by
        # about 2τ·v (10 mm at 0.5 m/s for τ = 10 ms); leading the target by that much removes the lag.
        lead_s = self.feedforward_s
        plan_pos = np.asarray(samples.positions_m)
        pos = plan_pos + lead_s * np.asarray(samples.velocities_mps)
        close_seg = {s.name: s.duration_s for s in plan.segments}
        i = 0
        while i < t_plan.size:
            while ci < len(commands) and commands[ci].time_s <= t_plan[i] + 1e-9:
                c = commands[ci]
                # Ramp the fingers over 70% of the dwell so the force has built up before it ends.
                dur = 0.7 * close_seg.get(c.segment, self.close_duration_s)
                if c.action == "close":
                    force = self.config.gripper.grip_force_n if c.force_n is None else float(c.force_n)
                    self.command_close(force, duration_s=dur)
                else:
                    self.command_open(c.width_m, duration_s=dur)
                ci += 1
            # Consecutive samples with the same target (dwells) and no gripper command between them run as one stretch.
            j = i + 1
            t_next_cmd = commands[ci].time_s if ci < len(commands) else np.inf
            while (
                j < t_plan.size
                and seg_idx[j] == seg_idx[i]
                and t_plan[j] < t_next_cmd - 1e-9
                and np.array_equal(pos[j], pos[i])
                and np.array_equal(quats[j], quats[i])
            ):
                j += 1
            self._segment = int(seg_idx[i])
            self.data.mocap_pos[self._mocap] = pos[i]
            self._target = plan_pos[i]
            self.data.mocap_quat[self._mocap] = quats[i]
            n = round((t0 + t_plan[j - 1] - self.time_s) / self.dt)
            self.step(max(n, 1) if i else max(n, 0))
            i = j
        self._segment = -1
        self._target = None
        log.events.append((self.time_s, "plan end"))

    def warnings(self) -> dict[str, int]:
        """MuJoCo warning counters so far."""
        return warnings_of(self.data)
