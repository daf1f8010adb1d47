"""run_ukf on the simulator's fixed-wing and multirotor motion with random sensor errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from ukf_flights import WINDOWS, synthetic_flight, window

from fprlog.errors import InsufficientDataError
from fprlog.ukf import DEFAULT_PARAMS, run_ukf
from fprlog.ukf.strapdown import SENSOR_PARAMS

BIASES = tuple(p for p in DEFAULT_PARAMS if "_bias_" in p)
GYRO = [p for p in BIASES if p.startswith("gyro")]


#: the largest gyro-bias error of each window (ukf_flights.WINDOWS), rounded up, as
#: documented in docs/ukf.md and measured by ``python benchmarks/bench_test_flights.py
#: --only ukf`` (benchmarks/results/bench_test_flights.md); each axis is bounded at twice it
#: (the 3-minute flights of benchmarks/bench_ukf.py are documented at 3e-5 and 5.7e-5: these
#: 60 s windows know less)
GYRO_DOCUMENTED = {"plane-1": 8e-5, "copter-2": 1.2e-4, "plane-4-two-segments": 1.2e-4,
                   "plane-1-gps-glitches": 9e-5, "plane-6-airspeed-wind": 1.4e-4}


def _check_biases(result, truth, gyro_tol=0.002):
    for name in BIASES:
        est = result.parameters[name]
        err = est["value"] - truth[name]
        assert est["identifiable"], name
        assert abs(err) <= 3.0 * est["sigma"], (name, err, est["sigma"])
        if name in GYRO:
            assert abs(err) <= gyro_tol, (name, err)


def _check_nis(result, kinds):
    assert set(result.nis) == set(kinds)
    for kind in kinds:
        st = result.nis[kind]
        assert st.n > 50, kind
        assert 0.5 <= st.mean_square <= 2.0, (kind, st)
        assert 0.85 <= st.frac_in_95 <= 1.0, (kind, st)


@pytest.mark.parametrize("name", ["plane-1", "copter-2"])
def test_biases_and_consistency_on_simulated_flights(name):
    """60 s windows (the copter's holds a full 360 deg yaw turn across +-180 deg)."""
    prepared, truth, _ = window(name)
    result = run_ukf(prepared, params=BIASES)
    _check_biases(result, truth, 2 * GYRO_DOCUMENTED[name])
    _check_nis(result, ("gps_pos", "gps_vel", "attitude"))
    # the smoother carried the information back to the start, where the filter knew nothing
    truth_v = np.array([truth[n] for n in BIASES])
    np.testing.assert_array_equal(result.filtered_history[0], 0.0)
    assert np.all(np.abs(result.bias_history[0] - truth_v) < 3.0 * result.bias_sigma_history[0])
    assert np.all(result.bias_sigma_history[0] < 0.2 * np.array([0.02] * 3 + [0.5] * 3))
    assert result.bias_history.shape == (result.times.size, 6)
    assert not result.warnings


def test_yaw_crossing_180_deg_is_tracked():
    prepared, _ = synthetic_flight("copter", 2, t0=125.0, t1=185.0)
    yaw = prepared.euler[:, 2]
    assert np.any(np.abs(np.diff(yaw)) > np.pi), "the test flight must cross +-180 deg"
    result = run_ukf(prepared, params=BIASES)
    yaw_s = np.interp(prepared.t_att, result.times, np.unwrap(result.states[:, 2]))
    err = (yaw_s - np.unwrap(yaw) + np.pi) % (2 * np.pi) - np.pi
    assert np.sqrt(np.mean(err ** 2)) < np.radians(0.5)


def test_gps_only_still_bounds_the_biases():
    prepared, truth = synthetic_flight("plane", 1, t0=40.0, t1=100.0)
    result = run_ukf(prepared, params=BIASES, options={"measurements": ("gps_pos", "gps_vel")})
    assert set(result.nis) == {"gps_pos", "gps_vel"}
    for name in BIASES:
        est = result.parameters[name]
        assert abs(est["value"] - truth[name]) <= 3.0 * est["sigma"], name
    # without attitude, the gyro biases are known less well than with it
    with_att = run_ukf(prepared, params=BIASES)
    assert all(result.parameters[n]["sigma"] > with_att.parameters[n]["sigma"] for n in GYRO)


def test_segments_share_the_sensor_parameters():
    prepared, truth, segs = window("plane-4-two-segments")
    result = run_ukf(prepared, segments=segs, params=BIASES)
    assert result.segments == segs
    assert result.times[0] == pytest.approx(5.0) and result.times[-1] == pytest.approx(95.0)
    assert not np.any((result.times > 35.0) & (result.times < 60.0))
    _check_biases(result, truth, 2 * GYRO_DOCUMENTED["plane-4-two-segments"])
    one = run_ukf(prepared, segments=segs[:1], params=BIASES)
    # two segments know the parameters better than the first alone
    assert all(result.parameters[n]["sigma"] < one.parameters[n]["sigma"] for n in BIASES)


def test_gps_outliers_are_gated_and_counted():
    prepared, truth, _ = window("plane-1-gps-glitches")
    glitch = np.arange(20, prepared.t_gps.size, 37)
    result = run_ukf(prepared, params=BIASES)
    assert result.nis["gps_pos"].rejected == glitch.size
    _check_biases(result, truth, 2 * GYRO_DOCUMENTED["plane-1-gps-glitches"])
    ungated = run_ukf(prepared, params=BIASES, options={"gate_probability": 0.0})
    assert ungated.nis["gps_pos"].mean_square > 20.0


def test_airspeed_with_wind_states():
    prepared, truth, _ = window("plane-6-airspeed-wind")
    wind = WINDOWS["plane-6-airspeed-wind"]["flight"]["wind_ned"]
    result = run_ukf(prepared, params=BIASES)
    assert "airspeed" in result.nis
    assert 0.5 <= result.nis["airspeed"].mean_square <= 2.0
    np.testing.assert_allclose(result.wind[result.times.size // 2], wind[:2], atol=0.5)
    _check_biases(result, truth, 2 * GYRO_DOCUMENTED["plane-6-airspeed-wind"])


def test_as_json_is_the_report_block():
    prepared, _ = synthetic_flight("plane", 1, t0=40.0, t1=60.0)
    result = run_ukf(prepared, params=("gyro_bias_x", "gyro_gain_y"))
    block = json.loads(json.dumps(result.as_json()))
    assert set(block["parameters"]) == {"gyro_bias_x", "gyro_gain_y"}
    for name, entry in block["parameters"].items():
        assert set(entry) == {"value", "sigma", "unit", "identifiable"}
    assert block["parameters"]["gyro_bias_x"]["unit"] == "rad/s"
    assert block["parameters"]["gyro_gain_y"]["unit"] == "1"
    assert set(block["consistency"]) == {"gps_pos", "gps_vel", "attitude"}
    assert block["consistency"]["gps_pos"]["dof"] == 3
    assert block["noise"]["gps_pos"]["source"] == "receiver h_acc/v_acc"
    assert block["steps"] == result.times.size


def test_unidentifiable_parameter_is_flagged_with_its_nominal_value():
    # a 20 s straight, level stretch says almost nothing about the yaw-axis gyro gain
    prepared, _ = synthetic_flight("plane", 1, t0=0.0, t1=18.0)
    result = run_ukf(prepared, params=("gyro_bias_y", "gyro_gain_z"))
    gain = result.parameters["gyro_gain_z"]
    assert not gain["identifiable"] and gain["value"] == 1.0
    assert result.parameters["gyro_bias_y"]["identifiable"]
    assert any("gyro_gain_z not identifiable" in w for w in result.warnings)


def test_bad_input_raises_clear_errors():
    prepared, _ = synthetic_flight("plane", 1, t0=40.0, t1=50.0)
    with pytest.raises(InsufficientDataError, match="no segment of at least 2 s"):
        run_ukf(prepared, segments=[(100.0, 200.0)])
    with pytest.raises(ValueError, match="unknown UKF option"):
        run_ukf(prepared, params=BIASES, options={"rate": 10})
    with pytest.raises(ValueError, match="unknown sensor parameter"):
        run_ukf(prepared, params=("gyro_bias_w",))


@pytest.mark.slow
@pytest.mark.parametrize("profile,seed", [("plane", 11), ("plane", 12), ("copter", 13),
                                          ("copter", 14)])
def test_full_flights_with_gains(profile, seed):
    """Three-minute flights, all twelve parameters (slow: ~10 s each)."""
    prepared, truth = synthetic_flight(profile, seed, t0=20.0, t1=200.0, gains=True)
    result = run_ukf(prepared, params=SENSOR_PARAMS)
    for name in SENSOR_PARAMS:
        est = result.parameters[name]
        if est["identifiable"]:
            assert abs(est["value"] - truth[name]) <= 3.0 * est["sigma"], name
    _check_biases(result, truth)
    _check_nis(result, ("gps_pos", "gps_vel", "attitude"))
