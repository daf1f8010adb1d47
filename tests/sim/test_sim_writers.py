"""Written logs read back through pymavlink / DFReader and fprlog's readers (fprlog/sim/writers)."""

from __future__ import annotations

import json
import os
import struct

import numpy as np
import pytest
from pymavlink import DFReader, mavutil

from fprlog.atmosphere import density_from_pressure_temperature, eas2tas
from fprlog.errors import FprlogError, UnsupportedOutputError
from fprlog.sim.flight import WALL_EPOCH, simulate_flight
from fprlog.sim.sensors import SensorErrors
from fprlog.sim.writers import check_format_holds, format_from_path, truth_path, write_log

G0 = 9.80665


@pytest.fixture(scope="module")
def plane():
    return simulate_flight("plane", seed=11, duration_s=40.0, att_rate=5.0)


@pytest.fixture(scope="module")
def copter():
    return simulate_flight("copter", seed=12, duration_s=40.0, imu_rate=25.0)


@pytest.fixture(scope="module")
def study():
    return simulate_flight("m2", seed=13, gps_rate=1.0, att_rate=20.0, airspeed_rate=20.0,
                           pitot="none", vanes="none")


def _sensor_tas(flight):
    """The pitot's indicated airspeed as a true airspeed (m/s): x EAS2TAS of the in-memory
    barometer's density at the airspeed times."""
    s, baro = flight.log.airspeed, flight.log.extra["barometer"]
    p = np.interp(s.time, baro.time, baro["pressure"])
    t_k = np.interp(s.time, baro.time, baro["temperature"]) + 273.15
    return s["airspeed"] * eas2tas(density_from_pressure_temperature(p, t_k))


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
    # the study's vt is a true airspeed: the pitot's indicated one x EAS2TAS
    assert np.allclose(log.airspeed["airspeed"], _sensor_tas(study), rtol=1e-9)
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


# ---- air data (issue 22): read back with pymavlink directly -----------------------------


def test_bin_air_data_messages_and_units(plane, tmp_path):
    """ARSP: the indicated airspeed m/s, DiffPress Pa, Temp degC (0.01); BARO: Press Pa,
    Temp degC (0.01); PARM: the configured ARSPD_RATIO, not the true one."""
    path, tpath = write_log(plane, tmp_path / "p.bin")
    df = DFReader.DFReader_binary(str(path))
    rows: dict[str, list] = {}
    while (m := df.recv_msg()) is not None:
        rows.setdefault(m.get_type(), []).append(m)
    fmt = {f.name: (f.format, ",".join(f.columns)) for f in df.formats.values()}
    assert fmt["BARO"] == ("QBffcfIffB", "TimeUS,I,Alt,Press,Temp,CRt,SMS,Offset,GndTemp,Health")
    assert fmt["ARSP"] == ("QBffcffBBffB",
                           "TimeUS,I,Airspeed,DiffPress,Temp,RawPress,Offset,U,H,Hp,TR,Pri")
    s, baro = plane.log.airspeed, plane.log.extra["barometer"]
    arsp = rows["ARSP"]
    assert len(arsp) == len(s) == 401                                     # 40 s at 10 Hz
    f32 = lambda x: np.asarray(x).astype(np.float32).astype(np.float64)  # noqa: E731
    np.testing.assert_array_equal([m.Airspeed for m in arsp], f32(s["airspeed"]))
    np.testing.assert_array_equal([m.DiffPress for m in arsp], f32(s["diff_pressure"]))
    assert np.abs(np.array([m.Temp for m in arsp]) - s["temperature"]).max() <= 0.005 + 1e-9
    assert all(m.RawPress == m.DiffPress and m.Offset == 0.0 for m in arsp)
    ratio = plane.air_data.pitot.ratio_logged
    ias = np.array([m.Airspeed for m in arsp])
    dp = np.array([m.DiffPress for m in arsp])
    np.testing.assert_allclose(ias, np.sqrt(ratio * np.maximum(dp, 0)), rtol=1e-6)
    bar = rows["BARO"]
    assert len(bar) == len(baro) == 401
    np.testing.assert_array_equal([m.Press for m in bar], f32(baro["pressure"]))
    assert np.abs(np.array([m.Temp for m in bar]) - baro["temperature"]).max() <= 0.005 + 1e-9
    assert 90000.0 < bar[0].Press < 95000.0 and all(m.Health == 1 for m in bar)       # Pa, 700 m
    alt = np.array([m.Alt for m in bar])
    gp = plane.extras["global_position"]
    np.testing.assert_allclose(alt, np.interp(baro.time, gp.time, gp["height"])
                               - plane.truth["home_height_m"], atol=1e-4)
    params = {m.Name: m.Value for m in rows["PARM"]}
    assert params["ARSPD_RATIO"] == pytest.approx(1.9936, rel=1e-7)
    assert params["ARSPD_RATIO"] != pytest.approx(plane.air_data.pitot.ratio_true, rel=1e-3)
    assert params["ARSPD_OFFSET"] == 0.0 and params["ARSPD_AUTOCAL"] == 0.0
    assert params["ARSPD_TYPE"] == 2.0
    messages = json.loads(tpath.read_text())["log"]["messages"]
    assert messages["BARO"] == 401 and messages["ARSP"] == 401


def test_copter_bin_has_a_barometer_and_no_airspeed(copter, tmp_path):
    path, _ = write_log(copter, tmp_path / "c.bin")
    df = DFReader.DFReader_binary(str(path))
    rows: dict[str, list] = {}
    while (m := df.recv_msg()) is not None:
        rows.setdefault(m.get_type(), []).append(m)
    assert "ARSP" not in rows and len(rows["BARO"]) == len(copter.log.extra["barometer"])
    assert not any(m.Name.startswith("ARSPD_R") for m in rows["PARM"])


def test_tlog_air_data_messages_and_units(plane, tmp_path):
    """SCALED_PRESSURE press_abs / press_diff hPa, temperatures cdegC; VFR_HUD.airspeed the
    indicated airspeed; PARAM_VALUE ARSPD_RATIO, ARSPD_OFFSET, ARSPD_AUTOCAL."""
    path, tpath = write_log(plane, tmp_path / "p.tlog")
    by: dict[str, list] = {}
    for m in _tlog_messages(path):
        by.setdefault(m.get_type(), []).append(m)
    baro, s = plane.log.extra["barometer"], plane.log.airspeed
    sp = by["SCALED_PRESSURE"]
    assert len(sp) == len(baro) == 401
    np.testing.assert_allclose([m.press_abs for m in sp], baro["pressure"] / 100.0, rtol=1e-7)
    np.testing.assert_allclose([m.press_diff for m in sp], s["diff_pressure"] / 100.0,
                               rtol=1e-6, atol=1e-7)
    np.testing.assert_array_equal([m.temperature for m in sp],
                                  np.rint(baro["temperature"] * 100.0))
    np.testing.assert_array_equal([m.temperature_press_diff for m in sp],
                                  np.rint(s["temperature"] * 100.0))
    hud = by["VFR_HUD"]
    t_att = plane.log.attitude.time
    np.testing.assert_allclose([m.airspeed for m in hud], np.interp(t_att, s.time, s["airspeed"]),
                               rtol=1e-6)
    params = {m.param_id: m.param_value for m in by["PARAM_VALUE"]}
    assert params["ARSPD_RATIO"] == pytest.approx(1.9936, rel=1e-7)
    assert params["ARSPD_OFFSET"] == 0.0 and params["ARSPD_AUTOCAL"] == 0.0
    assert json.loads(tpath.read_text())["log"]["messages"]["SCALED_PRESSURE"] == 401


def test_csv_vt_is_the_sensors_true_airspeed_and_vanes_only_when_fitted(tmp_path):
    plain = simulate_flight("m2", seed=13, duration_s=10.0, att_rate=20.0, airspeed_rate=20.0)
    path, tpath = write_log(plain, tmp_path / "m2.csv")
    rows = [r.split(",") for r in path.read_text().splitlines()[3:]]
    head = path.read_text().splitlines()[2].split(",")
    i_vt, i_a, i_b = head.index("vt"), head.index("alpha"), head.index("beta")
    vt = np.array([float(r[i_vt]) for r in rows if r[i_vt]])
    np.testing.assert_allclose(vt, _sensor_tas(plain), rtol=1e-9)
    assert all(r[i_a] == "" and r[i_b] == "" for r in rows)              # no vanes
    assert json.loads(tpath.read_text())["log"]["vanes"] is False
    vaned = simulate_flight("m2", seed=13, duration_s=10.0, att_rate=20.0, airspeed_rate=20.0,
                            vanes=True)
    path, _ = write_log(vaned, tmp_path / "v.csv")
    rows = [r.split(",") for r in path.read_text().splitlines()[3:]]
    alpha = np.array([float(r[i_a]) for r in rows if r[i_a]])
    np.testing.assert_allclose(alpha, vaned.log.extra["flow_angles"]["alpha"], rtol=1e-9)


@pytest.mark.parametrize("ext", ["tlog", "bin"])
def test_vanes_in_an_ardupilot_log_are_a_clean_error(ext, tmp_path):
    vaned = simulate_flight("m1", seed=2, duration_s=5.0, vanes=True)
    with pytest.raises(UnsupportedOutputError, match="vanes") as err:
        write_log(vaned, tmp_path / f"v.{ext}")
    assert err.value.exit_code == 2 and (".bin" in str(err.value) or ".tlog" in str(err.value))
    assert os.listdir(tmp_path) == []                                     # nothing written
    check_format_holds(ext, vanes=False)
    for ok in ("ulg", "csv"):
        check_format_holds(ok, vanes=True)
