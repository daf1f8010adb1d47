"""``fprlog simulate`` (fprlog/cli/simulate_cmd.py) and the sample logs (fprlog/sim/samples.py)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from fprlog.cli import main
from fprlog.sim.samples import SAMPLES, write_samples

SAMPLE_LOGS = Path(__file__).resolve().parents[2] / "sample_logs"


def test_simulate_writes_log_and_truth(tmp_path, capsys):
    out = tmp_path / "flight.bin"
    code = main(["simulate", str(out), "--profile", "COPTER", "--seed", "4", "--noise", "0.5",
                 "--imu-rate", "25", "--duration", "20", "--wind", "1,2,0", "--gps-latency", "0.1"])
    assert code == 0
    truth = json.loads((tmp_path / "flight.truth.json").read_text())
    assert out.read_bytes()[:2] == b"\xa3\x95"
    assert truth["profile"] == "copter" and truth["seed"] == 4
    assert truth["rates_hz"]["imu"] == 25.0 and truth["imu_samples"] == 501
    assert truth["imu_noise"]["gyro_sigma"] == pytest.approx(0.035)
    assert truth["wind_ned_mps"] == [1.0, 2.0, 0.0] and truth["gps_noise"]["latency"] == 0.1
    assert "wrote" in capsys.readouterr().out


def test_format_option_and_errors_file_round_trip(tmp_path):
    first = tmp_path / "a.tlog"
    assert main(["simulate", str(first), "--profile", "m1", "--seed", "1"]) == 0
    again = tmp_path / "b.dat"
    assert main(["simulate", str(again), "--profile", "m3", "--seed", "9", "--format", "csv",
                 "--errors", str(tmp_path / "a.truth.json"), "--noise", "mems"]) == 0
    assert again.read_text().startswith("# fprlog-csv: layout=fpr2007")
    ta = json.loads((tmp_path / "a.truth.json").read_text())["parameters"]
    tb = json.loads((tmp_path / "b.truth.json").read_text())["parameters"]
    assert ta == tb
    assert main(["simulate", str(tmp_path / "c.csv"), "--profile", "m1", "--seed", "1",
                 "--errors", "none", "--noise", "0"]) == 0
    tc = json.loads((tmp_path / "c.truth.json").read_text())
    assert all(v["value"] == (1.0 if "gain" in k else 0.0) for k, v in tc["parameters"].items())


@pytest.mark.parametrize("args, needle", [
    (["--profile", "glider", "--seed", "1"], "glider"),
    (["--profile", "m1"], "--seed"),
    (["--profile", "m1", "--seed", "1", "--noise", "loud"], "--noise"),
    (["--profile", "m1", "--seed", "1", "--imu-rate", "0"], "--imu-rate"),
    (["--profile", "m1", "--seed", "1", "--wind", "3"], "--wind"),
    (["--profile", "m1", "--seed", "1", "--errors", "missing.json"], "missing.json"),
    (["--profile", "m1", "--seed", "1", "--airspeed-ratio-error", "0"], "--airspeed-ratio-error"),
    (["--profile", "m1", "--seed", "1", "--pitot-noise-pa", "-1"], "--pitot-noise-pa"),
    (["--profile", "m1", "--seed", "1", "--pitot-offset-pa", "nan"], "--pitot-offset-pa"),
    (["--profile", "copter", "--seed", "1", "--vanes", "--format", "ulg"], "fixed wings"),
    (["--profile", "m1", "--seed", "1", "--compass-hard-iron", "1,2"], "--compass-hard-iron"),
    (["--profile", "m1", "--seed", "1", "--compass-soft-iron", "1,1,1,0.5,0,0.1,3"],
     "--compass-soft-iron"),
    (["--profile", "m1", "--seed", "1", "--compass-noise", "-1"], "--compass-noise"),
    (["--profile", "m1", "--seed", "1", "--compass-soft-iron", "1,1,1e-9,0,0,0"],
     "well conditioned"),
])
def test_bad_options_exit_2_with_one_message(tmp_path, capsys, args, needle):
    assert main(["simulate", str(tmp_path / "x.tlog"), *args]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err
    assert not list(tmp_path.iterdir())


def test_bad_outputs_and_bad_errors_files_exit_2(tmp_path, capsys):
    assert main(["simulate", str(tmp_path / "x.ulog"), "--profile", "m1", "--seed", "1"]) == 2
    assert "extension" in capsys.readouterr().err
    assert main(["simulate", str(tmp_path / "no" / "x.tlog"), "--profile", "m1", "--seed", "1"]) == 2
    assert "does not exist" in capsys.readouterr().err
    bad = tmp_path / "e.json"
    bad.write_text('{"gyro_bias_w": 1}')
    assert main(["simulate", str(tmp_path / "x.tlog"), "--profile", "m1", "--seed", "1",
                 "--errors", str(bad)]) == 2
    assert "gyro_bias_w" in capsys.readouterr().err
    bad.write_text("{not json")
    assert main(["simulate", str(tmp_path / "x.tlog"), "--profile", "m1", "--seed", "1",
                 "--errors", str(bad)]) == 2
    assert "JSON" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["e.json"]


def test_pitot_vane_and_wind_options(tmp_path, capsys):
    out = tmp_path / "v.ulg"
    assert main(["simulate", str(out), "--profile", "m1", "--seed", "3", "--duration", "10",
                 "--airspeed-ratio-error", "1.1", "--pitot-offset-pa", "0.5",
                 "--pitot-noise-pa", "0", "--vanes", "--wind", "3,4"]) == 0
    assert "pitot: hidden pressure scale 1.1000" in capsys.readouterr().out
    air = json.loads((tmp_path / "v.truth.json").read_text())["air_data"]
    assert air["pitot"]["pressure_scale"] == 1.1 and air["pitot"]["offset_pa"] == 0.5
    assert air["pitot"]["noise_pa"] == 0.0 and air["pitot"]["airspeed_scale"] == 1.1 ** 0.5
    assert air["wind_ned_mps"] == [3.0, 4.0, 0.0] and air["vanes"]["alpha"]["scale"] != 1.0
    # only the offset given: the pressure scale is the seed's draw
    assert main(["simulate", str(tmp_path / "o.csv"), "--profile", "m1", "--seed", "3",
                 "--duration", "10", "--pitot-offset-pa", "0"]) == 0
    other = json.loads((tmp_path / "o.truth.json").read_text())["air_data"]
    assert other["pitot"]["offset_pa"] == 0.0 and other["pitot"]["pressure_scale"] != 1.1
    assert other["vanes"] is None and other["pitot"]["noise_pa"] == 3.0


@pytest.mark.parametrize("ext", ["bin", "tlog"])
def test_vanes_in_an_ardupilot_log_exit_2_naming_the_format(ext, tmp_path, capsys):
    assert main(["simulate", str(tmp_path / f"v.{ext}"), "--profile", "m1", "--seed", "1",
                 "--vanes"]) == 2
    err = capsys.readouterr().err
    assert f"(.{ext}) has no message for flow-angle vanes" in err and "Traceback" not in err
    assert not list(tmp_path.iterdir())


def test_sample_logs_are_what_the_documented_command_writes(tmp_path):
    written = write_samples(tmp_path)
    assert len(written) == 2 * len(SAMPLES)
    total = sum(p.stat().st_size for p in written)
    assert total < 2_000_000
    if not (SAMPLE_LOGS / "m3_plane.tlog").is_file():
        pytest.skip("sample_logs/ not generated in this checkout")
    for p in written:
        assert (SAMPLE_LOGS / p.name).read_bytes() == p.read_bytes(), \
            f"sample_logs/{p.name} is stale: run sh sample_logs/regenerate.sh"


def test_compass_options(tmp_path, capsys):
    """A compass with seeded errors by default; the options set parts of it or switch it off."""
    out = tmp_path / "c.bin"
    assert main(["simulate", str(out), "--profile", "copter", "--seed", "3", "--duration", "10",
                 "--compass-hard-iron", "100,-50,20", "--compass-motor", "5,0,-5",
                 "--compass-noise", "0", "--compass-in-effect", "exact"]) == 0
    assert "compass: hidden hard iron (100.0, -50.0, 20.0) mGauss" in capsys.readouterr().out
    mag = json.loads((tmp_path / "c.truth.json").read_text())["mag"]
    assert mag["b_mgauss"] == [100.0, -50.0, 20.0] and mag["noise_mgauss"] == 0.0
    assert mag["c_mgauss_per_throttle"] == [5.0, 0.0, -5.0] and mag["A"][0][0] != 1.0
    assert mag["in_effect"] == mag["ardupilot"]
    assert main(["simulate", str(tmp_path / "p.tlog"), "--profile", "plane", "--seed", "3",
                 "--duration", "10", "--compass-errors", "none",
                 "--compass-soft-iron", "1.1,1,0.9,0.02,0,0"]) == 0
    mag = json.loads((tmp_path / "p.truth.json").read_text())["mag"]
    assert mag["b_mgauss"] == [0.0, 0.0, 0.0] and mag["A"][0] == [1.1, 0.02, 0.0]
    capsys.readouterr()
    assert main(["simulate", str(tmp_path / "n.tlog"), "--profile", "plane", "--seed", "3",
                 "--duration", "10", "--no-compass"]) == 0
    assert "compass: " not in capsys.readouterr().out
    assert "mag" not in json.loads((tmp_path / "n.truth.json").read_text())
