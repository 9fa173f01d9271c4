"""Time laws: hand-computed durations, limits respected, vectorised evaluation equals ruckig's."""

import numpy as np
import pytest
from ruckig import InputParameter, Ruckig, Trajectory

from transgrasp.core.errors import InputError
from transgrasp.execution.trajectory import ruckig_rest_to_rest, trapezoid_rest_to_rest


def test_trapezoid_hand_computed():
    law = trapezoid_rest_to_rest(0.3, 0.5, 1.0)
    # t_acc = v/a = 0.5 s over 0.125 m each side, cruise 0.05 m at 0.5 m/s = 0.1 s
    assert law.duration_s == pytest.approx(1.1)
    p, v, a, _ = law.evaluate(np.array([0.25, 0.5, 0.55, 1.1]))
    np.testing.assert_allclose(p, [0.03125, 0.125, 0.15, 0.3])
    np.testing.assert_allclose(v, [0.25, 0.5, 0.5, 0.0])
    np.testing.assert_allclose(a, [1.0, 0.0, 0.0, 0.0])
    tri = trapezoid_rest_to_rest(0.1, 0.5, 1.0)  # v^2/a = 0.25 m > 0.1 m: triangular
    assert tri.duration_s == pytest.approx(2 * np.sqrt(0.1))
    assert tri.evaluate(np.sqrt(0.1))[1] == pytest.approx(np.sqrt(0.1))


def test_ruckig_hand_computed_duration_and_limits():
    law = ruckig_rest_to_rest(0.3, 0.5, 1.0, 10.0)
    # both limits reached: T = d/v + v/a + a/j = 0.6 + 0.5 + 0.1
    assert law.duration_s == pytest.approx(1.2, abs=1e-9)
    t = np.linspace(0.0, law.duration_s, 4001)
    p, v, a, j = law.evaluate(t)
    assert p[0] == 0.0 and p[-1] == pytest.approx(0.3, abs=1e-12)
    assert np.abs(v).max() <= 0.5 + 1e-9 and np.abs(a).max() <= 1.0 + 1e-9 and np.abs(j).max() <= 10.0 + 1e-9
    # finite differences agree with the analytic derivatives
    dt = t[1] - t[0]
    np.testing.assert_allclose(np.gradient(p, dt)[1:-1], v[1:-1], atol=1e-3)
    np.testing.assert_allclose(np.gradient(v, dt)[2:-2], a[2:-2], atol=2e-2)


def test_vectorised_evaluation_matches_ruckig_at_time():
    inp = InputParameter(1)
    inp.current_position, inp.target_position = [0.0], [0.17]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [0.5], [1.0], [10.0]
    traj = Trajectory(1)
    Ruckig(1).calculate(inp, traj)
    law = ruckig_rest_to_rest(0.17, 0.5, 1.0, 10.0)
    for t in np.linspace(0.0, traj.duration, 37):
        p, v, a = traj.at_time(float(t))
        pe, ve, ae, _ = law.evaluate(t)
        assert (pe, ve, ae) == pytest.approx((p[0], v[0], a[0]), abs=1e-12)


def test_bad_limits():
    with pytest.raises(InputError, match="v_max"):
        ruckig_rest_to_rest(0.3, -0.5, 1.0, 10.0)
    with pytest.raises(InputError, match="a_max"):
        trapezoid_rest_to_rest(0.3, 0.5, 0.0)
    with pytest.raises(InputError, match="segment length"):
        ruckig_rest_to_rest(float("nan"), 0.5, 1.0, 10.0)


def test_random_segments_reach_their_target_within_limits():
    rng = np.random.default_rng(7)
    for _ in range(25):
        d = float(rng.uniform(1e-3, 1.0))
        v, a, j = (float(x) for x in rng.uniform([0.05, 0.2, 1.0], [1.5, 5.0, 100.0]))
        for law, jmax in ((ruckig_rest_to_rest(d, v, a, j), j), (trapezoid_rest_to_rest(d, v, a), np.inf)):
            t = np.linspace(0.0, law.duration_s, 2001)
            p, vel, acc, jerk = law.evaluate(t)
            assert p[-1] == pytest.approx(d, abs=1e-9) and abs(vel[-1]) < 1e-9
            assert np.abs(vel).max() <= v * (1 + 1e-9) and np.abs(acc).max() <= a * (1 + 1e-9)
            assert np.abs(jerk).max() <= jmax * (1 + 1e-9)
            assert np.all(np.diff(p) >= -1e-12)  # rest to rest, never backwards


def test_slerp_between_equal_orientations_is_finite():
    """Regression: a constant-orientation segment must not produce NaN rotations."""
    from transgrasp.core.transform import axis_angle_to_matrix
    from transgrasp.execution.plan import rotations_slerp

    R = axis_angle_to_matrix([0.3, 1.0, 0.2], 1.0)
    for R1 in (R, R @ axis_angle_to_matrix([0.0, 0.0, 1.0], 1e-9)):
        out = rotations_slerp(R, R1, np.linspace(0.0, 1.0, 7))
        assert np.all(np.isfinite(out))
        np.testing.assert_allclose(out, np.broadcast_to(R, out.shape), atol=1e-8)
