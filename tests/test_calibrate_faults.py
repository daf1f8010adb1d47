"""Calibration under bad data: GPS glitches and a yaw reset detected, reported and handled.

The flight's hidden errors are random in all twelve sensor parameters, and the default
parameter set is estimated: fitting the gyro biases alone leaves the accelerometer's
0.2-0.26 m/s^2 biases unmodelled, and they pull gyro_bias_z 0.0012 rad/s (4 sigmas) off
on the clean flight too (docs/robustness.md, "Estimation under bad data").
"""

import pytest
from fault_flights import RESET_T, boot, gps_and_yaw_faults, plane_150s, wrong_reset

from fprlog.calibrate import CalibrationOptions, calibrate_log

GYRO = ("gyro_bias_x", "gyro_bias_y", "gyro_bias_z")
#: the documented gyro-bias errors (docs/robustness.md, "Accuracy with faults": the largest
#: axis, rounded up), measured by ``python benchmarks/bench_test_flights.py --only faults``
#: (benchmarks/results/bench_test_flights.md): the faulty flight 1.96e-4 rad/s, its
#: difference from the clean flight 2.36e-4, the wrong-heading reset 1.17e-4; the tests
#: bound each axis at twice the figure
FAULTY_DOC, NEAR_CLEAN_DOC, WRONG_RESET_DOC = 2.0e-4, 2.4e-4, 1.2e-4   # rad/s


@pytest.fixture(scope="module")
def runs():
    f = plane_150s()
    opts = CalibrationOptions(ukf=False)
    assert opts.detect_faults          # on by default
    return f.truth["parameters"], calibrate_log(f.log, opts).report, \
        calibrate_log(gps_and_yaw_faults(f), opts).report, boot(f)


def test_faults_in_warnings(runs):
    _, clean, bad, _ = runs
    assert not any(w.startswith("fault:") for w in clean["warnings"])
    faults = [w for w in bad["warnings"] if w.startswith("fault:")]
    assert sum("GPS glitch" in w for w in faults) == 2
    assert sum("yaw reset of +12" in w and "realigned" in w for w in faults) == 1
    assert len(faults) == 3


def test_gyro_biases_within_twice_the_documented_error(runs):
    truth, clean, bad, _ = runs
    for n in GYRO:
        p = bad["parameters"][n]
        err = p["value"] - truth[n]["value"]
        assert p["identifiable"] and abs(err) <= 2 * FAULTY_DOC, f"{n}: error {err:.2g}"
        assert abs(err) < 3.0 * p["sigma"], f"{n}: error {err:.2g}, sigma {p['sigma']:.2g}"
        # the faulty flight gives what the clean one gives
        assert abs(p["value"] - clean["parameters"][n]["value"]) <= 2 * NEAR_CLEAN_DOC, n


def test_segments_span_the_realigned_yaw_reset(runs):
    """The yaw reset only moved the logged heading: it is taken out of the logged yaw, so
    the segment around it is kept (a roll or pitch reset would cut it)."""
    _, _, bad, b = runs
    t = b + RESET_T
    assert any(s["used"] and s["t_start"] < t < s["t_end"] for s in bad["segments"])


@pytest.mark.parametrize("flag, on", [([], True), (["--no-fault-detection"], False),
                                      (["--fault-detection"], True)])
def test_cli_switch(monkeypatch, tmp_path, flag, on):
    """``fprlog calibrate --no-fault-detection`` reaches the options (the run is stubbed: the
    calibration itself is tested above)."""
    import fprlog.calibrate
    from fprlog.cli import main
    from fprlog.errors import InsufficientDataError

    seen = []

    def fake(path, options, progress=None):
        seen.append(options.detect_faults)
        raise InsufficientDataError("stub", path)

    monkeypatch.setattr(fprlog.calibrate, "calibrate", fake)
    log = tmp_path / "x.bin"
    log.write_bytes(b"")
    assert main(["calibrate", str(log), "-q", *flag]) == 3
    assert seen == [on]


def test_reset_onto_a_wrong_heading_is_realigned_the_other_way(runs):
    """A yaw reset that takes a right heading 12 deg off (beyond the +-5.7 deg the yaw
    offset can absorb): the fit realigns to the heading before the reset and says so."""
    truth, _, _, b = runs
    rep = calibrate_log(wrong_reset(plane_150s()), CalibrationOptions(ukf=False)).report
    assert any("before the first yaw reset fits the GPS" in w for w in rep["warnings"])
    for n in GYRO:
        err = rep["parameters"][n]["value"] - truth[n]["value"]
        assert abs(err) <= 2 * WRONG_RESET_DOC, (n, err)
        assert abs(err) <= 3.0 * rep["parameters"][n]["sigma"], (n, err)
