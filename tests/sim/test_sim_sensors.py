"""IMU corruption model (fprlog/sim/sensors.py)."""

from __future__ import annotations

import numpy as np
import pytest

from fprlog.sim.sensors import (ERROR_RANGES, PARAM_NAMES, PARAM_UNITS, STUDY_SIGMA_ACC,
                                STUDY_SIGMA_GYRO, ImuNoise, SensorErrors, apply_errors,
                                corrupt_imu)


def test_apply_errors_is_gain_times_true_plus_bias_per_axis():
    err = SensorErrors(gyro_gain=[1.01, 0.99, 1.0], gyro_bias=[0.01, -0.02, 0.03],
                       accel_gain=[1.0, 1.02, 0.98], accel_bias=[0.1, 0.2, -0.3])
    g = np.array([[1.0, 2.0, 3.0], [0.0, 0.0, 0.0]])
    a = np.array([[0.0, 0.0, -9.8], [1.0, 1.0, 1.0]])
    gm, am = apply_errors(err, g, a)
    assert gm[0] == pytest.approx([1.02, 1.96, 3.03])
    assert gm[1] == pytest.approx([0.01, -0.02, 0.03])
    assert am[0] == pytest.approx([0.1, 0.2, -9.8 * 0.98 - 0.3])
    gn, an = apply_errors(SensorErrors.none(), g, a)
    assert np.array_equal(gn, g) and np.array_equal(an, a)


def test_params_round_trip_names_and_units():
    err = SensorErrors.random(np.random.default_rng(1))
    p = err.as_params()
    assert tuple(p) == PARAM_NAMES and len(p) == 12
    assert PARAM_UNITS["gyro_bias_x"] == "rad/s" and PARAM_UNITS["accel_bias_z"] == "m/s^2"
    assert PARAM_UNITS["gyro_gain_y"] == "1"
    back = SensorErrors.from_params({k: {"value": v, "unit": PARAM_UNITS[k]} for k, v in p.items()})
    assert back.as_params() == p
    partial = SensorErrors.from_params({"accel_bias_y": 0.5})
    assert partial.accel_bias[1] == 0.5 and partial.gyro_gain.tolist() == [1, 1, 1]
    with pytest.raises(ValueError, match="unknown"):
        SensorErrors.from_params({"gyro_offset_x": 0.1})
    with pytest.raises(ValueError):
        SensorErrors(gyro_bias=[1.0, 2.0])


@pytest.mark.parametrize("ranges", ["study", "mems"])
def test_random_errors_stay_in_range_and_are_seeded(ranges):
    r = ERROR_RANGES[ranges]
    draws = [SensorErrors.random(np.random.default_rng(s), ranges=ranges) for s in range(200)]
    for f in ("gyro_bias", "accel_bias"):
        v = np.array([getattr(d, f) for d in draws])
        assert np.abs(v).max() <= r[f] and np.abs(v).max() > 0.9 * r[f]
    for f in ("gyro_gain", "accel_gain"):
        v = np.array([getattr(d, f) for d in draws]) - 1.0
        assert np.abs(v).max() <= r[f] and np.abs(v).max() > 0.9 * r[f]
    a = SensorErrors.random(np.random.default_rng(7), ranges=ranges).as_params()
    b = SensorErrors.random(np.random.default_rng(7), ranges=ranges).as_params()
    assert a == b
    with pytest.raises(ValueError):
        SensorErrors.random(np.random.default_rng(0), ranges="tactical")


def test_noise_levels_and_bias_drift():
    rng = np.random.default_rng(0)
    n = 20000
    t = np.arange(n) / 50.0
    z = np.zeros((n, 3))
    noise = ImuNoise.study(2.0)
    assert noise.gyro_sigma == 2 * STUDY_SIGMA_GYRO and noise.accel_sigma == 2 * STUDY_SIGMA_ACC
    g, a, gd, ad = corrupt_imu(SensorErrors.none(), noise, t, z, z, rng)
    assert np.std(g, axis=0) == pytest.approx([0.14] * 3, rel=0.03)
    assert np.std(a, axis=0) == pytest.approx([0.24] * 3, rel=0.03)
    assert not gd.any() and not ad.any()
    # random walk: the spread of the final bias change over many seeds ~ intensity sqrt(T)
    walk = ImuNoise(gyro_bias_walk=1e-3)
    ends = np.array([corrupt_imu(SensorErrors.none(), walk, t[:5000], z[:5000], z[:5000],
                                 np.random.default_rng(s))[2][-1] for s in range(100)])
    assert np.std(ends) == pytest.approx(1e-3 * np.sqrt(t[4999]), rel=0.15)
    assert ImuNoise.mems(drift=True).gyro_bias_walk > 0 and ImuNoise.mems().accel_bias_walk == 0
    with pytest.raises(ValueError):
        ImuNoise.study(-1.0)


def test_imu_environment_default_adds_only_the_temperature_and_truth_records_it():
    """ImuEnvironment() leaves the IMU's samples as they were (40 degC, no slope, no
    bias instability); a warm-up with slopes shifts the bias by slope x (T - T at the
    flight's start), so the truth's parameters stay the flight-start biases."""
    from fprlog.sim.flight import simulate_flight
    from fprlog.sim.sensors import ImuEnvironment, apply_imu_environment

    f = simulate_flight("m1", seed=2, rest_s=(20.0, 0.0))
    before = f.log.imu[0].stack(("gyro_x", "accel_z")).copy()
    apply_imu_environment(f, ImuEnvironment(), seed=2)
    assert np.array_equal(f.log.imu[0].stack(("gyro_x", "accel_z")), before)
    assert np.all(f.log.imu[0]["temperature"] == 40.0)
    assert f.truth["imu_environment"]["gyro_bias_instability"] == 0.0

    g = simulate_flight("m1", seed=2, rest_s=(20.0, 0.0))
    env = ImuEnvironment(start_c=20.0, end_c=50.0, time_constant_s=100.0,
                         gyro_temp_slope=[1e-3, 0.0, 0.0])
    apply_imu_environment(g, env, seed=2)
    imu = g.log.imu[0]
    temp = np.asarray(imu["temperature"])
    k0 = int(np.searchsorted(imu.time, g.trajectory.time[0]))
    shift = np.asarray(imu["gyro_x"]) - before[:, 0]
    assert shift[k0] == pytest.approx(0.0, abs=1e-6)
    assert shift == pytest.approx(1e-3 * (temp - temp[k0]), abs=1e-6)
    assert g.truth["imu_environment"]["gyro_temp_slope"] == [1e-3, 0.0, 0.0]
    assert temp[0] == 20.0 and temp[-1] > temp[0]
