"""The UKF process model: pre-integration, strapdown accuracy, sensor correction, wrapping."""

from __future__ import annotations

import numpy as np
import pytest

from fprlog.sim.sensors import SensorErrors, apply_errors
from fprlog.sim.profiles import make_profile
from fprlog.ukf.strapdown import SENSOR_PARAMS, StateLayout, Step, preintegrate, strapdown_fx, wrap_angle


def _integrate(profile: str, layout: StateLayout, theta: np.ndarray, errors: SensorErrors | None,
               t_end: float = 60.0, rate: float = 20.0):
    prof = make_profile(profile, seed=1)
    ti = np.arange(int(t_end * 50) + 1) / 50.0
    tr = prof.evaluate(ti)
    gyro, accel = (tr.gyro, tr.accel) if errors is None else apply_errors(errors, tr.gyro, tr.accel)
    bounds = np.arange(int(t_end * rate) + 1) / rate
    dth, dv = preintegrate(ti, gyro, accel, bounds)
    fx = strapdown_fx(layout)
    x = np.concatenate([tr.euler[0], tr.vel_ned[0], tr.pos_ned[0], theta])
    for k in range(bounds.size - 1):
        x = fx(x, Step(bounds[k], bounds[k + 1], dth[k], dv[k], prof.gravity))
    return x, prof.evaluate(bounds[-1:])


@pytest.mark.parametrize("profile", ["plane", "copter"])
def test_open_loop_strapdown_follows_the_true_motion(profile):
    """Noise-free IMU at 50 Hz, filter steps at 20 Hz: 60 s open loop stays on the truth."""
    layout = StateLayout(("gyro_bias_x",))
    x, truth = _integrate(profile, layout, np.zeros(1), None)
    assert np.max(np.abs(np.degrees(wrap_angle(x[:3] - truth.euler[0])))) < 0.005
    assert np.max(np.abs(x[3:6] - truth.vel_ned[0])) < 0.01
    assert np.max(np.abs(x[6:9] - truth.pos_ned[0])) < 0.2


def test_state_parameters_invert_the_sensor_model():
    """With gains and biases in the state equal to the IMU's, the result is the perfect one."""
    rng = np.random.default_rng(5)
    errors = SensorErrors.random(rng)
    layout = StateLayout(SENSOR_PARAMS)
    theta = np.array([errors.as_params()[n] for n in SENSOR_PARAMS])
    x_ok, truth = _integrate("plane", layout, theta, errors, t_end=20.0)
    x_bad, _ = _integrate("plane", layout, np.array([layout.nominal(n) for n in SENSOR_PARAMS]),
                          errors, t_end=20.0)
    err_ok = np.abs(x_ok[3:6] - truth.vel_ned[0]).max()
    err_bad = np.abs(x_bad[3:6] - truth.vel_ned[0]).max()
    assert err_ok < 0.01
    assert err_bad > 1.0
    np.testing.assert_array_equal(x_ok[9:], theta)


def test_preintegration_is_exact_for_piecewise_linear_signals():
    t = np.array([0.0, 0.1, 0.3, 0.4, 0.7])
    g = np.column_stack([t, 2 * t, np.ones_like(t)])
    bounds = np.array([0.0, 0.2, 0.7])
    dth, dv = preintegrate(t, g, -g, bounds)
    # integral of t over [0, .2] = .02, over [.2, .7] = .225 (linear signal: exact)
    np.testing.assert_allclose(dth[:, 0], [0.02, 0.225], atol=1e-12)
    np.testing.assert_allclose(dth[:, 2], [0.2, 0.5], atol=1e-12)
    np.testing.assert_allclose(dv, -dth, atol=1e-12)


def test_fx_is_the_same_for_rows_and_single_states():
    layout = StateLayout(("gyro_bias_z", "accel_gain_x"))
    fx = strapdown_fx(layout)
    rng = np.random.default_rng(2)
    X = np.column_stack([rng.uniform(-3, 3, (7, 3)) * [1, 0.4, 1], rng.normal(size=(7, 6)),
                         rng.normal(0, 0.01, 7), 1 + rng.normal(0, 0.01, 7)])
    step = Step(0.0, 0.05, np.array([0.01, -0.02, 0.03]), np.array([0.1, 0.0, -0.49]), 9.81)
    rows = fx(X, step)
    for i in range(7):
        np.testing.assert_allclose(fx(X[i], step), rows[i], atol=1e-14)
    assert np.all(np.abs(rows[:, :3]) <= np.pi)


def test_angle_residual_and_mean_wrap_across_180_deg():
    layout = StateLayout(("gyro_bias_x",))
    a = np.zeros(layout.n)
    b = np.zeros(layout.n)
    a[2], b[2] = np.radians(179.0), np.radians(-179.0)
    d = layout.residual(a, b)
    assert d[2] == pytest.approx(np.radians(-2.0))
    sig = np.tile(a, (3, 1))
    sig[1, 2], sig[2, 2] = np.radians(-179.0), np.radians(177.0)
    m = layout.mean(sig, np.array([0.5, 0.25, 0.25]))
    assert np.degrees(m[2]) == pytest.approx(179.0 + 0.25 * 2.0 - 0.25 * 2.0, abs=1e-9)
    step_reset = Step(0.0, 1.0, np.zeros(3), np.zeros(3), 9.8, reset=np.arange(9.0))
    out = strapdown_fx(layout)(np.ones(layout.n), step_reset)
    np.testing.assert_array_equal(out[:9], np.arange(9.0))
    assert out[9] == 1.0


def test_layout_rejects_unknown_or_repeated_names():
    with pytest.raises(ValueError, match="unknown sensor parameter"):
        StateLayout(("gyro_bias_q",))
    with pytest.raises(ValueError, match="repeated"):
        StateLayout(("gyro_bias_x", "gyro_bias_x"))
