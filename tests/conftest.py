"""Shared fixtures: the real logs in ../shared/real_logs (skipped when absent)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
REAL_LOGS = Path(os.environ.get("FPRLOG_REAL_LOGS", REPO.parent / "shared" / "real_logs"))
SAMPLE_LOGS = REPO / "sample_logs"


def real_log_path(name: str) -> Path:
    """Path of a real log, or skip the test when the folder or the file is absent."""
    path = REAL_LOGS / name
    if not path.is_file():
        pytest.skip(f"real log {name} not available in {REAL_LOGS}")
    return path


@pytest.fixture
def real_log():
    """``real_log("dkla_log171.bin")`` -> Path, skipping when the file is absent."""
    return real_log_path


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    """Say (even with -q) how many tests skipped for want of the real logs, and where
    they were looked for: README.md, "Test logs"."""
    skipped = [r for r in terminalreporter.stats.get("skipped", [])
               if "real log" in str(getattr(r, "longrepr", ""))]
    if skipped:
        terminalreporter.write_line(
            f"{len(skipped)} test(s) skipped: real logs not found in {REAL_LOGS} "
            "(put them there, or set FPRLOG_REAL_LOGS=DIR; see README.md, Test logs)",
            yellow=True)
