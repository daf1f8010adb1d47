"""Every IMU against one flight (fprlog.calibrate.imus): a 60 s simulated plane with two IMUs
written as a tlog and read back, the JSON ``imus`` block, the difference's sigma, the
failing-IMU warning, the terminal table and the parameter file."""

from __future__ import annotations

import copy
import functools
import tempfile
from pathlib import Path

import numpy as np
import pytest

from fprlog.calibrate import CalibrationOptions, calibrate_log
from fprlog.io import read_log
from fprlog.sim import simulate_flight
from fprlog.sim.writers import write_log


@functools.lru_cache(maxsize=None)
def _flight():
    f = simulate_flight("plane", seed=5, noise="mems", duration_s=60.0, imus=2, imu_rate=50.0,
                        gps_rate=5.0, att_rate=5.0, airspeed_rate=5.0)
    path, _ = write_log(f, Path(tempfile.mkdtemp(prefix="fprlog_imus_")) / "two_imus.tlog")
    return path, f.truth


@functools.lru_cache(maxsize=None)
def _run(shift: float | None = None):
    """The 2-IMU flight calibrated; with ``shift``, IMU 1 replaced by IMU 0's samples with
    ``shift`` rad/s added to gyro z (identical otherwise)."""
    path, _ = _flight()
    log = read_log(str(path))
    if shift is not None:
        twin = copy.deepcopy(log.imu[0])
        twin.columns["gyro_z"] = twin.columns["gyro_z"] + shift
        twin.instance, twin.source = 1, "twin"
        log.imu[1] = twin
    return calibrate_log(log, CalibrationOptions(all_imus=True, ukf=False, rest=False))


def test_imus_block_has_every_instance_with_the_top_level_schema():
    rep = _run().report
    blocks = rep["imus"]
    assert [b["instance"] for b in blocks] == [0, 1]
    assert blocks[0]["primary"] and blocks[0]["parameters"] == rep["parameters"]
    assert blocks[1]["source"] == "SCALED_IMU2"
    assert set(blocks[1]["parameters"]) == set(rep["parameters"])
    for p in blocks[1]["parameters"].values():
        assert {"value", "sigma", "unit", "identifiable"} <= set(p)
    # the further IMU goes through the same efficient-estimate step: its bound beside sigma
    for name, p in blocks[1]["parameters"].items():
        assert ("crlb" in p) == ("crlb" in rep["parameters"][name])
    assert any("crlb" in p for p in blocks[1]["parameters"].values())


def test_differences_match_the_hidden_errors_within_their_sigma():
    _, truth = _flight()
    block = _run().report["imus"][1]
    t0, t1 = truth["parameters"], truth["imu2"]["parameters"]
    diffs = block["differences"]
    assert diffs, "no parameter identifiable on both IMUs"
    z = [(d["value"] - (t1[n]["value"] - t0[n]["value"])) / d["sigma"] for n, d in diffs.items()]
    assert np.max(np.abs(z)) < 4.0, dict(zip(diffs, np.round(z, 2)))
    for d in diffs.values():
        assert d["correlated"] and d["sigma"] <= d["sigma_independent"]


def test_identical_imus_raise_no_warning_and_a_shifted_gyro_is_flagged():
    same = _run(0.0).report
    assert not [w for w in same["warnings"] if w.startswith("IMU 1")]
    d0 = same["imus"][1]["differences"]["gyro_bias_z"]
    # the same samples: the same estimate to the optimizer's tolerance (with the GPS lever arm
    # free, whose forward axis trades with the time offset, the two fits stop 3e-6 rad/s apart)
    assert abs(d0["value"]) < 0.05 * d0["sigma"]
    shifted = _run(0.01).report
    d = shifted["imus"][1]["differences"]["gyro_bias_z"]
    assert d["value"] == pytest.approx(0.01, abs=3 * d["sigma"])
    warn = [w for w in shifted["warnings"] if w.startswith("IMU 1 gyro_bias_z differs from IMU 0")]
    assert warn and "sigma): a failing IMU" in warn[0]


def test_terminal_table_shows_the_imus_side_by_side():
    from fprlog.report.text import render_report

    text = render_report(_run().report)
    assert "IMU 0 (RAW_IMU)" in text and "IMU 1 (SCALED_IMU2)" in text
    assert "IMU 1 - IMU 0" in text


def test_params_file_has_each_instance_under_its_own_names():
    from fprlog.cli.report_cmd import params_text
    from fprlog.report.params_export import read_params

    run = _run()
    text = params_text(run.report, run.log, "ardupilot")
    values = read_params(text)
    assert any(n.startswith("INS_ACCOFFS_") for n in values)
    assert any(n.startswith("INS_ACC2OFFS_") for n in values)
    assert "# INS_GYR2OFFS_" in text          # re-measured at boot: comments, as INS_GYROFFS_*
    px4 = read_params(params_text(run.report, run.log, "px4"))
    assert any(n.startswith("CAL_ACC1_") for n in px4)
    one = params_text(run.report, run.log, "ardupilot", 1)
    assert "INS_ACC2OFFS_" in one and "INS_ACCOFFS_" not in one.replace("INS_ACC2", "")


def test_markdown_and_html_reports_have_the_imu_table():
    from fprlog.report.markdown import render_markdown

    md = render_markdown(_run().report)
    assert "| IMU 0 (RAW_IMU) | IMU 1 (SCALED_IMU2) | IMU 1 − primary | z |" in md


def test_lever_arm_acceleration_of_an_offset_imu():
    """An IMU 0.1 m ahead of the other on a vehicle turning at 0.5 rad/s about z senses the
    centripetal -w^2 r = -0.025 m/s^2 along x more."""
    import dataclasses

    from fprlog.calibrate.imus import _lever_accel, imu_positions

    prep = _run().prepared
    t = prep.t_imu[:500]
    spun = dataclasses.replace(prep, t_imu=t, gyro=np.tile([0.0, 0.0, 0.5], (t.size, 1)))
    got = _lever_accel(spun, [(t[0], t[-1])], np.array([0.1, 0.0, 0.0]))
    np.testing.assert_allclose(got, [-0.025, 0.0, 0.0], atol=1e-12)
    pos = imu_positions({"INS_POS1_X": 0.0, "INS_POS1_Y": 0.0, "INS_POS1_Z": 0.0,
                         "INS_POS2_X": 0.1, "INS_POS2_Y": 0.0, "INS_POS2_Z": 0.0}, 3)
    assert set(pos) == {0, 1} and pos[1][0] == 0.1
