"""The main command in a real terminal (tmux), as a person sees it (issue 19): the live
progress line, a resize while it runs, the table on clean lines afterwards, and Ctrl-C
leaving no partial file. ``.ci/run`` installs tmux when it is absent."""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

from fprlog.calibrate import STAGES

REPO = Path(__file__).resolve().parents[2]
SAMPLE = REPO / "sample_logs" / "m3_plane.tlog"

pytestmark = pytest.mark.skipif(shutil.which("tmux") is None,
                                reason="tmux not installed (.ci/run installs it)")


class Tmux:
    """One detached tmux session on a private server socket."""

    def __init__(self, command: str, cwd: Path, width: int = 110, height: int = 40) -> None:
        self.sock = f"fprlog-test-{uuid.uuid4().hex[:8]}"
        env = {k: v for k, v in os.environ.items() if not k.startswith("TMUX")}
        self.env = env
        self._tmux("new-session", "-d", "-s", "t", "-x", str(width), "-y", str(height),
                   "-c", str(cwd), f"bash --norc --noprofile -c {shlex.quote(command)}")
        self._tmux("set-option", "-t", "t", "remain-on-exit", "on")

    def _tmux(self, *args: str) -> str:
        return subprocess.run(["tmux", "-L", self.sock, "-f", "/dev/null", *args],
                              capture_output=True, text=True, env=self.env, check=True,
                              timeout=30).stdout

    def screen(self) -> str:
        return self._tmux("capture-pane", "-p", "-J", "-t", "t")

    def wait_for(self, text: str, timeout: float) -> str:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            screen = self.screen()
            if text in screen:
                return screen
            time.sleep(0.1)
        raise AssertionError(f"{text!r} not on the screen within {timeout} s:\n{self.screen()}")

    def resize(self, width: int, height: int) -> None:
        self._tmux("resize-window", "-t", "t", "-x", str(width), "-y", str(height))

    def keys(self, *keys: str) -> None:
        self._tmux("send-keys", "-t", "t", *keys)

    def close(self) -> None:
        subprocess.run(["tmux", "-L", self.sock, "kill-server"], capture_output=True,
                       env=self.env, timeout=30)


def _command(out: Path) -> str:
    fprlog = f"{shlex.quote(sys.executable)} -m fprlog"
    return (f"{fprlog} calibrate {shlex.quote(str(SAMPLE))} --json {out}/m3.json "
            f"--html {out}/m3.html; echo EXIT=$?")


@pytest.fixture
def out(tmp_path):
    d = tmp_path / "out"
    d.mkdir()
    return d


def test_live_progress_resize_then_a_clean_table(out):
    term = Tmux(_command(out), REPO)
    try:
        seen = term.wait_for("fprlog calibrate [", timeout=120)      # the live line
        assert any(f"[{k}/{len(STAGES)}]" in seen for k in range(1, 5))
        term.resize(60, 30)                                         # narrower while running
        time.sleep(1.2)
        narrow = term.screen()
        if "EXIT=" not in narrow:
            live = [ln for ln in narrow.splitlines() if ln.strip()]
            assert len(live) == 1 and live[0].startswith("fprlog calibrate ["), narrow
            assert len(live[0]) <= 59                               # redrawn to the new width
        term.resize(120, 75)             # the whole report, air data included
        screen = term.wait_for("EXIT=", timeout=600)
    finally:
        term.close()
    assert "EXIT=0" in screen, screen
    lines = screen.splitlines()
    head = next(i for i, ln in enumerate(lines) if ln.startswith("parameter "))
    assert lines[head + 1].startswith("-----")
    assert lines[head + 2].startswith("gyro_bias_x ")
    assert f"HTML report written to {out}/m3.html" in screen
    assert "fprlog calibrate [" not in screen                        # the live line is gone
    assert not any("\r" in ln for ln in lines)
    assert (out / "m3.html").is_file() and (out / "m3.json").is_file()


def test_ctrl_c_leaves_no_partial_file(out):
    term = Tmux(_command(out), REPO)
    try:
        term.wait_for("] fit", timeout=600)
        term.keys("C-c")
        screen = term.wait_for("EXIT=", timeout=60)
    finally:
        term.close()
    assert "EXIT=130" in screen, screen
    aborted = next(ln for ln in screen.splitlines() if "fprlog: aborted" in ln)
    assert aborted.strip() == "fprlog: aborted"                      # not on the bar's line
    assert sorted(p.name for p in out.iterdir()) == []               # no result, no temp file
