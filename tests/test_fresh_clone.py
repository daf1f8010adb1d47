"""The README's two set-up commands in a fresh clone and a new virtual environment
(tests/fresh_clone.sh): slow, so only under ``pytest -m slow``."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

SCRIPT = Path(__file__).with_name("fresh_clone.sh")


@pytest.mark.slow
def test_readme_commands_in_a_fresh_clone():
    # the suite itself runs in CI already: here only the commands' own checks and the CLI tests
    env = {**os.environ, "FRESH_CLONE_PYTEST_ARGS": os.environ.get(
        "FRESH_CLONE_PYTEST_ARGS", "tests/cli -x")}
    run = subprocess.run(["bash", str(SCRIPT)], capture_output=True, text=True, env=env,
                         timeout=3600)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert "fresh_clone: OK" in run.stdout
