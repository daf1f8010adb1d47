"""Written logs read back through pymavlink / DFReader and fprlog's readers (fprlog/sim/writers)."""

from __future__ import annotations

import json
import os
import struct

import numpy as np
import pytest
from pymavlink import DFReader, mavutil

from fprlog.errors import FprlogError
from fprlog.sim.flight import WALL_EPOCH, simulate_flight
from fprlog.sim.sensors import SensorErrors
from fprlog.sim.writers import format_from_path, truth_path, write_log

G0 = 9.80665


@pytest.fixture(scope="module")
def plane():
    return simulate_flight("plane", seed=11, duration_s=40.0, att_rate=5.0)


@pytest.fixture(scope="module")
def copter():
    return simulate_flight("copter", seed=12, duration_s=40.0, imu_rate=25.0)


@pytest.fixture(scope="module")
def study():
    return simulate_flight("m2", seed=13, gps_rate=1.0, att_rate=20.0, airspeed_rate=20.0)


def _tlog_messages(path):
    conn = mavutil.mavlink_connection(str(path))
    out = []
    while (m := conn.recv_match()) is not None:
        out.append(m)
    return out


def test_tlog_reads_back_with_pymavlink(plane, tmp_path):
    path, tpath = write_log(plane, tmp_path / "p.tlog")
    raw = path.read_bytes()
    (first_us,) = struct.unpack(">Q", raw[:8])
    assert first_us == int((WALL_EPOCH + 10.0) * 1e6) and raw[8] == 0xFD   # MAVLink 2
    msgs = _tlog_messages(path)
    by = {}
    for m in msgs:
        by.setdefault(m.get_type(), []).append(m)
    imu = plane.log.imu[0]
    assert len(by["RAW_IMU"]) == len(imu) == 2001
    assert len(by["GPS_RAW_INT"]) == 201 and len(by["ATTITUDE"]) == 201
    assert len(by["HEARTBEAT"]) == 41 and by["HEARTBEAT"][0].type == 1       # fixed wing
    assert by["STATUSTEXT"][0].text.startswith("ArduPlane V4.5.7")
    params = {m.param_id: m.param_value for m in by["PARAM_VALUE"]}
    assert params["INS_GYROFFS_X"] == 0.0 and params["INS_ACCSCAL_Z"] == 1.0
    # receive stamps never go back
    stamps = [m._timestamp for m in msgs]
    assert all(b >= a for a, b in zip(stamps, stamps[1:]))
    # RAW_IMU: milli-g and mrad/s integers, i.e. rounded measured values
    xacc = np.array([m.xacc for m in by["RAW_IMU"]])
    zgyro = np.array([m.zgyro for m in by["RAW_IMU"]])
    assert np.array_equal(xacc, np.rint(imu["accel_x"] / G0 * 1000).astype(int))
    assert np.array_equal(zgyro, np.rint(imu["gyro_z"] * 1000).astype(int))
    t_us = np.array([m.time_usec for m in by["RAW_IMU"]])
    assert np.array_equal(t_us, np.rint(imu.time * 1e6).astype(int))
    lat = np.array([m.lat for m in by["GPS_RAW_INT"]]) * 1e-7
    assert np.abs(lat - plane.log.gps[0]["lat"]).max() <= 0.5e-7 + 1e-12
    truth = json.loads(tpath.read_text())
    assert truth["log"]["format"] == "tlog" and truth["log"]["messages"]["RAW_IMU"] == 2001


def test_tlog_reads_back_with_fprlog_reader(plane, tmp_path):
    read_log = pytest.importorskip("fprlog.io").read_log
    path, _ = write_log(plane, tmp_path / "p.tlog")
    log = read_log(path)
    assert log.format == "tlog" and log.meta["vehicle_type"] == "fixed_wing"
    imu, mem = log.imu[0], plane.log.imu[0]
    assert np.allclose(imu.time, mem.time, atol=1e-6) and imu.median_rate_hz == pytest.approx(50.0)
    lsb_acc, lsb_gyro = G0 / 1000.0, 1e-3
    acc_err = imu.stack(("accel_x", "accel_y", "accel_z")) - mem.stack(("accel_x", "accel_y", "accel_z"))
    gyr_err = imu.stack(("gyro_x", "gyro_y", "gyro_z")) - mem.stack(("gyro_x", "gyro_y", "gyro_z"))
    assert np.abs(acc_err).max() <= 0.5 * lsb_acc + 1e-9
    assert np.abs(gyr_err).max() <= 0.5 * lsb_gyro + 1e-9
    assert np.abs(acc_err).max() > 0.3 * lsb_acc        # quantised, not passed through
    steps = imu["gyro_y"] / lsb_gyro
    assert np.allclose(steps, np.rint(steps), atol=1e-6)
    gps = log.gps[0]
    assert gps.median_rate_hz == pytest.approx(5.0)
    assert np.abs(gps["height"] - plane.log.gps[0]["height"]).max() <= 0.0005 + 1e-9
    att = log.attitude.stack(("roll", "pitch", "yaw"))
    assert np.abs(att - plane.log.attitude.stack(("roll", "pitch", "yaw"))).max() < 1e-6
    assert log.airspeed is not None and log.airspeed.median_rate_hz == pytest.approx(5.0)
    assert log.corrupt_packets == 0


def test_bin_reads_back_with_dfreader(copter, tmp_path):
    path, tpath = write_log(copter, tmp_path / "c.bin")
    assert path.read_bytes()[:3] == b"\xa3\x95\x80"
    df = DFReader.DFReader_binary(str(path))
    rows: dict[str, list] = {}
    while (m := df.recv_msg()) is not None:
        rows.setdefault(m.get_type(), []).append(m)
    assert df.mav_type == mavutil.mavlink.MAV_TYPE_QUADROTOR
    imu, mem = rows["IMU"], copter.log.imu[0]
    assert len(imu) == len(mem) == 1001 and "ARSP" not in rows
    gx = np.array([m.GyrX for m in imu])
    assert np.array_equal(gx, mem["gyro_x"].astype(np.float32).astype(np.float64))
    assert np.array_equal(np.array([m.TimeUS for m in imu]), np.rint(mem.time * 1e6).astype(int))
    roll = np.radians([m.Roll for m in rows["ATT"]])
    assert np.abs(roll - copter.log.attitude["roll"]).max() <= np.radians(0.005) + 1e-12
    gps = rows["GPS"]
    assert len(gps) == 201 and all(m.Status == 3 for m in gps)
    assert np.abs(np.array([m.Alt for m in gps]) - copter.log.gps[0]["height"]).max() <= 0.005 + 1e-9
    vz = np.array([m.VZ for m in gps])
    assert np.allclose(vz, copter.log.gps[0]["vel_d"], atol=1e-5)
    assert rows["MSG"][0].Message.startswith("ArduCopter V4.5.7")
    assert {m.Name for m in rows["PARM"]} >= {"INS_GYROFFS_X", "INS_ACCOFFS_Z", "INS_ACCSCAL_Y"}
    assert len(rows["GPA"]) == 201
    assert json.loads(tpath.read_text())["log"]["messages"]["IMU"] == 1001


def test_bin_reads_back_with_fprlog_reader(copter, tmp_path):
    read_log = pytest.importorskip("fprlog.io").read_log
    path, _ = write_log(copter, tmp_path / "c.bin")
    log = read_log(path)
    assert log.format == "dataflash" and log.meta["vehicle_type"] == "quadrotor"
    imu, mem = log.imu[0], copter.log.imu[0]
    assert imu.median_rate_hz == pytest.approx(25.0)
    assert np.abs(imu["accel_z"] - mem["accel_z"]).max() < 1e-5        # float32
    gps = log.gps[0]
    assert np.abs(gps["lat"] - copter.log.gps[0]["lat"]).max() <= 0.5e-7 + 1e-12
    assert np.abs(gps["vel_d"] - copter.log.gps[0]["vel_d"]).max() < 1e-5
    assert np.abs(gps["h_acc"] - copter.log.gps[0]["h_acc"]).max() <= 0.005 + 1e-9
    yaw_err = np.angle(np.exp(1j * (log.attitude["yaw"] - copter.log.attitude["yaw"])))
    assert np.abs(yaw_err).max() <= np.radians(0.005) + 1e-12
    assert log.airspeed is None and log.params["INS_ACCSCAL_X"] == 1.0


def test_csv_reads_back_with_fprlog_reader(study, tmp_path):
    read_log = pytest.importorskip("fprlog.io").read_log
    path, _ = write_log(study, tmp_path / "m2.csv")
    text = path.read_text().splitlines()
    assert text[0].startswith("# fprlog-csv: layout=fpr2007") and len(text[2].split(",")) == 26
    log = read_log(path)
    assert log.format == "csv"
    imu, mem = log.imu[0], study.log.imu[0]
    assert len(imu) == 1101 and imu.median_rate_hz == pytest.approx(20.0)
    assert np.allclose(imu.stack(("gyro_x", "accel_z")), mem.stack(("gyro_x", "accel_z")),
                       rtol=1e-9, atol=1e-12)
    gps = log.gps[0]
    assert len(gps) == 56 and gps.median_rate_hz == pytest.approx(1.0)   # the study's 1 s GPS
    assert np.abs(gps["lat"] - study.log.gps[0]["lat"]).max() <= 0.5e-9 + 1e-13
    assert np.allclose(log.attitude["yaw"], study.log.attitude["yaw"], rtol=1e-9)
    assert np.allclose(log.airspeed["airspeed"], study.log.airspeed["airspeed"], rtol=1e-9)
    assert np.allclose(log.extra["flow_angles"]["alpha"], study.log.extra["flow_angles"]["alpha"],
                       rtol=1e-9)


@pytest.mark.parametrize("ext", ["tlog", "bin", "csv"])
def test_same_seed_writes_byte_identical_files(ext, tmp_path):
    kw = dict(duration_s=20.0)
    a, ta = write_log(simulate_flight("plane", seed=21, **kw), tmp_path / f"a.{ext}")
    b, tb = write_log(simulate_flight("plane", seed=21, **kw), tmp_path / f"b.{ext}")
    c, _ = write_log(simulate_flight("plane", seed=22, **kw), tmp_path / f"c.{ext}")
    assert a.read_bytes() == b.read_bytes() and a.read_bytes() != c.read_bytes()
    ja, jb = json.loads(ta.read_text()), json.loads(tb.read_text())
    ja["log"].pop("file"), jb["log"].pop("file")
    assert ja == jb


def test_truth_file_holds_the_errors_and_writes_are_atomic(plane, tmp_path, monkeypatch):
    path, tpath = write_log(plane, tmp_path / "x.tlog")
    assert tpath == truth_path(path) == tmp_path / "x.truth.json"
    truth = json.loads(tpath.read_text())
    assert SensorErrors.from_params(truth["parameters"]).as_params() == plane.errors.as_params()
    assert truth["parameters"]["gyro_bias_x"]["unit"] == "rad/s"
    assert truth["rates_hz"]["imu"] == 50.0 and truth["seed"] == 11
    assert oct(path.stat().st_mode & 0o777) != "0o600"
    before = path.read_bytes()

    import fprlog.sim.writers.tlog as tlog_mod

    def broken(flight, **kwargs):
        raise RuntimeError("encoder failed")

    monkeypatch.setattr(tlog_mod, "tlog_bytes", broken)
    with pytest.raises(RuntimeError):
        write_log(plane, path)
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["x.tlog", "x.truth.json"]    # no temp files left
    with pytest.raises(FprlogError, match="does not exist"):
        write_log(plane, tmp_path / "nope" / "y.tlog")
    assert format_from_path("A.BIN") == "bin"
    with pytest.raises(ValueError):
        format_from_path("a.ulog")
