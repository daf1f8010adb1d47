"""The UKF against fprlog's estimate (issue 29 item 5): beyond 3 combined sigmas, a warning
that names the parameter and both values with their sigmas, in the result itself."""

from __future__ import annotations

import math

import pytest

from fprlog.calibrate.compare import ukf_warnings


def _p(deg_s: float, sigma_deg_s: float) -> dict:
    return {"value": math.radians(deg_s), "sigma": math.radians(sigma_deg_s),
            "unit": "rad/s", "identifiable": True}


def test_beyond_three_combined_sigmas_is_a_warning_with_both_values_and_sigmas():
    # |0.1040 - (-0.0100)| = 0.114 > 3 sqrt(0.0345^2 + 0.0039^2) = 0.104 deg/s
    fprlog = {"gyro_bias_z": _p(-0.0100, 0.0039)}
    ukf = {"gyro_bias_z": _p(0.1040, 0.0345)}
    (w,) = ukf_warnings(fprlog, ukf)
    assert w.startswith("gyro_bias_z: UKF 0.1040 +- 0.0345 deg/s and fprlog -0.0100 +- "
                        "0.0039 deg/s differ by 0.114 deg/s, beyond 3 combined sigmas "
                        "(0.104 deg/s)")


def test_within_three_combined_sigmas_is_no_warning():
    # the gyro_bias_y: |0.2275 - 0.0404| = 0.187 < 3 sqrt(0.076^2 + 0.004^2) = 0.228
    assert ukf_warnings({"gyro_bias_y": _p(0.0404, 0.004)},
                        {"gyro_bias_y": _p(0.2275, 0.076)}) == []


def test_the_estimate_shown_is_compared_and_the_flight_alone_is_named():
    """With the rest windows in the estimate, the UKF (flight only) is held against the
    estimate the table shows, and the line says how the flight-alone estimate compares."""
    fprlog = {"gyro_bias_z": _p(-0.0100, 0.0039)}
    ukf = {"gyro_bias_z": _p(0.1040, 0.0345)}
    alone = {"gyro_bias_z": {"value": math.radians(0.0825), "sigma": math.radians(0.045)}}
    (w,) = ukf_warnings(fprlog, ukf, alone)
    assert "fprlog -0.0100 +- 0.0039 deg/s" in w
    assert "flight alone" in w and "0.0825 +- 0.0450 deg/s" in w
    assert w.endswith("agrees with the UKF within 3 combined sigmas")
    # the flight alone disagreeing, the shown estimate agreeing: a warning about the former
    (w,) = ukf_warnings({"gyro_bias_z": _p(0.10, 0.004)}, ukf,
                        {"gyro_bias_z": {"value": math.radians(-0.2), "sigma": 1e-5}})
    assert "fprlog's estimate from the flight alone" in w and "-0.2000" in w


def test_tiny_sigmas_do_not_flag_rounding_and_unidentified_ukf_is_skipped():
    tiny = {"value": 1e-6, "sigma": 1e-9, "unit": "rad/s", "identifiable": True}
    assert ukf_warnings({"gyro_bias_x": {**tiny, "value": 0.0}}, {"gyro_bias_x": tiny}) == []
    held = {**_p(5.0, 0.1), "identifiable": False}
    assert ukf_warnings({"gyro_bias_x": _p(0.0, 0.001)}, {"gyro_bias_x": held}) == []
    assert ukf_warnings({"gyro_bias_x": _p(0.0, 0.001)}, None) == []


def test_accelerometer_and_gain_units():
    a = {"value": 0.30, "sigma": 0.01, "unit": "m/s^2", "identifiable": True}
    b = {"value": 0.10, "sigma": 0.01, "unit": "m/s^2", "identifiable": True}
    (w,) = ukf_warnings({"accel_bias_x": a}, {"accel_bias_x": b})
    assert "UKF 0.1000 +- 0.0100 m/s^2 and fprlog 0.3000 +- 0.0100 m/s^2" in w


def test_shared_uob_log_warns_in_the_result(real_log):
    """The shared uob quadrotor log: its UKF's gyro_bias_z (about 0.104 +- 0.035 deg/s)
    against fprlog's (about -0.010 +- 0.004 deg/s, with the rest window) is beyond 3
    combined sigmas; the result's warnings say so, with both values and sigmas, and
    every renderer shows it."""
    from fprlog.calibrate import CalibrationOptions, calibrate
    from fprlog.report.markdown import render_markdown
    from fprlog.report.text import render_report

    rep = calibrate(str(real_log("uob_2023-07-06_10-12-18.bin")), CalibrationOptions()).report
    u, p = rep["ukf"]["parameters"]["gyro_bias_z"], rep["parameters"]["gyro_bias_z"]
    d = abs(u["value"] - p["value"])
    assert d > 3 * math.hypot(u["sigma"], p["sigma"])
    lines = [w for w in rep["warnings"] if w.startswith("gyro_bias_z: UKF ")]
    assert len(lines) == 1
    assert (f"UKF {math.degrees(u['value']):.4f} +- {math.degrees(u['sigma']):.4f} deg/s and "
            f"fprlog {math.degrees(p['value']):.4f} +- {math.degrees(p['sigma']):.4f} deg/s"
            in lines[0])
    assert lines[0] in render_report(rep) and lines[0] in render_markdown(rep)
    for n in ("gyro_bias_x", "gyro_bias_y"):
        u, p = rep["ukf"]["parameters"][n], rep["parameters"][n]
        beyond = abs(u["value"] - p["value"]) > 3 * math.hypot(u["sigma"], p["sigma"])
        assert any(w.startswith(f"{n}: UKF ") for w in rep["warnings"]) == beyond, n
