"""Further simulated IMU instances (fprlog.sim.flight.add_imus) through the tlog and
DataFlash writers and back through the readers."""

from __future__ import annotations

import numpy as np
import pytest

from fprlog.io import read_log
from fprlog.sim import simulate_flight
from fprlog.sim.writers import write_log

KW = dict(seed=11, noise="mems", duration_s=30.0, imu_rate=50.0, gps_rate=5.0, att_rate=5.0,
          airspeed_rate=5.0)


def test_one_imu_is_unchanged_and_further_ones_have_their_own_errors():
    one = simulate_flight("plane", **KW)
    three = simulate_flight("plane", imus=3, **KW)
    assert len(one.log.imu) == 1 and "imu2" not in one.truth
    np.testing.assert_array_equal(one.log.imu[0]["gyro_x"], three.log.imu[0]["gyro_x"])
    assert one.truth["parameters"] == three.truth["parameters"]
    b = [three.truth[k]["parameters"]["gyro_bias_x"]["value"] for k in ("imu2", "imu3")]
    assert len({three.truth["parameters"]["gyro_bias_x"]["value"], *b}) == 3
    # own noise: the further IMU minus its own errors is not IMU 0 minus its own
    d = three.log.imu[1]["gyro_x"] - three.log.imu[0]["gyro_x"]
    assert np.std(np.diff(d)) > 0


@pytest.mark.parametrize("fmt, sources", [
    ("tlog", ["RAW_IMU", "SCALED_IMU2", "SCALED_IMU3"]),
    ("bin", ["IMU[0]", "IMU[1]", "IMU[2]"]),
    ("ulg", ["sensor_combined[0]", "sensor_gyro[1]+sensor_accel", "sensor_gyro[2]+sensor_accel"])])
def test_every_instance_is_written_and_read_back(tmp_path, fmt, sources):
    f = simulate_flight("plane", imus=3, **KW)
    path, _ = write_log(f, tmp_path / f"three.{fmt}")
    log = read_log(str(path))
    assert [s.source for s in log.imu] == sources
    for k, s in enumerate(log.imu):
        assert s.instance == k and "temperature" in s
        tol = 2e-3 if fmt == "tlog" else 1e-6     # tlog: 1 mrad/s steps; ulg: float32
        np.testing.assert_allclose(s["gyro_z"], f.log.imu[k]["gyro_z"], atol=tol)


def test_csv_refuses_further_imus(tmp_path):
    f = simulate_flight("plane", imus=2, **KW)
    with pytest.raises(ValueError, match="not csv"):
        write_log(f, tmp_path / "two.csv")


def test_one_imu_ulog_is_unchanged(tmp_path):
    """--imus 1 writes no sensor_gyro / sensor_accel (today's files)."""
    from fprlog.sim.writers.ulog import ulog_bytes

    data, details = ulog_bytes(simulate_flight("plane", **KW))
    assert b"sensor_gyro" not in data and "sensor_gyro#0" not in details["messages"]
