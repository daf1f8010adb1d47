"""``fprlog.calibrate`` on flights fprlog's own simulator did not make (issue 17).

* the two shared flights of ``../shared/independent_flights`` (another generator: its
  own trajectories, noise and writer; flat, non-rotating Earth, so calibrated with
  ``earth_rotation=False``), scored against their truth files (skipped when absent);
* JSBSim flights (6-DoF physics on a rotating WGS-84 Earth, light turbulence, flown by
  fprlog's autopilot) written as tlog (RAW_IMU 50 Hz), DataFlash and ULog, scored
  against their truth;
* the identifiability rule on both sides: a parameter no fixed-wing flight determines
  (the lateral accelerometer's gain: the lateral specific force of coordinated flight is
  zero) is flagged, and every parameter the flight does determine is not.

Limits are in the parameters' SI units (rad/s, m/s^2, 1) and in reported sigmas.
"""

from __future__ import annotations

import functools
import json
import tempfile
from pathlib import Path

import numpy as np
import pytest

from fprlog.calibrate import Calibration, CalibrationOptions, calibrate
from fprlog.model.parameters import IMU_PARAMS

INDEPENDENT = Path(__file__).resolve().parents[2] / "shared" / "independent_flights"


def _truth_values(truth: dict) -> dict[str, float]:
    """Sensor errors of either truth format: fprlog's ``parameters`` or the shared lists."""
    if "parameters" in truth:
        return {k: v["value"] for k, v in truth["parameters"].items()}
    return {f"{kind}_{a}": truth[kind][i] for kind in ("gyro_bias", "gyro_gain", "accel_bias",
                                                        "accel_gain") for i, a in enumerate("xyz")}


def _errors(cal: Calibration, truth: dict) -> dict[str, tuple[float, float | None, bool]]:
    tv = _truth_values(truth)
    out = {}
    for n in IMU_PARAMS:
        p = cal.report["parameters"][n]
        out[n] = (p["value"] - tv[n], p["sigma"], p["identifiable"])
    return out


# ------------------------------------------------------------------ shared independent flights
@functools.lru_cache(maxsize=None)
def _independent(name: str) -> tuple[Calibration, dict]:
    path = INDEPENDENT / f"{name}.tlog"
    if not path.is_file():
        pytest.skip(f"independent flight {path} not available")
    truth = json.loads(path.with_name(f"{name}.truth.json").read_text())
    return calibrate(str(path), CalibrationOptions(ukf=False, earth_rotation=False)), truth


#: flight -> (gyro-bias limit rad/s, gyro-gain limit, accel-bias x/y limit m/s^2,
#: accel-gain limit, altitude noise of the generator m): twice the largest error of the
#: class as documented (docs/calibrate.md, "Accuracy on independent flights": 1.1e-4 rad/s,
#: 0.0011, 0.009 m/s^2 on the fixed wing; 1.4e-5 rad/s, 0.0008, 0.009 m/s^2, 0.004 on the
#: multirotor), measured by ``python benchmarks/bench_test_flights.py --only independent``
#: (benchmarks/results/bench_test_flights.md)
INDEPENDENT_LIMITS = {"fixedwing_raw50": (2.2e-4, 2.2e-3, 0.018, 0.01, 0.8),
                      "multirotor_highres100": (2.8e-5, 1.6e-3, 0.018, 8e-3, 0.8)}
#: the parameters each holds at nominal (the same record); a flight holding more fails
INDEPENDENT_HELD = {"fixedwing_raw50": {"accel_bias_z", "accel_gain_x", "accel_gain_y",
                                        "accel_gain_z"},
                    "multirotor_highres100": {"accel_bias_z", "accel_gain_z"}}


@pytest.mark.parametrize("name", sorted(INDEPENDENT_LIMITS))
def test_independent_flight_scored_against_its_truth(name):
    cal, truth = _independent(name)
    gb, gg, ab, ag, alt_noise = INDEPENDENT_LIMITS[name]
    err = _errors(cal, truth)
    held = {n for n, (_, _, ok) in err.items() if not ok}
    assert held <= INDEPENDENT_HELD[name], held
    for axis in "xyz":
        e, s, ok = err[f"gyro_bias_{axis}"]
        assert ok, f"gyro_bias_{axis} flagged"
        assert abs(e) <= gb and abs(e) <= 3.0 * s, (axis, e, s)
    for n, (e, s, ok) in err.items():
        if not ok:
            continue
        assert abs(e) <= 3.0 * s, f"{n}: error {e:.3g} beyond 3 reported sigmas {s:.3g}"
        if n.startswith("gyro_gain"):
            assert abs(e) <= gg, (n, e)
        if n in ("accel_bias_x", "accel_bias_y"):
            assert abs(e) <= ab, (n, e)
        if n.startswith("accel_gain"):
            assert abs(e) <= ag, (n, e)
    # the altitude fits to its noise: with a z bias / gain pair the flight cannot separate,
    # the bias is kept as an effective bias (gain held), not dropped with it
    rmse_d = cal.report["fit"]["pos_d"]["rmse"]
    assert rmse_d <= 1.5 * alt_noise, rmse_d
    z = cal.report["parameters"]["accel_bias_z"]
    if not z["identifiable"]:
        assert z["value"] == 0.0 and "effective_value" in z
        tv = _truth_values(truth)
        # the effective bias is the z error at the mean measured specific force f (about -g):
        # with the gain held at 1, f - b_eff = (f - b) / k
        f_mean = float(np.mean(cal.prepared.accel[:, 2]))
        k = tv["accel_gain_z"]
        expected = f_mean * (1.0 - 1.0 / k) + tv["accel_bias_z"] / k
        assert abs(z["effective_value"] - expected) <= 0.05, (z, expected)
        from fprlog.report.text import render_report
        assert "effective bias at the mean specific force (gain held)" in render_report(
            cal.report)


def test_independent_report_says_which_streams_were_measurements():
    cal, _ = _independent("fixedwing_raw50")
    m = cal.report["measurements"]
    assert m["used"]["gps"]["source"] == "GPS_RAW_INT"
    assert "no vertical velocity" in m["used"]["gps"]["vertical"]
    assert "global_position" in m["not_used"]


# ------------------------------------------------------------------ JSBSim flights
@functools.lru_cache(maxsize=None)
def _jsbsim_calibration(fmt: str) -> tuple[Calibration, dict]:
    pytest.importorskip("jsbsim")
    from fprlog.sim.jsbsim_engine import simulate_jsbsim_flight
    from fprlog.sim.writers import write_log

    rate = 50.0 if fmt == "tlog" else 100.0
    flight = simulate_jsbsim_flight("c172p", seed=11, duration_s=150.0, turbulence="light",
                                    imu_rate=rate)
    folder = Path(tempfile.mkdtemp(prefix="fprlog_jsbsim_"))
    path, tpath = write_log(flight, folder / f"c172p.{fmt}")
    return calibrate(str(path), CalibrationOptions(ukf=False)), json.loads(tpath.read_text())


#: SI limits on a 150-s JSBSim flight (turns, climbs, doublets; light turbulence), each at
#: most twice the largest error of the class over the three formats (2.7e-4 rad/s, 0.0051,
#: 0.033 m/s^2, 0.0096: ``python benchmarks/bench_test_flights.py --only independent``,
#: benchmarks/results/bench_test_flights.md); at most 2 parameters held (1 there:
#: accel_gain_y)
JSBSIM_LIMITS = {"gyro_bias": 3.0e-4, "gyro_gain": 8e-3, "accel_bias": 0.066, "accel_gain": 0.015}


@pytest.mark.parametrize("fmt", ["tlog", "bin", "ulg"])
def test_jsbsim_flight_each_log_format(fmt):
    cal, truth = _jsbsim_calibration(fmt)
    err = _errors(cal, truth)
    flagged = [n for n, (_, _, ok) in err.items() if not ok]
    assert len(flagged) <= 2, flagged
    for n, (e, s, ok) in err.items():
        if ok:
            assert abs(e) <= JSBSIM_LIMITS[n[:-2]], (n, e)
            assert abs(e) <= 3.5 * s, (n, e, s)
    # every output fits to its noise: GPS white noise and wander, attitude, (airspeed is the
    # true airspeed in turbulence: about 2 m/s of gusts the constant-wind model leaves)
    fit = cal.report["fit"]
    gps = truth["gps_noise"]
    assert fit["pos_n"]["rmse"] <= 1.5 * np.hypot(gps["pos_white_h"], gps["wander_h"])
    assert fit["pos_d"]["rmse"] <= 1.5 * np.hypot(gps["pos_white_v"], gps["wander_v"])
    vel = "vel_n"
    assert fit[vel]["rmse"] <= 1.5 * gps["vel_white_h"]


def test_identifiability_flags_the_unobservable_and_keeps_the_observable():
    cal, _ = _jsbsim_calibration("tlog")
    params = cal.report["parameters"]
    # coordinated flight: the lateral specific force is ~0, so its gain has no regressor
    assert not params["accel_gain_y"]["identifiable"]
    assert "range" in params["accel_gain_y"]["reason"]
    # what turns, climbs and doublets do determine
    for n in ("gyro_bias_x", "gyro_bias_y", "gyro_bias_z", "gyro_gain_x", "accel_bias_x",
              "accel_bias_y", "accel_bias_z", "accel_gain_z"):
        assert params[n]["identifiable"], (n, params[n].get("reason"))
