"""Liquid slosh in an upright cylindrical container: first-mode equivalent model, spill check, safe acceleration.

Model
-----
Linear potential-flow sloshing in a vertical circular cylinder of radius ``R`` filled to depth ``h``
(Abramson, NASA SP-106, 1966, ch. 6; Ibrahim, *Liquid Sloshing Dynamics*, 2005, ch. 7). The first
antisymmetric mode (ξ₁ = 1.8412, the first zero of J₁') has

* natural frequency ``ω₁² = (g ξ₁ / R) tanh(ξ₁ h / R)``;
* the pendulum-equivalent model: slosh mass ``m₁ / m_liquid = 2 tanh(ξ₁ h/R) / (ξ₁ (ξ₁² − 1) h/R)``,
  pendulum length ``L₁ = R / (ξ₁ tanh(ξ₁ h / R)) = g / ω₁²``.

The container is driven by the *specific force* ``f = a + g ẑ`` (base frame) it feels along the
trajectory. Its quasi-static free surface is the plane normal to ``f``; relative to a container whose
axis is ``u`` that plane has slope ``s = f⊥ / (f · u)`` (two lateral components, one per degenerate
first mode) and the wall elevation it would give is ``x_qs = −R s``. A static tilt θ gives
``|x_qs| = R tan θ`` exactly; a steady acceleration ``a`` gives ``R a / g``.

The wall elevation is the first mode's dynamic response plus the static share of the higher modes
(modal truncation with a static correction): ``η = κ₁ H₁[x_qs] + (1 − κ₁) x_qs`` with
``κ₁ = 2 / (ξ₁² − 1) = 0.837`` the first mode's share of the Bessel expansion of a tilted plane
(``r cos φ = Σ 2R J₁(ξₙ r/R) cos φ / ((ξₙ² − 1) J₁(ξₙ))`` evaluated at the wall) and
``H₁: η̈ + 2 ζ ω₁ η̇ + ω₁² η = ω₁² x`` the damped first-mode oscillator. In pendulum terms the
first-mode wall amplitude is ``η₁ = x_p · κ₁ ξ₁ tanh(ξ₁ h/R)`` for a pendulum-mass displacement ``x_p``
(``ẍ_p + 2ζω₁ẋ_p + ω₁² x_p = −a_lateral``), the relation that makes the two views agree statically.

The oscillator is integrated exactly for piecewise-linear input (first-order-hold discretisation in
closed form, :func:`oscillator_foh_filter`, run by ``scipy.signal.lfilter``), starting from the
liquid at rest in equilibrium.

Validity and approximations (say them when reporting): linear waves (elevation ≪ R); vertical
acceleration and tilt *rate* effects are neglected (a vertical lift changes ω only parametrically);
conical vessels (Erlenmeyer) and necked bottles use the inner radius *at the liquid surface* and the
liquid depth, which is the usual engineering approximation (the surface mode is governed by the
surface width); the freeboard is measured from the resting surface to the rim.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from scipy.signal import lfilter

from transgrasp.core.errors import InputError

__all__ = [
    "KAPPA_1",
    "XI_1",
    "SloshCheck",
    "SloshResponse",
    "VesselLike",
    "check_spill",
    "check_vessel_spill",
    "max_safe_acceleration",
    "oscillator_foh_filter",
    "pendulum_length_m",
    "simulate_slosh",
    "slosh_mass_fraction",
    "slosh_natural_frequency",
    "spill_acceleration",
    "transport_slosh",
    "vessel_max_safe_acceleration",
    "vessel_slosh_geometry",
]

XI_1 = 1.8411837813406593
"""First zero of J₁' (the derivative of the Bessel function J₁): first antisymmetric slosh mode."""
KAPPA_1 = 2.0 / (XI_1**2 - 1.0)
"""Share of a tilted plane's wall elevation carried by the first mode (0.8368)."""
G_MPS2 = 9.81


def _check_geometry(radius_m: float, fill_height_m: float) -> None:
    if not np.isfinite(radius_m) or radius_m <= 0:
        raise InputError(f"container radius must be > 0 m, got {radius_m!r}")
    if not np.isfinite(fill_height_m) or fill_height_m <= 0:
        raise InputError(
            f"fill height (liquid depth) must be > 0 m, got {fill_height_m!r}; an empty vessel cannot spill"
        )
    if radius_m > 1.0 or fill_height_m > 2.0:
        raise InputError(
            f"container radius {radius_m} m / fill height {fill_height_m} m look like millimetres; pass metres"
        )


def slosh_natural_frequency(radius_m: float, fill_height_m: float, g: float = G_MPS2) -> float:
    """First-mode natural frequency ω₁ (rad/s): ``ω₁² = (g ξ₁ / R) tanh(ξ₁ h / R)``.

    Args:
        radius_m: inner radius at the liquid surface, metres.
        fill_height_m: liquid depth, metres.
    """
    _check_geometry(radius_m, fill_height_m)
    return float(np.sqrt(g * XI_1 / radius_m * np.tanh(XI_1 * fill_height_m / radius_m)))


def slosh_mass_fraction(radius_m: float, fill_height_m: float) -> float:
    """First-mode slosh mass over liquid mass: ``2 tanh(ξ₁ h/R) / (ξ₁ (ξ₁² − 1) h/R)`` (Abramson 1966)."""
    _check_geometry(radius_m, fill_height_m)
    hr = fill_height_m / radius_m
    return float(2.0 * np.tanh(XI_1 * hr) / (XI_1 * (XI_1**2 - 1.0) * hr))


def pendulum_length_m(radius_m: float, fill_height_m: float) -> float:
    """Equivalent pendulum length ``L₁ = R / (ξ₁ tanh(ξ₁ h/R))`` (= g / ω₁²), metres."""
    _check_geometry(radius_m, fill_height_m)
    return float(radius_m / (XI_1 * np.tanh(XI_1 * fill_height_m / radius_m)))


@dataclass(frozen=True)
class SloshResponse:
    """Wall elevation along a trajectory.

    Attributes:
        times_s: (N,) sample times (uniform; resampled if the input was not).
        elevation_xy_m: (N, 2) free-surface elevation at the walls facing the container's lateral
            axes (≈ base +x and +y for an upright container), metres, + = up.
        wall_elevation_m: (N,) highest elevation around the wall, ``|elevation_xy_m|``, metres.
        quasi_static_xy_m: (N, 2) the elevation of the quasi-static (plane) surface, metres.
        pendulum_displacement_xy_m: (N, 2) displacement of the equivalent pendulum mass, metres.
        omega_radps: first-mode natural frequency, rad/s.
        slosh_mass_fraction: m₁ / m_liquid.
        pendulum_length_m: L₁, metres.
        radius_m, fill_height_m, damping_ratio: the model's parameters.
    """

    times_s: np.ndarray
    elevation_xy_m: np.ndarray
    wall_elevation_m: np.ndarray
    quasi_static_xy_m: np.ndarray
    pendulum_displacement_xy_m: np.ndarray
    omega_radps: float
    slosh_mass_fraction: float
    pendulum_length_m: float
    radius_m: float
    fill_height_m: float
    damping_ratio: float

    @property
    def max_elevation_m(self) -> float:
        return float(self.wall_elevation_m.max())

    @property
    def t_max_s(self) -> float:
        return float(self.times_s[int(np.argmax(self.wall_elevation_m))])


def oscillator_foh_filter(omega_radps: float, damping_ratio: float, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """``(b, a)`` of the exact first-order-hold discretisation of ``ω² / (s² + 2ζωs + ω²)`` (for ``lfilter``).

    Closed form instead of ``scipy.signal.cont2discrete(..., method="foh")``: that calls a matrix
    exponential through LAPACK, which measured 7–30 ms per call on this shared machine versus
    microseconds here; a test checks both give the same coefficients. Requires 0 <= ζ < 1.

    With ``Φ = e^{A h}``, ``Γ0 = ∫₀ʰ e^{Aτ} B dτ``, ``Γ1 = ∫₀ʰ e^{Aτ} τ B dτ`` and the input linear over
    each step, ``x[k+1] = Φ x[k] + (Γ0 − Γ1/h) u[k+1] + (Γ1/h) u[k]``, ``y = x₀``.
    """
    w, z, h = float(omega_radps), float(damping_ratio), float(dt_s)
    sigma = z * w
    wd = w * np.sqrt(1.0 - z * z)
    e, c, s = np.exp(-sigma * h), np.cos(wd * h), np.sin(wd * h)
    Phi = e * np.array([[c + sigma / wd * s, s / wd], [-(w * w) / wd * s, c - sigma / wd * s]])
    B = np.array([0.0, w * w])
    A_inv = np.array([[-2.0 * z / w, -1.0 / (w * w)], [1.0, 0.0]])
    G0 = A_inv @ ((Phi - np.eye(2)) @ B)
    G1 = A_inv @ (Phi @ B * h - G0)
    g_next = G0 - G1 / h  # multiplies u[k+1]
    g_prev = G1 / h  # multiplies u[k]
    b = np.array([
        g_next[0],
        g_prev[0] - Phi[1, 1] * g_next[0] + Phi[0, 1] * g_next[1],
        -Phi[1, 1] * g_prev[0] + Phi[0, 1] * g_prev[1],
    ])
    a = np.array([1.0, -np.trace(Phi), np.linalg.det(Phi)])
    return b, a


def _lateral_axes(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors ⊥ ``axis`` (N, 3): base x projected, then axis × e1 (≈ base y for an upright axis)."""
    ex = np.broadcast_to(np.array([1.0, 0.0, 0.0]), axis.shape)
    e1 = ex - np.sum(ex * axis, axis=1, keepdims=True) * axis
    n1 = np.linalg.norm(e1, axis=1, keepdims=True)
    # An axis along base x (vessel lying down) has no x-projection: use base y's projection instead.
    ey = np.broadcast_to(np.array([0.0, 1.0, 0.0]), axis.shape)
    e1_alt = ey - np.sum(ey * axis, axis=1, keepdims=True) * axis
    e1 = np.where(n1 > 1e-6, e1 / np.maximum(n1, 1e-12), e1_alt / np.linalg.norm(e1_alt, axis=1, keepdims=True))
    e2 = np.cross(axis, e1)
    return e1, e2


def _container_axis(
    n: int, container_axis_base: np.ndarray | None, tilt_rad: np.ndarray | float | None
) -> np.ndarray:
    if container_axis_base is not None and tilt_rad is not None:
        raise InputError("give either container_axis_base or tilt_rad, not both")
    if container_axis_base is not None:
        u = np.asarray(container_axis_base, dtype=np.float64)
        if u.shape == (3,):
            u = np.broadcast_to(u, (n, 3))
        if u.shape != (n, 3) or not np.all(np.isfinite(u)):
            raise InputError(f"container_axis_base must be (3,) or ({n}, 3) finite unit vectors, got shape {u.shape}")
        norm = np.linalg.norm(u, axis=1, keepdims=True)
        if np.any(norm < 1e-9):
            raise InputError("container_axis_base has zero-length rows")
        u = u / norm
    elif tilt_rad is not None:
        th = np.asarray(tilt_rad, dtype=np.float64)
        if th.ndim == 0:
            th = np.broadcast_to(th, (n,))
        if th.shape == (n,):
            th = np.stack([th, np.zeros(n)], axis=1)
        if th.shape != (n, 2) or not np.all(np.isfinite(th)):
            raise InputError(f"tilt_rad must be a scalar, ({n},) or ({n}, 2) in radians, got shape {th.shape}")
        if np.any(np.abs(th) >= np.pi / 2):
            raise InputError("tilt_rad components must lie in (-pi/2, pi/2); a vessel tilted 90 degrees has spilled")
        u = np.stack([np.tan(th[:, 0]), np.tan(th[:, 1]), np.ones(n)], axis=1)
        u /= np.linalg.norm(u, axis=1, keepdims=True)
    else:
        u = np.broadcast_to(np.array([0.0, 0.0, 1.0]), (n, 3))
    if np.any(u[:, 2] <= 0.05):
        raise InputError("the container axis must point upward (tilt < ~87 degrees); a lying vessel holds no liquid")
    return np.ascontiguousarray(u)


def _validate_trajectory(times_s: np.ndarray, accel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(times_s, dtype=np.float64)
    if t.ndim != 1 or t.size < 2:
        raise InputError(f"times_s must be a 1-D array of at least 2 samples, got shape {t.shape}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise InputError("times_s must be finite and strictly increasing (seconds)")
    a = np.asarray(accel, dtype=np.float64)
    if a.ndim != 2 or a.shape[0] != t.size or a.shape[1] not in (2, 3):
        raise InputError(f"accelerations must be ({t.size}, 3) or ({t.size}, 2) in m/s^2, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError("accelerations contain NaN or inf")
    if a.shape[1] == 2:
        a = np.concatenate([a, np.zeros((t.size, 1))], axis=1)
    return t, a


def simulate_slosh(
    times_s: np.ndarray,
    accel_base_mps2: np.ndarray,
    radius_m: float,
    fill_height_m: float,
    *,
    container_axis_base: np.ndarray | None = None,
    tilt_rad: np.ndarray | float | None = None,
    damping_ratio: float = 0.03,
    g: float = G_MPS2,
) -> SloshResponse:
    """Free-surface elevation at the wall along a container trajectory (module docstring: the model).

    Args:
        times_s: (N,) strictly increasing sample times, s. Non-uniform samples are resampled
            linearly to the median step (the input is treated as piecewise linear anyway).
        accel_base_mps2: (N, 3) or (N, 2) container acceleration in the base frame (z up), m/s²;
            the horizontal part drives the slosh, z enters the specific force.
        radius_m: inner radius at the liquid surface (conical vessels: at the surface), metres.
        fill_height_m: liquid depth, metres.
        container_axis_base: (N, 3) or (3,) container axis (bottom → mouth) in the base frame.
        tilt_rad: alternative to the axis: scalar or (N,) lean toward base +x, or (N, 2) leans
            toward (+x, +y), radians (axis ∝ (tan θx, tan θy, 1)). Default: upright.
        damping_ratio: ζ of the first mode, in [0, 1).
        g: gravity, m/s².

    Returns:
        :class:`SloshResponse`; the liquid starts at rest, in equilibrium with the first sample.

    Convention:
        ``elevation_xy_m[:, 0]`` is the elevation at the wall facing the container's first lateral
        axis (base +x projected ⊥ the axis); accelerating toward +x raises the −x wall, so it is negative.
    """
    t, a = _validate_trajectory(times_s, accel_base_mps2)
    omega = slosh_natural_frequency(radius_m, fill_height_m, g)
    if not np.isfinite(damping_ratio) or not 0.0 <= damping_ratio < 1.0:
        raise InputError(f"damping_ratio must lie in [0, 1), got {damping_ratio!r}")
    u = _container_axis(t.size, container_axis_base, tilt_rad)

    dt_all = np.diff(t)
    dt = float(np.median(dt_all))
    if np.abs(dt_all - dt).max() > 1e-6 * max(dt, 1e-9) + 1e-9:
        n_uniform = int(np.floor((t[-1] - t[0]) / dt + 1e-9)) + 1
        t_uniform = t[0] + dt * np.arange(n_uniform)
        a = np.stack([np.interp(t_uniform, t, a[:, k]) for k in range(3)], axis=1)
        u = np.stack([np.interp(t_uniform, t, u[:, k]) for k in range(3)], axis=1)
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        t = t_uniform
    period = 2.0 * np.pi / omega
    if dt > period / 8.0:
        raise InputError(
            f"trajectory step {dt * 1e3:.1f} ms is too coarse for the slosh period {period * 1e3:.0f} ms; "
            f"sample at <= {period / 8 * 1e3:.1f} ms (e.g. Plan.dense(dt_s=0.002))"
        )

    f = a + np.array([0.0, 0.0, g])  # specific force felt by the liquid
    f_axial = np.sum(f * u, axis=1)
    if np.any(f_axial <= 0.1 * g):
        raise InputError("the container's specific force along its axis falls below 0.1 g (free fall or inverted)")
    e1, e2 = _lateral_axes(u)
    slope = np.stack([np.sum(f * e1, axis=1), np.sum(f * e2, axis=1)], axis=1) / f_axial[:, None]
    x_qs = -radius_m * slope  # quasi-static wall elevation (plane surface ⊥ f)

    b, den = oscillator_foh_filter(omega, damping_ratio, dt)
    x0 = x_qs[:1]
    first_mode = x0 + lfilter(b, den, x_qs - x0, axis=0)  # starts in equilibrium, at rest
    eta = KAPPA_1 * first_mode + (1.0 - KAPPA_1) * x_qs
    tanh_term = np.tanh(XI_1 * fill_height_m / radius_m)
    pendulum = KAPPA_1 * first_mode / (KAPPA_1 * XI_1 * tanh_term)
    return SloshResponse(
        times_s=t,
        elevation_xy_m=eta,
        wall_elevation_m=np.linalg.norm(eta, axis=1),
        quasi_static_xy_m=x_qs,
        pendulum_displacement_xy_m=pendulum,
        omega_radps=omega,
        slosh_mass_fraction=slosh_mass_fraction(radius_m, fill_height_m),
        pendulum_length_m=pendulum_length_m(radius_m, fill_height_m),
        radius_m=float(radius_m),
        fill_height_m=float(fill_height_m),
        damping_ratio=float(damping_ratio),
    )


@dataclass(frozen=True)
class SloshCheck:
    """Spill verdict for one trajectory.

    Attributes:
        spilled: the highest wall wave reached the rim (``margin_m < 0``).
        margin_m: freeboard − highest wall elevation, metres (negative = spilled by that much).
        max_elevation_m: highest wall elevation, metres; ``t_max_s`` when it happened.
        freeboard_m: rim height above the resting surface, metres.
        required_margin_m: the margin a planner was asked to keep (0 if none).
        response: the full :class:`SloshResponse`.
    """

    spilled: bool
    margin_m: float
    max_elevation_m: float
    t_max_s: float
    freeboard_m: float
    required_margin_m: float
    response: SloshResponse

    @property
    def keeps_margin(self) -> bool:
        return self.margin_m >= self.required_margin_m

    def to_dict(self) -> dict[str, Any]:
        r = self.response
        return {
            "spilled": self.spilled,
            "margin_m": self.margin_m,
            "max_elevation_m": self.max_elevation_m,
            "t_max_s": self.t_max_s,
            "freeboard_m": self.freeboard_m,
            "required_margin_m": self.required_margin_m,
            "radius_m": r.radius_m,
            "fill_height_m": r.fill_height_m,
            "omega_radps": r.omega_radps,
            "damping_ratio": r.damping_ratio,
        }


def _extend(times_s: np.ndarray, values: list[Any], settle_s: float, zero_first: bool) -> tuple:
    """Append ``settle_s`` of samples at the last step: acceleration → 0 (``zero_first``), others held."""
    t = np.asarray(times_s, dtype=np.float64)
    if settle_s <= 0 or t.size < 2:
        return (t, *values)
    dt = float(np.median(np.diff(t)))
    n_extra = int(np.ceil(settle_s / dt))
    t_ext = np.concatenate([t, t[-1] + dt * np.arange(1, n_extra + 1)])
    out: list[Any] = []
    for i, v in enumerate(values):
        if v is None:
            out.append(None)
            continue
        arr = np.asarray(v, dtype=np.float64)
        if arr.ndim == 0 or arr.shape[0] != t.size:
            out.append(arr)
            continue
        tail = np.zeros((n_extra, *arr.shape[1:])) if (i == 0 and zero_first) else np.repeat(arr[-1:], n_extra, axis=0)
        out.append(np.concatenate([arr, tail], axis=0))
    return (t_ext, *out)


def check_spill(
    times_s: np.ndarray,
    accel_base_mps2: np.ndarray,
    radius_m: float,
    fill_height_m: float,
    freeboard_m: float,
    *,
    container_axis_base: np.ndarray | None = None,
    tilt_rad: np.ndarray | float | None = None,
    damping_ratio: float = 0.03,
    settle_s: float = 2.0,
    required_margin_m: float = 0.0,
    g: float = G_MPS2,
) -> SloshCheck:
    """Does the liquid reach the rim along this trajectory? (see :func:`simulate_slosh` for the arguments)

    Args:
        freeboard_m: rim height above the resting liquid surface (vessel height − liquid height), metres.
        settle_s: seconds simulated after the last sample with the container at rest (acceleration 0,
            last axis held): the wave peaks can come after the arm stops.
        required_margin_m: reported in the result (``keeps_margin``); does not change ``spilled``.
    """
    if not np.isfinite(freeboard_m) or freeboard_m < 0:
        raise InputError(f"freeboard_m must be >= 0 (rim above the liquid surface), got {freeboard_m!r}; overfilled?")
    t, accel, axis, tilt = _extend(
        times_s, [accel_base_mps2, container_axis_base, tilt_rad], settle_s, zero_first=True
    )
    resp = simulate_slosh(
        t, accel, radius_m, fill_height_m, container_axis_base=axis, tilt_rad=tilt, damping_ratio=damping_ratio, g=g
    )
    margin = float(freeboard_m - resp.max_elevation_m)
    return SloshCheck(
        spilled=margin < 0.0,
        margin_m=margin,
        max_elevation_m=resp.max_elevation_m,
        t_max_s=resp.t_max_s,
        freeboard_m=float(freeboard_m),
        required_margin_m=float(required_margin_m),
        response=resp,
    )


def transport_slosh(
    radius_m: float,
    fill_height_m: float,
    freeboard_m: float,
    acceleration_mps2: float,
    *,
    distance_m: float = 0.30,
    max_velocity_mps: float = 0.5,
    max_jerk_mps3: float | None = None,
    jerk_ramp_s: float = 0.1,
    profile: str = "ruckig",
    damping_ratio: float = 0.03,
    settle_s: float = 2.0,
    dt_s: float = 0.002,
    g: float = G_MPS2,
) -> SloshCheck:
    """Spill check of one straight horizontal rest-to-rest transport of an upright container.

    Args:
        acceleration_mps2: the transport's acceleration limit; ``profile`` "ruckig" (jerk-limited)
            or "trapezoid" (unlimited jerk).
        max_jerk_mps3: jerk limit of the ruckig profile; None (default) scales it with the
            acceleration so the acceleration ramps in ``jerk_ramp_s`` (0.1 s: 1 m/s² → 10 m/s³, the
            planner's default pair), which keeps a high acceleration reachable on a short move.
    """
    from transgrasp.execution.trajectory import ruckig_rest_to_rest, trapezoid_rest_to_rest

    if profile == "ruckig":
        if max_jerk_mps3 is None:
            if not np.isfinite(jerk_ramp_s) or jerk_ramp_s <= 0:
                raise InputError(f"jerk_ramp_s must be > 0 s, got {jerk_ramp_s!r}")
            max_jerk_mps3 = acceleration_mps2 / jerk_ramp_s
        law = ruckig_rest_to_rest(distance_m, max_velocity_mps, acceleration_mps2, max_jerk_mps3)
    elif profile == "trapezoid":
        law = trapezoid_rest_to_rest(distance_m, max_velocity_mps, acceleration_mps2)
    else:
        raise InputError(f"profile must be 'ruckig' or 'trapezoid', got {profile!r}")
    t = np.arange(0.0, law.duration_s + dt_s, dt_s)
    _, _, acc, _ = law.evaluate(t)
    accel = np.stack([acc, np.zeros_like(acc), np.zeros_like(acc)], axis=1)
    return check_spill(
        t, accel, radius_m, fill_height_m, freeboard_m, damping_ratio=damping_ratio, settle_s=settle_s, g=g
    )


def largest_safe_value(margin_fn: Any, hi: float, required_margin_m: float, *, lo_fraction: float = 1e-3,
                       iterations: int = 24) -> float:
    """Largest ``x`` in (0, hi] with ``margin_fn(x) >= required_margin_m``.

    The margin is not strictly monotone in the acceleration (the move's timing moves through
    the slosh resonance), so a geometric scan downward from ``hi`` finds the first safe value and
    a bisection refines the boundary above it; every returned value was evaluated and is safe.
    Returns 0.0 if even ``hi * lo_fraction`` breaks the margin.
    """
    if margin_fn(hi) >= required_margin_m:
        return float(hi)
    unsafe = hi
    x = hi
    while x > hi * lo_fraction:
        x *= 0.8
        if margin_fn(x) >= required_margin_m:
            break
        unsafe = x
    else:
        return 0.0
    safe = x
    for _ in range(iterations):
        mid = 0.5 * (safe + unsafe)
        if margin_fn(mid) >= required_margin_m:
            safe = mid
        else:
            unsafe = mid
        if unsafe - safe < 1e-3 * safe:
            break
    return float(safe)


def max_safe_acceleration(
    radius_m: float,
    fill_height_m: float,
    freeboard_m: float,
    *,
    margin_m: float = 0.005,
    distance_m: float = 0.30,
    max_velocity_mps: float = 0.5,
    max_jerk_mps3: float | None = None,
    jerk_ramp_s: float = 0.1,
    profile: str = "ruckig",
    damping_ratio: float = 0.03,
    max_acceleration_mps2: float = 50.0,
    g: float = G_MPS2,
) -> float:
    """Largest transport acceleration (m/s²) whose wall wave stays ``margin_m`` below the rim.

    The transport is a straight horizontal rest-to-rest move of ``distance_m`` with the given speed
    and jerk limits (the planner's transport segment); each candidate is simulated with
    :func:`transport_slosh` (jerk scaled with the acceleration unless ``max_jerk_mps3`` is given).
    Returns ``max_acceleration_mps2`` when even that keeps the margin (the speed limit then bounds
    the wave: a short acceleration pulse hands the liquid at most ``Δv = max_velocity_mps``).

    Raises:
        InputError: the freeboard is already below the margin (the vessel is too full to carry).
    """
    if not np.isfinite(margin_m) or margin_m < 0:
        raise InputError(f"margin_m must be >= 0, got {margin_m!r}")
    if freeboard_m < margin_m:
        raise InputError(
            f"freeboard {freeboard_m * 1e3:.1f} mm is below the required margin {margin_m * 1e3:.1f} mm: "
            "the vessel is too full to carry; pour some out or lower the margin"
        )

    def margin(a: float) -> float:
        return transport_slosh(
            radius_m, fill_height_m, freeboard_m, a, distance_m=distance_m, max_velocity_mps=max_velocity_mps,
            max_jerk_mps3=max_jerk_mps3, jerk_ramp_s=jerk_ramp_s, profile=profile, damping_ratio=damping_ratio, g=g,
        ).margin_m

    return largest_safe_value(margin, max_acceleration_mps2, margin_m)


def spill_acceleration(radius_m: float, fill_height_m: float, freeboard_m: float, **kwargs: Any) -> float:
    """Smallest transport acceleration (m/s²) that spills: the margin-0 boundary of :func:`max_safe_acceleration`.

    Returns ``math.inf`` when nothing up to ``max_acceleration_mps2`` (default 50 m/s²) spills.
    Keyword arguments are those of :func:`max_safe_acceleration` (except ``margin_m``).
    """
    if "margin_m" in kwargs:
        raise InputError("spill_acceleration has no margin_m (it is the margin-0 boundary); use max_safe_acceleration")
    cap = float(kwargs.get("max_acceleration_mps2", 50.0))
    safe = max_safe_acceleration(radius_m, fill_height_m, freeboard_m, margin_m=0.0, **kwargs)
    return math.inf if safe >= cap else safe


class VesselLike(Protocol):
    """What the slosh wrapper needs from a vessel (``transgrasp.labware`` vessels provide it)."""

    @property
    def height_m(self) -> float: ...

    def inner_radius_at(self, z_m: Any, /) -> Any: ...

    def liquid_height_m(self, fill: Any, /) -> Any: ...


def vessel_slosh_geometry(vessel: VesselLike, fill: float) -> tuple[float, float, float]:
    """``(radius_at_surface_m, liquid_depth_m, freeboard_m)`` of an upright vessel filled to ``fill``.

    Uses the inner radius *at the liquid surface*, so a conical (Erlenmeyer) or necked vessel is
    treated as a cylinder of its surface radius (the surface mode is governed by the surface width;
    a wave climbing an inward-sloping wall runs higher than this predicts, so keep a margin).

    Heights follow the vessel's object frame (``transgrasp.labware``: z up from the outer bottom):
    ``liquid_height_m(fill)`` is the z of the free surface, ``inner_radius_at(z)`` the cavity radius,
    ``rim_height_m`` (or ``height_m``) the rim; the liquid depth is measured from ``inner_bottom_m``
    (the inside of the base) when the vessel has it, else from z = 0.

    Args:
        fill: the vessel's fill fraction (labware: fraction of the nominal capacity; may exceed 1 up to brim-full).
    """
    if not np.isfinite(fill) or fill <= 0.0:
        raise InputError(f"fill must be a fraction > 0 (labware: of the nominal capacity), got {fill!r}")
    z_surface = float(vessel.liquid_height_m(fill))
    z_bottom = float(getattr(vessel, "inner_bottom_m", getattr(vessel, "inner_bottom_z_m", 0.0)))
    rim = float(getattr(vessel, "rim_height_m", vessel.height_m))
    depth = z_surface - z_bottom
    radius = float(vessel.inner_radius_at(z_surface))
    freeboard = rim - z_surface
    if depth <= 0 or radius <= 0:
        raise InputError(f"vessel at fill {fill} gives liquid depth {depth} m and surface radius {radius} m")
    if freeboard < 0:
        raise InputError(
            f"vessel at fill {fill} is over-full: the liquid stands {-freeboard * 1e3:.1f} mm above the rim"
        )
    return radius, depth, freeboard


def check_vessel_spill(vessel: VesselLike, fill: float, times_s: np.ndarray, accel_base_mps2: np.ndarray,
                       **kwargs: Any) -> SloshCheck:
    """:func:`check_spill` with the geometry from :func:`vessel_slosh_geometry`."""
    radius, depth, freeboard = vessel_slosh_geometry(vessel, fill)
    return check_spill(times_s, accel_base_mps2, radius, depth, freeboard, **kwargs)


def vessel_max_safe_acceleration(vessel: VesselLike, fill: float, **kwargs: Any) -> float:
    """:func:`max_safe_acceleration` with the geometry from :func:`vessel_slosh_geometry`."""
    radius, depth, freeboard = vessel_slosh_geometry(vessel, fill)
    return max_safe_acceleration(radius, depth, freeboard, **kwargs)
