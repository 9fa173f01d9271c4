"""Physical settling of a scene: drop bodies onto the table and let MuJoCo bring them to rest.

The scene composer (:mod:`transgrasp.synth`) places vessels and distractors roughly, then
calls :func:`settle_bodies` so that nothing interpenetrates or floats in the rendered frame
and the same poses load into the grasp twin.

Convention
----------
World frame: table top is z = 0, +z up; poses are ``T_world_obj`` (``obj`` -> ``world``).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from transgrasp.core.errors import InputError, TransGraspError
from transgrasp.core.transform import RigidTransform, quat_to_matrix
from transgrasp.sim.bodies import SimBody
from transgrasp.sim.mjcf import WorldConfig, build_world_xml, compile_world, warnings_of

__all__ = ["SettleError", "SettleResult", "body_poses", "penetrations", "settle", "settle_bodies"]


class SettleError(TransGraspError):
    """The bodies did not come to rest within the time limit, or ended interpenetrating."""


@dataclass(frozen=True)
class SettleResult:
    """Outcome of :func:`settle`.

    Attributes:
        poses: final ``T_world_obj`` per body, in input order.
        at_rest: per body, linear speed < ``rest_speed_ms`` and angular < ``rest_angular_rads``.
        on_table: per body, its lowest point is not below the table top (False when it fell off).
        supported: per body, it touches the table or another body (nothing floats).
        max_penetration_m: deepest contact penetration among bodies and table at the end (>= 0).
        sim_time_s: simulated seconds used.
        settled: all bodies at rest and supported, penetration below tolerance.
        warnings: MuJoCo warning counters (empty when clean).
    """

    poses: list[RigidTransform]
    at_rest: list[bool]
    on_table: list[bool]
    supported: list[bool]
    max_penetration_m: float
    sim_time_s: float
    settled: bool
    warnings: dict[str, int]


def body_poses(model: mujoco.MjModel, data: mujoco.MjData, bodies: list[SimBody]) -> list[RigidTransform]:
    """Current ``T_world_obj`` of each body from MuJoCo state."""
    out = []
    for b in bodies:
        bid = model.body(b.mjcf_name).id
        R = quat_to_matrix(data.xquat[bid])
        out.append(RigidTransform(R, data.xpos[bid].copy(), from_frame="obj", to_frame="world"))
    return out


def penetrations(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """Penetration depths (m, >= 0) of all active contacts in ``data`` (MuJoCo dist < 0)."""
    if data.ncon == 0:
        return np.zeros(0)
    dist = np.array([data.contact[i].dist for i in range(data.ncon)])
    return np.clip(-dist, 0.0, None)


def _lift_above_table(bodies: list[SimBody], clearance_m: float) -> list[SimBody]:
    out = []
    for b in bodies:
        z_min = float(b.vertices_world()[:, 2].min())
        if z_min < clearance_m:
            T = b.T_world_obj
            shifted = RigidTransform(
                T.rotation,
                T.translation + np.array([0.0, 0.0, clearance_m - z_min]),
                from_frame="obj",
                to_frame="world",
            )
            b = b.with_pose(shifted)
        out.append(b)
    return out


def _speeds(model: mujoco.MjModel, data: mujoco.MjData, bodies: list[SimBody]) -> tuple[np.ndarray, np.ndarray]:
    lin, ang = [], []
    for b in bodies:
        j = model.joint(f"{b.mjcf_name}_free")
        v = data.qvel[j.dofadr[0] : j.dofadr[0] + 6]
        lin.append(np.linalg.norm(v[:3]))
        ang.append(np.linalg.norm(v[3:]))
    return np.array(lin), np.array(ang)


def settle(
    bodies: list[SimBody],
    *,
    seconds: float = 3.0,
    config: WorldConfig | None = None,
    lift_to_table: bool = True,
    rest_speed_ms: float = 0.002,
    rest_angular_rads: float = 0.05,
    rest_hold_s: float = 0.2,
    max_penetration_m: float = 0.001,
) -> SettleResult:
    """Simulate ``bodies`` on the table (no gripper) until all are at rest or ``seconds`` pass.

    Args:
        bodies: bodies at their initial poses (may hover: they fall). Bodies that start below
            the table top are first lifted to 1 mm above it when ``lift_to_table``.
        seconds: simulated-time limit (bounded: the call never hangs).
        rest_speed_ms / rest_angular_rads: thresholds for "at rest".
        rest_hold_s: all bodies must stay at rest this long before stopping early.
        max_penetration_m: tolerance on the final contact penetration.
    Raises:
        InputError: no bodies, ``seconds`` <= 0, or bodies that start interpenetrating one
            another by more than 2 mm (MuJoCo would blast them apart).
    """
    if not bodies:
        raise InputError("settle needs at least one body")
    if not seconds > 0:
        raise InputError(f"seconds must be > 0, got {seconds}")
    cfg = config or WorldConfig()
    cfg = WorldConfig(physics=cfg.physics, gripper=cfg.gripper, table=cfg.table, with_gripper=False, with_visual=False)
    if lift_to_table:
        bodies = _lift_above_table(bodies, 0.001)
    model, data = compile_world(build_world_xml(bodies, cfg, model_name="settle"))
    pen = penetrations(model, data)
    if pen.size and pen.max() > 0.002:
        i = int(np.argmax(pen))
        c = data.contact[i]
        b1 = model.body(model.geom_bodyid[c.geom1]).name
        b2 = model.body(model.geom_bodyid[c.geom2]).name
        raise InputError(
            f"bodies {b1!r} and {b2!r} start interpenetrating by {pen.max() * 1000:.1f} mm; "
            "place them apart (or higher, they fall) before settling"
        )
    dt = model.opt.timestep
    n_max = int(np.ceil(seconds / dt))
    hold_steps = max(1, round(rest_hold_s / dt))
    calm = 0
    step = 0
    for step in range(1, n_max + 1):
        mujoco.mj_step(model, data)
        if step % 10 == 0:
            lin, ang = _speeds(model, data, bodies)
            calm = calm + 10 if (np.all(lin < rest_speed_ms) and np.all(ang < rest_angular_rads)) else 0
            if calm >= hold_steps and step * dt > 0.1:
                break
    mujoco.mj_forward(model, data)
    lin, ang = _speeds(model, data, bodies)
    at_rest = [bool(a and b) for a, b in zip(lin < rest_speed_ms, ang < rest_angular_rads, strict=True)]
    supported = [False] * len(bodies)
    body_index = {model.body(b.mjcf_name).id: i for i, b in enumerate(bodies)}
    for k in range(data.ncon):
        c = data.contact[k]
        if c.dist > 0.0005:
            continue
        for g in (c.geom1, c.geom2):
            bi = body_index.get(int(model.geom_bodyid[g]))
            if bi is not None:
                supported[bi] = True
    poses = body_poses(model, data, bodies)
    # Off the table means its lowest point dropped below the table top (towards the floor).
    on_table = [bool(b.with_pose(T).vertices_world()[:, 2].min() > -0.005) for b, T in zip(bodies, poses, strict=True)]
    pen = penetrations(model, data)
    max_pen = float(pen.max()) if pen.size else 0.0
    warns = warnings_of(data)
    settled = all(at_rest) and all(supported) and max_pen <= max_penetration_m and not warns
    return SettleResult(poses, at_rest, on_table, supported, max_pen, step * dt, settled, warns)


def settle_bodies(
    bodies: list[SimBody], seconds: float = 3.0, *, config: WorldConfig | None = None, allow_fall_off: bool = False
) -> list[RigidTransform]:
    """Settle ``bodies`` on the table and return their resting ``T_world_obj`` poses (input order).

    Deterministic: MuJoCo gives the same result for the same input (no seed is needed; randomise
    the initial poses instead).

    Raises:
        SettleError: a body is still moving after ``seconds``, floats, ends interpenetrating
            another, MuJoCo warned, or (unless ``allow_fall_off``) a body fell off the table.
    """
    res = settle(bodies, seconds=seconds, config=config)
    problems = []
    for b, rest, sup, on in zip(bodies, res.at_rest, res.supported, res.on_table, strict=True):
        if not rest:
            problems.append(f"{b.mjcf_name} still moving")
        if not sup:
            problems.append(f"{b.mjcf_name} has no support")
        if not on and not allow_fall_off:
            problems.append(f"{b.mjcf_name} fell off the table")
    if res.max_penetration_m > 0.001:
        problems.append(f"penetration {res.max_penetration_m * 1000:.2f} mm")
    if res.warnings:
        problems.append(f"MuJoCo warnings {res.warnings}")
    if problems:
        raise SettleError(
            f"scene did not settle within {seconds:.1f} s simulated: "
            + "; ".join(problems)
            + " — give the bodies more room or more seconds"
        )
    return res.poses
