"""Issue 29, item 10: every usage error is one line, ``fprlog: error: ...``, exit code 2 (not
click's three-line usage block); the bare command still shows the help."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import pytest

from fprlog.cli import main

SAMPLE = Path(__file__).resolve().parents[2] / "sample_logs" / "m3_plane.tlog"


def run(args: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(args)
    return code, out.getvalue(), err.getvalue()


@pytest.mark.parametrize("args, needles", [
    # a directory instead of a file
    (["calibrate", "{tmp}"], ["'LOG'", "{tmp}", "is a directory"]),
    (["report", "{tmp}"], ["'SOURCE'", "is a directory"]),
    # a missing folder for an output
    (["calibrate", "{sample}", "--json", "{tmp}/no/r.json"], ["--json", "does not exist"]),
    (["calibrate", "{sample}", "--out", "{tmp}/no"], ["--out", "does not exist"]),
    (["simulate", "{tmp}/no/x.bin", "--profile", "m1", "--seed", "1"], ["OUT", "does not exist"]),
    # bad option values
    (["calibrate", "{sample}", "--imu", "-1"], ["'--imu'", "-1"]),
    (["calibrate", "{sample}", "--params", "mag_bias"], ["--params: unknown 'mag_bias'"]),
    (["calibrate", "{sample}", "--fail-on", "gyro_bias>1furlong"], ["unknown unit"]),
    (["report", "{sample}", "--format", "pdf"], ["'--format'", "'pdf'"]),
    (["simulate", "{tmp}/x.bin", "--profile", "m9", "--seed", "1"], ["'--profile'", "'m9'"]),
    (["bench", "--sets", "9", "--out", "{tmp}/b"], ["--sets must be among 1-5"]),
    # the command line itself not understood: the line says where the syntax is
    (["calibrate", "{sample}", "--bogus"], ["'--bogus'", "(see fprlog calibrate --help)"]),
    (["calibrate"], ["Missing argument 'LOG'", "(see fprlog calibrate --help)"]),
    (["calibrat"], ["No such command 'calibrat'", "(see fprlog --help)"]),
])
def test_usage_errors_are_one_line_exit_2(tmp_path, args, needles):
    args = [a.format(tmp=tmp_path, sample=SAMPLE) for a in args]
    code, out, err = run(args)
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("fprlog: error: "), err
    assert "Usage:" not in err and "Traceback" not in err and out == ""
    for needle in needles:
        assert needle.format(tmp=tmp_path) in lines[0], (needle, lines[0])
    assert list(tmp_path.iterdir()) == []


def test_bare_command_shows_the_help():
    code, out, err = run([])
    assert code in (0, 2) and "Commands:" in out + err and "calibrate" in out + err  # click 8.1: 0
