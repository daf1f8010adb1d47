"""Issue 29, items 3 and 11: the README's example commands name the install they need, and its
multirotor calibration flight identifies what the README says it does."""

from __future__ import annotations

import json
import re
import shlex
import tomllib
from pathlib import Path

import pytest

from fprlog.cli import main

REPO = Path(__file__).resolve().parents[2]
README = (REPO / "README.md").read_text(encoding="utf-8")
#: an option of a command -> the extra (pyproject optional-dependencies) it needs
NEEDS = {"--engine jsbsim": "jsbsim", "--dask": "dask", "--scheduler": "dask"}


def _blocks(text: str) -> list[str]:
    """Paragraphs, and each table row on its own (a row is one command's documentation)."""
    out = []
    for para in re.split(r"\n\s*\n", text):
        rows = [ln for ln in para.splitlines() if ln.startswith("|")]
        out += rows or [para]
    return out


def test_readme_commands_that_need_an_extra_show_its_install():
    extras = tomllib.loads((REPO / "pyproject.toml").read_text())["project"][
        "optional-dependencies"]
    checked = 0
    for block in _blocks(README):
        for trigger, extra in NEEDS.items():
            if trigger in block and "`fprlog " in block:
                assert f"pip install -e '.[{extra}]'" in block, (trigger, block)
                assert extras.get(extra), extra
                checked += 1
    assert checked >= 2          # the JSBSim example and the simulate row at least


def test_the_missing_jsbsim_message_names_the_install_that_works():
    from fprlog.sim.jsbsim_engine import INSTALL_HINT

    assert "pip install -e '.[jsbsim]'" in INSTALL_HINT       # fprlog is installed from its clone


def _readme_command(prefix: str) -> list[str]:
    cmd = next(c for c in re.findall(r"`(fprlog [^`]*)`", README) if c.startswith(prefix))
    return shlex.split(cmd)[1:]


def test_readme_copter_cal_flight_identifies_the_z_accelerometer(tmp_path, monkeypatch):
    """The README's multirotor calibration flight, as written: its vertical pumps separate the z
    accelerometer bias from the z gain, both identified and within 3 sigmas of the truth."""
    monkeypatch.chdir(tmp_path)
    sim = _readme_command("fprlog simulate copter_cal.bin")
    assert main(sim) == 0
    cal = _readme_command("fprlog calibrate copter_cal.bin")
    assert main(cal + ["--no-ukf", "-q", "--json", "cal.json"]) == 0
    params = json.loads(Path("cal.json").read_text())["parameters"]
    truth = json.loads(Path("copter_cal.truth.json").read_text())["parameters"]
    for name in ("accel_bias_z", "accel_gain_z"):
        p = params[name]
        assert p["identifiable"], (name, p)
        assert abs(p["value"] - truth[name]["value"]) < 3 * p["sigma"], (name, p, truth[name])
