"""Success criteria of a pick–transport–place trial, measured from the twin's log.

The paper (Sec. IV-D) counts a trial as a success only when every stage succeeds:

* **perception** — the body squeezed between the pads after the lift is the intended one;
* **grasp** — lifted (to ≥ ``min_lift_fraction`` of the planned lift) and held through the hold
  with the object's slip in the hand ≤ ``grasp_slip_mm`` and no drop;
* **transport** — still held after the horizontal move, moved ≥ ``min_transport_fraction`` of it,
  extra slip ≤ ``transport_slip_mm``;
* **placement** — released upright (tilt ≤ ``place_tilt_deg``; a vessel that was lying: put down lying, its
  axis' elevation changed by at most that) and still for ``still_window_s``
  (speed, angular speed and drift below thresholds);
* **liquid** — for a filled vessel, no spill by execution's slosh model fed with the *executed*
  vessel trajectory (CoM acceleration and axis from the twin).

Slip is the displacement of the object's CoM expressed in the tool frame, measured from the end
of the closing (grasp established) — so rigid motion with the hand is not slip. The threshold is
≥ 2 mm because MuJoCo's soft contacts creep ≈ 0.1 mm/s under a held grasp (ARCHITECTURE.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.core.transform import quat_to_matrix
from transgrasp.sim.bodies import SimBody
from transgrasp.sim.robot import SimLog

__all__ = [
    "STAGES",
    "CriteriaConfig",
    "StageResult",
    "TrialEvaluation",
    "evaluate_trial",
    "executed_acceleration",
    "tilt_deg",
]

STAGES = ("perception", "grasp", "transport", "placement", "liquid")


@dataclass
class CriteriaConfig:
    grasp_slip_mm: float = 3.0
    """Max slip of the object in the hand from grasp closure to the end of the hold (mm); ≥ 2 mm (creep)."""
    transport_slip_mm: float = 3.0
    """Max extra slip during the transport segment (mm)."""
    min_lift_fraction: float = 0.8
    """The object must rise by at least this fraction of the planned lift height."""
    min_transport_fraction: float = 0.8
    """The object must move horizontally by at least this fraction of the planned transport."""
    place_tilt_deg: float = 10.0
    """Max tilt of the vessel axis from vertical after release (deg)."""
    still_window_s: float = 1.0
    """Window at the end of the trial over which the placed object must be still (s)."""
    still_speed_ms: float = 0.005
    """Max CoM speed in the still window (m/s)."""
    still_angular_rads: float = 0.1
    """Max angular speed in the still window (rad/s)."""
    still_drift_mm: float = 2.0
    """Max CoM drift across the still window (mm)."""
    table_force_n: float = 15.0
    """Gripper pressing on the table harder than this during approach/close is a collision (N)."""
    neighbour_push_mm: float = 20.0
    """Another object pushed further than this by the gripper is a collision (mm)."""
    liquid_required_margin_m: float = 0.0
    """Required freeboard left at the peak slosh elevation (m)."""
    slosh_damping_ratio: float = 0.03
    """Damping ratio of the first slosh mode passed to the slosh model."""
    slosh_step_s: float = 0.002
    """Time step the executed trajectory is resampled to for the slosh model (s)."""


@dataclass
class StageResult:
    """Outcome of one stage: ``ok`` and, when not, the reason in words."""

    stage: str
    ok: bool
    reason: str = ""
    values: dict[str, float] = field(default_factory=dict)


@dataclass
class TrialEvaluation:
    """All stages of one trial plus the headline numbers of the issue's schema."""

    stages: list[StageResult]
    slip_mm: float
    max_tilt_deg: float
    spill_margin_m: float | None
    held_object_id: int | None

    @property
    def success(self) -> bool:
        return all(s.ok for s in self.stages)

    @property
    def failed_stage(self) -> str | None:
        for s in self.stages:
            if not s.ok:
                return s.stage
        return None

    @property
    def reason(self) -> str:
        for s in self.stages:
            if not s.ok:
                return s.reason
        return ""

    def to_dict(self) -> dict[str, Any]:
        return {
            "success": self.success,
            "failed_stage": self.failed_stage,
            "reason": self.reason,
            "slip_mm": self.slip_mm,
            "max_tilt_deg": self.max_tilt_deg,
            "spill_margin_m": self.spill_margin_m,
            "held_object_id": self.held_object_id,
            "stages": [{"stage": s.stage, "ok": s.ok, "reason": s.reason, **s.values} for s in self.stages],
        }


def tilt_deg(quats_wxyz: np.ndarray) -> np.ndarray:
    """Angle (deg) between each body's +z axis and world +z; ``quats_wxyz`` (..., 4).

    The world z component of the body's z axis is ``R[2, 2] = 1 - 2 (x² + y²)`` for a unit quaternion.
    """
    q = np.asarray(quats_wxyz, dtype=np.float64)
    x, y = q[..., 1], q[..., 2]
    zz = 1.0 - 2.0 * (x * x + y * y) / np.sum(q * q, axis=-1)
    return np.degrees(np.arccos(np.clip(zz, -1.0, 1.0)))


def tilt_from_rest_deg(quats_wxyz: np.ndarray) -> np.ndarray:
    """Tilt (deg) of a body over a trial, relative to how it rests at the first sample.

    A vessel that starts upright (axis within 45° of vertical): its axis' angle from vertical, as
    :func:`tilt_deg`. One that starts lying: how far its axis' elevation above the horizontal changed (it must
    be carried and put down lying; turning about the vertical is no tilt).
    """
    tilts = tilt_deg(quats_wxyz)
    if tilts.size == 0 or tilts.reshape(-1)[0] < 45.0:
        return tilts
    elevation = 90.0 - tilts
    return np.abs(elevation - elevation.reshape(-1)[0])


def _axes_z(quats_wxyz: np.ndarray) -> np.ndarray:
    return np.stack([quat_to_matrix(q)[:, 2] for q in quats_wxyz])


def executed_acceleration(times_s: np.ndarray, vel_ms: np.ndarray, smooth_s: float = 0.02) -> np.ndarray:
    """CoM acceleration (N, 3) from logged velocities by central differences, box-smoothed over ``smooth_s``.

    Contact impulses make raw differences spiky; the slosh mode (a few Hz) is unaffected by a 20 ms window.
    """
    t = np.asarray(times_s, dtype=np.float64)
    v = np.asarray(vel_ms, dtype=np.float64)
    if t.size < 3:
        return np.zeros_like(v)
    acc = np.gradient(v, t, axis=0)
    dt = float(np.median(np.diff(t)))
    k = max(1, round(smooth_s / dt))
    if k > 1:
        kernel = np.ones(k) / k
        pad = np.pad(acc, ((k // 2, k - 1 - k // 2), (0, 0)), mode="edge")
        acc = np.stack([np.convolve(pad[:, j], kernel, mode="valid") for j in range(pad.shape[1])], axis=1)
    return acc


def _in_tool(tool_pos: np.ndarray, tool_quat: np.ndarray, p_world: np.ndarray) -> np.ndarray:
    out = np.empty_like(p_world)
    for i in range(len(p_world)):
        R = quat_to_matrix(tool_quat[i])
        out[i] = R.T @ (p_world[i] - tool_pos[i])
    return out


def _first_index_at(times: np.ndarray, t: float) -> int:
    return min(int(np.searchsorted(times, t - 1e-9)), len(times) - 1)


def evaluate_trial(
    log: SimLog,
    bodies: list[SimBody],
    target_id: int,
    cfg: CriteriaConfig | None = None,
    *,
    planned_lift_m: float,
    planned_transport_m: float,
) -> TrialEvaluation:
    """Judge every stage of an executed pick–transport–place from the log (see module docstring).

    Args:
        log: the robot's log; its plan segments must include close, lift, hold, transport, release.
        bodies: scene bodies (log order), for CoM offsets and liquid geometry.
        target_id: the intended object.
        planned_lift_m / planned_transport_m: the plan's lift height and transport distance.
    """
    cfg = cfg or CriteriaConfig()
    a = log.arrays()
    t = a["times_s"]
    i_obj = log.body_index(target_id)
    body = bodies[i_obj]
    pos = a["body_pos_m"][:, i_obj]
    quat = a["body_quat"][:, i_obj]
    com_w = np.stack([p + quat_to_matrix(q) @ body.com_obj for p, q in zip(pos, quat, strict=True)])
    touch = a["pad_touch"]
    close_end = log.segment_window("close")[1]
    _lift_start, lift_end = log.segment_window("lift")
    hold_end = log.segment_window("hold")[1]
    tr_start, tr_end = log.segment_window("transport")
    rel_start = log.segment_window("release")[0]
    rel_end = log.segment_window("release")[1]
    i_close = _first_index_at(t, close_end)
    i_lift_end = _first_index_at(t, lift_end)
    i_hold = _first_index_at(t, hold_end)
    i_tr0 = _first_index_at(t, tr_start)
    i_tr1 = _first_index_at(t, tr_end)
    i_rel = _first_index_at(t, rel_start)
    com_tool = _in_tool(a["tool_pos_m"], a["tool_quat"], com_w)
    slip = np.linalg.norm(com_tool - com_tool[i_close], axis=1) * 1000.0
    tilts = tilt_from_rest_deg(quat)
    carry = slice(i_close, i_rel + 1)
    slip_carry = float(slip[carry].max()) if i_rel >= i_close else float("nan")
    max_tilt = float(tilts[i_close:].max())
    stages: list[StageResult] = []

    # perception: which body is between the pads after the lift
    held_ids = [int(x) for x in touch[i_lift_end] if x >= 0]
    held = held_ids[0] if len(held_ids) == 2 and held_ids[0] == held_ids[1] else None
    z_all = a["body_pos_m"][:, :, 2]
    lifted_others = [
        oid
        for j, oid in enumerate(log.object_ids)
        if oid != target_id and z_all[i_lift_end, j] - z_all[i_close, j] > 0.05
    ]
    if held is not None and held != target_id:
        stages.append(StageResult("perception", False, f"grasped object {held} instead of object {target_id}"))
    elif lifted_others:
        stages.append(
            StageResult("perception", False, f"lifted object(s) {lifted_others} instead of object {target_id}")
        )
    else:
        stages.append(StageResult("perception", True))

    # grasp: contact, no table collision, lifted, held through the hold, slip small
    table_f = a["gripper_table_force_n"][: i_close + 1]
    rise = float(com_w[i_hold, 2] - com_w[i_close, 2])
    slip_hold = float(slip[i_close : i_hold + 1].max())
    held_hold = bool(np.all(touch[i_lift_end : i_hold + 1] == target_id))
    values = {"rise_m": rise, "slip_hold_mm": slip_hold, "width_at_close_mm": float(a["width_m"][i_close] * 1000)}
    pushed = _neighbour_push(a["body_pos_m"], log.object_ids, target_id, 0, i_close, cfg.neighbour_push_mm)
    if table_f.size and table_f.max() > cfg.table_force_n:
        stages.append(
            StageResult(
                "grasp",
                False,
                f"gripper pressed on the table with {table_f.max():.1f} N before lifting (colliding approach)",
                values,
            )
        )
    elif pushed is not None:
        stages.append(
            StageResult(
                "grasp",
                False,
                f"gripper pushed object {pushed[0]} by {pushed[1]:.0f} mm during the approach (colliding approach)",
                values,
            )
        )
    elif not (touch[i_close] == target_id).all():
        stages.append(
            StageResult(
                "grasp",
                False,
                f"pads not both on object {target_id} after closing (touching {touch[i_close].tolist()}; -1 = nothing)",
                values,
            )
        )
    elif rise < cfg.min_lift_fraction * planned_lift_m or not held_hold:
        stages.append(
            StageResult(
                "grasp",
                False,
                f"object dropped or slid out during lift/hold (rose {rise * 100:.1f} cm "
                f"of {planned_lift_m * 100:.0f} cm)",
                values,
            )
        )
    elif slip_hold > cfg.grasp_slip_mm:
        stages.append(
            StageResult(
                "grasp",
                False,
                f"slip in hand {slip_hold:.1f} mm > {cfg.grasp_slip_mm:.1f} mm during lift and hold",
                values,
            )
        )
    else:
        stages.append(StageResult("grasp", True, values=values))

    # transport
    horiz = float(np.linalg.norm(com_w[i_tr1, :2] - com_w[i_tr0, :2]))
    slip_tr = float(np.linalg.norm(com_tool[i_tr1] - com_tool[i_tr0]) * 1000.0)
    held_tr = bool(np.all(touch[i_tr0 : i_tr1 + 1] == target_id))
    values = {"moved_m": horiz, "slip_transport_mm": slip_tr}
    if not held_tr:
        stages.append(StageResult("transport", False, "object lost from the hand during transport", values))
    elif horiz < cfg.min_transport_fraction * planned_transport_m:
        stages.append(
            StageResult(
                "transport",
                False,
                f"object moved {horiz * 100:.1f} cm of the planned {planned_transport_m * 100:.0f} cm",
                values,
            )
        )
    elif slip_tr > cfg.transport_slip_mm:
        stages.append(
            StageResult(
                "transport", False, f"slip {slip_tr:.1f} mm during transport > {cfg.transport_slip_mm:.1f} mm", values
            )
        )
    else:
        stages.append(StageResult("transport", True, values=values))

    # placement: upright and still over the last window, pads off the object
    i_win = _first_index_at(t, t[-1] - cfg.still_window_s)
    speed = np.linalg.norm(a["com_vel_ms"][i_win:, i_obj], axis=1)
    omega = np.linalg.norm(a["body_angvel_rads"][i_win:, i_obj], axis=1)
    drift = float(np.linalg.norm(com_w[-1] - com_w[i_win]) * 1000.0)
    final_tilt = float(tilts[-1])
    values = {
        "final_tilt_deg": final_tilt,
        "max_speed_ms": float(speed.max()),
        "drift_mm": drift,
        "final_height_m": float(pos[-1, 2]),
    }
    if t[-1] - rel_end < cfg.still_window_s - 1e-6:
        stages.append(StageResult("placement", False, "trial ended before the still window after release", values))
    elif (touch[-1] == target_id).any():
        stages.append(StageResult("placement", False, "object still stuck to a pad after release", values))
    elif final_tilt > cfg.place_tilt_deg:
        stages.append(
            StageResult(
                "placement", False, f"placed tilted {final_tilt:.1f}° > {cfg.place_tilt_deg:.0f}° (tipped over)", values
            )
        )
    elif speed.max() > cfg.still_speed_ms or omega.max() > cfg.still_angular_rads or drift > cfg.still_drift_mm:
        stages.append(
            StageResult(
                "placement",
                False,
                f"not still after release (speed {speed.max() * 1000:.0f} mm/s, drift {drift:.1f} mm)",
                values,
            )
        )
    else:
        stages.append(StageResult("placement", True, values=values))

    # liquid: slosh model on the executed trajectory while carried
    margin: float | None = None
    if body.fill_fraction > 0 and body.liquid_depth_m > 0 and body.liquid_radius_m > 0:
        from transgrasp.execution.slosh import check_spill

        i0, i1 = i_close, max(i_rel, i_close + 3)
        acc = executed_acceleration(t[i0:i1], a["com_vel_ms"][i0:i1, i_obj])
        # The slosh model wants a step well below the slosh period (~0.1 s for small vessels): resample the
        # logged series (50 Hz) linearly to the physics step.
        t_fine = np.arange(t[i0], t[i1 - 1], cfg.slosh_step_s)
        acc_fine = np.stack([np.interp(t_fine, t[i0:i1], acc[:, j]) for j in range(3)], axis=1)
        axes = _axes_z(quat[i0:i1])
        axes_fine = np.stack([np.interp(t_fine, t[i0:i1], axes[:, j]) for j in range(3)], axis=1)
        axes_fine /= np.linalg.norm(axes_fine, axis=1, keepdims=True)
        upright = float(axes[:, 2].min()) > np.cos(np.radians(80.0))
        try:
            if not upright:
                raise InputError("the vessel's axis leaned more than 80° from vertical while carried")
            check = check_spill(
                t_fine,
                acc_fine,
                body.liquid_radius_m,
                body.liquid_depth_m,
                body.freeboard_m,
                container_axis_base=axes_fine,
                damping_ratio=cfg.slosh_damping_ratio,
                required_margin_m=cfg.liquid_required_margin_m,
            )
        except InputError as exc:
            # Free fall or a vessel on its side: there is no free surface left to track; the liquid is lost.
            stages.append(StageResult("liquid", False, f"liquid lost: {exc}"))
        else:
            margin = float(check.margin_m)
            values = {
                "margin_m": margin,
                "max_elevation_m": float(check.max_elevation_m),
                "peak_accel_ms2": float(np.linalg.norm(acc[:, :2], axis=1).max()),
            }
            if check.spilled:
                stages.append(
                    StageResult("liquid", False, f"slosh reaches the rim (margin {margin * 1000:.1f} mm)", values)
                )
            else:
                stages.append(StageResult("liquid", True, values=values))
    else:
        stages.append(StageResult("liquid", True, "empty vessel: no liquid to spill"))
    return TrialEvaluation(stages, slip_carry, max_tilt, margin, held)


def _neighbour_push(
    body_pos: np.ndarray, object_ids: list[int], target_id: int, i0: int, i1: int, limit_mm: float = 20.0
) -> tuple[int, float] | None:
    worst: tuple[int, float] | None = None
    for j, oid in enumerate(object_ids):
        if oid == target_id:
            continue
        d = float(np.linalg.norm(body_pos[i1, j, :2] - body_pos[i0, j, :2]) * 1000.0)
        if d > limit_mm and (worst is None or d > worst[1]):
            worst = (oid, d)
    return worst
