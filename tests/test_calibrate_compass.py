"""The compass stage (``fprlog.calibrate.compass``) on the shared JSBSim fixed-wing flight,
against its truth; the JSON block, the params file, the terminal lines, the warnings, and a
log without a compass.

Tolerances are twice what ``benchmarks/bench_accuracy.py`` measured on that flight
(benchmarks/results/bench_compass.md: 0.15 mGauss RMS field error, 0.07 deg worst heading
error, largest |error| 2.0 sigma).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from fprlog.calibrate import CalibrationOptions, calibrate
from fprlog.calibrate.compass import (NO_COMPASS_LOG, calibrate_compasses,
                                      magnitude_warning)
from fprlog.report.json_report import validate_report
from fprlog.report.magnetometer import NO_COMPASS, render_compass
from fprlog.report.text import render_report

SHARED = Path(__file__).resolve().parents[2] / "shared" / "independent_flights"
FLIGHT = SHARED / "jsbsim_fixedwing_raw50_mag.tlog"
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))


@pytest.fixture(scope="module")
def fixed_wing():
    if not FLIGHT.is_file():
        pytest.skip("../shared/independent_flights absent")
    cal = calibrate(str(FLIGHT), CalibrationOptions(ukf=False))
    truth = json.loads(FLIGHT.with_name(FLIGHT.stem + ".truth.json").read_text())["mag"]
    return cal, truth


def test_recovers_the_hidden_compass_errors(fixed_wing, tmp_path):
    import bench_compass

    cal, truth = fixed_wing
    res = tmp_path / "r.json"
    res.write_text(json.dumps(cal.report))
    score = bench_compass.score_compass(res, FLIGHT, truth)
    fp = score["methods"]["fprlog"]
    assert fp["rms_mgauss"] <= 0.30 and fp["worst_heading_deg"] <= 0.15, fp
    base = score["methods"]["logged_attitude"]
    assert fp["rms_mgauss"] < base["rms_mgauss"]
    assert score["held"] == [] and max(abs(z) for z in score["z"].values()) <= 4.0, score["z"]


def test_the_block_validates_and_names_the_reference(fixed_wing):
    cal, _ = fixed_wing
    rep = cal.report
    assert validate_report(rep) == []
    m = rep["magnetometer"][0]
    ref = m["reference_field"]
    assert ref["model"] == "WMM2025" and ref["date"] == "2025-10-09"
    assert ref["declination_deg"] == pytest.approx(-23.04, abs=0.01)
    assert m["load"]["kind"] == "throttle" and m["attitude"]["logged_samples"] < 50
    assert m["after"]["field_rms_mgauss"] < m["before"]["field_rms_mgauss"] / 50
    assert set(m["baselines"]) == {"sphere", "ellipsoid", "logged_attitude", "onboard"}
    assert m["ardupilot"]["COMPASS_MOTCT"] == 1.0 and "CAL_MAG0_XOFF" in m["px4"]
    assert "compass" in rep["timing"]
    # the validator catches a non-identifiable parameter with a sigma
    bad = json.loads(json.dumps(rep))
    p = bad["magnetometer"][0]["parameters"]["hard_iron_x"]
    p["identifiable"] = False
    assert any("hard_iron_x" in e for e in validate_report(bad))
    del bad["magnetometer"][0]["reference_field"]["declination_deg"]
    assert any("declination_deg" in e for e in validate_report(bad))


def test_the_uncalibrated_compass_is_warned_about(fixed_wing):
    cal, _ = fixed_wing
    w = [x for x in cal.report["warnings"] if x.startswith("compass 0")]
    assert any("uncalibrated" in x and "hard iron" in x for x in w), w


def test_params_file_and_terminal_lines(fixed_wing):
    from fprlog.cli.report_cmd import params_text
    from fprlog.report.params_export import read_params

    cal, truth = fixed_wing
    text = params_text(json.loads(json.dumps(cal.report)), cal.log, "ardupilot")
    vals = read_params(text)
    for k, ax in enumerate("XYZ"):
        assert vals[f"COMPASS_OFS_{ax}"] == pytest.approx(truth["ardupilot"][f"COMPASS_OFS_{ax}"],
                                                          abs=1.0)
        assert vals[f"COMPASS_MOT_{ax}"] == pytest.approx(truth["ardupilot"][f"COMPASS_MOT_{ax}"],
                                                          abs=1.0)
    assert vals["COMPASS_DIA_Y"] == pytest.approx(truth["ardupilot"]["COMPASS_DIA_Y"], abs=0.003)
    assert "# compass 0 (RAW_IMU)" in text and "COMPASS_OFS_X: logged not in the log ->" in text
    lines = render_report(cal.report)
    assert "compass 0 (RAW_IMU): hard iron" in lines and "motor (throttle)" in lines
    assert "declination -23.0 deg" in lines


def test_a_log_without_a_compass_says_so_in_one_line():
    from fprlog.flightlog import FlightLog

    log = FlightLog(path="x.bin", format="dataflash")
    assert calibrate_compasses(log, None, None, np.zeros(0)) == ([], [], [])
    assert render_compass({"magnetometer": None}) == ["", NO_COMPASS]
    assert render_compass({}) == []
    assert "no magnetometer" in NO_COMPASS_LOG


def test_magnitude_warning_names_the_likely_cause():
    assert magnitude_warning("0", 500.0, 480.0, 480.0, False) is None
    units = magnitude_warning("0", 0.48, 480.0, 0.47, False)
    assert "wrong units" in units and "1000 times too low" in units
    assert "uncalibrated" in magnitude_warning("0", 700.0, 480.0, 470.0, False)
    assert "stale calibration" in magnitude_warning("0", 700.0, 480.0, 470.0, True)
    assert "ferrous mount" in magnitude_warning("1", 200.0, 480.0, 210.0, True)


@pytest.mark.realdata
def test_real_log_heading_is_scored_against_the_reconstruction_only(real_log):
    """dkla_log171 (ArduCopter 3.3, 2015-11-21): 37 % of its compass samples lie outside the
    fitted segments, on the ground before take-off, where the EKF's logged heading is
    12-16 deg off all three compasses (and drifts 3 deg at rest while they hold still), and
    after the crash at 231 s. Scored there, the corrected heading was 13-16 deg RMS off;
    against the reconstruction alone it is 5.8-7.0 deg (the EKF's own in-flight heading
    wander, which the reconstruction follows: benchmarks/results/bench_real_logs_compass.md).
    The reference is the WMM of the flight's date, read from the GPS week."""
    cal = calibrate(str(real_log("dkla_log171.bin")), CalibrationOptions(ukf=False))
    blocks = cal.report["magnetometer"]
    assert len(blocks) == 3
    for b in blocks:
        assert b["reference_field"]["date"] == "2015-11-21"
        assert "scores use the" in b["attitude"]["source"]
        assert b["after"]["heading_error_rms_deg"] < 8.0, b["source"]
        assert abs(b["after"]["magnitude_mean_mgauss"] / b["reference_field"]["total_mgauss"]
                   - 1.0) < 0.02


@pytest.mark.realdata
def test_real_log_soft_iron_the_jackknife_rejects_is_not_called_held(real_log):
    """dkla_log171's MAG[0]: the filter's sigmas pass the rule for the soft iron, the
    delete-one-segment jackknife's do not (0.065 of 0.2 on the x diagonal). Those terms stay
    estimated, not nominal, so the JSON says not held, and the terminal, the warnings and
    the parameter file say "not determined", not "held at nominal"."""
    from fprlog.report.magnetometer import compass_export

    cal = calibrate(str(real_log("dkla_log171.bin")), CalibrationOptions(ukf=False))
    b = cal.report["magnetometer"][0]
    xx = b["parameters"]["soft_iron_xx"]
    assert xx["identifiable"] is False and xx["held"] is False and abs(xx["value"] - 1) > 0.02
    text = "\n".join(render_compass(cal.report))
    assert f"{xx['value']:.4g} (not determined)" in text
    assert not any("soft_iron_xx" in w and "held at nominal" in w for w in cal.report["warnings"])
    assert any("soft_iron_xx" in w and "the estimate is used" in w for w in cal.report["warnings"])
    _, header = compass_export(cal.report["magnetometer"][:1], "ardupilot")
    assert not any("written at nominal" in h and "soft_iron_xx" in h for h in header)
    assert any("written at the estimate" in h and "soft_iron_xx" in h for h in header)
