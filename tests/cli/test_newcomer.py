"""Issue 19, a newcomer's first hour: the README's commands as written, the install's
dependencies, inspect agreeing with calibrate, skips that say why, a truncated log named."""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from fprlog.cli import main

REPO = Path(__file__).resolve().parents[2]
README = (REPO / "README.md").read_text(encoding="utf-8")
SAMPLE = REPO / "sample_logs" / "m3_plane.tlog"


def test_report_dependencies_are_in_the_main_install():
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    names = {re.split(r"[<>=\[ ;]", d, maxsplit=1)[0].lower() for d in project["dependencies"]}
    assert {"jinja2", "matplotlib", "tqdm"} <= names


def test_readme_simulate_commands_run_as_written(tmp_path, monkeypatch, capsys):
    cmds = sorted(set(re.findall(r"`(fprlog simulate [^`]*)`", README)))
    runnable = [c for c in cmds if "|" not in c and "OUT" not in c]
    assert runnable, "the README shows a runnable fprlog simulate line"
    monkeypatch.chdir(tmp_path)
    for cmd in runnable:
        args = shlex.split(cmd)[1:] + ["--duration", "20"]
        assert main(args) == 0, cmd
        out = Path(args[1])
        assert out.is_file() and out.stat().st_size > 0
    # the command table's synopsis names the required options
    synopsis = next(c for c in cmds if "OUT" in c)
    assert "--seed" in synopsis and "--profile" in synopsis


def _main_command() -> str:
    block = README.split("<!-- main-command -->", 1)[1]
    return next(ln for ln in block.splitlines() if ln.strip().startswith("python"))


def test_readme_main_command_says_where_the_report_is(tmp_path, monkeypatch, capsys):
    cmd = _main_command().split("&&")[-1].strip()
    args = shlex.split(cmd)
    assert args[:2] == ["fprlog", "calibrate"] and "--html" in args
    monkeypatch.chdir(REPO)
    html = tmp_path / "m3_plane.html"
    js = tmp_path / "m3_plane.json"
    args = [a if a not in ("m3_plane.html", "m3_plane.json") else str(tmp_path / a)
            for a in args[1:]]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert f"HTML report written to {html}" in out
    assert f"result (JSON) written to {js}" in out
    assert html.is_file() and js.is_file()
    # the README shows the same lines
    assert "HTML report written to m3_plane.html" in README
    assert "result (JSON) written to m3_plane.json" in README
    # and its `fprlog report` lines work on that result and on the log
    block = README.split("<!-- main-command -->", 1)[1].split("## What it does", 1)[0]
    reports = [ln.strip() for ln in block.splitlines() if ln.strip().startswith("fprlog report")]
    assert len(reports) == 2
    for line in reports:
        words = [str(tmp_path / w) if w.startswith("m3_plane.") else w
                 for w in shlex.split(line)[1:]]
        assert main(words) == 0, line
        for w in words:
            if w.startswith(str(tmp_path)):
                assert Path(w).is_file() and Path(w).stat().st_size > 500, w


def _inspect_rate(log: Path, stream: str) -> float:
    from fprlog.cli.inspect_cmd import format_summary
    from fprlog.inspect import inspect_log

    text = format_summary(inspect_log(log))
    row = next(ln for ln in text.splitlines() if ln.startswith(stream + " "))
    return float(row.split()[3])


@pytest.mark.realdata
def test_inspect_and_calibrate_agree_on_a_slow_imu_rate(real_log, tmp_path, capsys):
    log = real_log("dronekit_flight_replay.tlog")
    assert main(["calibrate", str(log), "-q"]) == 3
    err = capsys.readouterr().err
    said = float(re.search(r"logged at ([0-9.]+) Hz", err).group(1))
    assert _inspect_rate(log, "imu[0]") == pytest.approx(said, abs=0.051)


def test_inspect_rate_is_the_rate_calibrate_integrates():
    from fprlog.calibrate import calibrate

    report = calibrate(str(SAMPLE)).report
    assert report["log"]["imu_decimation"] == 1
    assert _inspect_rate(SAMPLE, "imu[0]") == pytest.approx(report["log"]["imu_rate_hz"],
                                                            abs=0.051)


def test_inspect_source_column_is_not_cut():
    from fprlog.cli.inspect_cmd import format_summary
    from fprlog.inspect import inspect_log

    s = inspect_log(SAMPLE)
    long = "vehicle_attitude_groundtruth_multi[1]"
    s["streams"][0]["source"] = long
    s["streams"][1]["name"] = "a_stream_name_longer_than_22"
    text = format_summary(s).splitlines()
    head = next(ln for ln in text if ln.startswith("stream "))
    col = head.index("source")
    rows = text[text.index(head) + 1:text.index(head) + 1 + len(s["streams"])]
    for st, ln in zip(s["streams"], rows):
        assert ln.startswith(st["name"] + " ")
        assert ln[col:col + len(st["source"]) + 1] == st["source"] + " "


def test_real_log_skips_are_documented_and_said(tmp_path):
    assert "FPRLOG_REAL_LOGS" in README
    test = tmp_path / "test_needs_real.py"
    test.write_text("import pytest\n\n@pytest.mark.realdata\ndef test_x(real_log):\n"
                    "    real_log('dkla_log171.bin')\n")
    (tmp_path / "conftest.py").write_text(
        (REPO / "tests" / "conftest.py").read_text())
    env = {**os.environ, "FPRLOG_REAL_LOGS": str(tmp_path / "nowhere")}
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                          "--rootdir", str(tmp_path), str(test)], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=120)
    assert "1 skipped" in run.stdout
    assert f"1 test(s) skipped: real logs not found in {tmp_path / 'nowhere'}" in run.stdout
    assert "FPRLOG_REAL_LOGS" in run.stdout


def test_truncated_bin_warns_about_the_truncation(tmp_path, capsys):
    from fprlog.sim import simulate_flight
    from fprlog.sim.writers import write_log

    flight = simulate_flight("plane", seed=5, noise="mems", duration_s=90.0)
    path, _ = write_log(flight, tmp_path / "cut.bin")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) - 7])       # cut inside the last record
    target = tmp_path / "cut.json"
    assert main(["calibrate", str(path), "--json", str(target), "--no-ukf", "-q"]) == 0
    warnings = json.loads(target.read_text())["warnings"]
    assert any(w.startswith("log: ") and "truncated" in w for w in warnings), warnings
    assert main(["calibrate", str(path), "--no-ukf"]) == 0
    assert "truncated" in capsys.readouterr().out
