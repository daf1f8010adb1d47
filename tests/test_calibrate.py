"""``fprlog.calibrate``: accuracy on simulated flights, real logs against the onboard EKF,
and the logs that cannot be calibrated (exit code 3 with the right reason).

Each flight is calibrated once per process (``calibrate_cases``) and many things are
asserted on that one result.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from calibrate_cases import real_calibration, simulated_calibration, simulated_log
from fprlog.calibrate import (CalibrationOptions, calibrate, decimate_imu, parse_outputs,
                              parse_params)
from fprlog.errors import InsufficientDataError, MissingStreamError, exit_code_for
from fprlog.model.parameters import IMU_PARAMS
from fprlog.report.json_report import validate_report

#: the acceptance limits of issue 8 (SI)
LIMITS = {"gyro_bias": 0.0005, "accel_bias": 0.03, "gyro_gain": 0.005, "accel_gain": 0.01}

#: the documented |error| per flight and parameter class (docs/calibrate.md, "Accuracy
#: (measured)": the largest of the class's axes, rounded up), measured by
#: ``python benchmarks/bench_test_flights.py --only calibrate``
#: (benchmarks/results/bench_test_flights.md); each parameter is bounded at twice it
#: (issue 30: a several-fold loss of accuracy fails), beside 3 reported sigmas
DOCUMENTED = {("plane", "gyro_bias"): 1.2e-4, ("plane", "gyro_gain"): 3.0e-3,
              ("plane", "accel_bias"): 8e-3, ("plane", "accel_gain"): 3e-4,
              ("copter_cal", "gyro_bias"): 3.2e-4, ("copter_cal", "gyro_gain"): 1.3e-3,
              ("copter_cal", "accel_bias"): 0.022, ("copter_cal", "accel_gain"): 2e-4}
#: the parameters each flight holds at nominal (documented beside the figures); the count is
#: bounded by that many, so that a flight holding more fails
HELD = {"plane": {"accel_gain_x", "accel_gain_y"},
        "copter_cal": {"gyro_gain_y", "accel_gain_x", "accel_gain_y"},
        "copter": {"gyro_gain_y", "accel_bias_z", "accel_gain_x", "accel_gain_y",
                   "accel_gain_z"}}

#: what the estimator does not yet meet on these flights (see docs/calibrate.md, "Accuracy"):
#: (flight, parameter) -> reason. strict: a fix makes the test fail until the entry goes.
#: (The near-hover ``copter`` flight's z accelerometer bias, flagged because its gain cannot
#: be separated, is tested as flagged by test_hover_flags_the_z_accelerometer_pair; the
#: multirotor acceptance flight is ``copter_cal``, with vertical pumps.)
KNOWN_SHORTFALLS: dict[tuple[str, str], str] = {}

#: the flights of issue 8's acceptance test
ACCEPTANCE = ("plane", "copter_cal")


def _family(name: str) -> str:
    return name[:-2]


def _check(flight: str, name: str) -> None:
    cal = simulated_calibration(flight)
    _, truth = simulated_log(flight)
    p = cal.report["parameters"][name]
    err = p["value"] - truth["parameters"][name]["value"]
    if not p["identifiable"]:
        assert p["sigma"] is None and p["reason"]
        assert p["value"] == (1.0 if "_gain_" in name else 0.0)
        # biases must be right whether or not their gain could be identified
        assert "_gain_" in name, f"{name} not identifiable: {p['reason']}"
        assert name in HELD[flight], f"{name} held: {p['reason']}"
        return
    assert abs(err) <= LIMITS[_family(name)], f"{name}: error {err:.3g}"
    bound = 2.0 * DOCUMENTED[(flight, _family(name))]
    assert abs(err) <= bound, f"{name}: error {err:.3g} > 2 x the documented {bound / 2:.2g}"
    assert abs(err) <= 3.0 * p["sigma"], f"{name}: error {err:.3g} > 3 sigma {p['sigma']:.3g}"


@pytest.mark.parametrize("flight", sorted(HELD))
def test_held_parameters_at_most_the_documented(flight):
    """Each flight holds at most the parameters documented as held (a flight that holds more
    has lost information, and the per-parameter test would skip them)."""
    params = simulated_calibration(flight).report["parameters"]
    held = {n for n in IMU_PARAMS if not params[n]["identifiable"]}
    assert len(held) <= len(HELD[flight]) and held <= HELD[flight], held


def _cases():
    out = []
    for flight in ACCEPTANCE:
        for name in IMU_PARAMS:
            why = KNOWN_SHORTFALLS.get((flight, name))
            marks = [pytest.mark.xfail(strict=True, reason=why)] if why else []
            out.append(pytest.param(flight, name, marks=marks, id=f"{flight}-{name}"))
    return out


@pytest.mark.parametrize("flight, name", _cases())
def test_simulated_accuracy_within_limits_and_three_sigma(flight, name):
    _check(flight, name)


@pytest.mark.parametrize("flight", ["plane", "copter", "copter_cal"])
def test_simulated_report_is_complete(flight):
    cal = simulated_calibration(flight)
    rep = cal.report
    assert validate_report(rep) == []
    assert rep["log"]["format"] == ("tlog" if flight == "plane" else "dataflash")
    assert rep["log"]["imu_rate_hz"] == pytest.approx(50.0, rel=0.01)
    assert rep["log"]["imu_decimation"] == (1 if flight == "plane" else 2)
    used = [s for s in rep["segments"] if s["used"]]
    assert len(used) >= 3 and all(10.0 <= s["duration_s"] <= 31.0 for s in used)
    assert set(rep["timing"]) >= {"read", "prepare", "segments", "fit", "identifiability",
                                  "ukf", "onboard"}
    assert rep["ukf"] is not None and rep["ukf"]["parameters"]
    assert abs(rep["parameters"]["gps_time_offset"]["value"]) < 0.05   # simulator: no latency
    # the fit explains the GPS to its simulated noise level (0.3 m white + 1 m wander)
    assert rep["fit"]["pos_n"]["rmse"] < 1.5 and rep["fit"]["vel_n"]["rmse"] < 0.3
    # the copter's x/y accelerometer gains see no specific force: flagged, with the reason
    if flight.startswith("copter"):
        for n in ("accel_gain_x", "accel_gain_y"):
            assert not rep["parameters"][n]["identifiable"]
            assert any(w.startswith(n) for w in rep["warnings"])


def test_hover_flags_the_z_accelerometer_pair():
    """Near hover the z specific force is always about -g: the z accelerometer gain and
    bias cannot be separated, and both are flagged (held at 1 and 0, with the reason)
    rather than reported wrong with a small sigma. The same flight with vertical pumps
    (``copter_cal``) determines both."""
    rep = simulated_calibration("copter").report
    for n, nominal in (("accel_gain_z", 1.0), ("accel_bias_z", 0.0)):
        p = rep["parameters"][n]
        assert not p["identifiable"] and p["sigma"] is None and p["value"] == nominal
        assert "x its range" in p["reason"], p["reason"]
        assert any(w.startswith(n + " not identifiable") for w in rep["warnings"])
    pumped = simulated_calibration("copter_cal").report["parameters"]
    assert pumped["accel_gain_z"]["identifiable"] and pumped["accel_bias_z"]["identifiable"]
    assert pumped["accel_gain_z"]["sigma"] < 0.1 * 0.05          # 0.1 x the MEMS gain range


def test_robust_fit_rejects_gps_glitches_and_counts_them(tmp_path):
    """The robust fit alone (fault detection off) rejects the glitched fixes; with it on
    (the default) fprlog.faults finds every one first and drops it (reported)."""
    from fprlog.io import read_log
    from fprlog.calibrate import calibrate_log
    from fprlog.faults import detect_faults
    from fprlog.prepare import prepare

    path, truth = simulated_log("plane")
    log = read_log(path)
    gps = log.gps[0]
    rng = np.random.default_rng(5)
    idx = rng.choice(np.arange(100, len(gps) - 100), 12, replace=False)
    gps.columns["lat"] = gps["lat"].copy()
    gps.columns["lat"][idx] += 40.0 / 111_000.0          # 40 m northward jumps
    found = detect_faults(prepare(log))
    assert [f.kind for f in found] == ["gps_glitch"] * 12
    assert sorted(f.t_start for f in found) == sorted(gps.time[idx])
    cal = calibrate_log(log, CalibrationOptions(ukf=False, params=("gyro_bias_x", "gyro_bias_y",
                                                                   "gyro_bias_z"),
                                                detect_faults=False))
    rep = cal.report
    assert rep["fit"]["pos_n"]["rejected"] >= 8
    assert any(w.startswith("outliers rejected") and "pos_n" in w for w in rep["warnings"])
    for n in ("gyro_bias_x", "gyro_bias_y"):
        assert abs(rep["parameters"][n]["value"] - truth["parameters"][n]["value"]) < 0.0005


def test_nominal_climb_rate_from_gps_height_without_gps_vertical_velocity():
    """A tlog's GPS_RAW_INT has no vel_d: each segment's nominal initial climb rate (the
    centre of its +-5 m/s bounds) comes from the GPS height, so a segment starting in a
    steep climb has its true state well inside the bounds (with 0 m/s it was outside, and
    the accelerometer's z bias and gain took up the difference)."""
    from fprlog.calibrate import build_problem
    from fprlog.prepare import prepare
    from fprlog.sim import simulate_flight

    flight = simulate_flight("plane", seed=31, noise="mems", duration_s=80.0, gps_rate=5.0,
                             att_rate=5.0, airspeed_rate=5.0)
    flight.log.gps[0].columns["vel_d"] = np.full(len(flight.log.gps[0]), np.nan)
    windows = [(20.0, 40.0), (40.0, 60.0), (60.0, 80.0)]           # 40 s: in a 6 deg climb
    prob = build_problem(prepare(flight.log), windows, ("accel_bias_z",),
                         ("position", "velocity", "attitude", "airspeed"), None)
    tr = flight.trajectory
    lo, hi = prob.bounds
    for k, (a, _) in enumerate(windows):
        i = prob.param_names.index(f"seg{k}.vel_d")
        true = float(np.interp(a, tr.time, tr.vel_ned[:, 2]))
        assert abs(prob.x_nominal[i] - true) < 1.0, (k, prob.x_nominal[i], true)
        assert lo[i] + 2.0 < true < hi[i] - 2.0
    assert float(np.interp(40.0, tr.time, tr.vel_ned[:, 2])) < -5.0


def _simulated_tlog(tmp_path, imu_rate: float):
    from fprlog.sim import simulate_flight
    from fprlog.sim.writers import write_log

    flight = simulate_flight("plane", seed=8, noise="mems", imu_rate=imu_rate, gps_rate=5.0,
                             att_rate=5.0, airspeed_rate=5.0, duration_s=60.0)
    path, tpath = write_log(flight, tmp_path / f"plane_{imu_rate:g}hz.tlog")
    return path, json.loads(tpath.read_text())


def test_imu_at_the_minimum_rate_is_accepted(tmp_path):
    """RAW_IMU logged at exactly 20 Hz measures just under it (19.99999 Hz from the time
    stamps) and must pass the >= 20 Hz check."""
    path, truth = _simulated_tlog(tmp_path, 20.0)
    names = ("gyro_bias_x", "gyro_bias_y")
    cal = calibrate(str(path), CalibrationOptions(ukf=False, params=names))
    rep = cal.report
    assert rep["log"]["imu_rate_hz"] < 20.0 and rep["log"]["imu_rate_hz"] == pytest.approx(20.0)
    for n in names:
        p = rep["parameters"][n]
        err = p["value"] - truth["parameters"][n]["value"]
        assert abs(err) < LIMITS["gyro_bias"] and abs(err) <= 3.0 * p["sigma"], (n, err)


def test_imu_below_the_minimum_rate_is_refused_with_both_rates(tmp_path):
    path, _ = _simulated_tlog(tmp_path, 15.0)
    with pytest.raises(InsufficientDataError) as err:
        calibrate(str(path), CalibrationOptions(ukf=False))
    msg = str(err.value)
    assert exit_code_for(err.value) == 3
    assert "\n" not in msg and msg.startswith(str(path))
    assert "15.0 Hz" in msg and "need >= 20 Hz" in msg and "SRn_RAW_SENS" in msg, msg


# ---------------------------------------------------------------- real logs
_EKF_LIMITS_DEG = {"gyro_bias_x": 0.1, "gyro_bias_y": 0.1, "gyro_bias_z": 0.3}
#: |fprlog - onboard EKF| per gyro axis (deg/s) as documented in docs/calibrate.md ("Real
#: logs"), measured by ``python benchmarks/bench_test_flights.py --only real``
#: (benchmarks/results/bench_test_flights.md; default options, so the rest windows are in
#: the fit where the log has them); each axis is bounded at twice it
EKF_DOCUMENTED_DEG = {"uob_2023-07-06_10-12-18.bin": (0.020, 0.010, 0.005),
                      "dkla_log171.bin": (0.14, 0.10, 0.065),
                      "auterion_corrupt_unregistered_msg_id.ulg": (0.008, 0.011, 0.15)}


def _within_documented(name: str, diff: dict) -> None:
    for n, doc in zip(_EKF_LIMITS_DEG, EKF_DOCUMENTED_DEG[name]):
        assert abs(diff[n]) <= 2.0 * doc, f"{n}: {diff[n]:+.4f} deg/s from the EKF, " \
                                          f"documented {doc}"


def _gyro_vs_onboard(cal):
    rep = cal.report
    onb = rep["onboard"]["parameters"]
    return {n: math.degrees(rep["parameters"][n]["value"] - onb[n]["value"])
            for n in _EKF_LIMITS_DEG}


@pytest.mark.realdata
def test_uob_ekf3_gyro_biases_agree(real_log):
    cal = real_calibration(str(real_log("uob_2023-07-06_10-12-18.bin")))
    rep = cal.report
    assert validate_report(rep) == []
    assert rep["onboard"]["source"].startswith("EKF3")
    diff = _gyro_vs_onboard(cal)
    for n, lim in _EKF_LIMITS_DEG.items():
        assert rep["parameters"][n]["identifiable"]
        assert abs(diff[n]) <= lim, f"{n}: {diff[n]:.3f} deg/s from the EKF3"
    _within_documented("uob_2023-07-06_10-12-18.bin", diff)
    assert not any("vs onboard" in w for w in rep["warnings"])


@pytest.mark.realdata
def test_dkla_ekf1_gyro_biases_and_the_named_cause(real_log):
    cal = real_calibration(str(real_log("dkla_log171.bin")))
    rep = cal.report
    assert validate_report(rep) == []
    assert rep["onboard"]["source"].startswith("EKF1")
    diff = _gyro_vs_onboard(cal)
    assert abs(diff["gyro_bias_z"]) <= 0.3
    # x and y differ from the EKF1 by more than its 0.1 deg/s (it runs on the mean of two
    # IMUs, below), but not by more than twice what is documented
    _within_documented("dkla_log171.bin", diff)
    # the log's EKF takes its GPS fixes as 200 ms late (EKF_POS_DELAY, EKF_VEL_DELAY, a
    # configured default, not a measurement): the fit finds a lag of that size (0.13 s with
    # the z accelerometer error fitted as an effective bias; 0.25 s when it was held at 0)
    dt = rep["parameters"]["gps_time_offset"]
    delay = cal.log.params["EKF_POS_DELAY"] * 1e-3
    assert dt["sigma"] < 0.1 and 0.5 * delay < dt["value"] < 1.5 * delay, dt
    # a hovering copter cannot separate its z accelerometer bias from its gain; the bias
    # at the mean specific force, fitted with the gain held, is the onboard EKF's own
    z = rep["parameters"]["accel_bias_z"]
    assert not z["identifiable"]
    assert abs(z["effective_value"] - rep["onboard"]["parameters"]["accel_bias_z"]["value"]) < 0.05
    for n in ("gyro_bias_x", "gyro_bias_y"):
        if abs(diff[n]) > 0.1:          # the disagreement is reported, with its cause
            assert any(w.startswith(n) and "vs onboard" in w for w in rep["warnings"])
            assert any("EKF1" in w and "blend" in w for w in rep["warnings"])


@pytest.mark.realdata
def test_px4_ulog_compared_with_estimator_sensor_bias(real_log):
    cal = real_calibration(str(real_log("auterion_corrupt_unregistered_msg_id.ulg")))
    rep = cal.report
    assert validate_report(rep) == []
    assert rep["log"]["format"] == "ulog"
    assert rep["log"]["imu_decimation"] >= 4                       # 200 Hz -> <= 50 Hz
    assert "estimator_sensor_bias" in rep["onboard"]["source"]
    diff = _gyro_vs_onboard(cal)
    assert abs(diff["gyro_bias_x"]) < 0.1 and abs(diff["gyro_bias_y"]) < 0.1
    assert abs(diff["gyro_bias_z"]) < 0.3
    _within_documented("auterion_corrupt_unregistered_msg_id.ulg", diff)


@pytest.mark.realdata
@pytest.mark.parametrize("name, exc, needles", [
    ("dronekit_flight_replay.tlog", InsufficientDataError, ("2.9 Hz", ">= 20 Hz", "RAW_IMU")),
    ("pyulog_sample_log_small.ulg", InsufficientDataError, ("too short", "6.", "at least 20 s")),
    ("auterion_quadrotor_local.ulg", MissingStreamError, ("3D fix", "fix_type", "GPS lock")),
])
def test_logs_that_cannot_be_calibrated(real_log, name, exc, needles):
    with pytest.raises(exc) as err:
        calibrate(str(real_log(name)), CalibrationOptions(ukf=False))
    msg = str(err.value)
    assert exit_code_for(err.value) == 3
    assert "\n" not in msg and msg.startswith(str(real_log(name)))
    for n in needles:
        assert n in msg, msg


# ---------------------------------------------------------------- pieces
def test_parse_params_and_outputs():
    assert parse_params("biases") == ("gyro_bias_x", "gyro_bias_y", "gyro_bias_z",
                                      "accel_bias_x", "accel_bias_y", "accel_bias_z")
    assert parse_params("gyro_gain_z,gyro_bias") == ("gyro_bias_x", "gyro_bias_y",
                                                     "gyro_bias_z", "gyro_gain_z")
    assert parse_params("all") == IMU_PARAMS
    with pytest.raises(ValueError, match="unknown 'mag'"):
        parse_params("mag")
    assert parse_outputs("auto") == "auto"
    assert parse_outputs("velocity,attitude") == ("position", "velocity", "attitude")
    with pytest.raises(ValueError, match="unknown"):
        parse_outputs("sonar")


def test_decimate_imu_block_average():
    from fprlog.sim import simulate_flight
    from fprlog.prepare import prepare

    flight = simulate_flight("copter", seed=1, noise=0.0, imu_rate=200.0, duration_s=20.0)
    prep = prepare(flight.log)
    out, k = decimate_imu(prep, 50.0)
    assert k == 4 and out.t_imu.size == prep.t_imu.size // 4
    np.testing.assert_allclose(out.gyro[3], prep.gyro[12:16].mean(axis=0))
    np.testing.assert_allclose(out.t_imu[3], prep.t_imu[12:16].mean())
    same, k1 = decimate_imu(out, 50.0)
    assert k1 == 1 and same is out
