"""``fprlog plan``: the mission written and printed, flown back by ``simulate --plan`` and
calibrated; bad options."""

from __future__ import annotations

import json

import click
import pytest

from fprlog.cli import cli, main
from fprlog.plan.mission import read_mission, steps_from_items

HOME = "-35.363261,149.165230,584"


def _help_sections(name: str) -> list[str]:
    cmd = cli.get_command(click.Context(cli), name)
    ctx = click.Context(cmd, info_name=name, parent=click.Context(cli, info_name="fprlog"))
    text = cmd.get_help(ctx)
    return [ln[:-1] for ln in text.splitlines() if ln and not ln[0].isspace() and ln[-1] == ":"]


def test_plan_help_has_its_sections():
    assert _help_sections("plan") == ["Flight", "Prediction", "Output", "Other options"]


def test_multirotor_plan_flown_and_calibrated(tmp_path, capsys):
    pytest.importorskip("jsbsim")
    mission, js = tmp_path / "cal.plan", tmp_path / "cal.json"
    assert main(["plan", "--vehicle", "multirotor", "--home", HOME, "--out", str(mission),
                 "--json", str(js)]) == 0
    out = capsys.readouterr().out
    # (JSBSim's C++ loader may print to the captured stream first)
    out = out[out.index("calibration plan for a multirotor: "):]
    for name in ("gyro_gain_x", "accel_gain_z"):
        assert f"\n{name} " in out
    # the antenna offset is in the model: its predicted 1-sigma is printed too, in cm
    for name in ("gps_lever_x", "gps_lever_y", "gps_lever_z"):
        assert f"\n{name:<15}cm " in out
    assert f"mission written to {mission}" in out
    doc = json.loads(js.read_text())
    assert doc["duration_s"] <= 360.0 and doc["blocks"]
    for n in ("gyro_gain_x", "gyro_gain_y", "gyro_gain_z", "accel_bias_z", "accel_gain_z"):
        assert doc["predicted"][n]["identifiable"], n
    items, vehicle = read_mission(mission)
    assert vehicle == "multirotor" and steps_from_items(items, vehicle)

    log = tmp_path / "cal.bin"
    assert main(["simulate", str(log), "--engine", "jsbsim", "--plan", str(mission),
                 "--seed", "3"]) == 0
    truth = json.loads((tmp_path / "cal.truth.json").read_text())
    assert truth["aircraft"] == "F450"
    assert truth["duration_s"] == pytest.approx(doc["duration_s"])
    kinds = {m["kind"] for m in truth["manoeuvres"]}
    assert {"climb", "descent", "turn_left", "turn_right", "speed_up"} <= kinds
    capsys.readouterr()
    res = tmp_path / "res.json"
    assert main(["calibrate", str(log), "--json", str(res), "--no-ukf", "--quiet"]) == 0
    params = json.loads(res.read_text())["parameters"]
    for n in ("gyro_gain_x", "gyro_gain_y", "gyro_gain_z", "accel_gain_z"):
        assert params[n]["identifiable"], n


@pytest.mark.parametrize("args, message", [
    (["--vehicle", "multirotor", "--home", "1,2", "--out", "x.plan"], "LAT,LON,ALT"),
    (["--vehicle", "multirotor", "--home", "95,2,3", "--out", "x.plan"], "LAT in -90..90"),
    (["--vehicle", "multirotor", "--home", HOME, "--out", "x.txt"], ".waypoints or .plan"),
    (["--vehicle", "rover", "--home", HOME, "--out", "x.plan"], "rover"),
])
def test_bad_options(tmp_path, monkeypatch, capsys, args, message):
    monkeypatch.chdir(tmp_path)
    assert main(["plan", *args]) == 2
    assert message in capsys.readouterr().err


def test_simulate_plan_needs_jsbsim_and_a_plan_file(tmp_path, capsys):
    bad = tmp_path / "bad.waypoints"
    bad.write_text("nonsense\n")
    assert main(["simulate", str(tmp_path / "x.tlog"), "--profile", "plane", "--seed", "1",
                 "--plan", str(bad)]) == 2
    assert "--plan needs --engine jsbsim" in capsys.readouterr().err
    pytest.importorskip("jsbsim")
    assert main(["simulate", str(tmp_path / "x.tlog"), "--engine", "jsbsim", "--seed", "1",
                 "--plan", str(bad)]) == 2
    assert "not a QGC WPL 110" in capsys.readouterr().err
