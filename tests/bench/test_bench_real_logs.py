"""``benchmarks/bench_real_logs.py``: the air-data rows of the real-log scoreboard (pure row
builder and table; the log reading on the one real fixed-wing log with an airspeed sensor)."""

from __future__ import annotations

import pytest
from benchmark_scripts import load

bench = load("bench_real_logs")

_LOG_AIR = {"vehicle": "vtol", "autopilot": "ardupilot", "source": "VFR_HUD",
            "kind": "indicated", "parameter": "ARSPD_RATIO", "configured": 1.9936,
            "onboard": {"value": 1.9936, "what": "ratio", "source": "AIRSPEED_AUTOCAL",
                        "enabled": False},
            "onboard_wind": {"wind_n": 0.1, "wind_e": -0.2, "source": "WIND"},
            "baseline": {"method": "GPS wind triangle (no IMU)", "pressure_scale": 1.157,
                         "pressure_scale_sigma": 0.0085, "wind_n": 0.16, "wind_e": 0.02,
                         "heading_change_deg": 1165.0,
                         "ratio": {"parameter": "ARSPD_RATIO", "logged": 1.9936,
                                   "estimate": 1.7229, "sigma_with_density": 0.053}}}


def _report(estimate=1.85, reason=None):
    return {"air_data": {
        "airspeed": {"source": "ARSP[0]", "kind": "indicated", "channel": "pitot_airspeed",
                     "ratio": {"parameter": "ARSPD_RATIO", "logged": 1.9936,
                               "estimate": estimate, "sigma": 0.004,
                               "sigma_with_density": 0.019 if estimate else None,
                               "identifiable": estimate is not None, "reason": reason,
                               "onboard": {"value": 1.9, "what": "ratio",
                                           "source": "AIRSPEED_AUTOCAL", "note": ""}}},
        "wind": {"wind_n": {"value": 3.0, "sigma": 0.05}, "wind_e": {"value": -4.0, "sigma": None},
                 "onboard": {"wind_n": 2.9, "wind_e": -4.2, "source": "XKF2[0]"}},
        "flow_angles": None}}


def test_air_row_of_a_calibrated_log():
    row = bench.air_row(_report(), _LOG_AIR)
    assert (row["parameter"], row["configured"], row["estimate"], row["sigma"]) == (
        "ARSPD_RATIO", 1.9936, 1.85, 0.019)
    assert row["onboard"]["value"] == 1.9 and row["onboard"]["enabled"] is False
    assert row["wind"]["wind_n"] == {"value": 3.0, "sigma": 0.05}
    assert row["onboard_wind"]["source"] == "XKF2[0]" and row["over"] == "used segments"
    held = bench.air_row(_report(None, "1-sigma is 0.3 x its range"), _LOG_AIR)
    assert held["estimate"] is None and "not identifiable: 1-sigma" in held["note"]
    assert bench.air_row(_report(), None) is None            # no airspeed sensor: no row


def test_air_row_of_a_refused_log_keeps_the_configured_ratio_and_the_reason():
    err = ("fprlog: error: /x/arduplane_sitl_vtol.tlog: IMU RAW_IMU is logged at 4.2 Hz, "
           "too slow to integrate: need >= 20 Hz")
    row = bench.air_row(None, _LOG_AIR, err)
    assert row["configured"] == 1.9936 and row["estimate"] is None
    assert row["note"] == "refused: IMU RAW_IMU is logged at 4.2 Hz, too slow to integrate: need >= 20 Hz"
    assert row["onboard_wind"]["wind_n"] == 0.1 and row["over"] == "log"
    lines = bench.air_table([{"log": "a.tlog", "air": row}, {"log": "copter.bin", "air": None},
                             {"log": "b.bin", "air": bench.air_row(_report(), _LOG_AIR)}])
    assert len(lines) == 4 and all(line.count("|") == lines[0].count("|") for line in lines)
    # the wind triangle needs no IMU: the refused log has it over its whole flight
    assert "| 1.723 ± 0.053; +0.16, +0.02 (over the flight, 1165 deg of turns) |" in lines[2]
    assert "| a.tlog | VFR_HUD (indicated) | ARSPD_RATIO | 1.994 | - | 1.994 (AIRSPEED_AUTOCAL, " \
           "autocal off) | - | +0.10, -0.20 (WIND, median over the log) |" in lines[2]
    assert lines[2].endswith("| refused: IMU RAW_IMU is logged at 4.2 Hz, too slow to "
                             "integrate: need >= 20 Hz |")
    assert "| 1.85 ± 0.019 |" in lines[3] and "+3.00 ± 0.05, -4.00" in lines[3]
    assert bench.air_table([{"log": "c", "air": None}]) == ["No log has an airspeed sensor."]


@pytest.mark.realdata
def test_log_air_of_the_arduplane_log(real_log):
    air = bench.log_air(str(real_log("arduplane_sitl_vtol.tlog")))
    assert air["parameter"] == "ARSPD_RATIO" and air["configured"] == pytest.approx(1.9936)
    assert air["kind"] == "indicated" and air["onboard_wind"] is not None
    # SITL's pitot reads true airspeed: the wind triangle's scale is near EAS2TAS^2 (1.15)
    assert air["baseline"]["pressure_scale"] == pytest.approx(1.15, abs=0.03)
    assert bench.log_air(str(real_log("uob_2023-07-06_10-12-18.bin"))) is None   # a quadrotor


def _rest_report(flight_deg, fused_deg=(0.0, 0.0, 0.0), onboard_deg=(0.02, 0.01, 0.003),
                 flight_sigma_deg=0.05):
    """A calibration report with a 20 s rest window reading zero bias and 60 s of flight."""
    import math

    r = math.radians
    names = bench.AXES
    return {
        "segments": [{"used": True, "t_start": 0.0, "t_end": 60.0}],
        "parameters": {n: {"value": r(v), "sigma": r(0.004), "identifiable": True,
                           "from": "flight and rest windows"} for n, v in zip(names, fused_deg)},
        "onboard": {"parameters": {n: {"value": r(v)} for n, v in zip(names, onboard_deg)}},
        "ukf": None,
        "references": {"rest": {
            "windows": [{"t_start": 70.0, "t_end": 90.0, "kind": "after flight",
                         "duration_s": 20.0}],
            "parameters": {n: {"value": 0.0, "sigma": r(0.003)} for n in names},
            "flight_only": {n: {"value": r(v), "sigma": r(flight_sigma_deg)}
                            for n, v in zip(names, flight_deg)}}}}


def _score(report):
    return bench.score({"log": "x.bin", "path": "/nonexistent/x.bin", "exit": 0, "wall_s": 1.0,
                        "report": report, "error": ""})


def test_the_check_is_the_flight_alone_not_the_fused_estimate():
    """Issue 30: the fused estimate holds the rest windows, so its agreement with them proves
    nothing; the target judges the flight's own estimate (the uob log's figures: the fused
    estimate sits on the rest reading, the flight alone is 0.079 deg/s off on x, further than
    the onboard EKF)."""
    s = _score(_rest_report(flight_deg=(-0.079, 0.024, 0.093)))
    x, y, z = (s["axes"][n] for n in bench.AXES)
    assert s["counts"] and x["fprlog-rest"] == pytest.approx(0.0)
    assert x["flight-rest"] == pytest.approx(-0.079)
    assert x["within"] and not x["not_worse_than_onboard"]          # 0.079 < 2 sigma = 0.1
    assert z["within"] and not z["not_worse_than_onboard"]
    v = bench.verdicts([s])
    assert v == {"counted": 1, "met": 0, "axes": 3, "within": 3, "not_worse_than_onboard": 0}
    rows = bench.table([s])
    assert rows[0].endswith("| target (flight alone) |")
    assert rows[2].endswith("| **miss**: further than onboard |")
    # a flight estimate beyond the limit misses on the first part as well
    far = _score(_rest_report(flight_deg=(0.3, 0.0, 0.0), flight_sigma_deg=0.02))
    assert not far["axes"]["gyro_bias_x"]["within"]
    assert bench.table([far])[2].endswith("| **miss**: > 0.050, further than onboard |")
    # met only when every axis passes both parts on the flight alone
    good = _score(_rest_report(flight_deg=(0.01, -0.005, 0.002)))
    assert bench.verdicts([good, s])["met"] == 1
    assert bench.table([good])[2].endswith("| pass |")
    # without the flight's own estimate a counted log is not met
    bare = _rest_report(flight_deg=(0.0, 0.0, 0.0))
    del bare["references"]["rest"]["flight_only"]
    assert bench.verdicts([_score(bare)])["met"] == 0
