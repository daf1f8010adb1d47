"""The ``fprlog.calibration/1`` JSON report: shape, SI units, validator, atomic write."""

from __future__ import annotations

import copy
import json

import pytest

from calibrate_cases import simulated_calibration, simulated_log
from fprlog.report.json_report import (OPTIONAL_KEYS, SCHEMA, TOP_LEVEL_KEYS, sha256_of,
                                       to_jsonable, validate_report, write_report)


@pytest.fixture(scope="module")
def report():
    return simulated_calibration("plane").report


def test_every_key_of_the_schema(report):
    assert tuple(k for k in report if k not in OPTIONAL_KEYS) == TOP_LEVEL_KEYS
    assert set(report) <= set(TOP_LEVEL_KEYS) | set(OPTIONAL_KEYS)
    assert report["schema"] == SCHEMA
    path, _ = simulated_log("plane")
    assert report["log"]["sha256"] == sha256_of(path) and len(report["log"]["sha256"]) == 64
    assert report["log"]["duration_s"] == pytest.approx(180.0, abs=0.5)
    assert report["method"]["name"] == "levenberg-marquardt"
    assert report["method"]["nfev"] > 0 and report["method"]["rounds"] >= 2
    assert validate_report(report) == []
    json.dumps(report, allow_nan=False)


def test_parameters_in_si_with_sigma_parts(report):
    params = report["parameters"]
    assert params["gyro_bias_x"]["unit"] == "rad/s"
    assert params["accel_bias_x"]["unit"] == "m/s^2"
    assert params["gyro_gain_x"]["unit"] == "1"
    assert params["gps_time_offset"]["unit"] == "s"
    for n, p in params.items():
        if p["identifiable"] and "sigma_output_noise" in p:
            parts = (p["sigma_output_noise"] ** 2 + p["sigma_imu_noise"] ** 2
                     + p["sigma_held_parameters"] ** 2) ** 0.5
            assert p["sigma"] == pytest.approx(parts, rel=1e-9), n
        if not p["identifiable"]:
            assert p["sigma"] is None and p["reason"]


def test_fit_block_per_channel(report):
    fit = report["fit"]
    assert set(fit) >= {"pos_n", "pos_e", "pos_d", "vel_n", "vel_e", "roll", "pitch", "yaw"}
    # the simulated plane logs a pitot's indicated airspeed (a true one is channel airspeed)
    assert "pitot_airspeed" in fit and fit["pitot_airspeed"]["unit"] == "m/s"
    assert fit["roll"]["unit"] == "rad" and fit["pos_d"]["unit"] == "m"
    assert all(f["samples"] > 100 for f in fit.values())


@pytest.mark.parametrize("mutate, needle", [
    (lambda r: r.pop("timing"), "missing top-level key 'timing'"),
    (lambda r: r.update(schema="fprlog.calibration/0"), "schema"),
    (lambda r: r["parameters"]["gyro_bias_x"].update(unit="deg/s"), "expected 'rad/s'"),
    (lambda r: r["parameters"]["gyro_bias_x"].update(value="0.1"), "gyro_bias_x.value"),
    (lambda r: r["parameters"]["accel_gain_x"].update(identifiable=False, sigma=0.1),
     "not identifiable but has a sigma"),
    (lambda r: r["segments"][0].pop("used"), "segments[0]: missing key 'used'"),
    (lambda r: r["timing"].update(fit=-1.0), "timing.fit"),
    (lambda r: r["warnings"].append(3), "warnings["),
    (lambda r: r.update(extra=1), "unknown top-level keys"),
    (lambda r: r["fit"]["pos_n"].update(rmse=float("nan")), "not strict JSON"),
])
def test_validator_catches_each_kind_of_problem(report, mutate, needle):
    bad = copy.deepcopy(report)
    mutate(bad)
    problems = validate_report(bad)
    assert any(needle in p for p in problems), problems


def test_write_is_atomic_and_round_trips(report, tmp_path):
    target = tmp_path / "cal.json"
    write_report(report, target)
    assert json.loads(target.read_text()) == report
    assert [p.name for p in tmp_path.iterdir()] == ["cal.json"]
    before = target.read_text()
    bad = copy.deepcopy(report)
    bad["fit"]["pos_n"]["rmse"] = float("nan")
    with pytest.raises(ValueError):
        write_report(bad, target)
    assert target.read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["cal.json"]
    with pytest.raises(OSError):
        write_report(report, tmp_path / "missing" / "cal.json")


def test_to_jsonable_cleans_numpy_and_nan():
    import numpy as np

    out = to_jsonable({"a": np.float32(1.5), "b": np.array([1, 2]), "c": float("inf"),
                       "d": (np.int64(3), np.bool_(True))})
    assert out == {"a": 1.5, "b": [1, 2], "c": None, "d": [3, True]}


class _Problem:
    param_names = ["gyro_bias_x", "gps_time_offset", "wind_n"]
    scale = [0.1, 0.5, 30.0]


def test_gps_time_offset_with_a_wide_sigma_is_not_identifiable():
    """Issue 19: 136 +- 698 ms was called identifiable."""
    from fprlog.calibrate.identify import nuisance_entry

    wide = nuisance_entry("gps_time_offset", 0.136, 0.698, _Problem(), "s")
    assert wide["identifiable"] is False and wide["sigma"] is None
    assert "698 ms" in wide["reason"] and wide["value"] == 0.136
    tight = nuisance_entry("gps_time_offset", 0.136, 0.012, _Problem(), "s")
    assert tight["identifiable"] is True and tight["sigma"] == 0.012
    assert nuisance_entry("wind_n", 3.0, 0.4, _Problem(), "m/s")["identifiable"] is True
    report = copy.deepcopy(simulated_calibration("plane").report)
    report["parameters"]["gps_time_offset"] = wide
    assert validate_report(report) == []


def test_reported_nuisance_follow_the_rule(report):
    from fprlog.calibrate import REL_SIGMA_MAX

    p = report["parameters"].get("gps_time_offset")
    if p is not None and p["identifiable"]:
        assert p["sigma"] <= REL_SIGMA_MAX * 0.5
