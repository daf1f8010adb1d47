"""The rest windows in a calibration: the reference column, the update, the warnings."""

from __future__ import annotations

import math

import pytest

from fprlog.calibrate import CalibrationOptions, calibrate
from fprlog.calibrate.compare import rest_warnings
from fprlog.report.json_report import validate_report
from fprlog.report.markdown import render_markdown
from fprlog.report.text import render_report

AXES = ("gyro_bias_x", "gyro_bias_y", "gyro_bias_z")


@pytest.fixture(scope="module")
def uob(request):
    from tests.conftest import real_log_path

    path = real_log_path("uob_2023-07-06_10-12-18.bin")
    return (calibrate(str(path), CalibrationOptions(ukf=False)).report,
            calibrate(str(path), CalibrationOptions(ukf=False, rest_fit=False)).report)


def test_rest_reference_in_the_report(uob):
    fused, alone = uob
    assert validate_report(fused) == [] and validate_report(alone) == []
    rest = fused["references"]["rest"]
    assert [w["kind"] for w in rest["windows"]] == ["after flight"]
    assert rest["used_in_fit"] is True and alone["references"]["rest"]["used_in_fit"] is False
    for n in AXES:
        assert fused["parameters"][n]["from"] == "flight and rest windows"
        # the flight's own estimate is what --no-rest-fit reports
        assert rest["flight_only"][n]["value"] == pytest.approx(alone["parameters"][n]["value"],
                                                                abs=1e-9)
        assert rest["flight_only"][n]["sigma"] == pytest.approx(alone["parameters"][n]["sigma"],
                                                                rel=1e-6)


#: |flight alone - rest| per gyro axis (deg/s) as documented in README.md's rest-window table
#: (benchmarks/results/bench_real_logs.md); the test bounds each at twice that (0.05 deg/s at
#: least), so that a several-fold loss fails
FLIGHT_MINUS_REST_DEG_S = {"uob_2023-07-06_10-12-18.bin": (0.079, 0.024, 0.093),
                           "dkla_log171.bin": (0.068, 0.077, 0.075)}


@pytest.mark.parametrize("name", ["uob_2023-07-06_10-12-18.bin", "dkla_log171.bin"])
def test_issue_18_limits_on_real_logs(real_log, name):
    """Every real log with a rest window of >= 15 s and >= 30 s of flight, checked on the
    flight's own estimate (``references.rest.flight_only``: the reported one has the rest
    windows in it as measurements, so its agreement with them is no check, issue 30): on every
    gyro axis |flight - rest| within 3 combined sigmas (the report's agreement test) and within
    twice the documented difference. Issue 18's target (within max(0.05 deg/s, 2 combined
    sigmas) and no further from rest than the onboard EKF) is **not** met on these logs
    (benchmarks/bench_real_logs.py scores it); this test bounds what is claimed instead. The
    update shrinks the sigma below the flight's own and moves the estimate onto the rest
    reading."""
    rep = calibrate(str(real_log(name)), CalibrationOptions(ukf=False)).report
    rest = rep["references"]["rest"]
    assert max(w["duration_s"] for w in rest["windows"]) >= 15.0
    for n, documented in zip(AXES, FLIGHT_MINUS_REST_DEG_S[name]):
        ref = rest["parameters"][n]
        fo = rest["flight_only"][n]
        d = fo["value"] - ref["value"]
        comb = math.hypot(fo["sigma"], ref["sigma"])
        assert abs(d) <= 3 * comb, (n, math.degrees(d), math.degrees(comb))
        assert abs(math.degrees(d)) <= max(0.05, 2 * documented), (n, math.degrees(d))
        assert rest["comparison"][n]["agree"]          # the flight alone agrees within 3 sigma
        p = rep["parameters"][n]
        assert p["sigma"] < fo["sigma"]
        assert abs(p["value"] - ref["value"]) <= 2 * math.hypot(p["sigma"], ref["sigma"])
    assert not [w for w in rep["warnings"] if "rest windows' reading" in w]


def test_fit_stays_consistent_after_the_update(uob):
    """The update holds the biases and refits the rest: residuals stay near the flight-only
    fit's (a covariance-only update of the initial states left 8.6 m of east misfit)."""
    fused, alone = uob
    for ch in ("pos_n", "pos_e", "pos_d", "vel_n", "vel_e"):
        assert fused["fit"][ch]["rmse"] < 1.5 * alone["fit"][ch]["rmse"] + 0.1, ch


def test_rest_column_and_lines_in_the_reports(uob):
    fused, _ = uob
    text = render_report(fused)
    header = next(ln for ln in text.splitlines() if ln.startswith("parameter"))
    assert header.split()[-1] == "rest"
    assert "rest windows: 1128-1143 s (after flight" in text
    assert "flight alone minus rest" in text
    md = render_markdown(fused)
    assert "| rest windows |" in md and "Rest windows (the vehicle still" in md


def test_no_rest_option(real_log):
    rep = calibrate(str(real_log("uob_2023-07-06_10-12-18.bin")),
                    CalibrationOptions(ukf=False, rest=False)).report
    assert rep["references"]["rest"] is None
    assert "from" not in rep["parameters"]["gyro_bias_x"]
    header = next(ln for ln in render_report(rep).splitlines() if ln.startswith("parameter"))
    assert "onboard" in header.split() and "rest" not in header.split()


def test_disagreement_warns():
    block = {"comparison": {"gyro_bias_z": {"difference": math.radians(0.2),
                                            "combined_sigma": math.radians(0.01),
                                            "agree": False},
                            "gyro_bias_x": {"difference": 0.0, "combined_sigma": 1.0,
                                            "agree": True}},
             "drift": {"rate": [0.0, 0.0, math.radians(0.01) / 60], "sigma": [1, 1, 1e-9],
                       "span_s": 300.0, "significant": [False, False, True]}}
    w = rest_warnings(block)
    assert len(w) == 2
    assert w[0].startswith("gyro_bias_z: the flight alone gives +0.2000 deg/s")
    assert "gyro_bias_z drifted +0.0100 deg/s per minute" in w[1]


# ------------------------------------------------------------ simulated flights with rest
def _sim_rest_log(tmp_path_factory, name: str, **kw):
    import json

    from fprlog.sim import simulate_flight
    from fprlog.sim.writers import write_log

    flight = simulate_flight("plane", seed=kw.pop("seed", 5), noise="mems", errors="random",
                             imu_rate=50.0, duration_s=120.0, rest_s=(40.0, 40.0), **kw)
    path, tpath = write_log(flight, tmp_path_factory.mktemp("rest") / name)
    return path, json.loads(tpath.read_text())


def test_bias_the_flight_cannot_give_comes_from_rest(tmp_path_factory, blind_screen):
    """A gyro bias the flight leaves unidentified is held at the rest reading, not nominal."""
    path, truth = _sim_rest_log(tmp_path_factory, "held.tlog")
    blind_screen("gyro_bias_z")
    rep = calibrate(str(path), CalibrationOptions(ukf=False)).report
    p = rep["parameters"]["gyro_bias_z"]
    rest = rep["references"]["rest"]
    assert p["identifiable"] and p["from"] == "rest windows"
    assert p["note"].startswith("from the rest windows alone") and "blind" in p["note"]
    assert p["value"] == pytest.approx(rest["parameters"]["gyro_bias_z"]["value"], abs=1e-12)
    assert p["sigma"] == pytest.approx(math.hypot(rest["parameters"]["gyro_bias_z"]["sigma"],
                                                  rest["stability_sigma"]), rel=1e-9)
    true = truth["parameters"]["gyro_bias_z"]["value"]
    assert abs(p["value"] - true) < 4 * p["sigma"]


def test_bias_drift_from_rest_before_and_after(tmp_path_factory):
    """--bias-drift on a flight whose gyro bias ramps: the drift is identifiable and right."""
    ramp = (3e-6, -2e-6, 2e-6)                        # rad/s per s
    path, truth = _sim_rest_log(tmp_path_factory, "ramp.tlog", seed=6, gyro_bias_ramp=ramp)
    rep = calibrate(str(path), CalibrationOptions(ukf=False, bias_drift=True)).report
    for i, a in enumerate("xyz"):
        d = rep["parameters"][f"gyro_drift_{a}"]
        assert d["identifiable"] and d["unit"] == "rad/s/s"
        assert abs(d["value"] - ramp[i]) < 4 * d["sigma"], (a, d)
    assert rep["references"]["rest"]["drift"]["significant"] == [True, True, True]
    assert any("drifted" in w for w in rep["warnings"])
    # without --bias-drift no drift parameter is reported
    plain = calibrate(str(path), CalibrationOptions(ukf=False)).report
    assert "gyro_drift_x" not in plain["parameters"]
