"""``execution.slosh``: the model's numbers by hand, every validation boundary, spill verdicts and the safe search.

Hand formulas (Abramson 1966): ω² = (g ξ/R) tanh(ξ h/R), m₁/m = 2 tanh(ξ h/R) / (ξ (ξ² − 1) h/R),
L₁ = R / (ξ tanh(ξ h/R)); quasi-static wall elevation R a / g (steady acceleration) and R tan θ (static tilt).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from transgrasp.core.errors import InputError
from transgrasp.execution.slosh import (
    G_MPS2,
    KAPPA_1,
    XI_1,
    check_spill,
    check_vessel_spill,
    largest_safe_value,
    max_safe_acceleration,
    pendulum_length_m,
    simulate_slosh,
    slosh_mass_fraction,
    slosh_natural_frequency,
    spill_acceleration,
    transport_slosh,
    vessel_max_safe_acceleration,
    vessel_slosh_geometry,
)

R = 0.03
H = 0.06  # h/R = 2
T = np.arange(0.0, 1.0, 0.002)


def _still(n: int = T.size) -> np.ndarray:
    return np.zeros((n, 3))


# ------------------------------------------------------------------ constants and formulas
def test_constants() -> None:
    xi = 1.8411837813406593  # first zero of J1'
    assert pytest.approx(xi, abs=0) == XI_1
    assert pytest.approx(2.0 / (xi**2 - 1.0), rel=1e-15) == KAPPA_1
    assert pytest.approx(0.8368, abs=1e-4) == KAPPA_1
    assert G_MPS2 == 9.81


def test_model_numbers_by_hand() -> None:
    th = math.tanh(1.8411837813406593 * 2.0)
    assert slosh_natural_frequency(R, H) == pytest.approx(math.sqrt(9.81 * 1.8411837813406593 / R * th), rel=1e-14)
    assert slosh_natural_frequency(R, H, g=1.62) == pytest.approx(math.sqrt(1.62 * 1.8411837813406593 / R * th))
    assert slosh_mass_fraction(R, H) == pytest.approx(2 * th / (1.8411837813406593 * (1.8411837813406593**2 - 1) * 2),
                                                      rel=1e-14)
    assert pendulum_length_m(R, H) == pytest.approx(R / (1.8411837813406593 * th), rel=1e-14)
    assert pendulum_length_m(R, H) == pytest.approx(9.81 / slosh_natural_frequency(R, H) ** 2, rel=1e-12)
    for f in (slosh_natural_frequency, slosh_mass_fraction, pendulum_length_m):
        assert isinstance(f(R, H), float)


@pytest.mark.parametrize("fn", [slosh_natural_frequency, slosh_mass_fraction, pendulum_length_m])
def test_geometry_checks(fn) -> None:
    for r in (0.0, -0.01, float("nan"), float("inf")):
        with pytest.raises(InputError, match=r"^container radius must be > 0 m, got"):
            fn(r, H)
    for h in (0.0, -0.01, float("nan"), float("inf")):
        with pytest.raises(InputError,
                           match=r"^fill height \(liquid depth\) must be > 0 m, got .*an empty vessel cannot"):
            fn(R, h)
    with pytest.raises(InputError, match=r"container radius 1\.5 m / fill height 0\.06 m look like millimetres"):
        fn(1.5, H)
    with pytest.raises(InputError, match="look like millimetres; pass metres"):
        fn(R, 2.5)
    assert np.isfinite(fn(1.0, 2.0))  # the limits themselves are metres


# ------------------------------------------------------------------ simulate_slosh
def test_steady_acceleration_along_x_and_y() -> None:
    a = np.tile([1.0, 0.0, 0.0], (T.size, 1))
    r = simulate_slosh(T, a, R, H)
    # x_qs = -R f_x / f_z = -R a / g at every sample; the liquid starts in equilibrium with it
    np.testing.assert_allclose(r.quasi_static_xy_m[:, 0], -R * 1.0 / 9.81, rtol=1e-12)
    np.testing.assert_allclose(r.quasi_static_xy_m[:, 1], 0.0, atol=1e-15)
    np.testing.assert_allclose(r.elevation_xy_m[:, 0], -R / 9.81, rtol=1e-9)
    np.testing.assert_allclose(r.wall_elevation_m, R / 9.81, rtol=1e-9)
    ay = simulate_slosh(T, np.tile([0.0, 2.0, 0.0], (T.size, 1)), R, H)
    np.testing.assert_allclose(ay.elevation_xy_m[:, 1], -2 * R / 9.81, rtol=1e-9)
    # vertical acceleration changes the specific force: a_x = 1 with a_z = 1 -> -R / (g + 1)
    az = simulate_slosh(T, np.tile([1.0, 0.0, 1.0], (T.size, 1)), R, H)
    np.testing.assert_allclose(az.elevation_xy_m[:, 0], -R / (9.81 + 1.0), rtol=1e-9)
    # (N, 2) accelerations are horizontal
    a2 = simulate_slosh(T, np.tile([1.0, 0.0], (T.size, 1)), R, H)
    np.testing.assert_allclose(a2.elevation_xy_m, r.elevation_xy_m, rtol=1e-12)


def test_response_fields() -> None:
    a = np.zeros((T.size, 3))
    a[T < 0.1, 0] = 3.0  # a short push, then coast: the wave rings after it
    r = simulate_slosh(T, a, R, H, damping_ratio=0.05)
    omega = slosh_natural_frequency(R, H)
    assert r.omega_radps == omega and r.radius_m == R and r.fill_height_m == H and r.damping_ratio == 0.05
    assert r.slosh_mass_fraction == slosh_mass_fraction(R, H) and r.pendulum_length_m == pendulum_length_m(R, H)
    np.testing.assert_allclose(r.times_s, T)
    np.testing.assert_allclose(r.wall_elevation_m, np.hypot(r.elevation_xy_m[:, 0], r.elevation_xy_m[:, 1]))
    assert r.max_elevation_m == pytest.approx(r.wall_elevation_m.max())
    assert r.t_max_s == pytest.approx(T[int(np.argmax(r.wall_elevation_m))])
    assert isinstance(r.max_elevation_m, float) and isinstance(r.t_max_s, float)
    # η = κ₁ first mode + (1 − κ₁) x_qs, and the pendulum mass carries first mode / (ξ tanh(ξ h/R))
    first = (r.elevation_xy_m - (1 - KAPPA_1) * r.quasi_static_xy_m) / KAPPA_1
    np.testing.assert_allclose(r.pendulum_displacement_xy_m, first / (XI_1 * math.tanh(XI_1 * H / R)), atol=1e-15)
    # after the push (a = 0) the quasi-static part is 0 and the wall rings at about ω
    late = T > 0.1
    assert np.all(r.quasi_static_xy_m[late] == 0.0)
    assert r.max_elevation_m > 0.0


def test_damping_and_frequency_of_the_free_ring() -> None:
    a = np.zeros((T.size, 3))
    a[T < 0.05, 0] = 5.0
    low = simulate_slosh(T, a, R, H, damping_ratio=0.0)
    high = simulate_slosh(T, a, R, H, damping_ratio=0.5)
    tail = T > 0.6
    assert high.wall_elevation_m[tail].max() < 0.2 * low.wall_elevation_m[tail].max()
    assert simulate_slosh(T, a, R, H, damping_ratio=0.999).max_elevation_m > 0
    for z in (1.0, -0.01, float("nan")):
        with pytest.raises(InputError, match=r"^damping_ratio must lie in \[0, 1\), got"):
            simulate_slosh(T, a, R, H, damping_ratio=z)


def test_static_tilt_forms() -> None:
    th = np.radians(10.0)
    for kw in ({"tilt_rad": th}, {"tilt_rad": np.full(T.size, th)}, {"tilt_rad": np.tile([th, 0.0], (T.size, 1))},
               {"container_axis_base": np.array([np.sin(th), 0.0, np.cos(th)])},
               {"container_axis_base": np.tile([2 * np.sin(th), 0.0, 2 * np.cos(th)], (T.size, 1))}):
        r = simulate_slosh(T, _still(), R, H, **kw)
        np.testing.assert_allclose(r.wall_elevation_m, R * np.tan(th), rtol=1e-9, err_msg=str(kw))
    ry = simulate_slosh(T, _still(), R, H, tilt_rad=np.tile([0.0, th], (T.size, 1)))
    np.testing.assert_allclose(np.abs(ry.elevation_xy_m[:, 1]), R * np.tan(th), rtol=1e-9)
    np.testing.assert_allclose(ry.elevation_xy_m[:, 0], 0.0, atol=1e-15)
    # a lean toward +x lowers... the +x-facing wall rises: elevation sign follows x_qs = -R s
    rx = simulate_slosh(T, _still(), R, H, tilt_rad=th)
    assert rx.elevation_xy_m[0, 0] == pytest.approx(R * np.tan(th), rel=1e-9)


def test_container_axis_checks() -> None:
    with pytest.raises(InputError, match=r"^give either container_axis_base or tilt_rad, not both$"):
        simulate_slosh(T, _still(), R, H, container_axis_base=np.array([0, 0, 1.0]), tilt_rad=0.1)
    with pytest.raises(InputError, match=rf"container_axis_base must be \(3,\) or \({T.size}, 3\) finite unit vectors"):
        simulate_slosh(T, _still(), R, H, container_axis_base=np.zeros((2, 3)))
    with pytest.raises(InputError, match="finite unit vectors"):
        simulate_slosh(T, _still(), R, H, container_axis_base=np.array([0.0, np.nan, 1.0]))
    with pytest.raises(InputError, match=r"^container_axis_base has zero-length rows$"):
        simulate_slosh(T, _still(), R, H, container_axis_base=np.array([0.0, 0.0, 1e-10]))
    with pytest.raises(InputError, match=rf"tilt_rad must be a scalar, \({T.size},\) or \({T.size}, 2\) in radians"):
        simulate_slosh(T, _still(), R, H, tilt_rad=np.zeros(3))
    with pytest.raises(InputError, match="tilt_rad must be a scalar"):
        simulate_slosh(T, _still(), R, H, tilt_rad=np.nan)
    with pytest.raises(InputError, match=r"tilt_rad components must lie in \(-pi/2, pi/2\)"):
        simulate_slosh(T, _still(), R, H, tilt_rad=np.pi / 2)
    with pytest.raises(InputError, match=r"tilt_rad components must lie"):
        simulate_slosh(T, _still(), R, H, tilt_rad=np.tile([0.0, -np.pi / 2], (T.size, 1)))
    with pytest.raises(InputError, match=r"^the container axis must point upward \(tilt < ~87 degrees\)"):
        simulate_slosh(T, _still(), R, H, container_axis_base=np.array([1.0, 0.0, 0.05]))
    # a lean of 87 degrees is still "upward" (z = 0.052 > 0.05), and a lying axis along x uses base y
    ok = simulate_slosh(np.arange(0, 0.1, 0.002), np.tile([0.0, 0.0, 200.0], (50, 1)), R, H,
                        container_axis_base=np.array([np.sin(np.radians(87)), 0.0, np.cos(np.radians(87))]))
    assert np.all(np.isfinite(ok.elevation_xy_m))


def test_trajectory_checks() -> None:
    with pytest.raises(InputError, match=r"^times_s must be a 1-D array of at least 2 samples, got shape \(1,\)$"):
        simulate_slosh(np.zeros(1), np.zeros((1, 3)), R, H)
    with pytest.raises(InputError, match=r"got shape \(2, 1\)"):
        simulate_slosh(np.zeros((2, 1)), np.zeros((2, 3)), R, H)
    with pytest.raises(InputError, match=r"^times_s must be finite and strictly increasing \(seconds\)$"):
        simulate_slosh(np.array([0.0, 0.0, 0.002]), np.zeros((3, 3)), R, H)
    with pytest.raises(InputError, match="strictly increasing"):
        simulate_slosh(np.array([0.0, np.inf]), np.zeros((2, 3)), R, H)
    with pytest.raises(InputError, match=rf"^accelerations must be \({T.size}, 3\) or \({T.size}, 2\) in m/s\^2, got "
                                         rf"shape \({T.size}, 4\)$"):
        simulate_slosh(T, np.zeros((T.size, 4)), R, H)
    with pytest.raises(InputError, match="accelerations must be"):
        simulate_slosh(T, np.zeros((T.size + 1, 3)), R, H)
    with pytest.raises(InputError, match="accelerations must be"):
        simulate_slosh(T, np.zeros(T.size), R, H)
    with pytest.raises(InputError, match=r"^accelerations contain NaN or inf$"):
        simulate_slosh(T, np.full((T.size, 3), np.inf), R, H)
    assert simulate_slosh(np.array([0.0, 0.002]), np.zeros((2, 3)), R, H).times_s.size == 2


def test_free_fall_and_too_coarse_steps() -> None:
    fall = np.tile([0.0, 0.0, -9.81 * 0.9], (T.size, 1))  # f_z = 0.1 g exactly: refused
    with pytest.raises(InputError, match=r"specific force along its axis falls below 0\.1 g"):
        simulate_slosh(T, fall, R, H)
    almost = np.tile([0.0, 0.0, -9.81 * 0.89], (T.size, 1))
    assert simulate_slosh(T, almost, R, H).max_elevation_m == pytest.approx(0.0, abs=1e-15)
    period = 2 * np.pi / slosh_natural_frequency(R, H)
    ok_dt = period / 8.0 * 0.999
    t = np.arange(0.0, 1.0, ok_dt)
    assert simulate_slosh(t, np.zeros((t.size, 3)), R, H).times_s.size == t.size
    bad_dt = period / 8.0 * 1.001
    t = np.arange(0.0, 1.0, bad_dt)
    with pytest.raises(InputError,
                       match=r"too coarse for the slosh period .* ms \(e\.g\. Plan\.dense\(dt_s=0\.002\)\)"):
        simulate_slosh(t, np.zeros((t.size, 3)), R, H)


def test_non_uniform_samples_are_resampled_to_the_median_step() -> None:
    t = np.array([0.0, 0.002, 0.004, 0.007, 0.009, 0.011, 0.013])  # median step 2 ms, one 3 ms gap
    a = np.tile([1.0, 0.0, 0.0], (t.size, 1))
    r = simulate_slosh(t, a, R, H, tilt_rad=np.full(t.size, 0.0))
    np.testing.assert_allclose(r.times_s, 0.002 * np.arange(7))  # floor(0.013 / 0.002) + 1 = 7 samples
    np.testing.assert_allclose(r.wall_elevation_m, R / 9.81, rtol=1e-9)
    # the axis is interpolated and renormalised too
    r2 = simulate_slosh(t, np.zeros((t.size, 3)), R, H, container_axis_base=np.tile([0.0, 0.0, 3.0], (t.size, 1)))
    np.testing.assert_allclose(r2.wall_elevation_m, 0.0, atol=1e-15)
    # tiny jitter (below 1e-6 of the step) is not resampled
    tj = 0.002 * np.arange(6) + np.array([0, 1e-12, 0, 0, 0, 0])
    assert simulate_slosh(tj, np.zeros((6, 3)), R, H).times_s[1] == tj[1]


# ------------------------------------------------------------------ check_spill
def test_check_spill_margin_and_verdict() -> None:
    a = np.tile([1.0, 0.0, 0.0], (T.size, 1))
    rise = R / 9.81  # 3.06 mm, held: with settle_s = 0 the wave stays at the quasi-static level
    c = check_spill(T, a, R, H, freeboard_m=0.005, settle_s=0.0, required_margin_m=0.001)
    assert c.margin_m == pytest.approx(0.005 - rise, rel=1e-6) and not c.spilled
    assert c.max_elevation_m == pytest.approx(rise, rel=1e-6) and c.freeboard_m == 0.005
    assert c.required_margin_m == 0.001 and c.keeps_margin
    assert not check_spill(T, a, R, H, 0.005, settle_s=0.0, required_margin_m=0.002).keeps_margin
    assert check_spill(T, a, R, H, freeboard_m=0.003, settle_s=0.0).spilled
    assert not check_spill(T, a, R, H, freeboard_m=rise * 1.0001, settle_s=0.0).spilled
    exact = check_spill(T, _still(), R, H, freeboard_m=0.0, settle_s=0.0)
    assert exact.margin_m == 0.0 and not exact.spilled  # at rest, brim-full does not spill
    assert exact.keeps_margin  # margin 0 >= required 0
    d = c.to_dict()
    assert d == {"spilled": False, "margin_m": c.margin_m, "max_elevation_m": c.max_elevation_m,
                 "t_max_s": c.t_max_s, "freeboard_m": 0.005, "required_margin_m": 0.001, "radius_m": R,
                 "fill_height_m": H, "omega_radps": slosh_natural_frequency(R, H), "damping_ratio": 0.03}
    for fb in (-0.001, float("nan")):
        with pytest.raises(InputError, match=r"^freeboard_m must be >= 0 \(rim above the liquid surface\), got"):
            check_spill(T, a, R, H, fb)


def test_settling_extends_at_rest_with_the_last_axis() -> None:
    a = np.tile([1.0, 0.0, 0.0], (T.size, 1))
    c = check_spill(T, a, R, H, 0.01, settle_s=0.5)
    r = c.response
    assert r.times_s.size == T.size + int(np.ceil(0.5 / 0.002))
    np.testing.assert_allclose(np.diff(r.times_s), 0.002)
    # after the stop the acceleration is 0: the quasi-static elevation drops to 0 and the first mode rings on
    assert np.all(r.quasi_static_xy_m[T.size:] == 0.0)
    assert r.wall_elevation_m[T.size:].max() > 0.5 * R / 9.81
    th = np.radians(5.0)
    tilted = check_spill(T, _still(), R, H, 0.01, tilt_rad=np.full(T.size, th), settle_s=0.2)
    np.testing.assert_allclose(tilted.response.wall_elevation_m, R * np.tan(th), rtol=1e-9)  # tilt held
    ax = np.tile([np.sin(th), 0.0, np.cos(th)], (T.size, 1))
    tilted2 = check_spill(T, _still(), R, H, 0.01, container_axis_base=ax, settle_s=0.2)
    np.testing.assert_allclose(tilted2.response.wall_elevation_m, R * np.tan(th), rtol=1e-9)
    scalar = check_spill(T, _still(), R, H, 0.01, tilt_rad=th, settle_s=0.2)
    np.testing.assert_allclose(scalar.response.wall_elevation_m, R * np.tan(th), rtol=1e-9)


# ------------------------------------------------------------------ transports and the safe search
def test_transport_profiles_and_checks() -> None:
    rk = transport_slosh(R, H, 0.02, 1.0, settle_s=0.0)
    tr = transport_slosh(R, H, 0.02, 1.0, profile="trapezoid", settle_s=0.0)
    assert rk.max_elevation_m > 0 and tr.max_elevation_m != pytest.approx(rk.max_elevation_m, rel=1e-3)
    fixed = transport_slosh(R, H, 0.02, 1.0, max_jerk_mps3=10.0, settle_s=0.0)  # = 1 / 0.1, the default ramp
    assert fixed.max_elevation_m == pytest.approx(rk.max_elevation_m, rel=1e-12)
    slow = transport_slosh(R, H, 0.02, 1.0, jerk_ramp_s=0.3, settle_s=0.0)
    assert slow.max_elevation_m != pytest.approx(rk.max_elevation_m, rel=1e-3)
    for ramp in (0.0, -0.1, float("nan")):
        with pytest.raises(InputError, match=r"^jerk_ramp_s must be > 0 s, got"):
            transport_slosh(R, H, 0.02, 1.0, jerk_ramp_s=ramp)
    with pytest.raises(InputError, match=r"^profile must be 'ruckig' or 'trapezoid', got 'linear'$"):
        transport_slosh(R, H, 0.02, 1.0, profile="linear")
    far = transport_slosh(R, H, 0.02, 1.0, distance_m=0.6, max_velocity_mps=0.25, settle_s=0.0)
    assert far.response.times_s[-1] > rk.response.times_s[-1]
    damped = transport_slosh(R, H, 0.02, 1.0, damping_ratio=0.5, settle_s=1.0)
    assert damped.response.damping_ratio == 0.5
    assert damped.max_elevation_m != pytest.approx(transport_slosh(R, H, 0.02, 1.0, settle_s=1.0).max_elevation_m,
                                                   rel=1e-3)
    assert rk.response.times_s.size == np.arange(0.0, rk.response.times_s[-1] + 0.002, 0.002).size
    moon = transport_slosh(R, H, 0.02, 1.0, g=1.62, settle_s=0.0)
    assert moon.response.omega_radps == pytest.approx(slosh_natural_frequency(R, H, g=1.62))


def test_largest_safe_value_by_hand() -> None:
    margin = lambda x: 1.0 - x  # noqa: E731 - safe up to x = 1 - r
    assert largest_safe_value(margin, 0.5, 0.2) == 0.5  # hi itself is safe
    got = largest_safe_value(margin, 2.0, 0.0)  # boundary at 1.0
    assert got <= 1.0 and got == pytest.approx(1.0, rel=2e-3)
    assert margin(got) >= 0.0
    assert largest_safe_value(lambda x: -1.0, 2.0, 0.0) == 0.0  # nothing safe
    tight = largest_safe_value(margin, 2.0, 0.0, iterations=60)
    assert tight == pytest.approx(1.0, rel=1e-3)
    coarse = largest_safe_value(margin, 2.0, 0.0, iterations=0)
    assert coarse == pytest.approx(2.0 * 0.8**4, rel=1e-12)  # the scan's first safe value: 0.8192
    # the scan stops at hi * lo_fraction
    assert largest_safe_value(lambda x: 1e-4 - x, 1.0, 0.0, lo_fraction=1e-3) == 0.0
    assert largest_safe_value(lambda x: 1e-2 - x, 1.0, 0.0, lo_fraction=1e-3) > 0.0
    assert isinstance(largest_safe_value(margin, 2.0, 0.0), float)


def test_max_safe_acceleration_boundaries() -> None:
    a = max_safe_acceleration(R, H, 0.010, margin_m=0.002)
    assert transport_slosh(R, H, 0.010, a).margin_m >= 0.002
    assert transport_slosh(R, H, 0.010, a * 1.05).margin_m < 0.002
    assert max_safe_acceleration(R, H, 0.5, margin_m=0.0) == 50.0  # a tall rim keeps anything up to the cap
    assert max_safe_acceleration(R, H, 0.5, max_acceleration_mps2=20.0) == 20.0
    tr = max_safe_acceleration(R, H, 0.010, margin_m=0.002, profile="trapezoid")
    assert tr != pytest.approx(a, rel=1e-3)
    assert transport_slosh(R, H, 0.010, tr, profile="trapezoid").margin_m >= 0.002
    with pytest.raises(InputError, match=r"^margin_m must be >= 0, got"):
        max_safe_acceleration(R, H, 0.01, margin_m=-0.001)
    with pytest.raises(InputError, match=r"freeboard 4\.0 mm is below the required margin 5\.0 mm: the vessel is "
                                         r"too full to carry"):
        max_safe_acceleration(R, H, 0.004, margin_m=0.005)
    assert max_safe_acceleration(R, H, 0.005, margin_m=0.005) >= 0.0  # freeboard == margin is allowed


def test_spill_acceleration() -> None:
    s = spill_acceleration(R, H, 0.010)
    assert s == pytest.approx(max_safe_acceleration(R, H, 0.010, margin_m=0.0))
    assert spill_acceleration(R, H, 0.5) == math.inf
    assert spill_acceleration(R, H, 0.5, max_acceleration_mps2=10.0) == math.inf
    with pytest.raises(InputError, match="spill_acceleration has no margin_m"):
        spill_acceleration(R, H, 0.01, margin_m=0.001)


# ------------------------------------------------------------------ vessels
@dataclass
class _Vessel:
    height_m: float = 0.10
    radius_m: float = 0.03
    surface_per_fill_m: float = 0.08

    def inner_radius_at(self, z_m):
        return self.radius_m

    def liquid_height_m(self, fill):
        return self.surface_per_fill_m * fill


@dataclass
class _Bottomed(_Vessel):
    inner_bottom_m: float = 0.01
    rim_height_m: float = 0.095


@dataclass
class _OldBottom(_Vessel):
    inner_bottom_z_m: float = 0.02


def test_vessel_geometry_by_hand() -> None:
    assert vessel_slosh_geometry(_Vessel(), 0.5) == pytest.approx((0.03, 0.04, 0.06))
    assert vessel_slosh_geometry(_Bottomed(), 0.5) == pytest.approx((0.03, 0.03, 0.055))
    assert vessel_slosh_geometry(_OldBottom(), 0.5) == pytest.approx((0.03, 0.02, 0.06))
    assert vessel_slosh_geometry(_Vessel(), 1.25) == pytest.approx((0.03, 0.10, 0.0))  # brim-full is allowed
    for fill in (0.0, -0.2, float("nan")):
        with pytest.raises(InputError, match=r"^fill must be a fraction > 0 \(labware: of the nominal capacity\)"):
            vessel_slosh_geometry(_Vessel(), fill)
    with pytest.raises(InputError, match=r"vessel at fill 0\.1 gives liquid depth .* m and surface radius"):
        vessel_slosh_geometry(_Bottomed(), 0.1)  # surface 8 mm, bottom 10 mm
    with pytest.raises(InputError, match="gives liquid depth"):
        vessel_slosh_geometry(_Vessel(radius_m=0.0), 0.5)
    with pytest.raises(InputError, match=r"vessel at fill 1\.5 is over-full: the liquid stands 20\.0 mm above the rim"):
        vessel_slosh_geometry(_Vessel(), 1.5)


def test_vessel_wrappers_pass_everything_through() -> None:
    v = _Vessel()
    a = np.tile([1.0, 0.0, 0.0], (T.size, 1))
    c = check_vessel_spill(v, 0.5, T, a, settle_s=0.0, required_margin_m=0.001)
    ref = check_spill(T, a, 0.03, 0.04, 0.06, settle_s=0.0, required_margin_m=0.001)
    assert c.margin_m == pytest.approx(ref.margin_m) and c.required_margin_m == 0.001
    assert vessel_max_safe_acceleration(v, 0.5, margin_m=0.003) == pytest.approx(
        max_safe_acceleration(0.03, 0.04, 0.06, margin_m=0.003))



def test_too_full_message_in_millimetres() -> None:
    with pytest.raises(InputError, match=r"^freeboard 300\.0 mm is below the required margin 400\.0 mm"):
        max_safe_acceleration(R, H, 0.3, margin_m=0.4)


def test_max_safe_acceleration_uses_every_transport_setting() -> None:
    kw = {"distance_m": 0.12, "max_velocity_mps": 0.3, "damping_ratio": 0.1}
    for extra in ({}, {"max_jerk_mps3": 4.0}, {"jerk_ramp_s": 0.4}, {"profile": "trapezoid"}):
        args = {**kw, **extra}
        a = max_safe_acceleration(R, H, 0.004, margin_m=0.001, **args)
        assert 0 < a < 50.0, extra
        assert transport_slosh(R, H, 0.004, a, **args).margin_m >= 0.001
        assert transport_slosh(R, H, 0.004, a * 1.02, **args).margin_m < 0.001, extra
        at_zero = max_safe_acceleration(R, H, 0.004, margin_m=0.0, **args)
        assert spill_acceleration(R, H, 0.004, **args) == (math.inf if at_zero >= 50.0 else pytest.approx(at_zero))
    with pytest.raises(InputError, match=r"use max_safe_acceleration$"):
        spill_acceleration(R, H, 0.01, margin_m=0.001)
    with pytest.raises(InputError, match=r"^spill_acceleration has no margin_m"):
        spill_acceleration(R, H, 0.01, margin_m=0.001)


def test_vessel_max_safe_acceleration_passes_its_settings() -> None:
    full = _Vessel(surface_per_fill_m=0.09)  # 90 mm of liquid, 10 mm freeboard
    a3 = vessel_max_safe_acceleration(full, 1.0, margin_m=0.003)
    a5 = vessel_max_safe_acceleration(full, 1.0)
    assert a3 == pytest.approx(max_safe_acceleration(0.03, 0.09, 0.01, margin_m=0.003))
    assert a5 == pytest.approx(max_safe_acceleration(0.03, 0.09, 0.01))
    assert a3 > a5


def test_largest_safe_value_boundaries_are_inclusive() -> None:
    # a margin exactly at the requirement is safe: at hi, in the scan and in the bisection
    assert largest_safe_value(lambda x: 1.0 - x, 0.5, 0.5) == 0.5
    step = lambda x: 0.0 if x <= 0.8 else -1.0  # noqa: E731 - exactly 0 up to 0.8 (the scan's first value)
    assert largest_safe_value(step, 1.0, 0.0) == 0.8
    # the first scan value already safe: bisection between it and hi
    got = largest_safe_value(lambda x: 1.0 - x, 1.1, 0.0)
    assert 0.88 <= got <= 1.0 and got == pytest.approx(1.0, rel=1e-3)
    # the scan stops at hi * lo_fraction exactly: 0.8 is the last value it tries
    assert largest_safe_value(lambda x: 0.7 - x, 1.0, 0.0, lo_fraction=0.8) == 0.0
    assert largest_safe_value(lambda x: 0.7 - x, 1.0, 0.0, lo_fraction=0.6) > 0.0


def test_largest_safe_value_stops_at_a_relative_tolerance() -> None:
    calls: list[float] = []

    def margin(x: float) -> float:
        calls.append(x)
        return 0.01 - x  # boundary at 0.01

    got = largest_safe_value(margin, 0.02, 0.0)
    assert got <= 0.01 and got == pytest.approx(0.01, rel=1e-3)  # within 1e-3 of the boundary, relative
    assert 0.01 - got < 1e-3 * got
    assert len(calls) <= 16  # 4 scan steps and a handful of halvings, far from the 24-iteration cap


def test_vessel_geometry_zero_depth_and_overfull_message() -> None:
    @dataclass
    class _Flat(_Vessel):
        inner_bottom_m: float = 0.02

        def liquid_height_m(self, fill):
            return 0.02  # the surface at the inside of the base: no liquid

    with pytest.raises(InputError, match=r"gives liquid depth 0\.0 m"):
        vessel_slosh_geometry(_Flat(), 0.5)
    with pytest.raises(InputError, match=r"is over-full: the liquid stands 300\.0 mm above the rim"):
        vessel_slosh_geometry(_Vessel(), 5.0)  # surface 0.40 m, rim 0.10 m


def test_max_safe_acceleration_uses_gravity() -> None:
    kw = {"distance_m": 0.12, "max_velocity_mps": 0.3}
    a = max_safe_acceleration(R, H, 0.004, margin_m=0.001, g=5.0, **kw)
    assert transport_slosh(R, H, 0.004, a, g=5.0, **kw).margin_m >= 0.001
    assert transport_slosh(R, H, 0.004, a * 1.02, g=5.0, **kw).margin_m < 0.001


def test_largest_safe_value_bisection_keeps_an_exact_tie_safe() -> None:
    step = lambda x: 0.0 if x <= 0.9 else -1.0  # noqa: E731 - exactly 0 up to 0.9, the first bisection midpoint
    assert largest_safe_value(step, 1.0, 0.0) == 0.9


def test_max_safe_acceleration_uses_the_speed_limit() -> None:
    kw = {"distance_m": 0.6, "max_velocity_mps": 0.2}  # a long move the speed limit caps
    a = max_safe_acceleration(R, H, 0.004, margin_m=0.001, **kw)
    assert transport_slosh(R, H, 0.004, a, **kw).margin_m >= 0.001
    if a < 50.0:
        assert transport_slosh(R, H, 0.004, a * 1.02, **kw).margin_m < 0.001
    assert a != pytest.approx(max_safe_acceleration(R, H, 0.004, margin_m=0.001, distance_m=0.6), rel=1e-3)


# ------------------------------------------------------------------ internals seen through the public functions
def test_tilts_up_to_just_under_ninety_degrees_are_accepted() -> None:
    th = 1.1  # 63 deg
    r = simulate_slosh(T, _still(), R, H, tilt_rad=th)
    np.testing.assert_allclose(r.wall_elevation_m, R * np.tan(th), rtol=1e-9)
    with pytest.raises(InputError, match=r"^tilt_rad components must lie in \(-pi/2, pi/2\); a vessel tilted 90 "
                                         r"degrees has spilled$"):
        simulate_slosh(T, _still(), R, H, tilt_rad=-np.pi / 2)


def test_two_samples_are_extended_by_the_settling_time() -> None:
    c = check_spill(np.array([0.0, 0.002]), np.zeros((2, 3)), R, H, 0.01, settle_s=0.01)
    assert c.response.times_s.size == 2 + 5
    d = check_spill(T, _still(), R, H, 0.01)  # default settle_s: 2 s after the last sample
    assert d.response.times_s[-1] == pytest.approx(T[-1] + 2.0, abs=1e-9)
    assert d.t_max_s == d.response.t_max_s and isinstance(d.t_max_s, float)
    tr = transport_slosh(R, H, 0.02, 1.0)
    law_end = tr.response.times_s[-1] - 2.0
    assert law_end >= 0.2 / 0.5  # the move itself (0.3 m at most 0.5 m/s) lies before the settling
    short = transport_slosh(R, H, 0.02, 1.0, settle_s=0.0)
    assert short.response.times_s[-1] == pytest.approx(law_end, abs=0.0021)


def test_free_fall_limit_is_inclusive_at_exactly_a_tenth_of_g() -> None:
    fall = np.tile([0.0, 0.0, -9.0], (T.size, 1))  # f_z = 10 - 9 = 1 = 0.1 g exactly with g = 10
    with pytest.raises(InputError, match=r"^the container's specific force along its axis falls below 0\.1 g "
                                         r"\(free fall or inverted\)$"):
        simulate_slosh(T, fall, R, H, g=10.0)


def test_coarse_step_message_numbers() -> None:
    omega = slosh_natural_frequency(R, H)
    period = 2 * np.pi / omega
    t = np.arange(0.0, 2.0, 0.1)
    with pytest.raises(InputError) as info:
        simulate_slosh(t, np.zeros((t.size, 3)), R, H)
    assert str(info.value) == (f"trajectory step 100.0 ms is too coarse for the slosh period {period * 1e3:.0f} ms; "
                               f"sample at <= {period / 8 * 1e3:.1f} ms (e.g. Plan.dense(dt_s=0.002))")


@pytest.mark.parametrize(("jitter", "resampled"), [(2e-9, False), (1e-7, True), (1e-5, True)])
def test_jitter_threshold_for_resampling(jitter: float, resampled: bool) -> None:
    tj = 0.002 * np.arange(40)
    tj[7] += jitter
    r = simulate_slosh(tj, np.zeros((40, 3)), R, H)
    if resampled:
        np.testing.assert_allclose(r.times_s, 0.002 * np.arange(40), atol=1e-15)
    else:
        assert r.times_s[7] == tj[7]


def test_resampling_keeps_the_span_and_the_start() -> None:
    t = 1.0 + np.array([0.0, 0.002, 0.004, 0.007, 0.008, 0.010, 0.012])  # median step 2 ms, 12 ms span
    r = simulate_slosh(t, np.zeros((7, 3)), R, H)
    np.testing.assert_allclose(r.times_s, 1.0 + 0.002 * np.arange(7), atol=1e-12)


def test_resampled_axes_are_renormalised() -> None:
    t = np.array([0.0, 0.002, 0.005, 0.006, 0.008, 0.010, 0.012, 0.014, 0.016, 0.018])
    th = np.where(np.arange(10) % 2 == 0, 0.2, -0.2)  # the axis rocks between ±0.2 rad about y
    axes = np.stack([np.sin(th), np.zeros(10), np.cos(th)], axis=1)
    a = np.tile([0.5, 0.0, 0.0], (10, 1))
    r = simulate_slosh(t, a, R, H, container_axis_base=axes)
    tu = 0.002 * np.arange(10)  # the median step over the same span
    ua = np.stack([np.interp(tu, t, axes[:, k]) for k in range(3)], axis=1)
    ua /= np.linalg.norm(ua, axis=1, keepdims=True)
    ref = simulate_slosh(tu, a, R, H, container_axis_base=ua)
    np.testing.assert_allclose(r.elevation_xy_m, ref.elevation_xy_m, rtol=1e-12, atol=1e-15)


def test_one_fixed_axis_for_the_whole_trajectory_is_settled_too() -> None:
    th = np.radians(5.0)
    axis = np.array([np.sin(th), 0.0, np.cos(th)])  # (3,): not one per sample
    c = check_spill(T, _still(), R, H, 0.01, container_axis_base=axis, settle_s=0.2)
    np.testing.assert_allclose(c.response.wall_elevation_m, R * np.tan(th), rtol=1e-9)
    assert c.response.times_s.size == T.size + 100


def test_coarse_step_message_rounds_the_period_in_milliseconds() -> None:
    r = 0.022  # a period of 219.4 ms: a wrong scale would show as 220
    period = 2 * np.pi / slosh_natural_frequency(r, H)
    t = np.arange(0.0, 2.0, 0.1)
    with pytest.raises(InputError, match=rf"too coarse for the slosh period {period * 1e3:.0f} ms;"):
        simulate_slosh(t, np.zeros((t.size, 3)), r, H)
    assert f"{period * 1e3:.0f}" == "219"


def test_transport_is_sampled_to_its_end() -> None:
    # 0.30 m at 0.5 m/s, 1 m/s^2, 10 m/s^3 (the default 0.1 s ramp): 0.6 + 0.5 + 0.1 = 1.2 s
    c = transport_slosh(R, H, 0.02, 1.0, settle_s=0.0)
    assert c.response.times_s[-1] >= 1.2 - 1e-9
