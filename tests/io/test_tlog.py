"""TlogReader: values equal pymavlink's own decoding in SI; clocks, reboots, senders, damage."""

from __future__ import annotations

import functools
import math
import struct
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink
from scipy.spatial.transform import Rotation

from fprlog.io import read_log
from fprlog.io.tlog import TlogReader

G0 = 9.80665
REPLAY = "dronekit_flight_replay.tlog"
VTOL = "arduplane_sitl_vtol.tlog"


@functools.lru_cache(maxsize=None)
def _read(path: Path):
    return read_log(path, clean=False)


@functools.lru_cache(maxsize=None)
def _pymavlink(path: Path) -> dict:
    """pymavlink's own decoding: per type, the rows from system 1 component 1, and BAD_DATA count."""
    conn = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    rows: dict[str, list] = {}
    bad = 0
    while (m := conn.recv_match()) is not None:
        t = m.get_type()
        if t == "BAD_DATA":
            bad += 1
        elif m.get_srcSystem() == 1 and m.get_srcComponent() == 1:
            rows.setdefault(t, []).append(m)
    return {"rows": rows, "bad": bad}


def _col(msgs, field, scale=1.0):
    return np.array([getattr(m, field) for m in msgs], dtype=float) * scale


@pytest.mark.realdata
@pytest.mark.parametrize("name", [REPLAY, VTOL])
def test_values_equal_pymavlink_in_si(real_log, name):
    path = real_log(name)
    flog, ref = _read(path), _pymavlink(path)["rows"]
    raw, imu2 = ref["RAW_IMU"], ref["SCALED_IMU2"]
    imu0, imu1 = flog.imu[0], flog.imu[1]
    assert imu0.source == "RAW_IMU" and imu1.source == "SCALED_IMU2"
    for axis in "xyz":
        np.testing.assert_allclose(imu0[f"accel_{axis}"], _col(raw, f"{axis}acc", G0 / 1000))
        np.testing.assert_allclose(imu0[f"gyro_{axis}"], _col(raw, f"{axis}gyro", 1e-3))
        np.testing.assert_allclose(imu1[f"accel_{axis}"], _col(imu2, f"{axis}acc", G0 / 1000))
        np.testing.assert_allclose(imu1[f"gyro_{axis}"], _col(imu2, f"{axis}gyro", 1e-3))
    np.testing.assert_allclose(imu0["wall_time"], [m._timestamp for m in raw])

    gps, g = flog.gps[0], ref["GPS_RAW_INT"]
    np.testing.assert_allclose(gps["lat"], _col(g, "lat", 1e-7))
    np.testing.assert_allclose(gps["lon"], _col(g, "lon", 1e-7))
    np.testing.assert_allclose(gps["height"], _col(g, "alt", 1e-3))
    speed, course = _col(g, "vel", 0.01), np.radians(_col(g, "cog", 0.01))
    np.testing.assert_allclose(gps["vel_n"], speed * np.cos(course), atol=1e-12)
    np.testing.assert_allclose(gps["vel_e"], speed * np.sin(course), atol=1e-12)
    assert np.all(np.isnan(gps["vel_d"]))
    np.testing.assert_array_equal(gps["fix_type"], _col(g, "fix_type"))
    np.testing.assert_array_equal(gps["satellites"], _col(g, "satellites_visible"))

    att, a = flog.attitude, ref["ATTITUDE"]
    for k in ("roll", "pitch", "yaw"):
        np.testing.assert_allclose(att[k], _col(a, k))
    boot = _col(a, "time_boot_ms", 1e-3)
    n0 = len(boot) if not flog.meta["reboots"] else int(np.argmax(np.diff(boot) < -100)) + 1
    np.testing.assert_allclose(att.time[:n0], boot[:n0])        # own clock, first boot session

    ahrs = flog.onboard_bias[0]
    for axis in "xyz":
        np.testing.assert_allclose(ahrs[f"gyro_bias_{axis}"], -_col(ref["AHRS"], f"omegaI{axis}"))
    assert np.all(np.isnan(ahrs["accel_bias_x"]))

    hud = flog.airspeed if flog.airspeed is not None else flog.extra["vfr_hud_airspeed"]
    np.testing.assert_allclose(hud["airspeed"], _col(ref["VFR_HUD"], "airspeed"))
    gp = flog.extra["global_position"]
    np.testing.assert_allclose(gp["vel_d"], _col(ref["GLOBAL_POSITION_INT"], "vz", 0.01))
    assert flog.params == {m.param_id: m.param_value for m in ref["PARAM_VALUE"]}


@pytest.mark.realdata
def test_radio_damaged_tlog(real_log):
    path = real_log(REPLAY)
    flog = _read(path)
    # 1314 packets the radio damaged, and the file's last record is cut off
    assert _pymavlink(path)["bad"] == 1314
    assert flog.corrupt_packets == 1314 + 1
    assert any("1314 corrupt" in n for n in flog.notes)
    assert any("last 19 bytes were not a whole packet" in n for n in flog.notes)
    assert flog.meta["vehicle_type"] == "quadrotor" and flog.meta["autopilot"] == "ardupilot"
    assert flog.meta["firmware_family"] == "ArduCopter"          # from SYSID_SW_TYPE = 10
    # the ground station and the telemetry radio also sent packets
    assert set(flog.meta["other_sources"]) == {"255:0", "51:68"}
    # the autopilot rebooted 233 s into the file (boot clock 279.4 s -> 19.0 s)
    (reboot,) = flog.meta["reboots"]
    assert reboot["boot_clock_before_s"] == pytest.approx(279.4, abs=0.01)
    t = flog.imu[0].time
    assert np.all(np.diff(t) > 0), "the reboot is bridged: the time base keeps increasing"
    raw = _pymavlink(path)["rows"]["RAW_IMU"]
    n0 = int(np.argmax(np.diff(_col(raw, "time_usec")) < 0)) + 1
    np.testing.assert_allclose(t[:n0], _col(raw[:n0], "time_usec", 1e-6))
    # the largest gap is the 18 s around the reboot, measured on the receive clock
    assert 17.0 < flog.imu[0].largest_gap < 20.0
    # GPS time_usec is 0 before the first fix: those samples are dated by receive time
    assert flog.gps[0].notes["samples_without_own_time"] == 148


@pytest.mark.realdata
def test_sitl_vtol_metadata(real_log):
    flog = _read(real_log(VTOL))
    assert flog.meta["vehicle_type"] == "vtol"               # fixed-wing HEARTBEAT + Q_ENABLE = 1
    assert flog.meta["firmware"] == "ArduPlane V3.10.0-dev (f2b4e06a)"
    assert flog.meta["reboots"] == []                          # late packets, not a reboot
    assert flog.airspeed is not None and flog.airspeed.source == "VFR_HUD"
    assert flog.airspeed["airspeed"].max() > 10.0              # it flew as a plane
    assert flog.corrupt_packets == 0 and not any("truncated" in n for n in flog.notes)


# --- synthetic logs: every clock the reader must handle -----------------------------------

class _Writer:
    def __init__(self) -> None:
        self.buf = bytearray()
        self.mav = {}

    def send(self, wall_s: float, sysid: int, comp: int, name: str, *args, corrupt=False):
        mav = self.mav.setdefault((sysid, comp), mavlink.MAVLink(None, srcSystem=sysid,
                                                                  srcComponent=comp))
        pkt = bytearray(getattr(mav, f"{name}_encode")(*args).pack(mav))
        if corrupt:
            pkt[-1] ^= 0xFF
        self.buf += struct.pack(">Q", int(round(wall_s * 1e6))) + pkt


def _synthetic(path: Path) -> None:
    w = _Writer()
    epoch = 1_700_000_000.0
    w.send(epoch, 255, 190, "heartbeat", 6, 8, 0, 0, 0)        # ground station first
    w.send(epoch + 0.01, 1, 1, "heartbeat", 13, 3, 0, 0, 0)    # hexarotor, ArduPilot
    w.send(epoch + 0.02, 1, 1, "statustext", 6, b"ArduCopter V4.5.1 (deadbeef)")
    w.send(epoch + 0.03, 1, 1, "param_value", b"FRAME_CLASS", 2.0, 9, 2, 0)
    w.send(epoch + 0.04, 1, 1, "param_value", b"ARSPD_TYPE", 0.0, 9, 2, 1)
    q = Rotation.from_euler("ZYX", [0.5, 0.1, -0.2]).as_quat()   # x, y, z, w
    boot0 = 100.0
    for k in range(40):
        boot = boot0 + 0.1 * k if k < 20 else 2.0 + 0.1 * (k - 20)   # reboot after 20 samples
        wall = epoch + 1.0 + 0.1 * k
        w.send(wall, 1, 1, "system_time", int((epoch + 1.0 + 0.1 * k) * 1e6), int(boot * 1e3))
        w.send(wall, 1, 1, "raw_imu", int(boot * 1e6), 100, -50, -1000, 10, -20, 30, 0, 0, 0,
               corrupt=(k == 5))
        w.send(wall, 1, 1, "scaled_imu2", int(boot * 1e3), 0, 0, -1000, 1, 2, 3, 0, 0, 0)
        w.send(wall, 1, 1, "attitude_quaternion", int(boot * 1e3), q[3], q[0], q[1], q[2],
               0, 0, 0)
        # GPS stamped in Unix time, 50 ms before the system-time sample
        w.send(wall, 1, 1, "gps_raw_int", int((epoch + 1.0 + 0.1 * k - 0.05) * 1e6), 3,
               int(47.1e7), int(8.5e7), 500_000, 120, 180, 1000, 9000, 12)
        w.send(wall, 1, 1, "vfr_hud", 3.0, 10.0, 90, 50, 500.0, 0.0)
        w.send(wall, 1, 1, "ahrs", 0.001, -0.002, 0.003, 0, 0, 0, 0)
        w.send(wall, 2, 1, "raw_imu", int(boot * 1e6), 0, 0, 0, 0, 0, 0, 0, 0, 0)   # another vehicle
    path.write_bytes(bytes(w.buf))


def test_synthetic_clocks_and_units(tmp_path):
    path = tmp_path / "synthetic.tlog"
    _synthetic(path)
    assert TlogReader().sniff(path.read_bytes()[:4096])
    flog = read_log(path, clean=False)
    assert flog.meta["system_id"] == 1 and flog.meta["other_sources"]["2:1"] == 40
    assert flog.meta["other_sources"]["255:190"] == 1
    assert flog.meta["vehicle_type"] == "hexarotor" and flog.meta["firmware"].startswith("ArduCopter")
    imu = flog.imu[0]
    assert len(imu) == 39 and flog.corrupt_packets == 1 and imu.repairs.corrupt_packets == 1
    np.testing.assert_allclose(imu["accel_z"], -G0)
    np.testing.assert_allclose(imu["gyro_z"], 0.03)
    # one continuous clock: the second boot session is shifted by the receive clock
    assert len(flog.meta["reboots"]) == 1
    expected = 100.0 + 0.1 * np.array([k for k in range(40) if k != 5])   # k = 5 was corrupt
    np.testing.assert_allclose(imu.time, expected, atol=1e-6)
    # attitude from the quaternion (no ATTITUDE message)
    att = flog.attitude
    assert att.source == "ATTITUDE_QUATERNION"
    np.testing.assert_allclose([att["roll"][0], att["pitch"][0], att["yaw"][0]], [-0.2, 0.1, 0.5])
    # GPS in Unix time, mapped through SYSTEM_TIME: 50 ms before the matching boot stamps
    gps = flog.gps[0]
    assert gps.notes["time_source"] == "unix"
    np.testing.assert_allclose(gps.time, flog.attitude.time - 0.05, atol=1e-6)
    np.testing.assert_allclose(gps["vel_e"], 10.0, atol=1e-9)
    np.testing.assert_allclose(gps["hdop"], 1.2)
    # multirotor without an airspeed sensor: VFR_HUD airspeed is an estimate, kept aside
    assert flog.airspeed is None and "vfr_hud_airspeed" in flog.extra
    np.testing.assert_allclose(flog.extra["vfr_hud_airspeed"].time, att.time, atol=1e-9)
    np.testing.assert_allclose(flog.onboard_bias[0]["gyro_bias_y"], 0.002)


def test_truncated_tlog_keeps_what_was_whole(tmp_path):
    path = tmp_path / "synthetic.tlog"
    _synthetic(path)
    data = path.read_bytes()
    cut = tmp_path / "cut.tlog"
    cut.write_bytes(data[: len(data) // 2 + 7])
    full, half = read_log(path, clean=False), read_log(cut, clean=False)
    n = len(half.imu[0])
    assert 0 < n < len(full.imu[0])
    np.testing.assert_array_equal(half.imu[0].time, full.imu[0].time[:n])
    assert math.isfinite(half.duration)
    assert full.corrupt_packets == 1 and half.corrupt_packets == 2    # + the cut last packet
    assert any("truncated" in n for n in half.notes)


@pytest.mark.realdata
@pytest.mark.parametrize("name", [REPLAY, VTOL])
def test_mavlink1_imu_has_no_temperature_column(real_log, name):
    """Both logs are MAVLink 1: the temperature extension of RAW_IMU / SCALED_IMU2 is not sent."""
    flog = _read(real_log(name))
    assert [s.source for s in flog.imu] == ["RAW_IMU", "SCALED_IMU2"]
    assert all("temperature" not in s for s in flog.imu)


# --- air data: SCALED_PRESSURE, WIND, AIRSPEED_AUTOCAL, AOA_SSA ------------------------------

def _air_tlog(path: Path, params: dict[str, float], press_diff_hpa=None, mav_type: int = 1) -> None:
    """An ArduPlane-like tlog: 40 bursts 0.25 s apart of ATTITUDE, VFR_HUD (airspeed
    sqrt(2 dp)), SCALED_PRESSURE stamped 0.1 s before the burst (dp = 50 + 16 t Pa, linear
    in time), WIND, AIRSPEED_AUTOCAL and AOA_SSA."""
    w = _Writer()
    epoch = 1_700_000_000.0
    w.send(epoch, 1, 1, "heartbeat", mav_type, 3, 0, 0, 0)
    for i, (name, value) in enumerate(params.items()):
        w.send(epoch + 0.01, 1, 1, "param_value", name.encode(), value, 9, len(params), i)
    for k in range(40):
        boot, wall = 10.0 + 0.25 * k, epoch + 1.0 + 0.25 * k
        dp = 50.0 + 4.0 * k
        w.send(wall, 1, 1, "attitude", int(round(boot * 1e3)), 0.0, 0.0, 0.0, 0, 0, 0)
        w.send(wall, 1, 1, "vfr_hud", float(np.sqrt(2.0 * (dp + 1.6))), 12.0, 90, 50, 100.0, 0.0)
        pd = (dp / 100.0) if press_diff_hpa is None else press_diff_hpa
        w.send(wall, 1, 1, "scaled_pressure", int(round((boot - 0.1) * 1e3)), 950.0 - 0.01 * k, pd,
               3125, 0 if k < 5 else 2150)
        direction, speed, up = (90.0, 5.0, 0.0) if k < 20 else (-135.0, 5.0, 3.0)
        w.send(wall, 1, 1, "wind", direction, speed, up)
        w.send(wall, 1, 1, "airspeed_autocal", 12.0, 0.0, 0.0, dp, 1.05, 2.0 + 0.001 * k,
               0, 0, 0.7, 100, 100, 0)
        w.send(wall, 1, 1, "aoa_ssa", int(round(boot * 1e6)), 3.0, -1.0)
    path.write_bytes(bytes(w.buf))


def test_air_data_streams_and_units(tmp_path):
    path = tmp_path / "plane.tlog"
    _air_tlog(path, {"ARSPD_TYPE": 1.0, "ARSPD_RATIO": 2.0, "ARSPD_AUTOCAL": 1.0})
    flog = read_log(path, clean=False)
    air = flog.airspeed
    assert air.source == "VFR_HUD" and air.notes["airspeed_kind"] == "indicated"
    # press_diff hPa -> Pa, interpolated onto the VFR_HUD times (0.1 s after the samples):
    # dp = 50 + 4 k at 0.25 k - 0.1 s, so 1.6 Pa more at the VFR_HUD time; none after the last
    np.testing.assert_allclose(air["diff_pressure"][:-1], 50.0 + 4.0 * np.arange(39) + 1.6,
                               rtol=1e-5)
    assert np.isnan(air["diff_pressure"][-1])
    np.testing.assert_allclose(air["airspeed"][:-1] ** 2, 2.0 * air["diff_pressure"][:-1], rtol=1e-4)
    # temperature_press_diff cdegC, 0 = not sent
    assert np.isnan(air["temperature"][:5]).all()
    np.testing.assert_allclose(air["temperature"][6:-1], 21.5)
    baro = flog.extra["barometer"]
    np.testing.assert_allclose(baro["pressure"], 95000.0 - np.arange(40), rtol=1e-7)   # hPa -> Pa
    np.testing.assert_allclose(baro["temperature"], 31.25)                            # cdegC
    np.testing.assert_allclose(baro.time, 10.0 + 0.25 * np.arange(40) - 0.1, atol=1e-9)
    assert "airspeed sensor's" in baro.notes["press_diff"]
    # WIND: the direction it comes FROM; 90 deg (from the east) blows toward the west
    wind = flog.extra["onboard_wind"]
    np.testing.assert_allclose(wind["wind_n"][:20], 0.0, atol=1e-6)
    np.testing.assert_allclose(wind["wind_e"][:20], -5.0, rtol=1e-6)
    # -135 deg (from the south-west) toward the north-east; horizontal sqrt(5^2 - 3^2) = 4
    np.testing.assert_allclose(wind["wind_n"][20:], 4.0 / np.sqrt(2.0), rtol=1e-6)
    np.testing.assert_allclose(wind["wind_e"][20:], 4.0 / np.sqrt(2.0), rtol=1e-6)
    np.testing.assert_allclose(wind["wind_d"][20:], 3.0)
    scale = flog.extra["onboard_airspeed_scale"]
    np.testing.assert_allclose(scale["ratio"], 2.0 + 0.001 * np.arange(40), rtol=1e-6)
    np.testing.assert_allclose(scale["eas2tas"], 1.05, rtol=1e-6)
    assert "ARSPD_RATIO" in scale.notes["what"] and scale.notes["autocal_enabled"] is True
    ang = flog.extra["onboard_flow_angles"]
    np.testing.assert_allclose(ang["alpha"], np.radians(3.0), rtol=1e-6)
    np.testing.assert_allclose(ang["beta"], np.radians(-1.0), rtol=1e-6)
    np.testing.assert_allclose(ang.time, flog.attitude.time, atol=1e-9)
    assert flog.params["ARSPD_RATIO"] == 2.0


def test_air_data_both_decoders_alike(tmp_path):
    from test_fast_path_readers import flightlog_diff

    path = tmp_path / "plane.tlog"
    _air_tlog(path, {"ARSPD_TYPE": 1.0, "ARSPD_RATIO": 2.0})
    assert flightlog_diff(TlogReader("fast").read(path), TlogReader("pymavlink").read(path)) == []


@pytest.mark.parametrize("params, press_diff, why", [
    # ArduCopter 3.x / ArduPlane 2.x sent the barometer's pressure minus its ground pressure
    ({}, -0.5, "not the airspeed sensor's"),
    ({"ARSPD_TYPE": 0.0}, None, "no airspeed sensor configured"),
])
def test_press_diff_that_is_not_the_pitot_is_left_out(tmp_path, params, press_diff, why):
    path = tmp_path / "plane.tlog"
    _air_tlog(path, params, press_diff_hpa=press_diff)
    flog = read_log(path, clean=False)
    assert flog.airspeed is not None and "diff_pressure" not in flog.airspeed
    assert "temperature" not in flog.airspeed
    assert why in flog.extra["barometer"].notes["press_diff"]


def test_absent_air_data_messages_give_no_streams(tmp_path):
    path = tmp_path / "synthetic.tlog"
    _synthetic(path)
    flog = read_log(path, clean=False)
    assert not {"barometer", "onboard_wind", "onboard_airspeed_scale",
                "onboard_flow_angles"} & set(flog.extra)
    assert flog.extra["vfr_hud_airspeed"].notes["airspeed_kind"] == "indicated"


@pytest.mark.realdata
def test_sitl_vtol_air_data(real_log):
    """ArduPlane 3.10 SITL: a pitot (ARSPD_TYPE 2) whose pressure comes in SCALED_PRESSURE,
    WIND (no wind simulated), AIRSPEED_AUTOCAL with autocal off (the ratio stays 1.9936)."""
    path = real_log(VTOL)
    flog = _read(path)
    ref = _pymavlink(path)["rows"]
    air = flog.airspeed
    assert air.notes["airspeed_kind"] == "indicated" and "temperature" not in air
    sp = ref["SCALED_PRESSURE"]
    baro = flog.extra["barometer"]
    assert len(baro) == len(sp) == 794
    np.testing.assert_allclose(baro["pressure"], _col(sp, "press_abs", 100.0))
    np.testing.assert_allclose(baro["temperature"], _col(sp, "temperature", 0.01))
    fast = air["airspeed"] > 10.0
    assert fast.sum() > 300
    # ArduPilot's own relation, airspeed^2 = ARSPD_RATIO * pressure, holds to a few per cent
    rel = air["airspeed"][fast] ** 2 / (flog.params["ARSPD_RATIO"] * air["diff_pressure"][fast])
    assert abs(np.median(rel) - 1.0) < 0.03
    wind = flog.extra["onboard_wind"]
    assert len(wind) == 810 and np.all(wind["wind_n"] == 0) and np.all(wind["wind_e"] == 0)
    scale = flog.extra["onboard_airspeed_scale"]
    assert len(scale) == 81 and scale.notes["autocal_enabled"] is False
    np.testing.assert_allclose(scale["ratio"], 1.9936, rtol=1e-6)
    assert "onboard_flow_angles" not in flog.extra             # MAVLink 1 log: no AOA_SSA
    assert {k: flog.params[k] for k in ("ARSPD_TYPE", "ARSPD_RATIO", "ARSPD_AUTOCAL",
                                        "ARSPD_USE")} == pytest.approx(
        {"ARSPD_TYPE": 2.0, "ARSPD_RATIO": 1.9936, "ARSPD_AUTOCAL": 0.0, "ARSPD_USE": 1.0})
    assert flog.params["ARSPD_OFFSET"] == pytest.approx(2013.47, abs=0.01)


@pytest.mark.realdata
def test_copter_replay_press_diff_is_not_a_pitot(real_log):
    """ArduCopter ~3.2: SCALED_PRESSURE is the barometer (its press_diff the baro's pressure
    minus ground pressure); VFR_HUD without a sensor is an estimate, kept aside."""
    flog = _read(real_log(REPLAY))
    assert flog.airspeed is None and "diff_pressure" not in flog.extra["vfr_hud_airspeed"]
    baro = flog.extra["barometer"]
    assert len(baro) > 2800 and 9.5e4 < baro["pressure"].min() < baro["pressure"].max() < 9.6e4
    assert not {"onboard_wind", "onboard_airspeed_scale"} & set(flog.extra)
