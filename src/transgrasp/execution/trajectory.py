"""Rest-to-rest 1-D time laws: jerk-limited (ruckig) and trapezoidal, evaluated vectorised.

Every straight segment of a plan moves a path parameter from 0 to its length at rest at both
ends; a :class:`PiecewiseProfile` holds the law as constant-jerk phases, so positions, velocities,
accelerations and jerks at any array of times come from one vectorised polynomial evaluation
(ruckig's own ``Trajectory.at_time`` is a per-sample Python call).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ruckig import InputParameter, Result, Ruckig, RuckigError, Trajectory

from transgrasp.core.errors import InputError

__all__ = ["PiecewiseProfile", "dwell", "ruckig_rest_to_rest", "trapezoid_rest_to_rest"]


@dataclass(frozen=True)
class PiecewiseProfile:
    """A 1-D time law made of constant-jerk phases.

    Attributes:
        phase_start_s: (K,) start time of each phase, from 0.
        p0, v0, a0: (K,) position (any unit u), velocity (u/s), acceleration (u/s²) at each phase start.
        jerk: (K,) constant jerk of each phase (u/s³).
        duration_s: total duration; after it the law holds its final position at rest.
    """

    phase_start_s: np.ndarray
    p0: np.ndarray
    v0: np.ndarray
    a0: np.ndarray
    jerk: np.ndarray
    duration_s: float

    def evaluate(self, t_s: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration and jerk at times ``t_s`` (any shape), clamped to [0, duration]."""
        t = np.clip(np.asarray(t_s, dtype=np.float64), 0.0, self.duration_s)
        k = np.clip(np.searchsorted(self.phase_start_s, t, side="right") - 1, 0, len(self.phase_start_s) - 1)
        tau = t - self.phase_start_s[k]
        j, a, v, p = self.jerk[k], self.a0[k], self.v0[k], self.p0[k]
        pos = p + v * tau + a * tau**2 / 2 + j * tau**3 / 6
        vel = v + a * tau + j * tau**2 / 2
        acc = a + j * tau
        end = np.asarray(t_s, dtype=np.float64) >= self.duration_s
        # Past the end the law is at rest (phases end at exactly zero velocity/acceleration up to rounding).
        vel = np.where(end, 0.0, vel)
        acc = np.where(end, 0.0, acc)
        jerk = np.where(end, 0.0, j)
        return pos, vel, acc, jerk

    @property
    def final_position(self) -> float:
        return float(self.evaluate(self.duration_s)[0])


def dwell(duration_s: float, position: float = 0.0) -> PiecewiseProfile:
    """A law that stays at ``position`` for ``duration_s``."""
    z = np.zeros(1)
    return PiecewiseProfile(z, z + position, z.copy(), z.copy(), z.copy(), float(duration_s))


def _check_limits(distance: float, **limits: float) -> None:
    if not np.isfinite(distance) or distance < 0:
        raise InputError(f"segment length must be a finite distance >= 0, got {distance!r}")
    for name, value in limits.items():
        if not np.isfinite(value) or value <= 0:
            raise InputError(f"{name} must be a finite limit > 0, got {value!r}; fix the motion limits")


def ruckig_rest_to_rest(distance: float, v_max: float, a_max: float, j_max: float) -> PiecewiseProfile:
    """Time-optimal jerk-limited law from 0 to ``distance`` at rest, computed by ruckig.

    Args:
        distance: path length (u >= 0).
        v_max, a_max, j_max: limits (u/s, u/s², u/s³), all > 0.

    Returns:
        The seven-phase profile ruckig finds (phases of zero duration included).
    """
    _check_limits(distance, v_max=v_max, a_max=a_max, j_max=j_max)
    if distance == 0.0:
        return dwell(0.0)
    inp = InputParameter(1)
    inp.current_position = [0.0]
    inp.current_velocity = [0.0]
    inp.current_acceleration = [0.0]
    inp.target_position = [float(distance)]
    inp.target_velocity = [0.0]
    inp.target_acceleration = [0.0]
    inp.max_velocity = [float(v_max)]
    inp.max_acceleration = [float(a_max)]
    inp.max_jerk = [float(j_max)]
    traj = Trajectory(1)
    try:
        result = Ruckig(1).calculate(inp, traj)
    except RuckigError as exc:
        raise InputError(
            f"ruckig rejected the segment (distance {distance}, limits {v_max}, {a_max}, {j_max}): {exc}"
        ) from exc
    if result not in (Result.Working, Result.Finished):
        raise InputError(f"ruckig could not time the segment (distance {distance}): {result}")
    prof = traj.profiles[0][0]
    # From rest there is no brake or pre-acceleration phase; the seven constant-jerk phases are the whole law.
    durations = np.asarray(prof.t, dtype=np.float64)
    starts = np.concatenate([[0.0], np.cumsum(durations)[:-1]])
    return PiecewiseProfile(
        phase_start_s=starts,
        p0=np.asarray(prof.p[:7], dtype=np.float64),
        v0=np.asarray(prof.v[:7], dtype=np.float64),
        a0=np.asarray(prof.a[:7], dtype=np.float64),
        jerk=np.asarray(prof.j, dtype=np.float64),
        duration_s=float(traj.duration),
    )


def trapezoid_rest_to_rest(distance: float, v_max: float, a_max: float) -> PiecewiseProfile:
    """Trapezoidal (bang–coast–bang acceleration, unlimited jerk) law from 0 to ``distance``.

    Triangular when the segment is too short to reach ``v_max`` (peak speed ``sqrt(distance * a_max)``).
    """
    _check_limits(distance, v_max=v_max, a_max=a_max)
    if distance == 0.0:
        return dwell(0.0)
    if distance >= v_max**2 / a_max:
        t_acc = v_max / a_max
        t_cruise = (distance - v_max**2 / a_max) / v_max
        v_peak = v_max
    else:
        t_acc = float(np.sqrt(distance / a_max))
        t_cruise = 0.0
        v_peak = a_max * t_acc
    d_acc = 0.5 * a_max * t_acc**2
    starts = np.array([0.0, t_acc, t_acc + t_cruise])
    return PiecewiseProfile(
        phase_start_s=starts,
        p0=np.array([0.0, d_acc, d_acc + v_peak * t_cruise]),
        v0=np.array([0.0, v_peak, v_peak]),
        a0=np.array([a_max, 0.0, -a_max]),
        jerk=np.zeros(3),
        duration_s=float(2 * t_acc + t_cruise),
    )
