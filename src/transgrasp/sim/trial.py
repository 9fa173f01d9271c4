"""One pick–transport–place trial in the twin: plan (execution), execute (MuJoCo), judge (criteria).

:func:`run_trial` takes the scene's bodies, the intended object and a grasp pose in the base
(= world) frame, plans with :func:`transgrasp.execution.plan_pick_and_place`, runs the plan on a
fresh :class:`~transgrasp.sim.robot.MujocoRobot` and returns a :class:`TrialOutcome` whose
evaluation names the failed stage. Infeasible inputs (a grasp wider than the stroke, an
unreachable plan, a gripper that starts inside something) become failed trials with a reason,
never a hang: simulated time is bounded.

Convention
----------
``T_base_grasp``: graspnetAPI grasp frame (x approach, y closing, z height, origin between the
fingers) in the base frame; base = MuJoCo world (table top z = 0).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform
from transgrasp.execution import ExecutionConfig, LiquidSpec, Plan, UnreachablePlanError, plan_pick_and_place
from transgrasp.execution.config import WorkspaceConfig
from transgrasp.sim.bodies import SimBody
from transgrasp.sim.criteria import CriteriaConfig, StageResult, TrialEvaluation, evaluate_trial
from transgrasp.sim.mjcf import WorldConfig
from transgrasp.sim.robot import MujocoRobot, SimLog, SimTimeExceededError

__all__ = ["TrialConfig", "TrialOutcome", "default_execution_config", "run_trial"]


def default_execution_config() -> ExecutionConfig:
    """Execution settings of the twin's trials: the arm's shoulder 0.45 m behind the bench origin."""
    return ExecutionConfig(workspace=WorkspaceConfig(base_position_m=(-0.45, 0.0, 0.0)))


@dataclass
class TrialConfig:
    world: WorldConfig = field(default_factory=WorldConfig)
    """MuJoCo world: physics, gripper, table."""
    execution: ExecutionConfig = field(default_factory=default_execution_config)
    """Planner settings (limits, lift/hold/transport, workspace, slosh margin)."""
    criteria: CriteriaConfig = field(default_factory=CriteriaConfig)
    """Success thresholds."""
    settle_after_s: float = 1.5
    """Simulated time after the plan ends, for the placement still window (s)."""
    max_sim_time_s: float = 40.0
    """Hard bound on simulated time per trial (s)."""
    log_every_steps: int = 10
    """Log one row every this many physics steps (10 = 50 Hz: 10x the slosh mode, enough for slip and tilt)."""
    grip_force_n: float = 10.0
    """Grip force limit per pad (N) when a trial does not set one: gentle for glass (a 0.9 kg full 500 ml
    beaker needs m(g+a)/(2μ) ≈ 6 N), so grasps far from the centroid show their torque as slip."""
    free_place: bool = True
    """In a scene with other bodies, place at the transport distance in the first direction (from the plan's)
    where the vessel's footprint is clear of every other body, instead of blindly along the plan's direction."""
    slosh_check_plan: bool = True
    """Pass the vessel's liquid to the planner so it slosh-checks (and may slow) the transport."""


@dataclass
class TrialOutcome:
    """Result of :func:`run_trial`.

    Attributes:
        evaluation: stage-by-stage judgement (``.success``, ``.failed_stage``, ``.reason``).
        plan: the executed plan (None when planning failed).
        log: the twin's log (None when nothing was simulated).
        sim_time_s / wall_time_s: simulated and wall-clock seconds.
        warnings: MuJoCo warning counters (empty when clean).
        robot: the robot (for rendering keyframes), None when nothing was simulated.
    """

    evaluation: TrialEvaluation
    plan: Plan | None
    log: SimLog | None
    sim_time_s: float
    wall_time_s: float
    warnings: dict[str, int]
    robot: MujocoRobot | None = None

    @property
    def success(self) -> bool:
        return self.evaluation.success

    def to_record(self) -> dict[str, Any]:
        """The trial fields of the issue's ``trials.json`` schema (plus reason and timings)."""
        e = self.evaluation
        return {
            "success": bool(e.success),
            "failed_stage": e.failed_stage,
            "reason": e.reason,
            "slip_mm": _finite_or_none(e.slip_mm),
            "max_tilt_deg": _finite_or_none(e.max_tilt_deg),
            "spill_margin_m": e.spill_margin_m,
            "held_object_id": e.held_object_id,
            "stages": e.to_dict()["stages"],
            "sim_time_s": self.sim_time_s,
            "wall_time_s": self.wall_time_s,
            "mujoco_warnings": self.warnings,
        }

    @classmethod
    def from_record(cls, record: dict[str, Any]) -> TrialOutcome:
        """The outcome a :meth:`to_record` dict describes (without plan, log and robot; a resumed run's
        finished trials): ``TrialOutcome.from_record(r).to_record() == r``."""
        stages = [
            StageResult(s["stage"], bool(s["ok"]), s["reason"], {k: v for k, v in s.items() if k not in _STAGE_KEYS})
            for s in record["stages"]
        ]
        evaluation = TrialEvaluation(
            stages,
            _nan_if_none(record["slip_mm"]),
            _nan_if_none(record["max_tilt_deg"]),
            record["spill_margin_m"],
            record["held_object_id"],
        )
        return cls(evaluation, None, None, record["sim_time_s"], record["wall_time_s"], dict(record["mujoco_warnings"]))


_STAGE_KEYS = ("stage", "ok", "reason")


def _finite_or_none(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def _nan_if_none(x: float | None) -> float:
    return float("nan") if x is None else x


def _failed(stage: str, reason: str, t0: float, plan: Plan | None = None) -> TrialOutcome:
    ev = TrialEvaluation([StageResult(stage, False, reason)], float("nan"), float("nan"), None, None)
    return TrialOutcome(ev, plan, None, 0.0, time.perf_counter() - t0, {})


def footprint(body: SimBody) -> tuple[np.ndarray, float]:
    """(xy centre (2,), radius) of a body's footprint on the table: the disc around its collision vertices."""
    v = body.vertices_world()[:, :2]
    centre = 0.5 * (v.min(axis=0) + v.max(axis=0))
    return centre, float(np.linalg.norm(v - centre, axis=1).max())


def choose_place_position(
    bodies: list[SimBody],
    target_id: int,
    T_base_grasp: RigidTransform,
    distance_m: float,
    direction_xy: tuple[float, float] = (0.0, 1.0),
    clearance_m: float = 0.01,
    n_directions: int = 16,
) -> np.ndarray | None:
    """TCP place position ``distance_m`` from the pick whose target footprint is clear of every other body.

    Directions are tried starting from ``direction_xy`` and turning both ways; None when all are blocked.
    """
    ids = [int(b.object_id) for b in bodies]
    target = bodies[ids.index(int(target_id))]
    c_t, r_t = footprint(target)
    others = [footprint(b) for b in bodies if int(b.object_id) != int(target_id)]
    base = np.arctan2(direction_xy[1], direction_xy[0])
    steps = [0] + [s * k for k in range(1, n_directions // 2 + 1) for s in (1, -1)]
    for k in steps[:n_directions]:
        ang = base + 2 * np.pi * k / n_directions
        offset = distance_m * np.array([np.cos(ang), np.sin(ang)])
        c_new = c_t + offset
        if all(np.linalg.norm(c_new - c) > r + r_t + clearance_m for c, r in others):
            return np.array([*(T_base_grasp.translation[:2] + offset), T_base_grasp.translation[2]])
    return None


def liquid_spec(body: SimBody) -> LiquidSpec | None:
    """The planner's liquid description of a filled body (None when empty)."""
    if body.fill_fraction <= 0 or body.liquid_depth_m <= 0 or body.liquid_radius_m <= 0:
        return None
    return LiquidSpec(radius_m=body.liquid_radius_m, fill_height_m=body.liquid_depth_m, freeboard_m=body.freeboard_m)


def run_trial(
    bodies: list[SimBody],
    target_id: int,
    T_base_grasp: RigidTransform,
    *,
    width_m: float,
    depth_m: float = 0.02,
    grip_force_n: float | None = None,
    config: TrialConfig | None = None,
    place_position_base: np.ndarray | None = None,
    keep_robot: bool = False,
) -> TrialOutcome:
    """Plan and execute one pick–transport–place of ``target_id`` with a grasp, and judge it.

    Args:
        bodies: the scene (settled poses).
        target_id: the intended object's id (must be one of the bodies).
        T_base_grasp: grasp pose (``grasp`` -> ``base``).
        width_m: the grasp's opening width (graspnetAPI ``width``); wider than the stroke fails.
        depth_m: finger depth beyond the grasp centre (graspnetAPI ``depth``).
        grip_force_n: force limit per pad; default ``config.grip_force_n``.
        keep_robot: keep the robot in the outcome (for rendering keyframes).
    Raises:
        InputError: ``target_id`` is not in the scene, or malformed poses.
    """
    cfg = config or TrialConfig()
    t0 = time.perf_counter()
    ids = [int(b.object_id) for b in bodies]
    if int(target_id) not in ids:
        raise InputError(f"object id {target_id} is not in the scene (ids: {ids}); pick one of them")
    if (T_base_grasp.from_frame, T_base_grasp.to_frame) != ("grasp", "base"):
        raise InputError(f"T_base_grasp must map 'grasp' to 'base', got {T_base_grasp.name}")
    stroke = cfg.world.gripper.stroke_m
    if not np.isfinite(width_m) or width_m <= 0:
        return _failed("grasp", f"grasp width {width_m!r} m is not a positive number", t0)
    if width_m > stroke:
        return _failed(
            "grasp", f"grasp width {width_m * 1000:.0f} mm exceeds the gripper stroke {stroke * 1000:.0f} mm", t0
        )
    body = bodies[ids.index(int(target_id))]
    if place_position_base is None and cfg.free_place and len(bodies) > 1:
        pc = cfg.execution.plan
        place_position_base = choose_place_position(
            bodies, int(target_id), T_base_grasp, pc.transport_m, pc.transport_direction_base
        )
        if place_position_base is None:
            return _failed("transport", f"no free spot {pc.transport_m * 100:.0f} cm from the pick to place it", t0)
    from dataclasses import replace

    force = cfg.grip_force_n if grip_force_n is None else float(grip_force_n)
    exec_cfg = replace(cfg.execution, plan=replace(cfg.execution.plan, grip_force_n=force))
    try:
        plan = plan_pick_and_place(
            T_base_grasp,
            exec_cfg,
            grasp_depth_m=depth_m,
            place_position_base=place_position_base,
            liquid=liquid_spec(body) if cfg.slosh_check_plan else None,
        )
    except UnreachablePlanError as exc:
        return _failed("grasp", f"unreachable plan: {exc}", t0)
    except InputError as exc:
        stage = "liquid" if "liquid" in str(exc) or "slosh" in str(exc) else "grasp"
        return _failed(stage, f"no plan: {exc}", t0)
    if plan.duration_s + cfg.settle_after_s > cfg.max_sim_time_s:
        return _failed(
            "grasp",
            f"plan lasts {plan.duration_s:.1f} s; with the {cfg.settle_after_s:.1f} s settle it "
            f"exceeds the {cfg.max_sim_time_s:.0f} s simulated-time bound",
            t0,
            plan,
        )
    world = replace(cfg.world, gripper=replace(cfg.world.gripper, tip_depth_m=float(depth_m)))
    T_start = plan.segments[0].T_base_tool_start
    robot = MujocoRobot(
        bodies, world, log_every_steps=cfg.log_every_steps, max_sim_time_s=cfg.max_sim_time_s, initial_tool=T_start
    )
    hits = robot.gripper_contacts_at_rest()
    if hits:
        return _failed("grasp", f"colliding plan: at the pre-grasp pose the gripper is inside {hits}", t0, plan)
    try:
        robot.execute(plan)
        robot.wait(cfg.settle_after_s)
    except SimTimeExceededError as exc:
        return _failed("grasp", str(exc), t0, plan)
    pc = exec_cfg.plan
    planned_transport = (
        float(np.linalg.norm(np.asarray(place_position_base)[:2] - T_base_grasp.translation[:2]))
        if place_position_base is not None
        else pc.transport_m
    )
    evaluation = evaluate_trial(
        robot.log, bodies, int(target_id), cfg.criteria, planned_lift_m=pc.lift_m, planned_transport_m=planned_transport
    )
    return TrialOutcome(
        evaluation,
        plan,
        robot.log,
        robot.time_s,
        time.perf_counter() - t0,
        robot.warnings(),
        robot if keep_robot else None,
    )
