"""PX4 ULog reader (``.ulg``), decoding through pyulog.

Source topics and their units (PX4 uORB message definitions):

=========================  ==================================================
topic                      fields used (unit) -> FlightLog column
=========================  ==================================================
``sensor_combined``        gyro_rad[0..2] (rad/s) -> gyro_x..z;
                           accelerometer_m_s2[0..2] (m/s^2) -> accel_x..z;
                           time = timestamp (us), the gyro sample time; the
                           accelerometer's ``accelerometer_timestamp_relative``
                           (us) offset is interpolated out when non-zero
``vehicle_gps_position``   latitude_deg / longitude_deg (deg, PX4 >= 1.14) or
(else ``sensor_gps``)      lat / lon (1e-7 deg int32, older PX4) -> lat, lon;
                           altitude_ellipsoid_m (m) or alt_ellipsoid (mm) ->
                           height, falling back to MSL altitude_msl_m / alt
                           when the ellipsoidal one is not filled (see
                           ``notes['height_datum']``); vel_n|e|d_m_s (m/s,
                           NaN where vel_ned_valid is false); fix_type;
                           satellites_used; eph, epv (m) -> h_acc, v_acc;
                           s_variance_m_s (m/s, an accuracy despite its name)
                           -> s_acc; time = timestamp (the message doc: "the
                           field 'timestamp' is for the position & velocity")
``vehicle_attitude``       q = [w, x, y, z] (Hamilton, body FRD -> NED) ->
                           roll, pitch, yaw (ZYX Euler, rad); time =
                           timestamp_sample where logged, else timestamp
``airspeed``               indicated_airspeed_m_s (m/s, the sensor's, before
(else ``airspeed_          ASPD_SCALE) -> airspeed, notes airspeed_kind
validated``)               "indicated"; true_airspeed_m_s -> true_airspeed;
                           air_temperature_celsius (PX4 <= 1.12) ->
                           temperature; time = timestamp_sample where logged.
                           The validated one is kept in ``extra``
``differential_            differential_pressure_pa (PX4 >= 1.13), else
pressure``                 differential_pressure_filtered_pa (what older PX4
                           computed the airspeed from), else _raw_pa (Pa) ->
                           diff_pressure; temperature (degC, -1000 / NaN =
                           unknown -> NaN). A column of the airspeed stream
                           when sampled with it (a sample within 2 ms of 95 %
                           of the airspeed samples), else
                           extra["differential_pressure"]
``vehicle_air_data``       extra["barometer"]: baro_pressure_pa (Pa) ->
                           pressure; baro_temp_celcius (PX4 <= 1.13) or
                           ambient_temperature (degC; NaN where
                           temperature_source 0 says it is the 15 degC
                           default) -> temperature; rho (kg/m^3) -> density
``airflow_aoa``,           extra["flow_angles"]: aoa_rad -> alpha, slip_rad ->
``airflow_slip``           beta (rad, vane measurements); samples whose
                           ``valid`` flag is false are dropped (counted in
                           repairs); one row per time stamp of either topic,
                           NaN where a vane did not sample or is absent
``wind`` (else the         extra["onboard_wind"]: windspeed_north, _east (m/s)
EKF's ``wind_estimate``)   -> wind_n, wind_e (NED, the air's velocity over the
                           ground), samples whose variances are both 0 ("not
                           estimated", Wind.msg) dropped
``airspeed_wind`` (else    extra["onboard_airspeed_scale"]: tas_scale_validated,
``wind_estimate``)         else tas_scale_raw (else tas_scale) -> tas_scale
                           (the airspeed selector's estimate of ASPD_SCALE_n,
                           CAS / IAS), windspeed_north/east -> wind_n, wind_e;
                           samples without a scale (<= 0) dropped
``estimator_sensor_bias``  gyro_bias[0..2] (rad/s), accel_bias[0..2] (m/s^2),
                           one stream per EKF2 instance, NaN where the
                           ``*_bias_valid`` flag is false
``sensor_mag``             mag instances: x, y, z (gauss, RAW: PX4 applies
                           CAL_MAG{n}_* only in vehicle_magnetometer) -> mGauss,
                           rotated into the body frame by CAL_MAG{n}_ROT (or the
                           board rotation for an internal one); n the slot whose
                           CAL_MAG{n}_ID is the device_id; time = timestamp_sample
``actuator_controls_0``,   extra["motor_load"]: control[3] (PX4 <= 1.13), else
``actuator_motors``,       the mean of the finite actuator_motors control[i]
``battery_status``         -> throttle (0..1); current_a (A, -1 = unknown) ->
                           current, onto the throttle's times
``sensor_gyro``,           temperature (degC) -> imu column temperature,
``sensor_accel``,          interpolated onto the sensor_combined time stamps
``sensor_selection``       (see below)
``vehicle_status``,        arming_state (2 = ARMED), landed ->
``vehicle_land_detected``  extra["vehicle_state"] armed, landed (see
                           :mod:`fprlog.io._vehicle_state`); without them the
                           logged messages "Armed by...", "Disarmed...",
                           "Takeoff detected", "Landing detected"
=========================  ==================================================

IMU temperature: sensor_combined carries none, so it is taken from the sensor behind it:
the ``sensor_gyro`` instance whose device_id is ``sensor_selection.gyro_device_id``
(the gyro sensor_combined uses; instance ``multi_id`` when the log has no
sensor_selection), or, when that gyro reports no temperature (NaN: some gyro chips
have no sensor), the selected ``sensor_accel``. Its ~1 Hz samples are interpolated
linearly onto the IMU time stamps and held for up to ``_TEMP_HOLD_S`` (5 s) beyond
the first and last one, NaN further out; ``notes["temperature_source"]`` names the
topic instance and device id used. A single column keeps the rest-window code simple:
temperature changes over tens of seconds, so nothing is lost by the interpolation.

Bias sign: PX4 subtracts the estimated bias from the (calibrated) sensor
value, ``angular_velocity_raw = _corrections.Correct(val) - _bias``
(PX4-Autopilot ``src/modules/sensors/vehicle_angular_velocity/
VehicleAngularVelocity.cpp``, ``VehicleAngularVelocity::Run``), i.e.
measured = true + bias, which is fprlog's convention (measured = gain * true +
bias) with gain 1: the values are kept with their sign.

Parameters: all of them, initial then changed values (ASPD_SCALE_1, older ASPD_SCALE,
SENS_DPRES_OFF, CAL_AIR_* ...). Topics and fields that are absent are left out silently;
a topic whose format lacks a field its stream needs is skipped and named in ``notes``.

Time: the ULog ``timestamp`` (us since boot) for every stream, in seconds.
Damage: pyulog reads up to a truncation and skips corrupt records; a scan of
the record headers counts what was lost (``FlightLog.corrupt_packets``,
``notes``). pyulog's console warnings are captured into ``notes``.
"""

from __future__ import annotations

import contextlib
import io
import logging
import pathlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from fprlog.errors import LogFormatError
from fprlog.flightlog import ATTITUDE_COLUMNS as _ATT_COLUMNS
from fprlog.flightlog import IMU_COLUMNS as _IMU_COLUMNS
from fprlog.flightlog import FlightLog, Repairs, Stream
from fprlog.io._compass import (
    MGAUSS_PER_GAUSS, MOTOR_LOAD, mag_stream, motor_load_stream, px4_calibration, px4_rotation,
)
from fprlog.io._mavlink_common import interpolate_at, nearest_match
from fprlog.io._vehicle_state import VEHICLE_STATE, state_stream
from fprlog.io.vehicle import type_from_mav_type, vehicle_class
from fprlog.rotations import quat2euler

__all__ = ["ULogReader", "ULOG_MAGIC", "scan_records", "decode_ver_sw_release"]

_logger = logging.getLogger(__name__)

#: first 7 bytes of every ULog file ("ULog" 0x01 0x12 0x35), followed by the version byte
ULOG_MAGIC = b"ULog\x01\x12\x35"
_HEADER_BYTES = 16
_SYNC = bytes([0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12])
_RECORD_TYPES = frozenset(b"BFIMPQARDLCSO")
#: accelerometer_timestamp_relative value meaning "no accelerometer sample"
_RELATIVE_TIMESTAMP_INVALID = 0x7FFFFFFF
_TOPICS = ["sensor_combined", "vehicle_gps_position", "sensor_gps", "vehicle_attitude",
           "airspeed", "airspeed_validated", "estimator_sensor_bias", "vehicle_status",
           "vehicle_land_detected", "sensor_selection", "sensor_gyro", "sensor_accel",
           "differential_pressure", "vehicle_air_data", "airflow_aoa", "airflow_slip", "wind",
           "wind_estimate", "airspeed_wind", "sensor_mag", "actuator_controls_0",
           "actuator_motors", "battery_status"]
_US = 1e-6
#: ver_sw_release type byte TT: >= 0 development, >= 64 alpha, >= 128 beta, >= 192 RC, 255 release
_RELEASE_TYPES = ((255, ""), (192, "rc"), (128, "beta"), (64, "alpha"), (0, "dev"))
#: PX4 vehicle_status.vehicle_type values (VehicleStatus.msg) in fprlog.io.vehicle's words
_PX4_VEHICLE_TYPES = {1: "multirotor", 2: "fixed_wing", 3: "rover", 4: "airship"}
#: vehicle_status.arming_state of an armed vehicle (VehicleStatus.msg ARMING_STATE_ARMED)
_ARMING_STATE_ARMED = 2
#: IMU temperature held this long (s) beyond its first and last sample
_TEMP_HOLD_S = 5.0
#: PX4 temperatures below this (degC) mean "unknown" (differential_pressure.temperature -1000)
_NO_TEMPERATURE_C = -100.0
#: a differential_pressure sample within this (s) of an airspeed sample was sampled with it
_SAMPLED_WITH_S = 2e-3
#: share of the airspeed samples that must have one for differential_pressure to be a column
_SAMPLED_WITH_SHARE = 0.95
#: vehicle_air_data.temperature_source of a default, not measured, temperature (15 degC)
_TEMPERATURE_DEFAULT = 0
#: logged-message starts (after the "[module] " prefix) -> (armed, landed)
_STATE_TEXTS = (("Armed by", (1.0, np.nan)), ("Disarmed", (0.0, np.nan)),
                ("Takeoff detected", (np.nan, 0.0)), ("Landing detected", (np.nan, 1.0)))


@dataclass
class RecordScan:
    """What a walk over the ULog record headers found.

    Attributes
    ----------
    records : int
        Complete records read.
    unknown_id : int
        Data records whose message id was never subscribed (pyulog skips them).
    bad_headers : int
        Invalid record headers, each followed by a search for the next sync marker.
    truncated_bytes : int
        Bytes missing from the last record when the file ends inside it (0 if not).
    """

    records: int = 0
    unknown_id: int = 0
    bad_headers: int = 0
    truncated_bytes: int = 0

    @property
    def damaged(self) -> int:
        """Records that could not be decoded (count)."""
        return self.unknown_id + self.bad_headers + (1 if self.truncated_bytes else 0)


def scan_records(data: bytes) -> RecordScan:
    """Walk the ULog records (3-byte header: uint16 size, uint8 type) and count damage.

    Follows the ULog file format: a 16-byte file header, then records; on an
    invalid header it resynchronises on the next sync record, as pyulog does.
    """
    scan = RecordScan()
    subscribed: set[int] = set()
    pos, n = _HEADER_BYTES, len(data)
    while pos + 3 <= n:
        size, kind = data[pos] | data[pos + 1] << 8, data[pos + 2]
        if kind not in _RECORD_TYPES or size == 0:
            scan.bad_headers += 1
            j = data.find(_SYNC, pos + 1)
            pos = n if j < 0 else j + len(_SYNC)
            continue
        end = pos + 3 + size
        if end > n:
            scan.truncated_bytes = end - n
            break
        if kind == 0x41:  # 'A': add logged message: multi_id u8, msg_id u16, name
            subscribed.add(data[pos + 4] | data[pos + 5] << 8)
        elif kind == 0x44 and (data[pos + 3] | data[pos + 4] << 8) not in subscribed:
            scan.unknown_id += 1
        scan.records += 1
        pos = end
    return scan


def decode_ver_sw_release(value: int) -> str:
    """PX4 ``ver_sw_release`` 0xAABBCCTT -> ``"v1.11.2"`` (``-rc`` / ``-dev`` ... from TT)."""
    major, minor, patch, kind = (value >> 24) & 0xFF, (value >> 16) & 0xFF, (value >> 8) & 0xFF, \
        value & 0xFF
    suffix = next(name for floor, name in _RELEASE_TYPES if kind >= floor)
    return f"v{major}.{minor}.{patch}" + (f"-{suffix}" if suffix else "")


class _NoProgress(LogFormatError):
    """pyulog kept re-reading the same bytes (a refusal, like any undecodable file)."""


class _GuardedBytes(io.BytesIO):
    """The file's bytes for pyulog, refusing to be read over and over.

    On some damaged files pyulog's record loop seeks back past what it has just read
    (a record header whose size runs beyond the end of the file) and never ends. Plain
    reading never goes back more than once or twice over a byte, so a position read
    again more than ``max_revisits`` times means the decoder is going round in circles.
    """

    def __init__(self, data: bytes, max_revisits: int = 64) -> None:
        super().__init__(data)
        self._high = 0
        self._revisits: dict[int, int] = {}
        self._max = max_revisits

    def read(self, size: int | None = -1) -> bytes:
        pos = self.tell()
        if pos < self._high:
            count = self._revisits.get(pos, 0) + 1
            if count > self._max:
                raise _NoProgress(f"the decoder went back to byte {pos} {count} times "
                                  "(damaged record headers); stopped")
            self._revisits[pos] = count
        out = super().read(size)
        self._high = max(self._high, pos + len(out))
        return out


def _parse(path: pathlib.Path, data: bytes) -> tuple[Any, list[str]]:
    """pyulog.ULog on the file's bytes, its console output captured as notes."""
    import pyulog

    captured = io.StringIO()
    try:
        with contextlib.redirect_stdout(captured), contextlib.redirect_stderr(captured):
            ulog = pyulog.ULog(_GuardedBytes(data), _TOPICS)
    except Exception as exc:  # pyulog raises bare Exceptions and struct errors alike
        raise LogFormatError(f"cannot parse ULog: {exc}", path) from exc
    notes = [f"pyulog: {line.strip()}" for line in captured.getvalue().splitlines() if line.strip()]
    return ulog, notes


def _datasets(ulog: Any, name: str) -> list[Any]:
    """The topic's instances, in instance order; an instance without a ``timestamp`` field
    (a format definition damaged in the file) is left out: it cannot be placed in time."""
    return sorted((d for d in ulog.data_list if d.name == name and "timestamp" in d.data),
                  key=lambda d: d.multi_id)


def _time_field(d: Any, prefer_sample: bool) -> str:
    """``timestamp_sample`` (time of the underlying sensor data) when asked and filled."""
    sample = d.data.get("timestamp_sample")
    return "timestamp_sample" if prefer_sample and sample is not None and np.all(sample > 0) \
        else "timestamp"


def _time(d: Any, prefer_sample: bool = False) -> np.ndarray:
    """Stream time (s) from the ULog boot clock (us)."""
    return d.data[_time_field(d, prefer_sample)].astype(np.float64) * _US


def _vec(d: Any, field: str, n: int = 3) -> list[np.ndarray]:
    return [d.data[f"{field}[{i}]"].astype(np.float64) for i in range(n)]


def _imu_stream(d: Any) -> Stream:
    t = _time(d)
    gx, gy, gz = _vec(d, "gyro_rad")
    acc = np.column_stack(_vec(d, "accelerometer_m_s2"))
    notes: dict[str, Any] = {"time_field": "timestamp"}
    rel = d.data.get("accelerometer_timestamp_relative")
    if rel is not None:
        invalid = rel == _RELATIVE_TIMESTAMP_INVALID
        acc[invalid] = np.nan
        offset = np.where(invalid, 0, rel).astype(np.float64) * _US
        if np.any(offset != 0):
            ta, ok = t + offset, ~invalid
            acc = np.column_stack([np.interp(t, ta[ok], acc[ok, i], left=np.nan, right=np.nan)
                                   for i in range(3)])
            notes["accel_resampled"] = "accelerometer interpolated onto the gyro time stamps"
    cols = {"gyro_x": gx, "gyro_y": gy, "gyro_z": gz,
            "accel_x": acc[:, 0], "accel_y": acc[:, 1], "accel_z": acc[:, 2]}
    return Stream("imu", t, cols, source=f"sensor_combined[{d.multi_id}]", instance=d.multi_id,
                  notes=notes)


def _temperature_topic(ulog: Any, multi_id: int) -> tuple[Any, str] | None:
    """(dataset, field) of the temperature of sensor_combined[multi_id]'s sensor."""
    sel = _datasets(ulog, "sensor_selection")
    for topic, key in (("sensor_gyro", "gyro_device_id"), ("sensor_accel", "accel_device_id")):
        found = [d for d in _datasets(ulog, topic) if "temperature" in d.data]
        if sel and key in sel[0].data and "device_id" in (found[0].data if found else {}):
            want = int(sel[0].data[key][-1])
            found = [d for d in found if int(d.data["device_id"][-1]) == want]
        else:
            found = [d for d in found if d.multi_id == multi_id]
        for d in found:
            if np.any(np.isfinite(d.data["temperature"].astype(np.float64))):
                return d, "temperature"
    return None


def _instance_imu_streams(ulog: Any, params: dict[str, float], skipped: list[str]
                          ) -> list[Stream]:
    """The further IMU instances: one stream per ``sensor_gyro`` instance with the
    ``sensor_accel`` of the same multi_id, but the pair behind ``sensor_combined`` (the gyro
    whose device_id is ``sensor_selection.gyro_device_id``; multi_id 0 without
    sensor_selection). Time: the gyro's ``timestamp_sample``; the accelerometer interpolated
    onto it; temperature: the gyro's (degC). PX4 >= 1.12 logs these raw (the calibration is
    applied only in vehicle_angular_velocity / vehicle_acceleration): gyro = R (raw - OFF),
    accel = R ((raw - OFF) .* SCALE), with CAL_GYRO{n}_* / CAL_ACC{n}_* of the slot holding
    the device id and R their ``_ROT`` (:func:`~fprlog.compass_calibration.px4_rotation`);
    before 1.12 the driver had applied the offsets and scales. Most logs hold these topics at
    1 Hz (for the temperature): such an instance is read, and the calibration refuses it as
    too slow to integrate."""
    version = _px4_version(ulog)
    old = version is not None and version < (1, 12)
    gyros = {d.multi_id: d for d in _datasets(ulog, "sensor_gyro")}
    accels = {d.multi_id: d for d in _datasets(ulog, "sensor_accel")}
    sel = _datasets(ulog, "sensor_selection")
    used = (int(sel[0].data["gyro_device_id"][-1])
            if sel and "gyro_device_id" in sel[0].data and len(sel[0].data["gyro_device_id"])
            else None)

    def corrected(d, prefix: str, scale: bool) -> tuple[np.ndarray, dict[str, Any]]:
        raw = np.column_stack([d.data[a].astype(np.float64) for a in "xyz"])
        dev = int(d.data["device_id"][0]) if "device_id" in d.data and len(d.data["device_id"]) else 0
        slot, why = _cal_slot(params, dev, d.multi_id, prefix)
        notes = {f"{prefix.lower()}_device_id": dev, f"{prefix.lower()}_slot": slot,
                 f"{prefix.lower()}_match": why}
        if slot is None or old:
            notes[f"{prefix.lower()}_correction"] = ("PX4 < 1.12: corrected in the driver"
                                                     if old else "none (no calibration slot)")
            return raw, notes
        off = np.array([params.get(f"{prefix}{slot}_{a}OFF", 0.0) for a in "XYZ"])
        sc = np.array([params.get(f"{prefix}{slot}_{a}SCALE", 1.0) or 1.0 for a in "XYZ"])
        out = (raw - off) * (sc if scale else 1.0)
        rot, why_rot = px4_rotation(params, slot, prefix)
        notes[f"{prefix.lower()}_frame"] = why_rot
        return (out if rot is None else out @ rot.T), notes

    def build(g) -> Stream | None:
        a = accels[g.multi_id]
        t = _time(g, prefer_sample=True)
        gyro, notes = corrected(g, "CAL_GYRO", False)
        acc, anotes = corrected(a, "CAL_ACC", True)
        ta = _time(a, prefer_sample=True)
        order = np.argsort(ta, kind="stable")
        ta, acc = ta[order], acc[order]
        ok = np.isfinite(ta)
        if t.size < 2 or np.count_nonzero(ok) < 2:
            return None
        acc = np.column_stack([np.interp(t, ta[ok], acc[ok, i], left=np.nan, right=np.nan)
                               for i in range(3)])
        cols = {"gyro_x": gyro[:, 0], "gyro_y": gyro[:, 1], "gyro_z": gyro[:, 2],
                "accel_x": acc[:, 0], "accel_y": acc[:, 1], "accel_z": acc[:, 2]}
        if "temperature" in g.data:
            cols["temperature"] = g.data["temperature"].astype(np.float64)
        return Stream("imu", t, cols, source=f"sensor_gyro[{g.multi_id}]+sensor_accel",
                      instance=g.multi_id, notes={**notes, **anotes,
                                                  "time_field": _time_field(g, True)})

    def behind_combined(d) -> bool:
        if used is not None and "device_id" in d.data and len(d.data["device_id"]):
            return int(d.data["device_id"][-1]) == used
        return d.multi_id == 0

    pairs = [g for m, g in sorted(gyros.items()) if m in accels and not behind_combined(g)]
    streams = [_drop_nonfinite(s, _IMU_COLUMNS) for s in _convert(build, pairs, skipped)
               if s is not None]
    return [s for s in streams if len(s) >= 2]


def _add_temperature(stream: Stream, ulog: Any) -> None:
    """The IMU temperature column (degC), where the log holds it (see the module docstring)."""
    got = _temperature_topic(ulog, stream.instance)
    if got is None:
        return
    d, field = got
    tt = d.data["timestamp"].astype(np.float64) * _US
    tv = d.data[field].astype(np.float64)
    ok = np.isfinite(tt) & np.isfinite(tv)
    tt, tv = tt[ok], tv[ok]
    order = np.argsort(tt, kind="stable")
    tt, tv = tt[order], tv[order]
    t = stream.time
    temp = np.interp(t, tt, tv)
    temp[(t < tt[0] - _TEMP_HOLD_S) | (t > tt[-1] + _TEMP_HOLD_S)] = np.nan
    stream.columns["temperature"] = temp
    dev = int(d.data["device_id"][-1]) if "device_id" in d.data else None
    stream.notes["temperature_source"] = f"{d.name}[{d.multi_id}].{field} (device_id {dev})"


def _text_state(ulog: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time s, armed, landed) from the logged messages (:data:`_STATE_TEXTS`)."""
    t, armed, landed = [], [], []
    for m in ulog.logged_messages:
        text = m.message.strip()
        if text.startswith("[") and "] " in text:
            text = text.split("] ", 1)[1]
        for start, (a, g) in _STATE_TEXTS:
            if text.startswith(start):
                t.append(m.timestamp * _US), armed.append(a), landed.append(g)
                break
    return np.array(t, float), np.array(armed, float), np.array(landed, float)


def _vehicle_state(ulog: Any) -> Stream | None:
    """extra["vehicle_state"] from vehicle_status and vehicle_land_detected, else the texts."""
    parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    used = []
    status = [d for d in _datasets(ulog, "vehicle_status") if "arming_state" in d.data][:1]
    land = [d for d in _datasets(ulog, "vehicle_land_detected") if "landed" in d.data][:1]
    for d in status:
        a = np.where(d.data["arming_state"] == _ARMING_STATE_ARMED, 1.0, 0.0)
        parts.append((_time(d), a, np.full(len(a), np.nan)))
        used.append("vehicle_status.arming_state")
    for d in land:
        g = np.where(d.data["landed"] != 0, 1.0, 0.0)
        parts.append((_time(d), np.full(len(g), np.nan), g))
        used.append("vehicle_land_detected.landed")
    if not status or not land:
        tt, a, g = _text_state(ulog)
        a = a if not status else np.full(len(tt), np.nan)
        g = g if not land else np.full(len(tt), np.nan)
        if np.isfinite(a).any() or np.isfinite(g).any():
            parts.append((tt, a, g))
            used.append("logged messages")
    if not parts:
        return None
    t, a, g = (np.concatenate([p[i] for p in parts]) for i in range(3))
    return state_stream(t, a, g, source=" + ".join(used))


def _gps_position(d: Any) -> tuple[np.ndarray, np.ndarray]:
    if "latitude_deg" in d.data:
        return d.data["latitude_deg"].astype(np.float64), d.data["longitude_deg"].astype(np.float64)
    return d.data["lat"].astype(np.float64) * 1e-7, d.data["lon"].astype(np.float64) * 1e-7


def _gps_height(d: Any, fixed: np.ndarray) -> tuple[np.ndarray, str]:
    if "altitude_msl_m" in d.data:
        ell, msl = d.data["altitude_ellipsoid_m"], d.data["altitude_msl_m"]
    else:
        ell, msl = d.data["alt_ellipsoid"] * 1e-3, d.data["alt"] * 1e-3
    ell, msl = ell.astype(np.float64), msl.astype(np.float64)
    unfilled = np.all(ell[fixed] == 0) and np.any(msl[fixed] != 0) if fixed.any() else False
    return (msl, "msl") if unfilled else (ell, "ellipsoid")


def _gps_stream(d: Any) -> Stream:
    lat, lon = _gps_position(d)
    fix = d.data["fix_type"].astype(np.float64)
    height, datum = _gps_height(d, fix >= 3)
    vel = np.column_stack([d.data[f"vel_{a}_m_s"].astype(np.float64) for a in "ned"])
    if "vel_ned_valid" in d.data:
        vel[d.data["vel_ned_valid"] == 0] = np.nan
    cols = {"lat": lat, "lon": lon, "height": height,
            "vel_n": vel[:, 0], "vel_e": vel[:, 1], "vel_d": vel[:, 2], "fix_type": fix,
            "satellites": d.data["satellites_used"].astype(np.float64),
            "h_acc": d.data["eph"].astype(np.float64), "v_acc": d.data["epv"].astype(np.float64),
            "s_acc": d.data["s_variance_m_s"].astype(np.float64)}
    return Stream("gps", _time(d), cols, source=f"{d.name}[{d.multi_id}]", instance=d.multi_id,
                  notes={"height_datum": datum, "time_field": "timestamp"})


def _attitude_stream(d: Any) -> Stream:
    euler = quat2euler(np.column_stack(_vec(d, "q", 4)))  # a zero q gives NaN, dropped later
    cols = {"roll": euler[:, 0], "pitch": euler[:, 1], "yaw": euler[:, 2]}
    return Stream("attitude", _time(d, prefer_sample=True), cols,
                  source=f"vehicle_attitude[{d.multi_id}]", instance=d.multi_id,
                  notes={"time_field": _time_field(d, prefer_sample=True)})


def _temperature_c(x: np.ndarray) -> np.ndarray:
    """A PX4 temperature (degC) with its "unknown" values (NaN, -1000) as NaN."""
    x = np.asarray(x, dtype=np.float64)
    return np.where(x > _NO_TEMPERATURE_C, x, np.nan)


def _airspeed_stream(d: Any) -> Stream:
    """airspeed (or airspeed_validated): indicated_airspeed_m_s -> airspeed (the sensor's,
    before ASPD_SCALE), true_airspeed_m_s -> true_airspeed, air_temperature_celsius (PX4 <=
    1.12) -> temperature."""
    cols = {"airspeed": d.data["indicated_airspeed_m_s"].astype(np.float64)}
    if "true_airspeed_m_s" in d.data:
        cols["true_airspeed"] = d.data["true_airspeed_m_s"].astype(np.float64)
    if "air_temperature_celsius" in d.data:
        cols["temperature"] = _temperature_c(d.data["air_temperature_celsius"])
    field = _time_field(d, prefer_sample=True)
    return Stream("airspeed", _time(d, prefer_sample=True), cols,
                  source=f"{d.name}[{d.multi_id}]", instance=d.multi_id,
                  notes={"airspeed_kind": "indicated", "time_field": field})


#: differential_pressure fields, newest PX4 first (PX4 <= 1.12 computed the airspeed from the
#: filtered one)
_DIFF_PRESSURE_FIELDS = ("differential_pressure_pa", "differential_pressure_filtered_pa",
                         "differential_pressure_raw_pa")


def _diff_pressure_stream(d: Any) -> Stream:
    """differential_pressure: differential_pressure_pa (PX4 >= 1.13), else
    differential_pressure_filtered_pa, else _raw_pa -> diff_pressure (Pa); temperature (degC)."""
    field = next((f for f in _DIFF_PRESSURE_FIELDS if f in d.data), _DIFF_PRESSURE_FIELDS[0])
    n = len(d.data["timestamp"])
    cols = {"diff_pressure": d.data[field].astype(np.float64),
            "temperature": _temperature_c(d.data["temperature"]) if "temperature" in d.data
            else np.full(n, np.nan)}
    return Stream("differential_pressure", _time(d, prefer_sample=True), cols,
                  source=f"{d.name}[{d.multi_id}]", instance=d.multi_id,
                  notes={"field": field, "time_field": _time_field(d, prefer_sample=True)})


def _sampled_with(air: Stream, dp: Stream) -> dict[str, np.ndarray] | None:
    """``dp``'s columns at the airspeed samples when it was sampled with them (a sample within
    :data:`_SAMPLED_WITH_S` for :data:`_SAMPLED_WITH_SHARE` of them), else None."""
    if not len(air) or not len(dp):
        return None
    got = {c: nearest_match(air.time, dp.time, dp[c], tol=_SAMPLED_WITH_S) for c in dp.columns}
    matched = np.isfinite(nearest_match(air.time, dp.time, np.zeros(len(dp)), tol=_SAMPLED_WITH_S))
    return got if matched.mean() >= _SAMPLED_WITH_SHARE else None


def _barometer_stream(d: Any) -> Stream:
    """vehicle_air_data: baro_pressure_pa -> pressure (Pa); baro_temp_celcius (PX4 <= 1.13) or
    ambient_temperature (NaN where temperature_source says it is the 15 degC default) ->
    temperature (degC); rho -> density (kg/m^3)."""
    n = len(d.data["timestamp"])
    cols = {"pressure": d.data["baro_pressure_pa"].astype(np.float64)}
    notes: dict[str, Any] = {"time_field": _time_field(d, prefer_sample=True)}
    if "baro_temp_celcius" in d.data:
        cols["temperature"] = _temperature_c(d.data["baro_temp_celcius"])
        notes["temperature_field"] = "baro_temp_celcius"
    elif "ambient_temperature" in d.data:
        temp = _temperature_c(d.data["ambient_temperature"])
        if "temperature_source" in d.data:
            default = d.data["temperature_source"] == _TEMPERATURE_DEFAULT
            temp[default] = np.nan
            if default.any():
                notes["temperature_default_samples"] = int(default.sum())
                notes["density_note"] = ("where temperature_source is 0, PX4 computed rho with "
                                         "its 15 degC default temperature")
        cols["temperature"] = temp
        notes["temperature_field"] = "ambient_temperature"
    else:
        cols["temperature"] = np.full(n, np.nan)
    if "rho" in d.data:
        rho = d.data["rho"].astype(np.float64)
        cols["density"] = np.where(rho > 0, rho, np.nan)
    return Stream("barometer", _time(d, prefer_sample=True), cols,
                  source=f"{d.name}[{d.multi_id}]", instance=d.multi_id, notes=notes)


def _vane(d: Any, field: str) -> tuple[np.ndarray, np.ndarray, int]:
    """(time s, angle rad, samples dropped) of an airflow_aoa / airflow_slip dataset: the
    samples its ``valid`` flag marks invalid (out of the sensor's range) or not finite go."""
    t, x = _time(d), d.data[field].astype(np.float64)
    ok = np.isfinite(t) & np.isfinite(x)
    if "valid" in d.data:
        ok &= d.data["valid"] != 0
    return t[ok], x[ok], int(np.count_nonzero(~ok))


def _flow_angles(ulog: Any, skipped: list[str]) -> Stream | None:
    """extra["flow_angles"]: airflow_aoa.aoa_rad -> alpha, airflow_slip.slip_rad -> beta (rad),
    valid samples only, on the union of both topics' time stamps (NaN where a vane did not
    sample or is absent)."""
    parts = {}
    for topic, field, col in (("airflow_aoa", "aoa_rad", "alpha"),
                              ("airflow_slip", "slip_rad", "beta")):
        got = _convert(lambda d, f=field: _vane(d, f), _datasets(ulog, topic)[:1], skipped)
        if got:
            parts[col] = (topic, got[0])
    if not parts:
        return None
    t = np.unique(np.concatenate([tt for _, (tt, _, _) in parts.values()]))
    cols = {c: np.full(len(t), np.nan) for c in ("alpha", "beta")}
    repairs = Repairs()
    for col, (topic, (tt, x, dropped)) in parts.items():
        cols[col][np.searchsorted(t, tt)] = x
        if dropped:
            repairs.invalid_values += dropped
            repairs.notes.append(f"{dropped} {topic} samples flagged invalid or not finite dropped")
    return Stream("flow_angles", t, cols, source="+".join(topic for topic, _ in parts.values()),
                  repairs=repairs, notes={"what": "vane measurements (rad)"})


def _estimated(d: Any) -> np.ndarray:
    """Samples of a wind topic that hold an estimate: the variances are 0 when not estimated
    (Wind.msg, AirspeedWind.msg: ``[@invalid 0 if not estimated]``)."""
    n = len(d.data["timestamp"])
    if "variance_north" not in d.data or "variance_east" not in d.data:
        return np.ones(n, bool)
    return (d.data["variance_north"] != 0) | (d.data["variance_east"] != 0)


def _wind_stream(d: Any) -> Stream:
    """wind / wind_estimate: windspeed_north, windspeed_east (m/s) -> wind_n, wind_e, the
    samples holding an estimate."""
    keep = _estimated(d)
    cols = {"wind_n": d.data["windspeed_north"].astype(np.float64)[keep],
            "wind_e": d.data["windspeed_east"].astype(np.float64)[keep]}
    return Stream("onboard_wind", _time(d, prefer_sample=True)[keep], cols,
                  source=f"{d.name}[{d.multi_id}]", instance=d.multi_id,
                  notes={"source": f"PX4 {d.name}[{d.multi_id}] (the EKF2 wind estimate)"})


#: airspeed_wind / wind_estimate scale fields, preferred first
_TAS_SCALE_FIELDS = ("tas_scale_validated", "tas_scale_raw", "tas_scale")


def _tas_scale(d: Any) -> tuple[str, np.ndarray]:
    """(field, values) of the first of :data:`_TAS_SCALE_FIELDS` holding an estimate (> 0)."""
    for f in _TAS_SCALE_FIELDS:
        if f in d.data:
            x = d.data[f].astype(np.float64)
            if np.any(np.isfinite(x) & (x > 0)):
                return f, x
    f = next((f for f in _TAS_SCALE_FIELDS if f in d.data), _TAS_SCALE_FIELDS[0])
    return f, d.data[f].astype(np.float64)


def _scale_stream(d: Any) -> Stream:
    """airspeed_wind (PX4 >= 1.12; wind_estimate before): tas_scale_validated, else
    tas_scale_raw (else tas_scale) -> tas_scale, windspeed_north/east -> wind_n, wind_e;
    the samples with a scale estimate (> 0)."""
    field, scale = _tas_scale(d)
    keep = np.isfinite(scale) & (scale > 0)
    cols = {"tas_scale": scale[keep],
            "wind_n": d.data["windspeed_north"].astype(np.float64)[keep],
            "wind_e": d.data["windspeed_east"].astype(np.float64)[keep]}
    return Stream("onboard_airspeed_scale", _time(d, prefer_sample=True)[keep], cols,
                  source=f"{d.name}[{d.multi_id}]", instance=d.multi_id,
                  notes={"what": f"tas_scale: PX4's airspeed selector estimate of ASPD_SCALE_n "
                                 f"(CAS / IAS), field {field}"})


def _onboard_air(ulog: Any, skipped: list[str]) -> dict[str, Stream]:
    """extra["onboard_wind"] and extra["onboard_airspeed_scale"].

    The EKF's wind is topic ``wind`` (PX4 >= 1.12); before that EKF2 and the airspeed
    selector both published ``wind_estimate``, the EKF's being the instance whose
    ``tas_scale`` it never sets (0). The scale is the airspeed selector's ``airspeed_wind``
    (else ``wind_estimate``) instance for airspeed sensor 1 (``source`` 1) where the topic
    says, else the one with the most scale samples.
    """
    out: dict[str, Stream] = {}
    old = _datasets(ulog, "wind_estimate")
    ekf = _datasets(ulog, "wind") or [d for d in old if "tas_scale" not in d.data
                                       or not np.any(d.data["tas_scale"] != 0)][:1]
    wind = [s for s in _convert(_wind_stream, ekf[:1], skipped) if len(s)]
    if wind:
        out["onboard_wind"] = wind[0]
    scales = [s for s in _convert(_scale_stream, _datasets(ulog, "airspeed_wind") or old, skipped)
              if len(s)]
    if scales:
        first = [s for s in scales if _source_is_sensor_1(ulog, s)]
        out["onboard_airspeed_scale"] = first[0] if first else max(scales, key=len)
    return out


def _source_is_sensor_1(ulog: Any, s: Stream) -> bool:
    """The airspeed_wind instance behind ``s`` says it used airspeed sensor 1 (``source`` 1,
    AirspeedWind.SOURCE_AS_SENSOR_1)."""
    d = next(d for d in _datasets(ulog, s.source.split("[")[0]) if d.multi_id == s.instance)
    return "source" in d.data and len(d.data["source"]) > 0 and int(d.data["source"][-1]) == 1


def _bias_stream(d: Any) -> Stream:
    cols: dict[str, np.ndarray] = {}
    for sensor in ("gyro", "accel"):
        values = np.column_stack(_vec(d, f"{sensor}_bias"))
        if f"{sensor}_bias_valid" in d.data:
            values[d.data[f"{sensor}_bias_valid"] == 0] = np.nan
        for i, axis in enumerate("xyz"):
            cols[f"{sensor}_bias_{axis}"] = values[:, i]
    notes = {"estimator": f"EKF2 instance {d.multi_id}", "sign": "measured = true + bias (PX4)",
             "gyro_device_id": int(d.data["gyro_device_id"][-1]),
             "accel_device_id": int(d.data["accel_device_id"][-1])}
    notes["time_field"] = _time_field(d, prefer_sample=True)
    return Stream("onboard_bias", _time(d, prefer_sample=True), cols,
                  source=f"estimator_sensor_bias[{d.multi_id}]", instance=d.multi_id, notes=notes)


def _px4_version(ulog: Any) -> tuple[int, int] | None:
    """(major, minor) from ver_sw_release (0xAABBCCTT), None when absent or 0."""
    v = ulog.msg_info_dict.get("ver_sw_release")
    if not isinstance(v, (int, np.integer)) or not int(v) >> 16:
        return None
    return int(v) >> 24 & 0xFF, int(v) >> 16 & 0xFF


def _cal_slot(params: dict[str, float], device_id: int, multi_id: int,
              prefix: str = "CAL_MAG") -> tuple[int | None, str]:
    """The CAL_MAG{n} slot of a compass (``prefix`` CAL_GYRO, CAL_ACC: of a gyro, an
    accelerometer): the one whose CAL_MAG{n}_ID is its device id (PX4 matches calibrations
    by device), else its multi_id when that slot has no ID."""
    for n in range(4):
        if device_id and params.get(f"{prefix}{n}_ID") == device_id:
            return n, f"{prefix}{n}_ID = device_id {device_id}"
    if f"{prefix}{multi_id}_ID" not in params:
        return (multi_id if any(k.startswith(f"{prefix}{multi_id}_") for k in params) else None,
                f"no {prefix}{{n}}_ID holds device_id {device_id}: slot by instance")
    return None, f"no {prefix}{{n}}_ID holds device_id {device_id}: not calibrated"


def _mag_streams(ulog: Any, params: dict[str, float], skipped: list[str]) -> list[Stream]:
    """One ``mag`` stream per ``sensor_mag`` instance: x, y, z (gauss, raw: PX4 applies its
    CAL_MAG{n}_* calibration only when it makes vehicle_magnetometer) -> mGauss, rotated into
    the body frame as vehicle_magnetometer does (:func:`~fprlog.io._compass.px4_rotation`);
    time = timestamp_sample where logged. calibration_in_effect: the CAL_MAG{n}_* parameters
    of the compass's slot (by device_id). PX4 before 1.12 calibrated in the driver, so its
    sensor_mag is (raw - OFF) .* SCALE (the v1.11.2 sample log's sensor_mag equals its
    vehicle_magnetometer): that is undone."""
    version = _px4_version(ulog)
    old = version is not None and version < (1, 12)

    def build(d) -> Stream | None:
        logged = np.column_stack([d.data[a].astype(np.float64) for a in "xyz"]) * MGAUSS_PER_GAUSS
        dev = int(d.data["device_id"][0]) if "device_id" in d.data and len(d.data["device_id"]) else 0
        slot, why_slot = _cal_slot(params, dev, d.multi_id)
        cal = px4_calibration(params, slot) if slot is not None else {}
        rot, why_rot = px4_rotation(params, slot)
        notes = {"logged_units": "gauss", "undone": False, "calibration_in_effect": cal,
                 "device_id": dev, "calibration_slot": slot, "calibration_match": why_slot,
                 "frame": "body FRD (" + why_rot + ")" if rot is not None else why_rot,
                 "time_field": _time_field(d, prefer_sample=True),
                 "correction": "PX4: vehicle_magnetometer = R S (raw - OFF); sensor_mag is raw"}
        if rot is not None:
            cal.update({k: params[k] for k in ("SENS_BOARD_ROT", "SENS_BOARD_X_OFF",
                                               "SENS_BOARD_Y_OFF", "SENS_BOARD_Z_OFF")
                        if k in params and cal.get(f"CAL_MAG{slot}_ROT", 0) < 0})
        if "error_count" in d.data and len(d.data["error_count"]):
            notes["error_count"] = int(np.max(d.data["error_count"]))
        field = logged
        if old:
            # the driver applied offsets and scales: corrected = (raw - OFF) .* SCALE
            p = f"CAL_MAG{slot}_"
            scale = np.array([cal.get(f"{p}{a}SCALE", 1.0) or 1.0 for a in "XYZ"])
            off = np.array([cal.get(f"{p}{a}OFF", 0.0) for a in "XYZ"]) * MGAUSS_PER_GAUSS
            field = field / scale + off
            notes["undone"] = bool(cal)
            notes["correction"] = ("PX4 < 1.12: the driver corrected sensor_mag, (raw - OFF) .* "
                                   "SCALE; undone")
        if rot is not None:
            field = field @ rot.T
        return mag_stream(_time(d, prefer_sample=True), field, source=f"sensor_mag[{d.multi_id}]",
                          instance=d.multi_id, logged=logged, notes=notes)

    return [s for s in _convert(build, _datasets(ulog, "sensor_mag"), skipped) if s is not None]


def _motor_load(ulog: Any, skipped: list[str]) -> Stream | None:
    """extra["motor_load"]: throttle from actuator_controls_0 control[3] (0..1, PX4 <= 1.13),
    else the mean of the finite actuator_motors control[i] (0..1, NaN = no motor); current
    from battery_status[0] current_a (A, -1 = unknown -> NaN), interpolated onto the
    throttle's times (its own without a throttle)."""
    thr_t = thr = None
    src = []
    ac = [d for d in _datasets(ulog, "actuator_controls_0") if "control[3]" in d.data][:1]
    am = [d for d in _datasets(ulog, "actuator_motors") if "control[0]" in d.data][:1]
    if ac:
        thr_t, thr = _time(ac[0]), ac[0].data["control[3]"].astype(np.float64)
        src.append("actuator_controls_0.control[3]")
    elif am:
        m = np.column_stack([am[0].data[k].astype(np.float64) for k in am[0].data
                             if k.startswith("control[")])
        with np.errstate(all="ignore"):
            thr = np.where(np.isfinite(m).any(axis=1), np.nanmean(np.where(np.isfinite(m), m,
                                                                           np.nan), axis=1),
                           np.nan) if m.size else None
        thr_t = _time(am[0])
        src.append("actuator_motors (mean)")
    bat = [d for d in _datasets(ulog, "battery_status") if "current_a" in d.data][:1]
    cur_t = cur = None
    if bat:
        cur_t = _time(bat[0])
        cur = bat[0].data["current_a"].astype(np.float64)
        cur = np.where(cur < 0, np.nan, cur)
        src.append("battery_status.current_a")
    if thr is not None:
        cols = {"throttle": thr}
        if cur is not None:
            cols["current"] = interpolate_at(thr_t, cur_t, cur, 2.0)
        return motor_load_stream(thr_t, cols, source=" + ".join(src))
    if cur is not None:
        return motor_load_stream(cur_t, {"current": cur}, source=" + ".join(src))
    return None


def _params(ulog: Any) -> tuple[dict[str, float], int]:
    """(parameters, count of values that were not finite numbers): a damaged type string
    in a parameter record makes pyulog hand back the raw bytes; those, NaN and inf are
    skipped."""
    params: dict[str, float] = {}
    bad = 0
    items = list(ulog.initial_parameters.items()) + [(n, v) for _, n, v in ulog.changed_parameters]
    for name, value in items:
        try:
            value = float(value)
        except (TypeError, ValueError):
            value = np.nan
        if np.isfinite(value):
            params[str(name)] = value
        else:
            bad += 1
    return params, bad


def _drop_nonfinite(stream: Stream, columns: tuple[str, ...]) -> Stream:
    """Drop the rows whose time or any of ``columns`` is NaN/inf, counted in
    ``repairs.invalid_values`` (as the MAVLink readers do)."""
    ok = np.isfinite(stream.time)
    for c in columns:
        ok &= np.isfinite(stream.columns[c])
    bad = int(np.count_nonzero(~ok))
    if not bad:
        return stream
    out = stream.select(ok)
    out.repairs.invalid_values += bad
    out.repairs.notes.append(f"{bad} samples without a valid time or value dropped")
    return out


def _vehicle_type(params: dict[str, float], status: list[Any]) -> str:
    if status and "is_vtol" in status[0].data and np.any(status[0].data["is_vtol"]):
        return "vtol"
    if "MAV_TYPE" in params:
        return type_from_mav_type(int(params["MAV_TYPE"]))
    if status:
        return _PX4_VEHICLE_TYPES.get(int(status[0].data["vehicle_type"][-1]), "unknown")
    return "unknown"


def _firmware(info: dict[str, Any]) -> str:
    parts = [str(info.get("sys_name", "PX4"))]
    if isinstance(info.get("ver_sw_release"), (int, np.integer)):  # bytes when damaged
        parts.append(decode_ver_sw_release(int(info["ver_sw_release"])))
    if "ver_sw" in info:
        parts.append(f"({str(info['ver_sw'])[:8]})")
    return " ".join(parts)


def _start_wall_time(raw: list[Any]) -> float | None:
    """Unix time (s) of boot, from the first GPS record with a UTC time."""
    for d in raw:
        utc, boot = d.data.get("time_utc_usec"), d.data.get("timestamp")
        if utc is not None and boot is not None and np.any(utc > 0):
            i = int(np.argmax(utc > 0))
            return float(utc[i] * _US - boot[i] * _US)
    return None


def _meta(ulog: Any, params: dict[str, float], status: list[Any]) -> dict[str, Any]:
    info = ulog.msg_info_dict
    vehicle = _vehicle_type(params, status)
    meta: dict[str, Any] = {
        "autopilot": "px4" if str(info.get("sys_name", "PX4")).upper().startswith("PX4")
        else str(info.get("sys_name")).lower(),
        "vehicle_type": vehicle,
        "vehicle_class": vehicle_class(vehicle),
        "firmware": _firmware(info),
        "hardware": info.get("ver_hw"),
        "messages": [(m.timestamp * _US, m.message.strip()) for m in ulog.logged_messages],
    }
    if "MAV_TYPE" in params:
        meta["mav_type"] = int(params["MAV_TYPE"])
    if status and "system_id" in status[0].data:
        meta["system_id"] = int(status[0].data["system_id"][-1])
    elif "MAV_SYS_ID" in params:
        meta["system_id"] = int(params["MAV_SYS_ID"])
    return meta


def _gps_topics(ulog: Any) -> tuple[list[Any], list[Any]]:
    """(datasets used as FlightLog.gps, datasets kept in extra)."""
    primary, secondary = _datasets(ulog, "vehicle_gps_position"), _datasets(ulog, "sensor_gps")
    return (primary, secondary) if primary else (secondary, [])


def _airspeed_topics(ulog: Any) -> tuple[Any | None, list[Any]]:
    raw, validated = _datasets(ulog, "airspeed"), _datasets(ulog, "airspeed_validated")
    if raw:
        return raw[0], raw[1:] + validated
    return (validated[0], validated[1:]) if validated else (None, [])


def _damage_notes(ulog: Any, scan: RecordScan) -> list[str]:
    notes = []
    if scan.truncated_bytes:
        notes.append(f"file truncated inside a record ({scan.truncated_bytes} bytes missing); "
                     "read up to the damage")
    if scan.unknown_id:
        notes.append(f"{scan.unknown_id} data records with an unregistered message id skipped")
    if scan.bad_headers:
        notes.append(f"{scan.bad_headers} invalid record headers; resynchronised on sync markers")
    if ulog.file_corruption and not scan.damaged:
        notes.append("pyulog reported file corruption")
    if ulog.dropouts:
        lost = sum(d.duration for d in ulog.dropouts)
        notes.append(f"{len(ulog.dropouts)} logger dropouts, {lost} ms of data lost in total")
    return notes


def _gps_fix_note(gps: list[Stream]) -> list[str]:
    if not gps:
        return ["no GPS topic in the log"]
    best = max(float(np.max(s["fix_type"])) if len(s) else 0.0 for s in gps)
    return [] if best >= 3 else [f"GPS never reached a 3D fix (best fix_type {best:g})"]


class ULogReader:
    """Reader for PX4 ULog files (``.ulg``); see the module docstring for the mapping."""

    name = "ulog"
    extensions = (".ulg",)

    def sniff(self, head: bytes) -> bool:
        """True when ``head`` (the first bytes of a file) starts with the ULog magic."""
        return head.startswith(ULOG_MAGIC)

    def read(self, path: pathlib.Path) -> FlightLog:
        """Read a ULog file into a :class:`FlightLog` (SI units, seconds since boot).

        Raises
        ------
        LogFormatError
            Not a file, not a ULog, or no data record could be read.
        """
        path = pathlib.Path(path)
        data = _read_bytes(path)
        if not self.sniff(data[:len(ULOG_MAGIC)]):
            raise LogFormatError("not a ULog file (missing the 'ULog' magic bytes)", path)
        if len(data) < _HEADER_BYTES:
            raise LogFormatError(f"ULog file too short ({len(data)} bytes) for its header", path)
        ulog, notes = _parse(path, data)
        if not ulog.data_list and not ulog.initial_parameters:
            raise LogFormatError("ULog holds no readable data (truncated or corrupt in its "
                                 "definitions section)", path)
        return _build(path, ulog, scan_records(data), notes)


def _read_bytes(path: pathlib.Path) -> bytes:
    try:
        return path.read_bytes()
    except IsADirectoryError as exc:
        raise LogFormatError("is a directory, not a log file", path) from exc
    except OSError as exc:
        raise LogFormatError(f"cannot read: {exc.strerror or exc}", path) from exc


def _convert(builder, datasets: list[Any], skipped: list[str]) -> list[Stream]:
    """``builder(d)`` for each dataset; one whose format definition lacks a field the
    builder needs (damaged or foreign definitions) is skipped and named in ``skipped``."""
    out = []
    for d in datasets:
        try:
            out.append(builder(d))
        except KeyError as exc:
            skipped.append(f"topic {d.name}[{d.multi_id}] skipped: its format has no field "
                           f"{exc.args[0]!r} (damaged or unknown message definition)")
    return out


def _add_air_data(flight: FlightLog, ulog: Any, skipped: list[str]) -> None:
    """Differential pressure (a column of the airspeed stream when sampled with it, else
    extra["differential_pressure"]), barometer, vanes, the onboard wind and airspeed scale."""
    dps = _convert(_diff_pressure_stream, _datasets(ulog, "differential_pressure"), skipped)
    air = flight.airspeed
    got = _sampled_with(air, dps[0]) if air is not None and dps else None
    if got is not None:
        air.columns["diff_pressure"] = got["diff_pressure"]
        if "temperature" not in air.columns:
            air.columns["temperature"] = got["temperature"]
        air.notes["diff_pressure_source"] = f"{dps[0].source}.{dps[0].notes['field']}"
        dps = dps[1:]
    for k, s in enumerate(dps):
        key = "differential_pressure" if k == 0 else f"differential_pressure[{s.instance}]"
        flight.extra[key] = s
    baro = _convert(_barometer_stream, _datasets(ulog, "vehicle_air_data")[:1], skipped)
    if baro:
        flight.extra["barometer"] = baro[0]
    vanes = _flow_angles(ulog, skipped)
    if vanes is not None:
        flight.extra["flow_angles"] = vanes
    flight.extra.update(_onboard_air(ulog, skipped))


def _build(path: pathlib.Path, ulog: Any, scan: RecordScan, notes: list[str]) -> FlightLog:
    params, bad_params = _params(ulog)
    skipped: list[str] = []
    if bad_params:
        skipped.append(f"{bad_params} parameter values were not finite numbers (damaged "
                       "records) and were skipped")
    status = [d for d in _datasets(ulog, "vehicle_status") if "vehicle_type" in d.data]
    gps_raw, gps_other = _gps_topics(ulog)
    airspeed, airspeed_other = _airspeed_topics(ulog)
    gps = _convert(_gps_stream, gps_raw, skipped)
    attitude = _convert(lambda d: _drop_nonfinite(_attitude_stream(d), _ATT_COLUMNS),
                        _datasets(ulog, "vehicle_attitude")[:1], skipped)
    air = _convert(lambda d: _drop_nonfinite(_airspeed_stream(d), ("airspeed",)),
                   [airspeed] if airspeed is not None else [], skipped)
    flight = FlightLog(
        path=str(path), format="ulog",
        imu=_convert(lambda d: _drop_nonfinite(_imu_stream(d), _IMU_COLUMNS),
                     _datasets(ulog, "sensor_combined"), skipped),
        gps=gps,
        attitude=attitude[0] if attitude else None,
        airspeed=air[0] if air else None,
        onboard_bias=_convert(_bias_stream, _datasets(ulog, "estimator_sensor_bias"), skipped),
        params=params,
        meta=_meta(ulog, params, status),
        corrupt_packets=scan.damaged,
        notes=notes + _damage_notes(ulog, scan) + _gps_fix_note(gps),
    )
    flight.meta["start_wall_time"] = _start_wall_time(gps_raw + gps_other)
    for s in _convert(_gps_stream, gps_other, skipped):
        flight.extra[s.source] = s
    for s in _convert(_airspeed_stream, airspeed_other, skipped):
        flight.extra[s.source] = s
    _add_air_data(flight, ulog, skipped)
    for s in flight.imu:
        _add_temperature(s, ulog)
    for k, s in enumerate(_instance_imu_streams(ulog, params, skipped), start=len(flight.imu)):
        s.instance = k
        flight.imu.append(s)
    state = _vehicle_state(ulog)
    if state is not None:
        flight.extra[VEHICLE_STATE] = state
    load = _motor_load(ulog, skipped)
    if load is not None:
        flight.extra[MOTOR_LOAD] = load
    flight.mag = _mag_streams(ulog, params, skipped)
    flight.notes.extend(skipped)
    _logger.debug("read %s: %d streams, %d damaged records", path, len(list(flight.streams())),
                  scan.damaged)
    return flight
