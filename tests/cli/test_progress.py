"""Progress (issue 19): live only on a terminal, one clean line per stage otherwise, quiet
silent, errors on their own line, the first-run compilation and long stages named."""

from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

from fprlog.calibrate import STAGES
from fprlog.cli import main
from fprlog.cli import progress as progress_mod
from fprlog.cli.progress import COMPILING, StageProgress

REPO = Path(__file__).resolve().parents[2]


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def _short_log(tmp_path: Path) -> Path:
    """A 12-second simulated flight: read and prepared, then 'too short' (exit 3)."""
    from fprlog.sim import simulate_flight
    from fprlog.sim.writers import write_log

    flight = simulate_flight("plane", seed=3, noise="mems", duration_s=12.0)
    path, _ = write_log(flight, tmp_path / "short.tlog")
    return path


def test_lines_mode_one_clean_line_per_stage():
    out = io.StringIO()
    p = StageProgress("fprlog calibrate", STAGES, stream=out)
    for s in STAGES:
        p(s)
        p.detail("half way")                  # not printed off a terminal
    p.close()
    text = out.getvalue()
    assert "\r" not in text and "\x1b" not in text
    lines = text.splitlines()
    assert len(lines) == len(STAGES)
    n, k = len(STAGES), STAGES.index("ukf")
    assert lines[0] == f"fprlog calibrate: [1/{n}] read: reading the log"
    assert lines[k].startswith(f"fprlog calibrate: [{k + 1}/{n}] ukf: UKF")
    assert "half way" not in text


def test_quiet_prints_nothing_even_on_a_terminal():
    out = _Tty()
    p = StageProgress("fprlog calibrate", STAGES, stream=out, quiet=True)
    for s in STAGES:
        p(s)
        p.detail("x")
    p.close()
    assert out.getvalue() == ""


def test_live_mode_redraws_one_line_and_erases_it(monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")
    monkeypatch.setattr(progress_mod, "kernels_need_compiling", lambda: False)
    out = _Tty()
    p = StageProgress("fprlog calibrate", STAGES, stream=out)
    assert p.live
    p("read")
    p("fit")
    p.detail("round 2")
    p.close()
    text = out.getvalue()
    assert "\n" not in text                    # redrawn in place, never scrolled
    assert f"[{STAGES.index('fit') + 1}/{len(STAGES)}] fit" in text and "round 2" in text
    assert text.endswith("\r\x1b[K")          # the next output starts on a clean line


def test_live_line_never_wider_than_the_terminal(monkeypatch):
    monkeypatch.setenv("COLUMNS", "40")
    out = _Tty()
    p = StageProgress("fprlog calibrate", STAGES, stream=out)
    p("identifiability")
    p.detail("a long explanation of what is going on right now")
    p.close()
    frames = [f for f in out.getvalue().split("\r") if f.strip() and "\x1b" not in f]
    assert frames and max(len(f) for f in frames) <= 39


def test_fit_says_it_compiles_on_the_first_run(monkeypatch):
    out = io.StringIO()
    monkeypatch.setattr(progress_mod, "kernels_need_compiling", lambda: True)
    p = StageProgress("fprlog calibrate", STAGES, stream=out)
    p("fit")
    assert "compiling the model kernel, first run only" in out.getvalue()
    assert COMPILING in out.getvalue()


def test_compilation_is_detected_from_fprlogs_kernel_cache(tmp_path):
    """An empty cache folder: the fit will compile; after one compile it will not."""
    code = ("from fprlog.cli.progress import kernels_need_compiling as k; before = k(); "
            "from fprlog.model.kernels import compile_sweep; compile_sweep(); print(before, k())")
    env = {**os.environ, "FPRLOG_CACHE_DIR": str(tmp_path / "empty")}
    fresh = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                           text=True, timeout=300)
    assert fresh.stdout.split() == ["True", "False"], fresh.stderr
    again = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                           text=True, timeout=300)
    assert again.stdout.split() == ["False", "False"], again.stderr


def test_redirected_stderr_gets_whole_lines_and_the_error_its_own(tmp_path, capsys):
    log = _short_log(tmp_path)
    code = main(["calibrate", str(log)])
    err = capsys.readouterr().err
    assert code == 3
    assert "\r" not in err
    lines = err.splitlines()
    assert lines[0] == f"fprlog calibrate: [1/{len(STAGES)}] read: reading the log"
    assert all(ln.startswith("fprlog calibrate: [") for ln in lines[:-1])
    assert lines[-1].startswith("fprlog: error: ")


def test_quiet_calibrate_prints_only_the_error(tmp_path, capsys):
    log = _short_log(tmp_path)
    assert main(["calibrate", str(log), "--quiet"]) == 3
    captured = capsys.readouterr()
    assert captured.out == ""
    assert len(captured.err.splitlines()) == 1 and captured.err.startswith("fprlog: error:")


def test_long_stages_say_how_far_along():
    """The fit reports its robust rounds, the UKF the fraction of flight filtered."""
    from fprlog.calibrate import calibrate

    seen: list[tuple[str, str]] = []

    class Recorder:
        stage = None

        def __call__(self, stage):
            self.stage = stage

        def detail(self, text):
            seen.append((self.stage, text))

    calibrate(str(REPO / "sample_logs" / "m3_plane.tlog"), progress=Recorder())
    fit = [t for s, t in seen if s == "fit"]
    ukf = [t for s, t in seen if s == "ukf"]
    assert fit and fit[0].endswith("robust round 1 of at most 2") and "segment(s)" in fit[0]
    assert ukf and ukf[0].endswith("0 % filtered") and "s of flight at 10 Hz" in ukf[0]
    assert len(ukf) >= 2


def test_error_after_a_live_bar_starts_on_a_clean_line(tmp_path, monkeypatch):
    log = _short_log(tmp_path)
    tty = _Tty()
    monkeypatch.setattr(sys, "stderr", tty)
    code = main(["calibrate", str(log)])
    text = tty.getvalue()
    assert code == 3
    bar, _, error = text.rpartition("\r\x1b[K")
    assert "fprlog calibrate [" in bar                       # the live line was there
    assert error.startswith("fprlog: error: ") and error.count("\n") == 1


def test_log_messages_go_above_the_live_line(monkeypatch):
    import logging

    out = _Tty()
    monkeypatch.setattr(sys, "stderr", out)
    handler = logging.StreamHandler(sys.stderr)        # as the CLI's logging.basicConfig
    root = logging.getLogger()
    root.addHandler(handler)
    try:
        p = StageProgress("fprlog calibrate", STAGES, stream=out)
        p("ukf")
        logging.getLogger("fprlog.ukf").warning("UKF failed: test")
        p.close()
    finally:
        root.removeHandler(handler)
    text = out.getvalue()
    assert "UKF failed: test\n" in text
    before = text.split("UKF failed: test")[0]
    assert f"fprlog calibrate [{STAGES.index('ukf') + 1}/{len(STAGES)}] ukf" in before
    assert before.endswith("\r")                      # the live line was cleared first
