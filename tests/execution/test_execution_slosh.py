"""Slosh model: formula checks, static limits, an independent ODE integration, the paper's liquid test."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from transgrasp.core.errors import InputError
from transgrasp.core.transform import RigidTransform
from transgrasp.execution import (
    ExecutionConfig,
    PlanConfig,
    check_spill,
    max_safe_acceleration,
    plan_pick_and_place,
    simulate_slosh,
    slosh_natural_frequency,
    spill_acceleration,
    transport_slosh,
    vessel_max_safe_acceleration,
    vessel_slosh_geometry,
)
from transgrasp.execution.slosh import KAPPA_1, XI_1, pendulum_length_m, slosh_mass_fraction

G = 9.81
R_BOTTLE, H_BOTTLE = 0.024, 0.10


class ProfileVessel:
    """A solid of revolution given by its inner radius at heights (inner bottom at z = 0); fill = volume fraction."""

    def __init__(self, z_m, r_m, height_m):
        self.z, self.r, self.height_m = np.asarray(z_m, float), np.asarray(r_m, float), float(height_m)
        self._zz = np.linspace(0.0, self.height_m, 4001)
        area = np.pi * np.interp(self._zz, self.z, self.r) ** 2
        self._vol = np.concatenate([[0.0], np.cumsum(0.5 * (area[1:] + area[:-1]) * np.diff(self._zz))])

    def inner_radius_at(self, z):
        return float(np.interp(z, self.z, self.r))

    def liquid_height_m(self, fill):
        return float(np.interp(fill * self._vol[-1], self._vol, self._zz, right=np.inf))


# 50 ml Erlenmeyer (DIN 12380-like: 49 mm inner base, cone to a 19 mm neck at 58 mm, rim at 83 mm)
ERLENMEYER_50 = ProfileVessel([0.0, 0.058, 0.083], [0.0245, 0.0095, 0.0095], 0.083)
BOTTLE_100 = ProfileVessel([0.0, H_BOTTLE], [R_BOTTLE, R_BOTTLE], H_BOTTLE)


def _transport_cfg():
    return ExecutionConfig(plan=PlanConfig(transport_m=0.30))


T_GRASP = RigidTransform(np.eye(3), [0.5, 0.0, 0.05], "grasp", "base")


def test_natural_frequency_formula_hand_computed():
    # w^2 = g xi / R tanh(xi h / R) = 9.81 * 1.8412 / 0.024 * tanh(3.8358) = 752.58 * 0.99907
    assert slosh_natural_frequency(0.024, 0.05) == pytest.approx(np.sqrt(752.58 * 0.99907), rel=1e-4)
    assert slosh_natural_frequency(0.024, 0.05) == pytest.approx(27.42, abs=0.01)
    assert pendulum_length_m(0.024, 0.05) == pytest.approx(G / 27.4205**2, rel=1e-4)
    np.testing.assert_allclose(XI_1, 1.8412, atol=1e-4)
    np.testing.assert_allclose(KAPPA_1, 2 / (1.8412**2 - 1), atol=1e-4)  # 0.8368
    # Abramson's mass ratio: tall tank (h/R = 10): 2/(xi (xi^2-1) 10) = 0.04545; shallow: -> 2/(xi^2-1)
    assert slosh_mass_fraction(0.02, 0.2) == pytest.approx(0.04545, abs=1e-4)
    assert slosh_mass_fraction(0.05, 1e-4) == pytest.approx(0.8368, abs=1e-3)


def test_simulated_free_oscillation_has_the_formula_frequency():
    R, h = 0.03, 0.04
    omega = np.sqrt(G * XI_1 / R * np.tanh(XI_1 * h / R))
    t = np.arange(0.0, 4.0, 0.001)
    acc = np.zeros((t.size, 3))
    acc[t < 0.05, 0] = 1.0  # a short push, then free oscillation
    resp = simulate_slosh(t, acc, R, h, damping_ratio=0.0)
    x = resp.elevation_xy_m[:, 0]
    free = t > 0.1
    tf, xf = t[free], x[free]
    crossings = np.nonzero(np.signbit(xf[1:]) != np.signbit(xf[:-1]))[0]
    t_cross = tf[crossings] - xf[crossings] * (tf[crossings + 1] - tf[crossings]) / (xf[crossings + 1] - xf[crossings])
    period = 2 * np.mean(np.diff(t_cross))
    assert 2 * np.pi / period == pytest.approx(omega, rel=0.01)
    assert resp.omega_radps == pytest.approx(omega, rel=1e-9)


def test_static_tilt_gives_R_tan_theta():
    t = np.arange(0.0, 1.0, 0.002)
    theta = np.radians(10.0)
    resp = simulate_slosh(t, np.zeros((t.size, 3)), R_BOTTLE, 0.05, tilt_rad=theta)
    np.testing.assert_allclose(resp.wall_elevation_m, R_BOTTLE * np.tan(theta), rtol=1e-9)
    axis = np.array([np.sin(theta), 0.0, np.cos(theta)])
    resp2 = simulate_slosh(t, np.zeros((t.size, 3)), R_BOTTLE, 0.05, container_axis_base=axis)
    np.testing.assert_allclose(resp2.wall_elevation_m, R_BOTTLE * np.tan(theta), rtol=1e-9)
    assert resp2.elevation_xy_m[0, 0] > 0  # leaning toward +x lifts the +x wall relative to the glass
    # tilting from upright to 20 deg (about y, toward +y) and holding: the wave settles at R tan(20 deg)
    t = np.arange(0.0, 8.0, 0.002)
    tilt = np.stack([np.zeros(t.size), np.radians(20.0) * np.clip(t / 0.3, 0, 1)], axis=1)
    resp3 = simulate_slosh(t, np.zeros((t.size, 3)), R_BOTTLE, 0.05, tilt_rad=tilt, damping_ratio=0.05)
    assert resp3.wall_elevation_m[-1] == pytest.approx(R_BOTTLE * np.tan(np.radians(20.0)), rel=0.01)
    assert resp3.wall_elevation_m.max() > resp3.wall_elevation_m[-1]  # it overshoots on the way


def test_steady_acceleration_gives_R_a_over_g_behind():
    t = np.arange(0.0, 1.0, 0.002)
    acc = np.tile([2.0, 0.0, 0.0], (t.size, 1))
    resp = simulate_slosh(t, acc, R_BOTTLE, 0.05)
    np.testing.assert_allclose(resp.elevation_xy_m[:, 0], -R_BOTTLE * 2.0 / G, rtol=1e-9)  # piles up at -x


def test_matches_an_independent_pendulum_integration():
    R, h, zeta = 0.024, 0.05, 0.03
    omega = np.sqrt(G * XI_1 / R * np.tanh(XI_1 * h / R))

    def a_of_t(t):
        return 1.5 * np.sin(2 * np.pi * 1.25 * t) * (t < 0.8)  # continuous: sin(2 pi) = 0 at the cut

    # pendulum mass: x'' + 2 zeta w x' + w^2 x = -a(t); first-mode wall amplitude = x kappa xi tanh(xi h/R)
    sol = solve_ivp(lambda t, y: [y[1], -a_of_t(t) - 2 * zeta * omega * y[1] - omega**2 * y[0]],
                    (0.0, 2.0), [0.0, 0.0], max_step=5e-4, rtol=1e-10, atol=1e-12, dense_output=True)
    t = np.arange(0.0, 2.0, 0.0005)
    eta_expected = sol.sol(t)[0] * KAPPA_1 * XI_1 * np.tanh(XI_1 * h / R) + (1 - KAPPA_1) * (-R * a_of_t(t) / G)
    acc = np.stack([a_of_t(t), np.zeros(t.size), np.zeros(t.size)], axis=1)
    resp = simulate_slosh(t, acc, R, h, damping_ratio=zeta)
    # small-angle: the model uses the exact slope a/g (no tan) for a horizontal push, so agreement is tight
    assert np.abs(resp.elevation_xy_m[:, 0] - eta_expected).max() < 1e-3 * np.abs(eta_expected).max() + 1e-7
    np.testing.assert_allclose(resp.pendulum_displacement_xy_m[:, 0], sol.sol(t)[0], atol=1e-6)


def test_closed_form_discretisation_equals_scipy():
    from scipy.signal import cont2discrete

    from transgrasp.execution.slosh import oscillator_foh_filter

    for w, z, dt in ((27.4, 0.03, 0.002), (12.0, 0.0, 0.01), (40.0, 0.5, 0.0005)):
        b, a = oscillator_foh_filter(w, z, dt)
        b_ref, a_ref, _ = cont2discrete(([w * w], [1.0, 2 * z * w, w * w]), dt, method="foh")
        np.testing.assert_allclose(b, np.ravel(b_ref), rtol=1e-8, atol=1e-14)
        np.testing.assert_allclose(a, a_ref, rtol=1e-10, atol=1e-14)


def test_paper_liquid_test_no_spill_at_half_fill():
    for vessel in (ERLENMEYER_50, BOTTLE_100):
        plan = plan_pick_and_place(T_GRASP, _transport_cfg(), vessel=vessel, fill=0.5)
        assert plan.segment("transport").length_m == pytest.approx(0.30)
        assert not plan.slosh.spilled and plan.slosh.margin_m > 0.005
        assert plan.transport_acceleration_mps2 == 1.0 and not plan.notes  # the paper's 1.0 m/s^2 kept
        d = plan.dense(0.002)
        speed = np.linalg.norm(d.velocities_mps[d.in_segments(["transport"])], axis=1)
        assert speed.max() == pytest.approx(0.5, abs=1e-6)


def test_ninety_percent_fill_at_5_mps2_spills():
    radius, depth, freeboard = vessel_slosh_geometry(BOTTLE_100, 0.9)
    assert (radius, depth, freeboard) == pytest.approx((0.024, 0.09, 0.01), abs=1e-5)
    for profile in ("ruckig", "trapezoid"):
        check = transport_slosh(radius, depth, freeboard, 5.0, distance_m=0.30, profile=profile)
        assert check.spilled and check.margin_m < 0
    # even a steady 5 m/s^2 would tilt the surface by R a/g = 12.2 mm > 10 mm freeboard
    assert freeboard < R_BOTTLE * 5.0 / G
    assert spill_acceleration(radius, depth, freeboard) < 5.0


def test_max_safe_acceleration_is_the_boundary():
    radius, depth, freeboard = 0.024, 0.09, 0.01
    a_safe = max_safe_acceleration(radius, depth, freeboard, margin_m=0.005)
    assert 0.1 < a_safe < 5.0
    assert transport_slosh(radius, depth, freeboard, a_safe).margin_m >= 0.005
    assert transport_slosh(radius, depth, freeboard, a_safe * 1.01).margin_m < 0.005
    assert vessel_max_safe_acceleration(BOTTLE_100, 0.9, margin_m=0.005) == pytest.approx(a_safe, rel=1e-3)
    # a margin-0 boundary lies above the margin-5-mm one
    assert spill_acceleration(radius, depth, freeboard) > a_safe


def test_conical_vessel_uses_the_surface_radius():
    radius, depth, freeboard = vessel_slosh_geometry(ERLENMEYER_50, 0.5)
    expected_r = 0.0245 + (0.0095 - 0.0245) * depth / 0.058  # on the cone: linear in z
    assert radius == pytest.approx(expected_r, rel=1e-6)
    assert freeboard == pytest.approx(0.083 - depth)
    assert 0.005 < depth < 0.058 and radius < 0.0245


def test_bad_input():
    t = np.arange(0.0, 1.0, 0.002)
    acc = np.zeros((t.size, 3))
    with pytest.raises(InputError, match="radius"):
        simulate_slosh(t, acc, -0.02, 0.05)
    with pytest.raises(InputError, match="millimetres"):
        simulate_slosh(t, acc, 24.0, 50.0)
    with pytest.raises(InputError, match="increasing"):
        simulate_slosh(t[::-1], acc, 0.024, 0.05)
    with pytest.raises(InputError, match="NaN"):
        simulate_slosh(t, np.full((t.size, 3), np.nan), 0.024, 0.05)
    with pytest.raises(InputError, match="shape"):
        simulate_slosh(t, acc[:, :1], 0.024, 0.05)
    with pytest.raises(InputError, match="too coarse"):
        simulate_slosh(np.arange(0.0, 2.0, 0.1), np.zeros((20, 3)), 0.024, 0.05)
    with pytest.raises(InputError, match="damping"):
        simulate_slosh(t, acc, 0.024, 0.05, damping_ratio=1.5)
    with pytest.raises(InputError, match="freeboard"):
        check_spill(t, acc, 0.024, 0.05, -0.01)
    with pytest.raises(InputError, match="too full"):
        max_safe_acceleration(0.024, 0.098, 0.002, margin_m=0.005)
    with pytest.raises(InputError, match="fill"):
        vessel_slosh_geometry(BOTTLE_100, -0.5)
    with pytest.raises(InputError, match="over-full"):
        vessel_slosh_geometry(BOTTLE_100, 1.5)


def test_nonuniform_samples_are_resampled():
    rng = np.random.default_rng(1)
    t = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0.0, 1.0, 700)]))
    acc = np.tile([1.0, 0.0, 0.0], (t.size, 1))
    resp = simulate_slosh(t, acc, R_BOTTLE, 0.05)
    assert np.all(np.diff(resp.times_s) > 0)
    np.testing.assert_allclose(np.diff(resp.times_s), np.diff(resp.times_s)[0])
    np.testing.assert_allclose(resp.wall_elevation_m, R_BOTTLE / G, rtol=1e-9)


def test_with_the_labware_catalogue():
    from transgrasp.labware import make_vessel

    erl, bottle, beaker = (make_vessel(n) for n in ("erlenmeyer_50ml", "reagent_bottle_100ml", "beaker_100ml"))
    for vessel in (erl, bottle):  # the paper's liquid test: 50% fill, 30 cm at 0.5 m/s and 1.0 m/s^2
        plan = plan_pick_and_place(T_GRASP, _transport_cfg(), vessel=vessel, fill=0.5)
        assert not plan.slosh.spilled and plan.transport_acceleration_mps2 == 1.0
        radius, depth, freeboard = vessel_slosh_geometry(vessel, 0.5)
        assert radius == pytest.approx(vessel.inner_radius_at(vessel.liquid_height_m(0.5)))
        assert freeboard == pytest.approx(vessel.spill_margin_m(0.5))
        assert depth == pytest.approx(vessel.liquid_height_m(0.5) - vessel.inner_bottom_m)
    # a 90%-full 100 ml beaker (15 mm freeboard) carried at 5 m/s^2 spills
    check = transport_slosh(*vessel_slosh_geometry(beaker, 0.9), 5.0, distance_m=0.30)
    assert check.spilled
