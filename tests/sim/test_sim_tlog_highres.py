"""The tlog writer's HIGHRES_IMU option (``fprlog simulate --imu-message highres``)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pymavlink import mavutil

from fprlog.cli import main
from fprlog.io import read_log
from fprlog.sim.flight import simulate_flight
from fprlog.sim.writers import write_log


@pytest.fixture(scope="module")
def plane():
    return simulate_flight("plane", seed=21, duration_s=20.0, imu_rate=200.0)


def test_highres_tlog_reads_back_with_pymavlink_and_fprlog(plane, tmp_path):
    path, tpath = write_log(plane, tmp_path / "h.tlog", imu_message="highres")
    conn = mavutil.mavlink_connection(str(path))
    types = {}
    while (m := conn.recv_match()) is not None:
        types.setdefault(m.get_type(), []).append(m)
    mem = plane.log.imu[0]
    assert "RAW_IMU" not in types and len(types["HIGHRES_IMU"]) == len(mem) == 4001
    xacc = np.array([m.xacc for m in types["HIGHRES_IMU"]])
    assert np.allclose(xacc, mem["accel_x"], rtol=1e-6, atol=1e-6)     # float32, not milli-g
    assert json.loads(tpath.read_text())["log"]["messages"]["HIGHRES_IMU"] == 4001

    log = read_log(path)
    imu = log.imu[0]
    assert imu.source == "HIGHRES_IMU" and imu.median_rate_hz == pytest.approx(200.0)
    assert np.allclose(imu.time, mem.time, atol=1e-6)
    for c in ("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"):
        assert np.abs(imu[c] - mem[c]).max() < 1e-5 * max(1.0, np.abs(mem[c]).max())
    steps = imu["gyro_y"] / 1e-3
    assert not np.allclose(steps, np.rint(steps), atol=1e-3)            # not quantised to mrad/s


def test_raw_stays_the_default_and_highres_is_tlog_only(plane, tmp_path):
    path, _ = write_log(plane, tmp_path / "r.tlog")
    assert read_log(path).imu[0].source == "RAW_IMU"
    with pytest.raises(ValueError, match="tlog only"):
        write_log(plane, tmp_path / "r.bin", imu_message="highres")
    out = tmp_path / "c.tlog"
    assert main(["simulate", str(out), "--profile", "plane", "--seed", "3", "--duration", "10",
                 "--imu-message", "highres"]) == 0
    assert read_log(out).imu[0].source == "HIGHRES_IMU"
    assert main(["simulate", str(tmp_path / "c.bin"), "--profile", "plane", "--seed", "3",
                 "--duration", "10", "--imu-message", "highres"]) == 2
    assert not (tmp_path / "c.bin").exists()
