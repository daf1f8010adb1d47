"""simulate_flight: the in-memory FlightLog and truth (fprlog/sim/flight.py, aiding.py)."""

from __future__ import annotations

import numpy as np
import pytest

from fprlog.atmosphere import eas2tas, isa_density
from fprlog.flightlog import FlightLog
from fprlog.geodesy import geodetic2ned, ned2geodetic
from fprlog.sim.aiding import GpsNoise, gauss_markov
from fprlog.sim.flight import simulate_flight
from fprlog.sim.sensors import ERROR_RANGES, PARAM_NAMES, SensorErrors, apply_errors


def test_noise_free_flight_is_the_truth():
    f = simulate_flight("m3", seed=4, noise=0.0, errors="none", aux_noise=0.0,
                        earth_rotation=False, pitot="none", vanes="none")
    assert isinstance(f.log, FlightLog)
    tr, imu = f.trajectory, f.log.imu[0]
    assert np.array_equal(imu.time, tr.time) and tr.time[0] == pytest.approx(10.0)
    assert np.array_equal(imu.stack(("gyro_x", "gyro_y", "gyro_z")), tr.gyro)
    assert np.array_equal(imu.stack(("accel_x", "accel_y", "accel_z")), tr.accel)
    gps = f.log.gps[0]
    ref = f.truth["reference"]
    n, e, d = geodetic2ned(gps["lat"], gps["lon"], gps["height"], ref["lat_deg"],
                           ref["lon_deg"], ref["height_m"])
    every = int(round(imu.rate_hz / gps.rate_hz))
    assert np.abs(np.column_stack([n, e, d]) - tr.pos_ned[::every]).max() < 1e-6
    assert np.abs(np.column_stack([gps["vel_n"], gps["vel_e"], gps["vel_d"]])
                  - tr.vel_ned[::every]).max() < 1e-12
    att = f.log.attitude.stack(("roll", "pitch", "yaw"))
    every = int(round(imu.rate_hz / f.log.attitude.rate_hz))
    assert np.abs(att - tr.euler[::every]).max() < 1e-12
    # a perfect pitot indicates the equivalent airspeed (ISA density at the ellipsoid height
    # the GPS reports), unbiased vanes the true flow angles
    pos = tr.pos_ned[::every]
    height = ned2geodetic(pos[:, 0], pos[:, 1], pos[:, 2], ref["lat_deg"], ref["lon_deg"],
                          ref["height_m"])[2]
    tas = f.log.airspeed["airspeed"] * eas2tas(isa_density(height))
    assert np.abs(tas - tr.airspeed[::every]).max() < 1e-9
    assert f.log.airspeed.notes["airspeed_kind"] == "indicated"
    fa = f.log.extra["flow_angles"]
    assert np.abs(fa["alpha"] - tr.alpha[::every]).max() < 1e-15
    assert np.abs(fa["beta"] - tr.beta[::every]).max() < 1e-15


def test_errors_and_noise_are_applied_as_stated():
    f0 = simulate_flight("plane", seed=9, noise=0.0, duration_s=30.0, error_ranges="study",
                         earth_rotation=False)
    g0, a0 = apply_errors(f0.errors, f0.trajectory.gyro, f0.trajectory.accel)
    assert np.array_equal(f0.log.imu[0].stack(("gyro_x", "gyro_y", "gyro_z")), g0)
    assert np.array_equal(f0.log.imu[0].stack(("accel_x", "accel_y", "accel_z")), a0)
    p = {k: v["value"] for k, v in f0.truth["parameters"].items()}
    assert tuple(p) == PARAM_NAMES and p == f0.errors.as_params()
    assert abs(p["accel_bias_x"]) <= ERROR_RANGES["study"]["accel_bias"]
    f2 = simulate_flight("plane", seed=9, noise=2.0, duration_s=30.0, error_ranges="study",
                         earth_rotation=False)
    # the noise level does not change the error draw, only the noise
    assert f2.errors.as_params() == f0.errors.as_params()
    res = f2.log.imu[0].stack(("gyro_x", "gyro_y", "gyro_z")) - g0
    assert np.std(res, axis=0) == pytest.approx([0.14] * 3, rel=0.05)
    assert f2.truth["imu_noise"]["factor"] == 2.0 and f2.truth["imu_noise"]["accel_sigma"] == 0.24
    mine = SensorErrors(gyro_bias=[0.01, 0.0, 0.0])
    f3 = simulate_flight("m1", seed=1, noise=0.0, errors=mine, earth_rotation=False)
    assert np.allclose(f3.log.imu[0]["gyro_x"] - f3.trajectory.gyro[:, 0], 0.01)
    with pytest.raises(ValueError):
        simulate_flight("m1", seed=1, errors="some")
    with pytest.raises(ValueError):
        simulate_flight("m1", seed=1, noise="loud")
    with pytest.raises(ValueError):
        simulate_flight("m1", seed=1, gps_rate=0.0)


def test_gps_latency_wander_and_vehicle_streams():
    f = simulate_flight("copter", seed=2, noise=0.0, errors="none", aux_noise=0.0,
                        gps=GpsNoise(latency=0.2), duration_s=60.0)
    assert f.log.airspeed is None and f.log.meta["vehicle_type"] == "quadrotor"
    assert f.log.params["ARSPD_TYPE"] == 0.0 and f.log.params["INS_ACCSCAL_X"] == 1.0
    prof_late = simulate_flight("copter", seed=2, noise=0.0, errors="none", aux_noise=0.0,
                                duration_s=60.0)
    gps, late = f.log.gps[0], prof_late.log.gps[0]
    # a fix stamped t reports where the vehicle was at t - 0.2 s
    assert np.abs(gps["vel_n"][1:] - late["vel_n"][:-1]).max() < 1e-12
    assert f.truth["gps_noise"]["latency"] == 0.2
    # default noise: GPS wander is slow (neighbouring fixes correlated), stationary sigma
    x = gauss_markov(np.random.default_rng(0), np.arange(20000) * 0.2, 1.5, 120.0, dims=1)[:, 0]
    assert np.std(x) == pytest.approx(1.5, rel=0.25)
    assert np.corrcoef(x[:-1], x[1:])[0, 1] > 0.99


def test_bias_drift_is_recorded_and_seeds_reproduce():
    a = simulate_flight("m2", seed=5, noise="mems", bias_drift=True)
    b = simulate_flight("m2", seed=5, noise="mems", bias_drift=True)
    c = simulate_flight("m2", seed=6, noise="mems", bias_drift=True)
    assert a.truth == b.truth and a.truth != c.truth
    assert np.array_equal(a.log.imu[0]["accel_x"], b.log.imu[0]["accel_x"])
    drift = a.truth["bias_drift_final"]
    assert set(drift) == {f"{s}_bias_{x}" for s in ("gyro", "accel") for x in "xyz"}
    assert 0 < abs(drift["gyro_bias_x"]) < 0.01
    assert a.truth["imu_noise"]["gyro_bias_walk"] > 0
    assert a.truth["seed"] == 5 and a.truth["profile"] == "m2"


@pytest.mark.parametrize("profile", ["plane", "copter"])
def test_the_imu_senses_the_earth_rotation(profile):
    """The logged IMU minus the Earth-relative motion is C^T Omega on the gyro (rad/s) and
    the Coriolis term C^T (2 Omega x v) on the accelerometer (m/s^2), to rounding."""
    from fprlog.geodesy import earth_rate_ned
    from fprlog.rotations import euler2dcm

    f = simulate_flight(profile, seed=2, noise=0.0, errors="none", aux_noise=0.0,
                        duration_s=40.0)
    assert f.truth["earth_rotation"] is True
    tr, imu = f.trajectory, f.log.imu[0]
    omega = earth_rate_ned(f.truth["reference"]["lat_deg"])
    c_nb = euler2dcm(tr.euler)
    d_gyro = imu.stack(("gyro_x", "gyro_y", "gyro_z")) - tr.gyro
    d_acc = imu.stack(("accel_x", "accel_y", "accel_z")) - tr.accel
    np.testing.assert_allclose(d_gyro, np.einsum("nji,j->ni", c_nb, omega), atol=1e-15)
    coriolis = np.einsum("nji,nj->ni", c_nb, 2.0 * np.cross(omega, tr.vel_ned))
    np.testing.assert_allclose(d_acc, coriolis, atol=1e-12)
    assert np.abs(d_gyro).max() > 5e-5
