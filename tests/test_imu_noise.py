"""fprlog.imu_noise: the Allan figures against seeded synthetic noise of known level, the
temperature slope on a simulated flight, the error model's rule, the pipeline's block."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fprlog.imu_noise import (FLICKER_FACTOR, MIN_WINDOW_S, MeasuredImuNoise, allan_curve,
                              error_model_sigma, measure_imu_noise, read_bias_instability,
                              read_random_walk)
from fprlog.sim.sensors import ImuEnvironment, apply_imu_environment, flicker_noise

FS = 100.0
SEEDS = 20


def _white_and_walk(seed: int, n_arw: float, k_rrw: float, seconds: float) -> np.ndarray:
    """White rate noise of density n_arw^2 plus a rate random walk of k_rrw (unit/s/sqrt(s))."""
    rng = np.random.default_rng(seed)
    n = int(seconds * FS)
    return (n_arw * math.sqrt(FS) * rng.standard_normal(n)
            + k_rrw * math.sqrt(1.0 / FS) * np.cumsum(rng.standard_normal(n)))


def test_random_walk_on_white_noise_and_rate_random_walk():
    """N of 20 seeded 60 s series (white 4e-4 rad/s/sqrt(Hz), rate random walk 1e-5):
    the mean within 3 standard errors of the truth, the standard error taken from the 20
    estimates' own spread (1.1 % of N per series when written); the reported 1-sigma
    within a factor 2 of that spread, and every estimate within 4 reported sigmas."""
    truth = 4e-4
    got, sig = [], []
    for seed in range(SEEDS):
        c = allan_curve(_white_and_walk(seed, truth, 1e-5, 60.0), FS)
        n, s, taus, status = read_random_walk(c, FS)
        assert status.startswith("measured") and taus[0] < 1.0
        got.append(n)
        sig.append(s)
    got, sig = np.array(got), np.array(sig)
    spread = got.std(ddof=1)
    assert abs(got.mean() - truth) < 3.0 * spread / math.sqrt(SEEDS)
    assert 0.5 < np.mean(sig) / spread < 2.0
    assert np.all(np.abs(got - truth) < 4.0 * sig)


def test_bias_instability_on_flicker_noise():
    """B of 20 seeded 300 s series of white noise (1e-4) plus flicker of B = 5e-4 (its
    Allan floor 0.664 B), read as the fitted floor: the mean within 3 standard errors (from
    the estimates' spread, 7.6 % of B per series when written; the mean then 0.96 B), and
    the spread itself under 15 %."""
    truth = 5e-4
    got = []
    for seed in range(SEEDS):
        rng = np.random.default_rng(100 + seed)
        n = int(300 * FS)
        x = 1e-4 * math.sqrt(FS) * rng.standard_normal(n) + flicker_noise(rng, n, FS, truth)[:, 0]
        b, tau, _, _ = read_bias_instability(allan_curve(x, FS), FS)
        assert 1.0 < tau <= 30.0
        got.append(b)
    got = np.array(got)
    spread = got.std(ddof=1)
    assert abs(got.mean() - truth) < 3.0 * spread / math.sqrt(SEEDS)
    assert spread < 0.15 * truth


def test_random_walk_is_not_lifted_by_the_floor():
    """White noise N = 4.24e-4 with flicker whose floor (0.664 x 5e-4) equals the white
    line at tau = 1.6 s: the fitted N of 20 seeded 300 s series within 3 standard errors
    of the truth (spread 0.9 % when written)."""
    truth = 4.24e-4
    got = []
    for seed in range(SEEDS):
        rng = np.random.default_rng(200 + seed)
        n = int(300 * FS)
        x = truth * math.sqrt(FS) * rng.standard_normal(n) + flicker_noise(rng, n, FS, 5e-4)[:, 0]
        got.append(read_random_walk(allan_curve(x, FS), FS)[0])
    got = np.array(got)
    assert abs(got.mean() - truth) < 3.0 * got.std(ddof=1) / math.sqrt(SEEDS)


def test_flicker_floor_is_0664_b():
    """The simulator's flicker noise has the Allan floor IEEE Std 952 gives it."""
    rng = np.random.default_rng(7)
    c = allan_curve(flicker_noise(rng, 60000, FS, 1e-3)[:, 0], FS)
    mid = (c.tau_s >= 0.1) & (c.tau_s <= 10.0)
    assert np.median(c.adev[mid]) / 1e-3 == pytest.approx(FLICKER_FACTOR, rel=0.05)


def test_a_short_window_says_too_short():
    """White noise plus flicker whose floor lies beyond T/10 of a 20 s window: the bias
    instability is an upper bound, said so."""
    rng = np.random.default_rng(3)
    n = int(20 * FS)
    x = 4e-3 * math.sqrt(FS) * rng.standard_normal(n) + flicker_noise(rng, n, FS, 1e-4)[:, 0]
    b, _, status, _ = read_bias_instability(allan_curve(x, FS))
    assert status.startswith("too short") and b > 1e-4


def _noise(window_s: float, n: float | None) -> MeasuredImuNoise:
    from fprlog.imu_noise import IMU_AXES, AxisNoise, AllanCurve

    c = AllanCurve(np.array([0.1]), np.array([1.0]), np.array([10.0]), window_s)
    axes = {a: AxisNoise(a, c, n, None, None, "measured" if n else "no white region",
                         None, None, "") for a in IMU_AXES}
    return MeasuredImuNoise(0, (0.0, window_s), 50.0, axes)


def test_error_model_rule():
    """Measured where the window is long enough and the flight is not much noisier;
    assumed otherwise, each with its reason."""
    assumed = np.full(6, 0.003)
    n = 0.003 / math.sqrt(50.0)
    sigma, src = error_model_sigma(_noise(42.0, n * 0.9), assumed, 50.0)
    assert np.allclose(sigma, 0.9 * 0.003) and src == ["measured: rest 42 s"] * 6
    sigma, src = error_model_sigma(_noise(MIN_WINDOW_S - 1, n), assumed, 50.0)
    assert np.array_equal(sigma, assumed) and all("< 10 s" in s for s in src)
    sigma, src = error_model_sigma(_noise(60.0, n / 3.0), assumed, 50.0)
    assert np.array_equal(sigma, assumed) and all("vibration" in s for s in src)
    sigma, src = error_model_sigma(None, assumed, 50.0)
    assert np.array_equal(sigma, assumed) and all("no rest window" in s for s in src)


@pytest.fixture(scope="module")
def warm_flight():
    from fprlog.sim.flight import simulate_flight

    f = simulate_flight("plane", seed=3, noise="mems", rest_s=(120.0, 60.0))
    env = ImuEnvironment(start_c=30.0, end_c=45.0, time_constant_s=200.0,
                         gyro_temp_slope=[2e-4, -1e-4, 5e-5],
                         accel_temp_slope=[3e-3, 0.0, -2e-3])
    return apply_imu_environment(f, env, seed=3)


def test_temperature_slope_on_a_simulated_flight(warm_flight):
    """A board warming from 30 towards 45 degC: every axis's slope within 3 sigma of the
    simulator's truth, identifiable, the warm-up's time correlation named."""
    m = measure_imu_noise(warm_flight.log)
    truth = warm_flight.truth["imu_environment"]
    want = truth["gyro_temp_slope"] + truth["accel_temp_slope"]
    for (axis, s), k in zip(m.temperature.items(), want):
        assert s.identifiable, axis
        assert abs(s.slope - k) < 3.0 * s.sigma, (axis, s.slope, k, s.sigma)
        assert "moved with time" in s.reason
    n = 0.003 / math.sqrt(m.rate_hz)
    for a in ("gyro_x", "gyro_y", "gyro_z"):
        v = m.axes[a]
        assert abs(v.random_walk - n) < 4.0 * v.random_walk_sigma


def test_no_temperature_span_no_slope():
    from fprlog.sim.flight import simulate_flight

    f = apply_imu_environment(simulate_flight("plane", seed=4, noise="mems",
                                              rest_s=(30.0, 0.0)), ImuEnvironment(), seed=4)
    m = measure_imu_noise(f.log)
    assert m.temperature and not any(s.identifiable for s in m.temperature.values())
    assert "less than 5 degC" in m.temperature["gyro_x"].reason


def test_pipeline_block(warm_flight, tmp_path):
    """calibrate: the imu_noise block with what the error model used, valid JSON, and the
    terminal lines."""
    from fprlog.calibrate import CalibrationOptions, calibrate
    from fprlog.report.json_report import validate_report
    from fprlog.report.text import render_report
    from fprlog.sim.writers import write_log

    path = tmp_path / "warm.bin"
    write_log(warm_flight, path)
    report = calibrate(str(path), CalibrationOptions(ukf=False)).report
    assert validate_report(report) == []
    block = report["imu_noise"]
    assert block["window_s"] > 100
    assert {u["source"] for u in block["used"].values()} == {f"measured: rest "
                                                             f"{block['window_s']:.0f} s"}
    assert block["temperature"]["axes"]["gyro_x"]["identifiable"]
    assert "noise" in report["timing"]
    text = render_report(report)
    assert "gyro angle random walk (deg/sqrt(h))" in text
    assert "INS_TCAL1_ENABLE" in text


def test_real_pixhawk_rest_and_its_vibrating_flight(real_log):
    """dkla_log171.bin (Pixhawk 1, 28 s of rest at 50 Hz): the gyro's angle random walk is
    a MEMS gyro's (0.1-0.5 deg/sqrt(h); 0.20-0.28 when written), the bias instability only a
    bound (the window is too short for the floor), and the flight, several times noisier
    than the rest on every axis, keeps the error model at the flight's level."""
    from fprlog.calibrate import CalibrationOptions, calibrate

    report = calibrate(str(real_log("dkla_log171.bin")), CalibrationOptions(ukf=False)).report
    block = report["imu_noise"]
    for a in ("gyro_x", "gyro_y", "gyro_z"):
        v = block["axes"][a]
        assert 0.1 < v["random_walk_deg_per_sqrt_h"] < 0.5
        assert v["bias_instability_status"].startswith("too short")
    for u in block["used"].values():
        assert u["source"].startswith("assumed") and "vibration" in u["source"]
        assert u["sigma_per_sample"] == u["flight_sigma_per_sample"]
