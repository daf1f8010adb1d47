"""``fprlog calibrate``: the sample log end to end, options, exit codes 2, 3 and 4."""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import pytest

from fprlog.cli import main
from fprlog.report.json_report import validate_report

SAMPLE = Path(__file__).resolve().parents[2] / "sample_logs" / "m3_plane.tlog"


@pytest.fixture(scope="module")
def sample_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("cal")
    t0 = time.perf_counter()
    code = main(["calibrate", str(SAMPLE), "--out", str(out), "--quiet",
                 "--html", str(out / "report.html"), "--params-out", str(out / "cal.param")])
    return code, out / "m3_plane.calibration.json", time.perf_counter() - t0


def test_sample_log_end_to_end_with_timings(sample_run):
    code, path, elapsed = sample_run
    assert code == 0
    report = json.loads(path.read_text())
    assert validate_report(report) == []
    truth = json.loads(SAMPLE.with_suffix(".truth.json").read_text())["parameters"]
    for n in ("gyro_bias_x", "gyro_bias_y", "gyro_bias_z"):
        assert abs(report["parameters"][n]["value"] - truth[n]["value"]) < 0.0005
    timing = report["timing"]
    assert {"read", "fit", "ukf", "total"} <= set(timing)
    assert timing["total"] <= elapsed
    assert report["ukf"] is not None
    # the README's claim (< 10 s, UKF included) is measured by benchmarks/bench_calibrate.py,
    # not here (a first run also pays numba's compilation)
    stages = sum(v for k, v in timing.items() if k != "total")
    assert 0.0 < stages <= timing["total"] + 1e-6


def test_html_report_and_params_file_written_beside_the_json(sample_run):
    code, path, _ = sample_run
    assert code == 0
    html = (path.parent / "report.html").read_text(encoding="utf-8")
    for section in ("summary", "track", "segments", "parameters", "outputs", "ukf", "health"):
        assert f'id="{section}"' in html
    assert html.count("data:image/") >= 3
    report = json.loads(path.read_text())
    params = (path.parent / "cal.param").read_text()
    assert report["log"]["sha256"] in params
    written = {line.split(",")[0] for line in params.splitlines() if line and line[0] != "#"}
    assert {"INS_ACCOFFS_X", "INS_ACCOFFS_Y", "INS_ACCOFFS_Z"} <= written
    # no INS_GYR_CAL in the log: ArduPilot's default re-measures the gyro offsets at boot
    assert all(f"# INS_GYROFFS_{a}," in params for a in "XYZ") and "INS_GYR_CAL=1" in params
    assert not list(path.parent.glob(".*.tmp"))


def test_table_on_stdout_and_fail_on_exit_4(tmp_path, capsys):
    target = tmp_path / "r.json"
    code = main(["calibrate", str(SAMPLE), "--params", "gyro_bias", "--no-ukf",
                 "--segments", "130:160,220:250", "--json", str(target),
                 "--fail-on", "gyro_bias>0.5deg/s"])
    out, err = capsys.readouterr()
    assert code == 4
    assert "gyro_bias_x      deg/s" in out
    assert re.search(r"gyro_bias_\w = -?[0-9.]+ deg/s exceeds 0.5 deg/s( in magnitude)? "
                     r"\(gyro_bias>0.5deg/s\)", err), err
    report = json.loads(target.read_text())                 # written before the check
    assert [s["used"] for s in report["segments"]] == [True, True]
    assert report["ukf"] is None and set(report["parameters"]) >= {"gyro_bias_x"}
    assert "accel_bias_x" not in report["parameters"]
    code = main(["calibrate", str(SAMPLE), "--params", "gyro_bias", "--no-ukf", "-q",
                 "--segments", "130:160,220:250", "--fail-on", "gyro_bias>2deg/s"])
    assert code == 0 and capsys.readouterr().out == ""


@pytest.mark.parametrize("args, needle", [
    (["--params", "mag_bias"], "--params: unknown"),
    (["--outputs", "sonar"], "--outputs: unknown"),
    (["--segments", "10:5"], "ends before it starts"),
    (["--fail-on", "gyro_bias>1furlong"], "unknown unit"),
    (["--method", "no-such-optimizer"], "unknown optimizer"),
    (["--json", "/nonexistent/dir/x.json"], "does not exist"),
    (["--gps-time-offset", "soon"], "--gps-time-offset"),
])
def test_bad_usage_exit_2_one_line(capsys, args, needle):
    code = main(["calibrate", str(SAMPLE), "-q", *args])
    err = capsys.readouterr().err
    assert code == 2 and needle in err
    assert "Traceback" not in err


def test_unreadable_log_exit_2(tmp_path, capsys):
    bad = tmp_path / "junk.bin"
    bad.write_bytes(b"not a log at all" * 10)
    assert main(["calibrate", str(bad), "-q"]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and len(err.strip().splitlines()) == 1


@pytest.mark.realdata
def test_slow_imu_exit_3_one_line_nothing_written(real_log, tmp_path, capsys):
    log = real_log("dronekit_flight_replay.tlog")
    code = main(["calibrate", str(log), "-q", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 3
    assert len(err.strip().splitlines()) == 1
    assert "too slow to integrate" in err and ">= 20 Hz" in err
    assert list(tmp_path.iterdir()) == []
