"""MAVLink telemetry log (.tlog) writer, as MAVProxy / Mission Planner record them.

Each record is an 8-byte big-endian unsigned time stamp (microseconds since
the Unix epoch, the ground station's receive time) followed by one MAVLink 2
packet built and packed by pymavlink's own ``ardupilotmega`` dialect classes.
Receive times are ``WALL_EPOCH + boot time`` (no link latency), so files are
reproducible.

Messages (as ArduPilot 4.x streams them; units of the packed fields):

==================== ============ ==========================================
message              rate         content
==================== ============ ==========================================
HEARTBEAT            1 Hz         MAV_TYPE_FIXED_WING / QUADROTOR, ArduPilot, armed, AUTO
                                  (disarmed, STANDBY in rest periods; none in logging gaps)
SYSTEM_TIME          1 Hz         Unix us and boot ms
STATUSTEXT           once         firmware string, frame, simulator note
PARAM_VALUE          once         INS_GYROFFS_* (rad/s), INS_ACCOFFS_* (m/s^2), INS_ACCSCAL_*,
                                  ARSPD_TYPE, and on a fixed wing ARSPD_RATIO (the
                                  configured ratio), ARSPD_OFFSET (Pa), ARSPD_AUTOCAL 0
RAW_IMU              IMU rate     acc int16 milli-g (1 g = 9.80665 m/s^2), gyro int16
                                  mrad/s, mag int16 mGauss, time_usec = boot us
HIGHRES_IMU          IMU rate     instead of RAW_IMU with ``imu_message="highres"``: float32
                                  acc m/s^2, gyro rad/s, mag gauss, time_usec = boot us
GPS_RAW_INT          GPS rate     lat/lon 1e-7 deg, alt mm (MSL = ellipsoid here),
                                  vel cm/s ground speed, cog cdeg, eph/epv cm,
                                  h_acc/v_acc mm, vel_acc mm/s; time_usec = boot us
ATTITUDE             att. rate    roll, pitch, yaw rad; bias-corrected body rates rad/s
GLOBAL_POSITION_INT  att. rate    EKF-like position (the true one): 1e-7 deg, mm, cm/s
VFR_HUD              att. rate    airspeed m/s: the pitot's indicated airspeed, as
                                  ArduPlane sends it (ground speed on copters, as
                                  ArduCopter without an airspeed sensor), ground speed,
                                  heading deg, throttle % (the simulated compass's
                                  motor load; 55 / 45 without a compass)
SCALED_PRESSURE      baro rate    press_abs hPa (static), temperature cdegC (the
                                  barometer's), press_diff hPa and
                                  temperature_press_diff cdegC (the airspeed sensor's;
                                  0 without one)
==================== ============ ==========================================

The compass (RAW_IMU / HIGHRES_IMU ``xmag..``): with a simulated one (``log.mag``), the
field ArduPilot sends, ``compass.get_field(0)``: the raw one corrected with the in-effect
COMPASS_* parameters (written as PARAM_VALUE) and the throttle
(:func:`fprlog.sim.compass.logged_field`); without one, the error-free field of
:data:`EARTH_FIELD_NED_MGAUSS`.

ArduPilot streams no vane angles (``AOA_SSA`` is computed from airspeed, wind and
velocity): a flight with vanes cannot be written as a tlog
(:class:`~fprlog.errors.UnsupportedOutputError`).
"""

from __future__ import annotations

import io
import struct

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fprlog.sim.compass import logged_field
from fprlog.sim.flight import WALL_EPOCH
from fprlog.sim.rest import housekeeping_times
from fprlog.sim.writers.formats import check_format_holds

__all__ = ["tlog_bytes", "GRAVITY_MSS", "EARTH_FIELD_NED_MGAUSS"]

#: the g ArduPilot uses to scale RAW_IMU accelerations (AP_Math GRAVITY_MSS)
GRAVITY_MSS = 9.80665
#: a constant Earth magnetic field (mGauss, NED), roughly Canberra's
EARTH_FIELD_NED_MGAUSS = np.array([230.0, 50.0, -520.0])

_MAV_TYPE = {"fixed_wing": mavlink.MAV_TYPE_FIXED_WING, "quadrotor": mavlink.MAV_TYPE_QUADROTOR}
_AUTO_MODE = {"fixed_wing": 10, "quadrotor": 3}          # Plane AUTO = 10, Copter AUTO = 3
_BASE_MODE = (mavlink.MAV_MODE_FLAG_SAFETY_ARMED | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
              | mavlink.MAV_MODE_FLAG_GUIDED_ENABLED | mavlink.MAV_MODE_FLAG_AUTO_ENABLED
              | mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)


def _i16(x: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(x), -32768, 32767).astype(np.int64)


def _cdeg_heading(yaw: np.ndarray) -> np.ndarray:
    return np.rint(np.degrees(yaw) % 360.0 * 100.0).astype(np.int64) % 36000


def _compass_mgauss(flight) -> np.ndarray:
    """The field ArduPilot sends at each IMU sample (mGauss): the simulated compass's, or the
    error-free one without a compass."""
    if flight.log.mag:
        return logged_field(flight.log)
    return np.einsum("nji,j->ni", flight.trajectory.dcm, EARTH_FIELD_NED_MGAUSS)


def _raw_imu(flight) -> list:
    imu = flight.log.imu[0]
    t_us = np.rint(imu.time * 1e6).astype(np.int64)
    acc = _i16(imu.stack(("accel_x", "accel_y", "accel_z")) / GRAVITY_MSS * 1000.0)
    gyr = _i16(imu.stack(("gyro_x", "gyro_y", "gyro_z")) * 1000.0)
    mag = _i16(_compass_mgauss(flight))
    recs = []
    for k in range(len(imu)):
        a, g, m = acc[k].tolist(), gyr[k].tolist(), mag[k].tolist()
        recs.append((int(t_us[k]), 5, lambda mv, k=k, a=a, g=g, m=m: mv.raw_imu_encode(
            int(t_us[k]), *a, *g, *m, 0, 4000)))
    return recs


def _scaled_imus(flight) -> list:
    """SCALED_IMU2 / SCALED_IMU3 (mG, mrad/s, time_boot_ms) of the further IMU instances
    (no compass fields: the simulated compass is compass 0's)."""
    recs = []
    for imu in flight.log.imu[1:3]:
        t_ms = np.rint(imu.time * 1e3).astype(np.int64)
        acc = _i16(imu.stack(("accel_x", "accel_y", "accel_z")) / GRAVITY_MSS * 1000.0)
        gyr = _i16(imu.stack(("gyro_x", "gyro_y", "gyro_z")) * 1000.0)
        enc = "scaled_imu2_encode" if imu.instance == 1 else "scaled_imu3_encode"
        for k in range(len(imu)):
            a, g = acc[k].tolist(), gyr[k].tolist()
            recs.append((int(np.rint(imu.time[k] * 1e6)), 5,
                         lambda mv, k=k, a=a, g=g, enc=enc: getattr(mv, enc)(
                             int(t_ms[k]), *a, *g, 0, 0, 0, 4000)))
    return recs


def _highres_imu(flight) -> list:
    imu = flight.log.imu[0]
    t_us = np.rint(imu.time * 1e6).astype(np.int64)
    acc = imu.stack(("accel_x", "accel_y", "accel_z"))
    gyr = imu.stack(("gyro_x", "gyro_y", "gyro_z"))
    mag = _compass_mgauss(flight) * 1e-3
    recs = []
    for k in range(len(imu)):
        a, g, m = acc[k].tolist(), gyr[k].tolist(), mag[k].tolist()
        recs.append((int(t_us[k]), 5, lambda mv, k=k, a=a, g=g, m=m: mv.highres_imu_encode(
            int(t_us[k]), *a, *g, *m, 0.0, 0.0, 0.0, 40.0, 0x1FF | 0x1000, 0)))
    return recs


def _gps_raw(flight) -> list:
    gps = flight.log.gps[0]
    t_us = np.rint(gps.time * 1e6).astype(np.int64)
    lat = np.rint(gps["lat"] * 1e7).astype(np.int64)
    lon = np.rint(gps["lon"] * 1e7).astype(np.int64)
    alt = np.rint(gps["height"] * 1000.0).astype(np.int64)
    vn, ve = gps["vel_n"], gps["vel_e"]
    vel = np.rint(np.hypot(vn, ve) * 100.0).astype(np.int64)
    cog = _cdeg_heading(np.arctan2(ve, vn))
    hacc = np.rint(gps["h_acc"] * 1000.0).astype(np.int64)
    vacc = np.rint(gps["v_acc"] * 1000.0).astype(np.int64)
    sacc = np.rint(gps["s_acc"] * 1000.0).astype(np.int64)
    recs = []
    for k in range(len(gps)):
        args = (int(t_us[k]), int(gps["fix_type"][k]), int(lat[k]), int(lon[k]), int(alt[k]),
                80, 120, int(vel[k]), int(cog[k]), int(gps["satellites"][k]), int(alt[k]),
                int(hacc[k]), int(vacc[k]), int(sacc[k]), 0, 0)
        recs.append((int(t_us[k]), 3, lambda mv, args=args: mv.gps_raw_int_encode(*args)))
    return recs


def _attitude_group(flight) -> list:
    att, gp = flight.log.attitude, flight.extras["global_position"]
    rates = flight.extras["att_rates"]
    ms = np.rint(att.time * 1000.0).astype(np.int64)
    t_us = ms * 1000
    home = flight.truth["home_height_m"]
    lat = np.rint(gp["lat"] * 1e7).astype(np.int64)
    lon = np.rint(gp["lon"] * 1e7).astype(np.int64)
    alt = np.rint(gp["height"] * 1000.0).astype(np.int64)
    rel = np.rint((gp["height"] - home) * 1000.0).astype(np.int64)
    v_cm = np.rint(np.column_stack([gp["vel_n"], gp["vel_e"], gp["vel_d"]]) * 100.0).astype(np.int64)
    hdg = _cdeg_heading(att["yaw"])
    gspeed = np.hypot(gp["vel_n"], gp["vel_e"])
    if flight.log.airspeed is not None:
        aspd = np.interp(att.time, flight.log.airspeed.time, flight.log.airspeed["airspeed"])
    else:
        aspd = gspeed
    if "motor_load" in flight.log.extra:
        load = flight.log.extra["motor_load"]
        throttle = np.rint(100.0 * np.interp(att.time, load.time, load["throttle"])).astype(int)
    else:
        throttle = np.full(len(att), 55 if flight.truth["vehicle"] == "fixed_wing" else 45)
    recs = []
    for k in range(len(att)):
        a = (int(ms[k]), float(att["roll"][k]), float(att["pitch"][k]), float(att["yaw"][k]),
             *map(float, rates[k]))
        g = (int(ms[k]), int(lat[k]), int(lon[k]), int(alt[k]), int(rel[k]),
             *map(int, v_cm[k]), int(hdg[k]))
        v = (float(aspd[k]), float(gspeed[k]), int(hdg[k] // 100), int(throttle[k]),
             float(gp["height"][k]), float(-gp["vel_d"][k]))
        recs.append((int(t_us[k]), 6, lambda mv, a=a: mv.attitude_encode(*a)))
        recs.append((int(t_us[k]), 7, lambda mv, g=g: mv.global_position_int_encode(*g)))
        recs.append((int(t_us[k]), 8, lambda mv, v=v: mv.vfr_hud_encode(*v)))
    return recs


def _scaled_pressure(flight) -> list:
    baro, s = flight.log.extra["barometer"], flight.log.airspeed
    ms = np.rint(baro.time * 1000.0).astype(np.int64)
    press = baro["pressure"] * 0.01
    temp = _i16(baro["temperature"] * 100.0)
    if s is not None:
        diff = np.interp(baro.time, s.time, s["diff_pressure"]) * 0.01
        temp_diff = _i16(np.interp(baro.time, s.time, s["temperature"]) * 100.0)
    else:
        diff, temp_diff = np.zeros(len(baro)), np.zeros(len(baro), dtype=np.int64)
    recs = []
    for k in range(len(baro)):
        args = (int(ms[k]), float(press[k]), float(diff[k]), int(temp[k]), int(temp_diff[k]))
        recs.append((int(ms[k]) * 1000, 9, lambda mv, args=args: mv.scaled_pressure_encode(*args)))
    return recs


def _housekeeping(flight) -> list:
    vehicle = flight.truth["vehicle"]
    t0 = float(flight.log.imu[0].time[0])
    t1 = float(flight.log.duration + t0)
    recs = []
    beats, on_ground = housekeeping_times(flight.truth, np.arange(np.floor(t0), t1 + 1e-9, 1.0))
    for s, ground in zip(beats, on_ground):
        us = int(round(s * 1e6))
        mode = _BASE_MODE & ~mavlink.MAV_MODE_FLAG_SAFETY_ARMED if ground else _BASE_MODE
        state = mavlink.MAV_STATE_STANDBY if ground else mavlink.MAV_STATE_ACTIVE
        recs.append((us, 0, lambda mv, mode=mode, state=state: mv.heartbeat_encode(
            _MAV_TYPE[vehicle], mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, mode,
            _AUTO_MODE[vehicle], state)))
        recs.append((us, 1, lambda mv, us=us: mv.system_time_encode(
            int(round(WALL_EPOCH * 1e6)) + us, us // 1000)))
    us0 = int(round(np.floor(t0) * 1e6))
    texts = [flight.log.meta["firmware"],
             "Frame: QUAD/X" if vehicle == "quadrotor" else "Frame: PLANE",
             f"fprlog simulator: profile {flight.truth['profile']}, seed {flight.truth['seed']}"]
    for text in texts:
        recs.append((us0, 2, lambda mv, text=text: mv.statustext_encode(
            mavlink.MAV_SEVERITY_INFO, text.encode())))
    params = sorted(flight.log.params.items())
    for i, (name, value) in enumerate(params):
        recs.append((us0, 2, lambda mv, i=i, name=name, value=value: mv.param_value_encode(
            name.encode(), float(value), mavlink.MAV_PARAM_TYPE_REAL32, len(params), i)))
    return recs


def tlog_bytes(flight, imu_message: str = "raw") -> tuple[bytes, dict]:
    """Encode ``flight`` as tlog bytes; returns (bytes, details for the truth file).

    ``imu_message``: ``"raw"`` (RAW_IMU, milli-g and mrad/s) or ``"highres"`` (HIGHRES_IMU,
    float SI units, as PX4 and ArduPilot send it).

    Raises
    ------
    ValueError
        Unknown ``imu_message``.
    UnsupportedOutputError
        The flight has vanes (``log.extra["flow_angles"]``): ArduPilot streams none.
    """
    if imu_message not in ("raw", "highres"):
        raise ValueError(f"imu_message must be 'raw' or 'highres', got {imu_message!r}")
    check_format_holds("tlog", vanes="flow_angles" in flight.log.extra)
    imu_recs = (_raw_imu(flight) if imu_message == "raw" else _highres_imu(flight)) \
        + _scaled_imus(flight)
    recs = (_housekeeping(flight) + imu_recs + _gps_raw(flight) + _attitude_group(flight)
            + _scaled_pressure(flight))
    order = sorted(range(len(recs)), key=lambda i: (recs[i][0], recs[i][1], i))
    buf = io.BytesIO()
    mv = mavlink.MAVLink(buf, srcSystem=1, srcComponent=1)
    stamp = struct.Struct(">Q")
    epoch_us = int(round(WALL_EPOCH * 1e6))
    for i in order:
        t_us, _, build = recs[i]
        packet = build(mv).pack(mv)
        buf.write(stamp.pack(epoch_us + t_us))
        buf.write(packet)
    imu_name = "RAW_IMU" if imu_message == "raw" else "HIGHRES_IMU"
    imu_quant = ({"RAW_IMU.acc": "1 milli-g, 1 g = 9.80665 m/s^2", "RAW_IMU.gyro": "1 mrad/s"}
                 if imu_message == "raw" else {"HIGHRES_IMU": "float32 m/s^2 and rad/s"})
    details = {
        "messages": {imu_name: len(flight.log.imu[0]), "GPS_RAW_INT": len(flight.log.gps[0]),
                     "ATTITUDE": len(flight.log.attitude),
                     "GLOBAL_POSITION_INT": len(flight.log.attitude),
                     "VFR_HUD": len(flight.log.attitude),
                     "SCALED_PRESSURE": len(flight.log.extra["barometer"])},
        "quantisation": {**imu_quant, "GPS_RAW_INT.latlon": "1e-7 deg",
                         "GPS_RAW_INT.alt": "1 mm",
                         "SCALED_PRESSURE": "float32 hPa, temperatures 0.01 degC"},
        "wall_time_epoch": WALL_EPOCH,
        "vfr_hud_airspeed": ("airspeed sensor, indicated" if flight.log.airspeed is not None
                             else "ground speed (no airspeed sensor)"),
    }
    if flight.log.mag:
        details["compass"] = (f"{imu_name} xmag..: the raw field corrected with the in-effect "
                              "COMPASS_* parameters (PARAM_VALUE) and the VFR_HUD throttle, "
                              + ("int16 mGauss" if imu_message == "raw" else "float32 gauss"))
    return buf.getvalue(), details
