"""The UKF baseline on the simulator's flights (fprlog.sim.flight), through prepare().

The simulator draws random gains and biases, adds GPS white noise plus slow
wander and an EKF-like correlated attitude error, so the filter is checked against a
world it does not share its noise model with exactly. (The plane's pitot airspeed is
indicated, with a hidden pressure scale: the filter leaves it out.)
All twelve sensor parameters are estimated (gains left out would bias the biases).
"""

from __future__ import annotations

import pytest
from ukf_flights import sim_minute

from fprlog.prepare import prepare
from fprlog.sim.flight import simulate_flight
from fprlog.ukf import run_ukf

BIASES = ("gyro_bias_x", "gyro_bias_y", "gyro_bias_z",
          "accel_bias_x", "accel_bias_y", "accel_bias_z")


def _run(profile: str, seed: int, noise, duration: float, segment):
    sim = simulate_flight(profile, seed=seed, noise=noise, duration_s=duration)
    prepared = prepare(sim.log)
    b = sim.truth["boot_time_s"]
    segments = None if segment is None else [(b + segment[0], b + segment[1])]
    truth = {k: v["value"] for k, v in sim.truth["parameters"].items()}
    return run_ukf(prepared, segments=segments), truth, sim


#: the largest gyro-bias error of each one-minute window (ukf_flights.SIM_MINUTES), rounded
#: up, as documented in docs/ukf.md and measured by ``python benchmarks/bench_test_flights.py
#: --only ukf`` (benchmarks/results/bench_test_flights.md); each axis is bounded at twice it
GYRO_DOCUMENTED = {"plane-3": 9e-5, "copter-4": 3e-4}
#: the parameters each window holds (the same record): holding more fails
HELD = {"plane-3": {"accel_gain_x"}, "copter-4": {"accel_gain_x", "accel_gain_y"}}


def _check(result, truth, kinds, gyro_tol=0.002):
    for name in BIASES:
        est = result.parameters[name]
        err = est["value"] - truth[name]
        assert est["identifiable"], name
        assert abs(err) <= 3.0 * est["sigma"], (name, err, est["sigma"])
        if name.startswith("gyro"):
            assert abs(err) <= gyro_tol, (name, err)
    for name, est in result.parameters.items():
        if est["identifiable"]:
            assert abs(est["value"] - truth[name]) <= 3.0 * est["sigma"], name
        else:
            assert est["value"] == (1.0 if "_gain_" in name else 0.0)
    assert set(result.nis) == set(kinds)
    for kind in kinds:
        assert 0.5 <= result.nis[kind].mean_square <= 2.0, (kind, result.nis[kind])


@pytest.mark.parametrize("name", ["plane-3", "copter-4"])
def test_one_minute_of_simulated_flight_mems_imu(name):
    """One minute (a turn / a yaw spin with steps) with a MEMS-grade IMU. The plane's pitot
    logs an indicated airspeed with a hidden pressure scale, which the filter has no state
    for: it runs on GPS and attitude."""
    prepared, truth, segments = sim_minute(name)
    result = run_ukf(prepared, segments=segments)
    _check(result, truth, ("gps_pos", "gps_vel", "attitude"), 2 * GYRO_DOCUMENTED[name])
    held = {n for n, est in result.parameters.items() if not est["identifiable"]}
    assert held <= HELD[name], held


@pytest.mark.slow
@pytest.mark.parametrize("profile,seed", [("plane", 1), ("plane", 5), ("copter", 1),
                                          ("copter", 6)])
def test_three_minute_flights_study_noise(profile, seed):
    """Three-minute flights with the source study's IMU noise (0.07 rad/s, 0.12 m/s^2).
    Seed 1 is benchmarks/bench_ukf.py's flight, documented at 9.7e-4 (plane) and 1.1e-3 rad/s
    (copter) of gyro-bias error (benchmarks/results/bench_ukf.md): the 2e-3 bound is twice
    that."""
    kinds = ("gps_pos", "gps_vel", "attitude")
    result, truth, _ = _run(profile, seed, 1.0, 180.0, None)
    _check(result, truth, kinds, gyro_tol=2e-3)
