"""The air-data result: the autopilot's ratio parameter from the pressure scale, the export,
the terminal lines, and the estimate against a simulated pitot's hidden errors."""

from __future__ import annotations

import math

import pytest

from fprlog.calibrate.air_data import air_data_warnings, ratio_parameter
from fprlog.report.params_export import format_params, plan_export
from fprlog.report.text import render_air_data

GAIN = {"value": 1.25, "sigma": 0.01, "unit": "1", "identifiable": True}


def test_ardupilot_ratio_is_the_logged_one_over_the_pressure_scale():
    r = ratio_parameter("ardupilot", {"ARSPD_RATIO": 2.0}, GAIN, 0.01, None)
    assert r["parameter"] == "ARSPD_RATIO" and r["logged"] == 2.0
    assert r["estimate"] == pytest.approx(1.6, rel=1e-12)
    assert r["sigma"] == pytest.approx(1.6 / 1.25 * 0.01, rel=1e-12)         # d(r/g)/dg
    assert r["sigma_with_density"] == pytest.approx(1.6 / 1.25 * math.hypot(0.01, 0.0125))
    assert ratio_parameter("ardupilot", {}, GAIN, 0.01, None) is None


def test_px4_scale_is_one_over_the_root_of_the_pressure_scale():
    g = {**GAIN, "value": 1.21}
    r = ratio_parameter("px4", {"ASPD_SCALE_1": 1.0}, g, 0.01, {"value": 0.93})
    assert r["parameter"] == "ASPD_SCALE_1" and r["logged"] == 1.0
    assert r["estimate"] == pytest.approx(1.0 / 1.1, rel=1e-12)
    assert r["sigma"] == pytest.approx(0.5 / 1.1 / 1.21 * 0.01, rel=1e-12)
    assert r["onboard"] == {"value": 0.93}
    assert ratio_parameter("px4", {"ASPD_SCALE": 1.0}, g, 0.01, None)["parameter"] == "ASPD_SCALE"


def _air(identifiable: bool = True) -> dict:
    gain = {**GAIN, "identifiable": identifiable}
    if not identifiable:
        gain.update(sigma=None, reason="1-sigma is 0.3 x its range (limit 0.1)")
    return {"airspeed": {
        "source": "ARSP[0]", "kind": "indicated", "channel": "pitot_airspeed",
        "density": {"source": "ISA at the GPS height", "sigma_rel": 0.035},
        "pressure_scale": {**gain, "sigma_with_density": 0.02 if identifiable else None},
        "airspeed_scale": {"value": math.sqrt(1.25), "sigma": 0.0045, "unit": "1",
                           "identifiable": identifiable},
        "offset_pa": {"value": 0.0, "sigma": None, "unit": "Pa", "identifiable": False,
                      "held": True, "reason": "1-sigma is 13 x its range (limit 0.1)"},
        "ratio": ratio_parameter("ardupilot", {"ARSPD_RATIO": 2.0}, gain, 0.035,
                                 {"value": 1.7, "what": "ratio", "source": "AIRSPEED_AUTOCAL"})},
        "wind": {"mode": "constant over the flight",
                 "wind_n": {"value": 4.0, "sigma": 0.1, "unit": "m/s", "identifiable": True},
                 "wind_e": {"value": -3.0, "sigma": 0.1, "unit": "m/s", "identifiable": True},
                 "speed_mps": 5.0, "from_deg": 143.13, "onboard": None},
        "flow_angles": None}


def test_params_file_writes_the_ratio_beside_the_logged_one_and_the_autopilots():
    export = plan_export({}, {"ARSPD_RATIO": 2.0}, "ardupilot", air_data=_air())
    assert export.values == {"ARSPD_RATIO": pytest.approx(1.6)}
    text = format_params(export, generated="2026-12-20T00:00:00Z")
    assert "ARSPD_RATIO,1.6" in text
    assert "# ARSPD_RATIO: logged 1.9936" not in text and "# ARSPD_RATIO: logged 2 -> 1.6" in text
    assert "AIRSPEED_AUTOCAL" in text and "ISA at the GPS height" in text


def test_a_scale_the_flight_cannot_give_is_not_written_and_says_why():
    from fprlog.errors import CalibrationExportError

    with pytest.raises(CalibrationExportError, match="airspeed ratio"):
        plan_export({}, {"ARSPD_RATIO": 2.0}, "ardupilot", air_data=_air(False))
    imu = {"gyro_bias_x": {"value": 0.01, "sigma": 0.001, "identifiable": True, "unit": "rad/s"}}
    export = plan_export(imu, {"ARSPD_RATIO": 2.0}, "ardupilot", air_data=_air(False))
    assert "ARSPD_RATIO" not in export.values
    assert any("not written: ARSPD_RATIO: 1-sigma is 0.3" in line for line in export.air_data)


def test_terminal_lines_show_the_scale_error_the_ratio_and_the_wind():
    lines = "\n".join(render_air_data(_air()))
    # the 1-sigma with the density's error (the pressure scale's 0.02 halved, relative),
    # labelled, and the fit's alone beside it
    assert "reads 11.8 +- 0.89 % high, pressure scale 1.25 +- 0.02" in lines
    assert "1-sigma with the air density's +-3.5 % (ISA at the GPS height); from the fit " \
           "alone +-0.45 % (pressure scale +-0.01)" in lines
    assert "ARSPD_RATIO: logged 2 -> 1.6 +- 0.057 (with the density's error)" in lines
    assert "zero offset: held at 0 Pa" in lines
    assert "autopilot's own estimate 1.7" in lines
    assert "wind: north 4 +- 0.1 m/s, east -3 +- 0.1 m/s (5 m/s from 143 deg" in lines
    assert render_air_data(None) == []
    held = "\n".join(render_air_data(_air(False)))
    assert "(not determined)" in held


def test_warnings_name_what_the_flight_could_not_give():
    w = air_data_warnings(_air(False))
    assert any(x.startswith("airspeed sensor pressure scale not identifiable") for x in w)
    assert air_data_warnings(None) == []


def test_simulated_pitot_ratio_and_wind_against_the_truth():
    """The 3-minute simulated plane tlog (VFR_HUD indicated airspeed from a pitot with a
    hidden ratio and zero offset, SCALED_PRESSURE for the density): the ARSPD_RATIO estimate
    within 3 sigma and 1 % of the true ratio, the wind within 0.3 m/s (issue 22's targets),
    and both within twice their documented errors on this flight (docs/calibrate.md,
    "Accuracy (measured)": ratio 0.15 %, wind 0.02 m/s, measured +0.14 % and 0.01 m/s by
    ``python benchmarks/bench_test_flights.py --only calibrate``)."""
    from calibrate_cases import simulated_calibration, simulated_log

    _, truth = simulated_log("plane")
    air = simulated_calibration("plane").report["air_data"]
    pitot = truth["air_data"]["pitot"]
    ratio = air["airspeed"]["ratio"]
    assert air["airspeed"]["kind"] == "indicated"
    assert air["airspeed"]["density"]["source"].startswith("barometer")
    assert ratio["logged"] == pytest.approx(pitot["ratio_logged"])
    err = ratio["estimate"] - pitot["ratio_true"]
    assert abs(err) <= 3 * ratio["sigma"] and abs(err) <= 0.01 * pitot["ratio_true"]
    assert abs(err) <= 2 * 0.0015 * pitot["ratio_true"]
    wn, we = air["wind"]["wind_n"]["value"], air["wind"]["wind_e"]["value"]
    tw = truth["air_data"]["wind_ned_mps"]
    assert math.hypot(wn - tw[0], we - tw[1]) <= min(0.3, 2 * 0.02)       # m/s
