"""PX4 ULog (.ulg) writer, laid out as PX4 v1.11's logger writes a file.

File structure (ULog file format, version 1; all little-endian):

* 16-byte header: the magic ``"ULog" 0x01 0x12 0x35``, version byte 1, uint64
  start time (us since boot: the first sample's time);
* definitions: the flag-bits record ``B`` first (all flags 0, no appended data),
  info records ``I`` (``sys_name`` PX4, ``ver_sw``, ``ver_sw_release`` v1.11.3,
  ``ver_hw`` PX4_SITL, ...), one format record ``F`` per topic
  (``name:type field;...``, fields in PX4's size-sorted order with the trailing
  ``_padding0`` array), and the parameters ``P``;
* data: one subscription ``A`` (multi_id 0, msg_id, name) per topic, then the
  logged strings ``L`` and the data records ``D`` (uint16 msg_id, then the fields
  packed without alignment, the trailing padding left out as PX4 does) in time
  order, with a sync record ``S`` at every whole second of the boot clock.

Every record starts with ``uint16 msg_size`` (bytes after the 3-byte header)
and ``uint8 msg_type``.

Topics (uORB layouts of PX4 v1.11, copied from the format records of a real
v1.11.2 log; units of the fields used):

========================  ============  ===========================================
topic                     rate          content
========================  ============  ===========================================
``sensor_combined``       IMU rate      gyro_rad[3] rad/s, accelerometer_m_s2[3]
                                        m/s^2 (float32), gyro/accelerometer
                                        integral_dt = the sample interval (us),
                                        accelerometer_timestamp_relative 0
``vehicle_gps_position``  GPS rate      lat / lon int32 1e-7 deg, alt / alt_ellipsoid
                                        int32 mm (MSL = ellipsoid in the simulator),
                                        vel_n|e|d_m_s, vel_m_s, cog_rad, eph / epv m,
                                        s_variance_m_s m/s, fix_type 3, 14 satellites,
                                        time_utc_usec from the boot epoch
``vehicle_attitude``      att. rate     q[4] = [w, x, y, z] (Hamilton, body FRD ->
                                        NED, float32) of the ZYX Euler angles
``airspeed``              airspeed      indicated_airspeed_m_s = the pitot's (as PX4
(fixed wing only)         rate          computes it, ``sign(dp) sqrt(2 |dp| / rho0)``:
                                        negative for a negative pressure),
                                        true_airspeed_m_s = indicated x EAS2TAS, EAS2TAS
                                        = sqrt(rho0 / rho) of the barometer's density
                                        (ASPD_SCALE 1), air_temperature_celsius the
                                        sensor's
``airspeed_validated``    airspeed      the same speeds (calibrated = indicated x
(fixed wing only)         rate          ASPD_SCALE), sensor 1 selected
``differential_pressure`` airspeed      differential_pressure_raw_pa = _filtered_pa (Pa):
(fixed wing only)         rate          the pressure PX4 turns into the same indicated
                                        airspeed, ArduPilot's DiffPress x ARSPD_RATIO x
                                        rho0 / 2; temperature degC
``vehicle_air_data``      baro rate     baro_pressure_pa (static), baro_temp_celcius,
                                        rho = p / (R T) kg/m^3 (as PX4 computes it),
                                        baro_alt_meter (m above MSL)
``airflow_aoa``,          airspeed      aoa_rad / slip_rad (the vanes, rad), valid 1
``airflow_slip``          rate          (only for a flight with vanes; layouts of
(with vanes only)                       PX4's msg/airflow_aoa.msg, airflow_slip.msg)
``sensor_mag``            IMU rate      with a simulated compass only: x, y, z gauss
(with a compass only)                   (float32) as PX4 v1.11's driver publishes it,
                                        calibrated: (raw - CAL_MAG0_OFF) .* SCALE
                                        (:func:`fprlog.sim.compass.px4_in_effect`),
                                        device_id CAL_MAG0_ID, is_external 1
``actuator_controls_0``   IMU rate      control[3] = the throttle (0..1), with a
(with a compass only)                   compass only
``vehicle_status``        1 Hz          vehicle_type (1 rotary wing, 2 fixed wing),
                                        system_type = MAV_TYPE, armed (standby in
                                        rest periods), AUTO_MISSION
========================  ============  ===========================================

Parameters: CAL_GYRO0_[XYZ]OFF = 0, CAL_ACC0_[XYZ]OFF = 0, CAL_ACC0_[XYZ]SCALE
= CAL_GYRO0_[XYZ]SCALE = 1 (the logged IMU is the raw sensor, so the truth errors
are the whole error), SYS_AUTOSTART (2100 standard plane / 4001 generic quad),
MAV_TYPE, MAV_SYS_ID, SENS_BOARD_ROT 0; on a fixed wing FW_ARSP_MODE 0,
ASPD_SCALE = 1 (v1.11's name of the later ASPD_SCALE_1: calibrated = scale x
indicated), ASPD_SCALE_EST 0 (no in-flight scale estimate), SENS_DPRES_OFF 0 Pa.
Logged strings (level INFO): the logger start line and a simulator note. The
layouts of differential_pressure, vehicle_air_data and the ASPD_* names are those of
the real v1.11.2 log too.
"""

from __future__ import annotations

import struct
from typing import Any

import numpy as np

from fprlog.atmosphere import RHO0_KGPM3, eas2tas
from fprlog.rotations import euler2quat
from fprlog.flightlog import MAG_COLUMNS
from fprlog.sim.airdata import logged_density
from fprlog.sim.compass import px4_in_effect
from fprlog.sim.flight import WALL_EPOCH
from fprlog.sim.rest import housekeeping_times

__all__ = ["ulog_bytes", "TOPICS", "VER_SW_RELEASE", "px4_params"]

_MAGIC = b"ULog\x01\x12\x35"
_VERSION = 1
_SYNC = bytes([0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12])
#: PX4 v1.11.3 release: 0xAABBCCTT with TT = 255 for a release
VER_SW_RELEASE = 0x010B03FF
_VER_SW = "0" * 40
_LOG_LEVEL_INFO = ord("6")

#: topic -> uORB fields ``(type, name)`` of PX4 v1.11 (a ``[n]`` suffix on the type
#: makes an array), the last one PX4's trailing padding
TOPICS: dict[str, list[tuple[str, str]]] = {
    "sensor_combined": [
        ("uint64_t", "timestamp"), ("float[3]", "gyro_rad"), ("uint32_t", "gyro_integral_dt"),
        ("int32_t", "accelerometer_timestamp_relative"), ("float[3]", "accelerometer_m_s2"),
        ("uint32_t", "accelerometer_integral_dt"), ("uint8_t", "accelerometer_clipping"),
        ("uint8_t[3]", "_padding0")],
    "vehicle_gps_position": [
        ("uint64_t", "timestamp"), ("uint64_t", "time_utc_usec"), ("int32_t", "lat"),
        ("int32_t", "lon"), ("int32_t", "alt"), ("int32_t", "alt_ellipsoid"),
        ("float", "s_variance_m_s"), ("float", "c_variance_rad"), ("float", "eph"),
        ("float", "epv"), ("float", "hdop"), ("float", "vdop"), ("int32_t", "noise_per_ms"),
        ("int32_t", "jamming_indicator"), ("float", "vel_m_s"), ("float", "vel_n_m_s"),
        ("float", "vel_e_m_s"), ("float", "vel_d_m_s"), ("float", "cog_rad"),
        ("int32_t", "timestamp_time_relative"), ("float", "heading"),
        ("float", "heading_offset"), ("uint8_t", "fix_type"), ("bool", "vel_ned_valid"),
        ("uint8_t", "satellites_used"), ("uint8_t[5]", "_padding0")],
    "vehicle_attitude": [
        ("uint64_t", "timestamp"), ("float[4]", "q"), ("float[4]", "delta_q_reset"),
        ("uint8_t", "quat_reset_counter"), ("uint8_t[7]", "_padding0")],
    "airspeed": [
        ("uint64_t", "timestamp"), ("float", "indicated_airspeed_m_s"),
        ("float", "true_airspeed_m_s"), ("float", "air_temperature_celsius"),
        ("float", "confidence")],
    "airspeed_validated": [
        ("uint64_t", "timestamp"), ("float", "indicated_airspeed_m_s"),
        ("float", "equivalent_airspeed_m_s"), ("float", "true_airspeed_m_s"),
        ("float", "equivalent_ground_minus_wind_m_s"), ("float", "true_ground_minus_wind_m_s"),
        ("bool", "airspeed_sensor_measurement_valid"), ("int8_t", "selected_airspeed_index"),
        ("uint8_t[2]", "_padding0")],
    "differential_pressure": [
        ("uint64_t", "timestamp"), ("uint64_t", "error_count"),
        ("float", "differential_pressure_raw_pa"), ("float", "differential_pressure_filtered_pa"),
        ("float", "temperature"), ("uint32_t", "device_id")],
    "vehicle_air_data": [
        ("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"), ("uint32_t", "baro_device_id"),
        ("float", "baro_alt_meter"), ("float", "baro_temp_celcius"), ("float", "baro_pressure_pa"),
        ("float", "rho"), ("uint8_t[4]", "_padding0")],
    "airflow_aoa": [
        ("uint64_t", "timestamp"), ("float", "aoa_rad"), ("bool", "valid"),
        ("uint8_t[3]", "_padding0")],
    "airflow_slip": [
        ("uint64_t", "timestamp"), ("float", "slip_rad"), ("bool", "valid"),
        ("uint8_t[3]", "_padding0")],
    "sensor_mag": [
        ("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"), ("uint32_t", "device_id"),
        ("float", "x"), ("float", "y"), ("float", "z"), ("float", "temperature"),
        ("uint32_t", "error_count"), ("bool", "is_external"), ("uint8_t[7]", "_padding0")],
    "sensor_gyro": [
        ("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"), ("uint32_t", "device_id"),
        ("float", "x"), ("float", "y"), ("float", "z"), ("float", "temperature"),
        ("uint32_t", "error_count")],
    "sensor_accel": [
        ("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"), ("uint32_t", "device_id"),
        ("float", "x"), ("float", "y"), ("float", "z"), ("float", "temperature"),
        ("uint32_t", "error_count"), ("uint8_t[3]", "clip_counter"), ("uint8_t[5]", "_padding0")],
    "actuator_controls_0": [
        ("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"), ("float[8]", "control")],
    "vehicle_status": [
        ("uint64_t", "timestamp"), ("uint64_t", "nav_state_timestamp"),
        ("uint32_t", "onboard_control_sensors_present"),
        ("uint32_t", "onboard_control_sensors_enabled"),
        ("uint32_t", "onboard_control_sensors_health"), ("uint8_t", "nav_state"),
        ("uint8_t", "arming_state"), ("uint8_t", "hil_state"), ("bool", "failsafe"),
        ("uint8_t", "system_type"), ("uint8_t", "system_id"), ("uint8_t", "component_id"),
        ("uint8_t", "vehicle_type"), ("bool", "is_vtol"), ("bool", "is_vtol_tailsitter"),
        ("bool", "vtol_fw_permanent_stab"), ("bool", "in_transition_mode"),
        ("bool", "in_transition_to_fw"), ("bool", "rc_signal_lost"), ("uint8_t", "rc_input_mode"),
        ("bool", "data_link_lost"), ("uint8_t", "data_link_lost_counter"),
        ("bool", "high_latency_data_link_lost"), ("bool", "engine_failure"),
        ("bool", "mission_failure"), ("uint8_t", "failure_detector_status"),
        ("uint8_t", "latest_arming_reason"), ("uint8_t", "latest_disarming_reason"),
        ("uint8_t[5]", "_padding0")],
}

_NUMPY = {"int8_t": "i1", "uint8_t": "u1", "int16_t": "<i2", "uint16_t": "<u2",
          "int32_t": "<i4", "uint32_t": "<u4", "int64_t": "<i8", "uint64_t": "<u8",
          "float": "<f4", "double": "<f8", "bool": "u1", "char": "S1"}
_INFO_CODES = {"int32_t": "<i", "uint32_t": "<I"}

# PX4 enums (v1.11 msg/vehicle_status.msg, MAVLink MAV_TYPE)
_PX4_VEHICLE_TYPE = {"fixed_wing": 2, "quadrotor": 1}
_MAV_TYPE = {"fixed_wing": 1, "quadrotor": 2}
_AUTOSTART = {"fixed_wing": 2100, "quadrotor": 4001}
_NAV_STATE_AUTO_MISSION = 3
_ARMING_STATE_ARMED = 2
_ARMING_STATE_STANDBY = 1                     # disarmed, ready (rest periods on the ground)
_SENSOR_DEVICE_ID = 1310988          # a simulated IMU's PX4 device id
_BARO_DEVICE_ID = 6620172            # a simulated barometer's
_DPRES_DEVICE_ID = 2687497           # a simulated differential-pressure sensor's


def _split(typ: str) -> tuple[str, int]:
    base, _, rest = typ.partition("[")
    return base, int(rest[:-1]) if rest else 0


def _dtype(topic: str) -> np.dtype:
    """Packed record dtype: the 3-byte record header, msg_id, then the fields without
    the trailing padding (which PX4 leaves out of the data records)."""
    fields: list[tuple] = [("_msg_size", "<u2"), ("_msg_type", "u1"), ("_msg_id", "<u2")]
    for typ, name in TOPICS[topic]:
        if name.startswith("_padding"):
            continue
        base, n = _split(typ)
        fields.append((name, _NUMPY[base], (n,)) if n else (name, _NUMPY[base]))
    return np.dtype(fields)


def _format_record(topic: str) -> bytes:
    text = topic + ":" + "".join(f"{typ} {name};" for typ, name in TOPICS[topic])
    return _record(b"F", text.encode("ascii"))


def _record(kind: bytes, body: bytes) -> bytes:
    return struct.pack("<HB", len(body), kind[0]) + body


def _key_value(typ: str, key: str, value: Any) -> bytes:
    """Body of an info or parameter record: uint8 key length, ``"type name"``, value."""
    if typ == "float":
        raw = struct.pack("<f", value)
    elif typ in _INFO_CODES:
        raw = struct.pack(_INFO_CODES[typ], value)
    else:
        raw = value.encode("ascii")
        typ = f"char[{len(raw)}]"
    k = f"{typ} {key}".encode("ascii")
    return bytes([len(k)]) + k + raw


def px4_params(vehicle: str) -> dict[str, tuple[str, float | int]]:
    """PX4 parameters of the simulated log: ``name -> (ULog type, value)``.

    Parameters
    ----------
    vehicle : {"fixed_wing", "quadrotor"}

    Returns
    -------
    dict
        The IMU calibration in effect (offsets 0, scales 1: the logged IMU is the
        raw sensor), the airframe and the vehicle identity.
    """
    p: dict[str, tuple[str, float | int]] = {
        "CAL_ACC0_ID": ("int32_t", _SENSOR_DEVICE_ID),
        "CAL_GYRO0_ID": ("int32_t", _SENSOR_DEVICE_ID)}
    for ax in "XYZ":
        p[f"CAL_ACC0_{ax}OFF"] = ("float", 0.0)
        p[f"CAL_ACC0_{ax}SCALE"] = ("float", 1.0)
        p[f"CAL_GYRO0_{ax}OFF"] = ("float", 0.0)
        p[f"CAL_GYRO0_{ax}SCALE"] = ("float", 1.0)
        p[f"SENS_BOARD_{ax}_OFF"] = ("float", 0.0)
    p.update({"MAV_SYS_ID": ("int32_t", 1), "MAV_TYPE": ("int32_t", _MAV_TYPE[vehicle]),
              "SENS_BOARD_ROT": ("int32_t", 0), "SYS_AUTOSTART": ("int32_t", _AUTOSTART[vehicle])})
    if vehicle == "fixed_wing":
        p["FW_ARSP_MODE"] = ("int32_t", 0)        # use the airspeed sensor
        p["ASPD_SCALE"] = ("float", 1.0)          # calibrated = ASPD_SCALE x indicated
        p["ASPD_SCALE_EST"] = ("int32_t", 0)      # no in-flight scale estimate
        p["SENS_DPRES_OFF"] = ("float", 0.0)      # differential-pressure zero offset, Pa
    return dict(sorted(p.items()))


def _info(vehicle: str) -> list[tuple[str, str, Any]]:
    return [("char", "sys_name", "PX4"), ("char", "ver_sw", _VER_SW),
            ("uint32_t", "ver_sw_release", VER_SW_RELEASE), ("char", "ver_sw_branch", "v1.11.3"),
            ("char", "ver_hw", "PX4_SITL"), ("char", "sys_os_name", "Linux"),
            ("int32_t", "ver_data_format", 1), ("int32_t", "time_ref_utc", 0),
            ("char", "sys_airframe", "Standard Plane" if vehicle == "fixed_wing"
             else "Generic Quadcopter")]


def _us(t: np.ndarray) -> np.ndarray:
    return np.rint(np.asarray(t, dtype=np.float64) * 1e6).astype(np.uint64)


def _table(topic: str, msg_id: int, n: int) -> np.ndarray:
    dt = _dtype(topic)
    arr = np.zeros(n, dtype=dt)
    arr["_msg_size"] = dt.itemsize - 3
    arr["_msg_type"] = ord("D")
    arr["_msg_id"] = msg_id
    return arr


def _euler_to_q(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Hamilton [w, x, y, z] (body -> NED, :func:`fprlog.rotations.euler2quat`) with w >= 0."""
    q = euler2quat(np.column_stack([roll, pitch, yaw]))
    return np.where(q[:, :1] < 0, -q, q)


def _sensor_combined(flight, msg_id: int) -> np.ndarray:
    imu = flight.log.imu[0]
    arr = _table("sensor_combined", msg_id, len(imu))
    arr["timestamp"] = _us(imu.time)
    arr["gyro_rad"] = imu.stack(("gyro_x", "gyro_y", "gyro_z"))
    arr["accelerometer_m_s2"] = imu.stack(("accel_x", "accel_y", "accel_z"))
    dt = np.diff(arr["timestamp"].astype(np.int64), prepend=0)
    dt[0] = int(round(1e6 / imu.median_rate_hz)) if len(imu) > 1 else 0
    dt = np.clip(dt, 0, None)                 # a backward stamp (injected fault) integrates 0
    arr["gyro_integral_dt"] = dt
    arr["accelerometer_integral_dt"] = dt
    return arr


def _gps(flight, msg_id: int) -> np.ndarray:
    gps = flight.log.gps[0]
    arr = _table("vehicle_gps_position", msg_id, len(gps))
    us = _us(gps.time)
    vn, ve, vd = gps["vel_n"], gps["vel_e"], gps["vel_d"]
    alt_mm = np.rint(gps["height"] * 1e3).astype(np.int64)
    arr["timestamp"] = us
    arr["time_utc_usec"] = us + np.uint64(round(WALL_EPOCH * 1e6))
    arr["lat"] = np.rint(gps["lat"] * 1e7).astype(np.int64)
    arr["lon"] = np.rint(gps["lon"] * 1e7).astype(np.int64)
    arr["alt"] = alt_mm
    arr["alt_ellipsoid"] = alt_mm
    arr["s_variance_m_s"] = gps["s_acc"]
    arr["c_variance_rad"] = 0.01
    arr["eph"], arr["epv"] = gps["h_acc"], gps["v_acc"]
    arr["hdop"], arr["vdop"] = 0.8, 1.2
    arr["noise_per_ms"] = 100
    arr["vel_m_s"] = np.hypot(vn, ve)
    arr["vel_n_m_s"], arr["vel_e_m_s"], arr["vel_d_m_s"] = vn, ve, vd
    arr["cog_rad"] = np.arctan2(ve, vn)
    arr["heading"] = np.nan                   # no dual-antenna heading, as PX4 logs it
    arr["fix_type"] = gps["fix_type"].astype(np.int64)
    arr["vel_ned_valid"] = 1
    arr["satellites_used"] = gps["satellites"].astype(np.int64)
    return arr


def _attitude(flight, msg_id: int) -> np.ndarray:
    att = flight.log.attitude
    arr = _table("vehicle_attitude", msg_id, len(att))
    arr["timestamp"] = _us(att.time)
    arr["q"] = _euler_to_q(att["roll"], att["pitch"], att["yaw"])
    return arr


def _px4_pressure(flight) -> np.ndarray:
    """The differential pressure (Pa) PX4 turns into the flight's indicated airspeed:
    ArduPilot's DiffPress x ARSPD_RATIO x rho0 / 2 (PX4: IAS = sqrt(2 dp / rho0))."""
    return flight.log.airspeed["diff_pressure"] * (flight.air_data.pitot.ratio_logged
                                                   * RHO0_KGPM3 / 2.0)


def _airspeed(flight, msg_ids: tuple[int, int, int]) -> tuple[np.ndarray, ...]:
    s = flight.log.airspeed
    dp = _px4_pressure(flight)
    ias = np.sign(dp) * np.sqrt(2.0 * np.abs(dp) / RHO0_KGPM3)
    tas = ias * eas2tas(logged_density(flight.log, s.time))
    raw = _table("airspeed", msg_ids[0], len(s))
    raw["timestamp"] = _us(s.time)
    raw["indicated_airspeed_m_s"] = ias
    raw["true_airspeed_m_s"] = tas
    raw["air_temperature_celsius"] = s["temperature"]
    raw["confidence"] = 1.0
    val = _table("airspeed_validated", msg_ids[1], len(s))
    val["timestamp"] = raw["timestamp"]
    val["indicated_airspeed_m_s"] = val["equivalent_airspeed_m_s"] = ias      # ASPD_SCALE 1
    val["true_airspeed_m_s"] = tas
    val["equivalent_ground_minus_wind_m_s"] = ias
    val["true_ground_minus_wind_m_s"] = tas
    val["airspeed_sensor_measurement_valid"] = 1
    val["selected_airspeed_index"] = 1        # first airspeed sensor
    diff = _table("differential_pressure", msg_ids[2], len(s))
    diff["timestamp"] = raw["timestamp"]
    diff["differential_pressure_raw_pa"] = diff["differential_pressure_filtered_pa"] = dp
    diff["temperature"] = s["temperature"]
    diff["device_id"] = _DPRES_DEVICE_ID
    return raw, val, diff


def _air_data(flight, msg_id: int) -> np.ndarray:
    baro = flight.log.extra["barometer"]
    gp = flight.extras["global_position"]
    arr = _table("vehicle_air_data", msg_id, len(baro))
    arr["timestamp"] = arr["timestamp_sample"] = _us(baro.time)
    arr["baro_device_id"] = _BARO_DEVICE_ID
    arr["baro_alt_meter"] = np.interp(baro.time, gp.time, gp["height"])
    arr["baro_temp_celcius"] = baro["temperature"]
    arr["baro_pressure_pa"] = baro["pressure"]
    arr["rho"] = logged_density(flight.log, baro.time)
    return arr


def _vanes(flight, msg_ids: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    fa = flight.log.extra["flow_angles"]
    out = []
    for topic, field, col, mid in (("airflow_aoa", "aoa_rad", "alpha", msg_ids[0]),
                                   ("airflow_slip", "slip_rad", "beta", msg_ids[1])):
        arr = _table(topic, mid, len(fa))
        arr["timestamp"] = _us(fa.time)
        v = fa[col]
        arr[field] = np.where(np.isfinite(v), v, 0.0)
        arr["valid"] = np.isfinite(v)
        out.append(arr)
    return out[0], out[1]


def _compass(flight, msg_ids: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """sensor_mag (PX4 v1.11: the driver's calibrated field, gauss) and actuator_controls_0
    (control[3] throttle) of a simulated compass."""
    mag, load = flight.log.mag[0], flight.log.extra["motor_load"]
    cal = px4_in_effect(mag.notes["calibration_in_effect"])
    off = np.array([cal[f"CAL_MAG0_{a}OFF"] for a in "XYZ"])
    scale = np.array([cal[f"CAL_MAG0_{a}SCALE"] for a in "XYZ"])
    field = (mag.stack(MAG_COLUMNS) / 1000.0 - off) * scale
    arr = _table("sensor_mag", msg_ids[0], len(mag))
    arr["timestamp"] = arr["timestamp_sample"] = _us(mag.time)
    arr["device_id"] = int(cal["CAL_MAG0_ID"])
    arr["x"], arr["y"], arr["z"] = field[:, 0], field[:, 1], field[:, 2]
    arr["temperature"] = 35.0
    arr["is_external"] = 1
    act = _table("actuator_controls_0", msg_ids[1], len(load))
    act["timestamp"] = act["timestamp_sample"] = _us(load.time)
    control = np.zeros((len(load), 8))
    control[:, 3] = load["throttle"]
    act["control"] = control
    return arr, act


#: device ids of the simulated IMU instances (the sample v1.11 log's first three)
IMU_DEVICE_IDS = (2424842, 3670050, 2621474)


def _instance_imus(flight, ids: dict[str, int]) -> dict[str, np.ndarray]:
    """``sensor_gyro`` and ``sensor_accel`` of every IMU instance (PX4 v1.11: the driver's
    calibrated output; no calibration is in effect in a simulated log), subscription names
    ``sensor_gyro#k`` / ``sensor_accel#k`` for multi_id k."""
    out = {}
    for k, imu in enumerate(flight.log.imu[:3]):
        for topic, cols in (("sensor_gyro", ("gyro_x", "gyro_y", "gyro_z")),
                            ("sensor_accel", ("accel_x", "accel_y", "accel_z"))):
            name = f"{topic}#{k}"
            arr = _table(topic, ids[name], len(imu))
            arr["timestamp"] = arr["timestamp_sample"] = _us(imu.time)
            arr["device_id"] = IMU_DEVICE_IDS[k]
            v = imu.stack(cols)
            arr["x"], arr["y"], arr["z"] = v[:, 0], v[:, 1], v[:, 2]
            arr["temperature"] = 40.0
            out[name] = arr
    return out


def _status(flight, msg_id: int, t0: float, t1: float) -> np.ndarray:
    vehicle = flight.truth["vehicle"]
    times = np.arange(np.ceil(t0), np.floor(t1) + 1.0)
    times, on_ground = housekeeping_times(flight.truth, times[times >= t0])
    arr = _table("vehicle_status", msg_id, len(times))
    arr["timestamp"] = _us(times)
    arr["nav_state_timestamp"] = _us(t0)
    arr["nav_state"] = _NAV_STATE_AUTO_MISSION
    arr["arming_state"] = np.where(on_ground, _ARMING_STATE_STANDBY, _ARMING_STATE_ARMED)
    arr["system_type"] = _MAV_TYPE[vehicle]
    arr["system_id"] = arr["component_id"] = 1
    arr["vehicle_type"] = _PX4_VEHICLE_TYPE[vehicle]
    return arr


def _definitions(flight, t0_us: int, vehicle: str, topics: list[str]) -> bytes:
    out = [_MAGIC, bytes([_VERSION]), struct.pack("<Q", t0_us),
           _record(b"B", bytes(16) + struct.pack("<3Q", 0, 0, 0))]
    out += [_record(b"I", _key_value(typ, key, value)) for typ, key, value in _info(vehicle)]
    out += [_format_record(t) for t in dict.fromkeys(t.partition("#")[0] for t in topics)]
    params = px4_params(vehicle)
    if len(flight.log.imu) > 1:
        for k in range(min(len(flight.log.imu), 3)):
            params[f"CAL_GYRO{k}_ID"] = ("int32_t", IMU_DEVICE_IDS[k])
            params[f"CAL_ACC{k}_ID"] = ("int32_t", IMU_DEVICE_IDS[k])
        params = dict(sorted(params.items()))
    if flight.log.mag:
        cal = px4_in_effect(flight.log.mag[0].notes["calibration_in_effect"])
        params.update({k: ("int32_t", int(v)) if k.endswith(("_ID", "_ROT")) else ("float", v)
                       for k, v in cal.items()})
        params = dict(sorted(params.items()))
    if "GPS_POS1_X" in flight.log.params:
        # the antenna offset the autopilot is told, under PX4's names (m, body axes)
        params.update({f"EKF2_GPS_POS_{a}": ("float", float(flight.log.params[f"GPS_POS1_{a}"]))
                       for a in "XYZ"})
        params = dict(sorted(params.items()))
    out += [_record(b"P", _key_value(typ, name, value)) for name, (typ, value) in params.items()]
    return b"".join(out)


def _logging(t_us: int, text: str) -> bytes:
    return _record(b"L", struct.pack("<BQ", _LOG_LEVEL_INFO, t_us) + text.encode("ascii"))


def ulog_bytes(flight) -> tuple[bytes, dict]:
    """Encode ``flight`` as a PX4 ULog file.

    Parameters
    ----------
    flight : SimulatedFlight

    Returns
    -------
    (bytes, dict)
        The file's bytes and the details for the truth file (record counts per
        topic, quantisation, the PX4 version whose layouts are used).
    """
    vehicle = flight.truth["vehicle"]
    vanes = "flow_angles" in flight.log.extra
    topics = ["sensor_combined", "vehicle_gps_position", "vehicle_attitude"]
    if flight.log.airspeed is not None:
        topics += ["airspeed", "airspeed_validated", "differential_pressure"]
    topics.append("vehicle_air_data")
    if vanes:
        topics += ["airflow_aoa", "airflow_slip"]
    if flight.log.mag:
        topics += ["sensor_mag", "actuator_controls_0"]
    if len(flight.log.imu) > 1:
        topics += [f"{t}#{k}" for k in range(min(len(flight.log.imu), 3))
                   for t in ("sensor_gyro", "sensor_accel")]
    topics.append("vehicle_status")
    ids = {t: i for i, t in enumerate(topics)}

    tables = {"sensor_combined": _sensor_combined(flight, ids["sensor_combined"]),
              "vehicle_gps_position": _gps(flight, ids["vehicle_gps_position"]),
              "vehicle_attitude": _attitude(flight, ids["vehicle_attitude"]),
              "vehicle_air_data": _air_data(flight, ids["vehicle_air_data"])}
    if flight.log.airspeed is not None:
        (tables["airspeed"], tables["airspeed_validated"],
         tables["differential_pressure"]) = _airspeed(
            flight, (ids["airspeed"], ids["airspeed_validated"], ids["differential_pressure"]))
    if vanes:
        tables["airflow_aoa"], tables["airflow_slip"] = _vanes(
            flight, (ids["airflow_aoa"], ids["airflow_slip"]))
    if flight.log.mag:
        tables["sensor_mag"], tables["actuator_controls_0"] = _compass(
            flight, (ids["sensor_mag"], ids["actuator_controls_0"]))
    if len(flight.log.imu) > 1:
        tables.update(_instance_imus(flight, ids))
    starts = [float(s.time[0]) for _, s in flight.log.streams() if len(s)]
    ends = [float(s.time[-1]) for _, s in flight.log.streams() if len(s)]
    t0, t1 = min(starts), max(ends)
    tables["vehicle_status"] = _status(flight, ids["vehicle_status"], t0, t1)
    t0_us = int(_us(t0))

    head = _definitions(flight, t0_us, vehicle, topics)
    subs = b"".join(_record(b"A", struct.pack("<BH", int(t.partition("#")[2] or 0), ids[t])
                            + t.partition("#")[0].encode("ascii")) for t in topics)
    logs = (_logging(t0_us, "[logger] Start file log (type: full)")
            + _logging(t0_us, f"fprlog simulator: profile {flight.truth['profile']}, "
                              f"seed {flight.truth['seed']}"))

    # merge every record by (time, kind): sync first at a whole second, then topics in order
    sync_times = _us(np.arange(np.floor(t0) + 1.0, np.floor(t1) + 1.0))
    sync = _record(b"S", _SYNC)
    rows: list[bytes] = [sync] * len(sync_times)
    keys_t = [sync_times]
    keys_p = [np.zeros(len(sync_times), dtype=np.int64)]
    for t in topics:
        table = tables[t]
        u8 = table.view(np.uint8).reshape(len(table), table.dtype.itemsize)
        rows.extend(r.tobytes() for r in u8)
        keys_t.append(table["timestamp"])
        keys_p.append(np.full(len(table), 1 + ids[t], dtype=np.int64))
    kt, kp = np.concatenate(keys_t), np.concatenate(keys_p)
    order = np.lexsort((np.arange(len(kt)), kp, kt))
    data = b"".join(rows[i] for i in order)

    counts = {t: int(len(tables[t])) for t in topics}
    counts["sync"] = int(len(sync_times))
    details = {"px4_version": "v1.11.3 (uORB layouts of PX4 v1.11)",
               "messages": counts,
               "differential_pressure": ("ArduPilot's DiffPress x ARSPD_RATIO x rho0 / 2: the "
                                         "pressure PX4 (IAS = sqrt(2 dp / rho0)) reads as the "
                                         "same indicated airspeed; the pitot's pressure_scale "
                                         "holds, its offset_pa scales by the same factor")
               if flight.log.airspeed is not None else None,
               "quantisation": {"sensor_combined": "float32",
                                "vehicle_gps_position.lat/lon": "1e-7 deg (int32)",
                                "vehicle_gps_position.alt": "1 mm (int32, MSL = ellipsoid)",
                                "vehicle_gps_position.vel_*": "float32",
                                "vehicle_attitude.q": "float32",
                                "airspeed": "float32", "differential_pressure": "float32",
                                "vehicle_air_data": "float32", "airflow_aoa/slip": "float32",
                                "sensor_mag": "float32 gauss",
                                "timestamps": "1 us"},
               "formats": {t: _format_record(t)[3:].decode("ascii")
                           for t in dict.fromkeys(t.partition("#")[0] for t in topics)}}
    return head + subs + logs + data, details
