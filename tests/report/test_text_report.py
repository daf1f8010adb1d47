"""The terminal table: human units (deg/s, mg, %), one row per parameter, UKF and onboard."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest

from calibrate_cases import simulated_calibration
from fprlog.report.text import render_report, render_table
from fprlog.report.units import human_unit, to_human


def _row(text: str, name: str) -> list[str]:
    return next(line.split() for line in text.splitlines() if line.startswith(name + " "))


def test_human_units():
    assert human_unit("gyro_bias_z")[0] == "deg/s"
    assert to_human("gyro_bias_x", math.radians(0.5)) == pytest.approx(0.5)
    assert to_human("accel_bias_y", 9.80665e-3) == pytest.approx(1.0)          # 1 mg
    assert to_human("gyro_gain_x", 1.02) == pytest.approx(2.0)                 # %
    assert to_human("gyro_gain_x", 0.01, sigma=True) == pytest.approx(1.0)     # no offset
    assert to_human("gps_time_offset", 0.25) == pytest.approx(250.0)


def test_table_rows_match_the_json():
    report = simulated_calibration("plane").report
    text = render_table(report)
    for name, p in report["parameters"].items():
        row = _row(text, name)
        assert row[1] == human_unit(name)[0]
        if row[2] != "held":
            assert float(row[2]) == pytest.approx(to_human(name, p["value"]), abs=6e-5)
        if p["identifiable"]:
            assert row[4] == "yes"
            assert float(row[3]) == pytest.approx(to_human(name, p["sigma"], sigma=True),
                                                  abs=6e-5)
        elif name.startswith(("gyro_", "accel_")):
            assert row[2] == "held" and row[3] == "-" and row[4] == "no"
        else:
            assert row[3] == "-" and row[4] == "no"
    ukf = report["ukf"]["parameters"]["gyro_bias_x"]
    assert float(_row(text, "gyro_bias_x")[5]) == pytest.approx(math.degrees(ukf["value"]),
                                                                abs=6e-5)
    assert _row(text, "gyro_bias_x")[7] == "-"          # the simulated tlog has no onboard EKF


def test_ukf_column_has_its_sigma():
    """Issue 29 item 5: the UKF's 1-sigma beside its value, in the table's units."""
    report = simulated_calibration("plane").report
    text = render_table(report)
    assert text.splitlines()[0].split()[6:8] == ["UKF", "sigma"]
    for name, u in report["ukf"]["parameters"].items():
        row = _row(text, name)
        if u["identifiable"]:
            assert float(row[6]) == pytest.approx(to_human(name, u["sigma"], sigma=True),
                                                  abs=6e-5), name
        else:
            assert row[5:7] == ["-", "-"], name


def test_onboard_column_and_report_sections():
    report = copy.deepcopy(simulated_calibration("plane").report)
    report["onboard"] = {"source": "EKF3 XKF1+XKF2[0]", "selection": "test",
                         "parameters": {"gyro_bias_x": {"value": math.radians(0.25), "std": 0.0,
                                                        "unit": "rad/s"}}}
    report["warnings"] = ["something to say"]
    text = render_report(report)
    assert float(_row(text, "gyro_bias_x")[7]) == pytest.approx(0.25)
    assert "onboard: EKF3 XKF1+XKF2[0]" in text
    assert "  - something to say" in text
    assert "fit RMSE: pos_n" in text and "timing: read" in text
    for n, p in report["parameters"].items():
        if not p["identifiable"]:
            assert f"  {n}: {p['reason']}" in text


def _with_held(report):
    report = copy.deepcopy(report)
    p = report["parameters"]["accel_gain_z"]
    p.update(value=1.0, sigma=None, identifiable=False, reason="correlated 0.9998 with "
             "accel_bias_z")
    report["warnings"] = [f"accel_gain_z not identifiable from this flight, held at 1: "
                          f"{p['reason']}", "something else"]
    return report


def test_held_parameters_show_held_not_a_zero():
    text = render_table(_with_held(simulated_calibration("plane").report))
    row = _row(text, "accel_gain_z")
    assert row[2:5] == ["held", "-", "no"]
    assert "0.0000" not in " ".join(row[2:4])


def test_not_identifiable_reason_printed_once():
    text = render_report(_with_held(simulated_calibration("plane").report))
    assert text.count("correlated 0.9998 with accel_bias_z") == 1
    assert "  accel_gain_z: correlated 0.9998" in text
    assert "  - something else" in text


def test_attitude_rmse_in_degrees_like_the_table():
    report = copy.deepcopy(simulated_calibration("plane").report)
    fit = report["fit"]
    att = [ch for ch, f in fit.items() if f["unit"] == "rad"]
    assert att
    text = render_report(report)
    line = next(ln for ln in text.splitlines() if ln.startswith("fit RMSE:"))
    for ch in att:
        assert f"{ch} {math.degrees(fit[ch]['rmse']):.3g} deg" in line
    assert " rad" not in line


def test_gain_percent_column_is_explained():
    text = render_report(simulated_calibration("plane").report)
    assert "gain - 1, in %" in text
    assert "docs/reading-the-table.md" in (Path(__file__).resolve().parents[2]
                                            / "README.md").read_text()
