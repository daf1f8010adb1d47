"""The PX4 ULog writer (fprlog/sim/writers/ulog.py): read back by pyulog and fprlog's reader."""

from __future__ import annotations

import contextlib
import io
import json
import os
import struct

import numpy as np
import pytest
import pyulog

from fprlog.atmosphere import RHO0_KGPM3, density_from_pressure_temperature, eas2tas
from fprlog.cli import main
from fprlog.io import read_log
from fprlog.io.ulog import ULOG_MAGIC, scan_records
from fprlog.sim.flight import WALL_EPOCH, simulate_flight
from fprlog.sim.writers import FORMATS, format_from_path, write_log
from fprlog.sim.writers.ulog import TOPICS, VER_SW_RELEASE

IMU = ("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z")
F32 = 2.0 ** -24          # float32 relative rounding (half an ulp)


@pytest.fixture(scope="module")
def plane():
    return simulate_flight("plane", seed=3, duration_s=40.0, imu_rate=200.0)


@pytest.fixture(scope="module")
def copter():
    return simulate_flight("copter", seed=12, duration_s=20.0, imu_rate=100.0)


@pytest.fixture(scope="module")
def plane_ulg(plane, tmp_path_factory):
    return write_log(plane, tmp_path_factory.mktemp("ulg") / "p.ulg")


def _pyulog(path):
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
        ulog = pyulog.ULog(str(path))
    return ulog, out.getvalue()


def _f32_close(a, b, what):
    """|a - b| within float32 rounding of b (half an ulp, relative 2^-24)."""
    tol = np.abs(b) * F32 * 1.0001 + 1e-45
    assert np.all(np.abs(a - b) <= tol), what


def test_format_is_registered():
    assert FORMATS["ulg"] == ".ulg" and format_from_path("X.ULG") == "ulg"


def test_fprlog_reader_round_trip_plane(plane, plane_ulg):
    path, _ = plane_ulg
    log = read_log(path)
    assert log.format == "ulog" and log.corrupt_packets == 0 and log.notes == []
    assert log.meta["autopilot"] == "px4" and log.meta["vehicle_type"] == "fixed_wing"
    assert log.meta["firmware"] == "PX4 v1.11.3 (00000000)" and log.meta["system_id"] == 1
    assert log.meta["start_wall_time"] == pytest.approx(WALL_EPOCH, abs=1e-6)   # s
    # IMU: float32 values, time stamps to 1 us (exact here: the rate divides 1 s)
    imu, mem = log.imu[0], plane.log.imu[0]
    assert len(imu) == len(mem) == 8001 and imu.source == "sensor_combined[0]"
    assert np.abs(imu.time - mem.time).max() <= 0.5e-6
    for c in IMU:
        np.testing.assert_array_equal(imu[c], mem[c].astype(np.float32).astype(np.float64))
        _f32_close(imu[c], mem[c], c)
    # GPS: lat/lon to 1e-7 deg, height to 1 mm, velocities and accuracies float32
    gps, mg = log.gps[0], plane.log.gps[0]
    assert gps.source == "vehicle_gps_position[0]" and len(gps) == len(mg) == 201
    assert np.abs(gps.time - mg.time).max() <= 0.5e-6                      # s
    assert np.abs(gps["lat"] - mg["lat"]).max() <= 0.5e-7 + 1e-12           # deg
    assert np.abs(gps["lon"] - mg["lon"]).max() <= 0.5e-7 + 1e-12           # deg
    assert np.abs(gps["height"] - mg["height"]).max() <= 0.5e-3 + 1e-9      # m
    assert gps.notes["height_datum"] == "ellipsoid"
    for c in ("vel_n", "vel_e", "vel_d", "h_acc", "v_acc", "s_acc"):
        _f32_close(gps[c], mg[c], c)                                         # m/s, m
    np.testing.assert_array_equal(gps["fix_type"], mg["fix_type"])
    np.testing.assert_array_equal(gps["satellites"], mg["satellites"])
    # attitude through a float32 quaternion: < 1e-6 rad
    att, ma = log.attitude, plane.log.attitude
    assert np.abs(att.time - ma.time).max() <= 0.5e-6
    for c in ("roll", "pitch", "yaw"):
        d = np.angle(np.exp(1j * (att[c] - ma[c])))
        assert np.abs(d).max() < 1e-6, c                                    # rad
    # true airspeed float32; the validated topic kept in extra
    assert log.airspeed.source == "airspeed[0]"
    _f32_close(log.airspeed["airspeed"], plane.log.airspeed["airspeed"], "airspeed")
    _f32_close(log.extra["airspeed_validated[0]"]["airspeed"], plane.log.airspeed["airspeed"],
               "validated")
    # PX4 parameters: calibration in effect zero / one, airframe
    p = log.params
    assert all(p[f"CAL_GYRO0_{a}OFF"] == 0.0 and p[f"CAL_ACC0_{a}OFF"] == 0.0
               and p[f"CAL_ACC0_{a}SCALE"] == 1.0 for a in "XYZ")
    assert p["SYS_AUTOSTART"] == 2100 and p["MAV_TYPE"] == 1


def test_fprlog_reader_round_trip_copter(copter, tmp_path):
    path, tpath = write_log(copter, tmp_path / "c.ulg")
    log = read_log(path)
    assert log.meta["vehicle_type"] == "quadrotor" and log.meta["vehicle_class"] == "multirotor"
    assert log.airspeed is None and set(log.extra) <= {"vehicle_state", "barometer"}
    assert len(log.imu[0]) == 2001 and log.imu[0].median_rate_hz == pytest.approx(100.0)
    assert log.params["SYS_AUTOSTART"] == 4001 and log.params["MAV_TYPE"] == 2
    yaw = np.angle(np.exp(1j * (log.attitude["yaw"] - copter.log.attitude["yaw"])))
    assert np.abs(yaw).max() < 1e-6                                          # rad
    truth = json.loads(tpath.read_text())
    assert truth["log"]["format"] == "ulg" and "airspeed" not in truth["log"]["messages"]
    assert truth["log"]["messages"]["sensor_combined"] == 2001


def test_same_flight_as_bin_reads_the_same(plane, plane_ulg, tmp_path):
    """IMU float32 in both formats: identical input to calibrate; GPS to 1 cm (the .bin's)."""
    ulg, bn = read_log(plane_ulg[0]), read_log(write_log(plane, tmp_path / "p.bin")[0])
    for c in IMU:
        np.testing.assert_array_equal(ulg.imu[0][c], bn.imu[0][c])
    np.testing.assert_array_equal(ulg.imu[0].time, bn.imu[0].time)
    assert np.abs(ulg.gps[0]["height"] - bn.gps[0]["height"]).max() <= 0.0055   # m
    assert np.abs(ulg.gps[0]["lat"] - bn.gps[0]["lat"]).max() <= 1e-7 + 1e-12    # deg


def test_pyulog_parses_without_corruption(plane, plane_ulg):
    path, _ = plane_ulg
    ulog, printed = _pyulog(path)
    assert printed == "" and not ulog.file_corruption and not ulog.dropouts
    names = sorted(d.name for d in ulog.data_list)
    # no vanes, no compass fitted, one IMU (no per-instance sensor_gyro / sensor_accel)
    assert names == sorted(set(TOPICS) - {"airflow_aoa", "airflow_slip", "sensor_mag",
                                          "actuator_controls_0", "sensor_gyro",
                                          "sensor_accel"})
    assert ulog.msg_info_dict["sys_name"] == "PX4" and len(ulog.msg_info_dict["ver_sw"]) == 40
    assert ulog.msg_info_dict["ver_sw_release"] == VER_SW_RELEASE
    assert ulog.get_version_info_str() == "v1.11.3"
    assert [m.log_level_str() for m in ulog.logged_messages] == ["INFO", "INFO"]
    assert ulog.start_timestamp == 10_000_000                               # us since boot
    sc = ulog.get_dataset("sensor_combined").data
    assert np.all(sc["gyro_integral_dt"] == 5000) and np.all(sc["accelerometer_integral_dt"] == 5000)
    assert np.all(sc["accelerometer_timestamp_relative"] == 0)
    assert np.all(np.diff(sc["timestamp"].astype(np.int64)) == 5000)
    gps = ulog.get_dataset("vehicle_gps_position").data
    assert gps["lat"].dtype == np.int32 and gps["alt"].dtype == np.int32
    np.testing.assert_array_equal(gps["alt"], gps["alt_ellipsoid"])          # MSL = ellipsoid
    assert np.all(gps["fix_type"] == 3) and np.all(gps["vel_ned_valid"] == 1)
    np.testing.assert_array_equal(gps["time_utc_usec"],
                                  gps["timestamp"] + np.uint64(int(WALL_EPOCH * 1e6)))
    q = np.column_stack([ulog.get_dataset("vehicle_attitude").data[f"q[{i}]"] for i in range(4)])
    assert np.allclose(np.linalg.norm(q.astype(float), axis=1), 1.0, atol=1e-6)
    status = ulog.get_dataset("vehicle_status").data
    assert np.all(status["vehicle_type"] == 2) and np.all(status["is_vtol"] == 0)  # fixed wing
    assert len(status["timestamp"]) == 41                                   # 1 Hz
    assert ulog.initial_parameters["CAL_GYRO0_XOFF"] == 0.0
    assert ulog.initial_parameters["SYS_AUTOSTART"] == 2100


def test_file_layout_follows_the_spec(plane_ulg):
    data = plane_ulg[0].read_bytes()
    assert data[:7] == ULOG_MAGIC and data[7] == 1
    assert struct.unpack_from("<Q", data, 8)[0] == 10_000_000
    size, kind = struct.unpack_from("<HB", data, 16)
    assert (size, chr(kind)) == (40, "B") and data[19:59] == bytes(40)       # flags first, 0
    scan = scan_records(data)
    assert scan.damaged == 0 and scan.records > 8001
    # data records carry no trailing padding, as PX4 writes them
    pos, sizes, kinds = 16, {}, []
    while pos < len(data):
        size, kind = struct.unpack_from("<HB", data, pos)
        kinds.append(chr(kind))
        if kind == ord("D"):
            sizes.setdefault(struct.unpack_from("<H", data, pos + 3)[0], set()).add(size)
        pos += 3 + size
    assert pos == len(data)
    assert sizes[0] == {2 + 45}                                               # sensor_combined
    first_a = kinds.index("A")
    assert set(kinds[:first_a]) == {"B", "I", "F", "P"}
    assert kinds.count("S") == 40                                             # one a second


def test_same_seed_same_bytes(tmp_path):
    kw = dict(duration_s=15.0, imu_rate=100.0)
    a, ta = write_log(simulate_flight("plane", seed=21, **kw), tmp_path / "a.ulg")
    b, tb = write_log(simulate_flight("plane", seed=21, **kw), tmp_path / "b.ulg")
    c, _ = write_log(simulate_flight("plane", seed=22, **kw), tmp_path / "c.ulg")
    assert a.read_bytes() == b.read_bytes() and a.read_bytes() != c.read_bytes()
    ja, jb = json.loads(ta.read_text()), json.loads(tb.read_text())
    assert ja["log"].pop("file") == "a.ulg"
    jb["log"].pop("file")
    assert ja == jb


def test_write_is_atomic(copter, tmp_path, monkeypatch):
    import fprlog.sim.writers.ulog as ulog_mod

    path, _ = write_log(copter, tmp_path / "x.ulg")
    before = path.read_bytes()

    def broken(flight):
        raise RuntimeError("encoder failed")

    monkeypatch.setattr(ulog_mod, "ulog_bytes", broken)
    with pytest.raises(RuntimeError):
        write_log(copter, path)
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["x.truth.json", "x.ulg"]


def test_cli_simulate_and_inspect(tmp_path, capsys):
    out = tmp_path / "f.ulg"
    assert main(["simulate", str(out), "--profile", "plane", "--seed", "3", "--imu-rate", "100",
                 "--duration", "10"]) == 0
    assert "(ulg," in capsys.readouterr().out
    assert out.read_bytes()[:7] == ULOG_MAGIC and (tmp_path / "f.truth.json").is_file()
    other = tmp_path / "g.log"
    assert main(["simulate", str(other), "--format", "ULG", "--profile", "copter", "--seed", "1",
                 "--duration", "5"]) == 0
    assert other.read_bytes()[:7] == ULOG_MAGIC
    capsys.readouterr()
    assert main(["inspect", str(out)]) == 0
    text = capsys.readouterr().out
    assert "ulog" in text and "sensor_combined[0]" in text and "PX4 v1.11.3" in text


# ---- air data (issue 22): read back with pyulog directly --------------------------------


def test_air_data_topics_and_units(tmp_path):
    """airspeed: indicated = the pitot's, true = indicated x EAS2TAS of the barometer's
    density; differential_pressure in Pa (PX4's IAS = sqrt(2 dp / rho0)); vehicle_air_data
    Pa, degC, kg/m^3; airflow_aoa / airflow_slip the vanes (rad); ASPD_SCALE 1."""
    f = simulate_flight("plane", seed=5, duration_s=20.0, vanes=True)
    path, tpath = write_log(f, tmp_path / "v.ulg")
    ulog, printed = _pyulog(path)
    assert printed == "" and not ulog.file_corruption
    assert sorted(d.name for d in ulog.data_list) == sorted(
        set(TOPICS) - {"sensor_mag", "actuator_controls_0",          # no compass fitted
                       "sensor_gyro", "sensor_accel"})                # one IMU
    fields = {n: [(f_[0], f_[2]) for f_ in ulog.message_formats[n].fields]
              for n in ("vehicle_air_data", "differential_pressure", "airflow_aoa")}
    assert fields["vehicle_air_data"][:7] == [
        ("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"),
        ("uint32_t", "baro_device_id"), ("float", "baro_alt_meter"),
        ("float", "baro_temp_celcius"), ("float", "baro_pressure_pa"), ("float", "rho")]
    assert [n for _, n in fields["differential_pressure"]] == [
        "timestamp", "error_count", "differential_pressure_raw_pa",
        "differential_pressure_filtered_pa", "temperature", "device_id"]
    assert fields["airflow_aoa"][:3] == [("uint64_t", "timestamp"), ("float", "aoa_rad"),
                                         ("bool", "valid")]
    s, baro, fa = f.log.airspeed, f.log.extra["barometer"], f.log.extra["flow_angles"]
    asp = ulog.get_dataset("airspeed").data
    _f32_close(asp["indicated_airspeed_m_s"].astype(float), s["airspeed"], "indicated")
    rho = density_from_pressure_temperature(np.interp(s.time, baro.time, baro["pressure"]),
                                            np.interp(s.time, baro.time, baro["temperature"])
                                            + 273.15)
    np.testing.assert_allclose(asp["true_airspeed_m_s"], s["airspeed"] * eas2tas(rho), rtol=1e-6)
    assert np.all(asp["true_airspeed_m_s"] > asp["indicated_airspeed_m_s"])   # 700 m up
    dp = ulog.get_dataset("differential_pressure").data
    ratio = f.air_data.pitot.ratio_logged
    np.testing.assert_allclose(dp["differential_pressure_raw_pa"],
                               s["diff_pressure"] * ratio * RHO0_KGPM3 / 2.0, rtol=1e-6)
    np.testing.assert_allclose(np.sqrt(2.0 * dp["differential_pressure_filtered_pa"] / RHO0_KGPM3),
                               asp["indicated_airspeed_m_s"], rtol=1e-6)
    air = ulog.get_dataset("vehicle_air_data").data
    _f32_close(air["baro_pressure_pa"].astype(float), baro["pressure"], "pressure")
    _f32_close(air["baro_temp_celcius"].astype(float), baro["temperature"], "temperature")
    np.testing.assert_allclose(air["rho"], density_from_pressure_temperature(
        baro["pressure"], baro["temperature"] + 273.15), rtol=1e-6)
    assert 1.0 < air["rho"].min() <= air["rho"].max() < 1.225                 # kg/m^3
    aoa, slip = ulog.get_dataset("airflow_aoa").data, ulog.get_dataset("airflow_slip").data
    _f32_close(aoa["aoa_rad"].astype(float), fa["alpha"], "aoa")
    _f32_close(slip["slip_rad"].astype(float), fa["beta"], "slip")
    assert np.all(aoa["valid"] == 1) and np.all(slip["valid"] == 1)
    p = ulog.initial_parameters
    assert p["ASPD_SCALE"] == 1.0 and p["ASPD_SCALE_EST"] == 0 and p["SENS_DPRES_OFF"] == 0.0
    messages = json.loads(tpath.read_text())["log"]["messages"]
    assert messages["airflow_aoa"] == messages["airspeed"] == len(s)
    assert messages["vehicle_air_data"] == len(baro)


def test_copter_has_vehicle_air_data_only(copter, tmp_path):
    path, _ = write_log(copter, tmp_path / "c.ulg")
    ulog, _ = _pyulog(path)
    names = {d.name for d in ulog.data_list}
    assert "vehicle_air_data" in names
    assert not names & {"airspeed", "differential_pressure", "airflow_aoa", "airflow_slip"}
    assert "ASPD_SCALE" not in ulog.initial_parameters
