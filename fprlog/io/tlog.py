"""MAVLink telemetry logs (``.tlog``), decoded by :func:`fprlog.io.fast.decode_tlog` (pymavlink's
values, columnar) or, as the fallback and on request, by pymavlink itself.

A tlog is a sequence of records: an 8-byte big-endian receive time (µs since
the Unix epoch, the ground station's clock) followed by one MAVLink v1 (0xFE)
or v2 (0xFD) packet. Fields kept and their source units:

======================  =====================================================
message                 FlightLog use (conversion)
======================  =====================================================
RAW_IMU                 imu (ArduPilot only: xacc.. milli-g * g0/1000 -> m/s^2,
                        xgyro.. mrad/s / 1000 -> rad/s, g0 = 9.80665; other
                        autopilots send raw ADC counts there, which are skipped)
SCALED_IMU, _2, _3      imu instances (mG and mrad/s as above)
  temperature           (RAW_IMU, SCALED_IMU*: a MAVLink 2 extension, cdegC)
                        -> column temperature (degC); 0 means "not sent"
                        (MAVLink spec: an IMU at 0 degC sends 1) -> NaN; the
                        column exists only when some message sent one
HIGHRES_IMU             imu (m/s^2, rad/s); temperature (degC) likewise
RAW_IMU, SCALED_IMU     mag[0] (ArduPilot only, as for the IMU), SCALED_IMU2
  xmag, ymag, zmag      mag[1], SCALED_IMU3 mag[2]: mGauss, int16; ArduPilot
                        sends ``compass.get_field(i)``, the CORRECTED field,
                        so the COMPASS_* correction (PARAM_VALUE, last value;
                        the motor term from extra["motor_load"]) is undone
                        (:mod:`fprlog.io._compass`); (0, 0, 0) = no compass
HIGHRES_IMU xmag..      mag[id]: gauss -> mGauss; only the samples whose
                        fields_updated has the xmag..zmag bits (64|128|256),
                        when any has; PX4's CAL_MAG{id}_* undone
VFR_HUD throttle,       extra["motor_load"]: throttle % / 100 -> throttle
SYS_STATUS              (0..1); current_battery cA -> current A (-1 = not
  current_battery       measured -> NaN), interpolated onto the VFR_HUD times
GPS_RAW_INT, GPS2_RAW   gps[0], gps[1]: lat/lon 1e-7 deg; alt mm MSL, or
                        alt_ellipsoid mm when given; vel cm/s and cog cdeg ->
                        vel_n, vel_e (vel_d NaN: not sent); eph/epv /100 ->
                        columns hdop, vdop; h_acc, v_acc mm -> m; vel_acc
                        mm/s -> s_acc m/s (0 or UINT_MAX = unknown -> NaN)
GLOBAL_POSITION_INT     extra["global_position"]: lat, lon, height (MSL m),
                        relative_height (m), vel_n/e/d (vx/vy/vz cm/s -> m/s)
ATTITUDE                attitude (rad)
ATTITUDE_QUATERNION     attitude when ATTITUDE is absent (ZYX Euler from q)
VFR_HUD                 airspeed (m/s, the autopilot's indicated airspeed:
                        notes airspeed_kind "indicated"); kept in
                        extra["vfr_hud_airspeed"] instead when the vehicle
                        has no airspeed sensor (a multirotor without
                        ARSPD_TYPE > 0), since it is then an estimate
SCALED_PRESSURE         extra["barometer"]: press_abs hPa -> pressure Pa,
                        temperature cdegC -> degC (barometer 0). ArduPilot:
                        press_diff hPa -> airspeed column diff_pressure Pa
                        and temperature_press_diff cdegC (0 = not sent) ->
                        airspeed column temperature degC, interpolated onto
                        the VFR_HUD times, only when press_diff is the
                        airspeed sensor's (see :func:`_add_pitot_pressure`;
                        the barometer's notes["press_diff"] says why not)
WIND                    extra["onboard_wind"]: direction (deg, where the wind
                        comes FROM), speed, speed_z (m/s) -> wind_n = -speed
                        cos(direction), wind_e = -speed sin(direction)
                        (NED, the direction it blows toward), wind_d =
                        speed_z; ArduPilot's speed is the 3-D length, so the
                        horizontal one is sqrt(speed^2 - speed_z^2)
AIRSPEED_AUTOCAL        extra["onboard_airspeed_scale"]: ratio (ArduPilot's
                        estimate of ARSPD_RATIO; sent with ARSPD_AUTOCAL 0
                        too, then it stays the configured one), EAS2TAS ->
                        eas2tas, diff_pressure (Pa)
AOA_SSA                 extra["onboard_flow_angles"]: AOA, SSA deg -> alpha,
                        beta rad, computed by the autopilot (no vane): for
                        comparison only
HEARTBEAT               meta vehicle_type (MAV_TYPE), autopilot (MAV_AUTOPILOT);
                        base_mode & 128 (MAV_MODE_FLAG_SAFETY_ARMED) ->
                        extra["vehicle_state"] armed (the main vehicle's
                        HEARTBEATs only: never a GCS's, MAV_TYPE_GCS = 6)
EXTENDED_SYS_STATE      landed_state -> extra["vehicle_state"] landed (1 on
                        ground -> 1; 2 in air, 3 takeoff, 4 landing -> 0;
                        0 undefined -> no information); see
                        :mod:`fprlog.io._vehicle_state`
STATUSTEXT              meta firmware (e.g. "ArduPlane V3.10.0-dev (f2b4e06a)")
PARAM_VALUE             params (last value received; ARSPD_RATIO,
                        ARSPD_OFFSET, ARSPD_AUTOCAL, ARSPD_TYPE ...)
AHRS                    onboard_bias[0]: gyro_bias = -omegaI (see below)
SENSOR_OFFSETS          extra["sensor_offsets"]: the INS calibration offsets
                        (gyro_cal rad/s, accel_cal m/s^2) ArduPilot subtracts
                        *before* RAW_IMU, so they are not a bias of it
======================  =====================================================

AHRS sign: ArduPilot sends ``AHRS.omegaI = ahrs.get_gyro_drift()``
(GCS_Common.cpp ``send_ahrs``). With DCM that is the integral correction it
*adds* to the measured rate (AP_AHRS_DCM ``_omega = gyro + _omega_I``); with an
EKF it is ``-getGyroBias()`` ("sign convention used by EKF is bias =
measurement - truth", AP_AHRS_NavEKF.cpp). Either way true = measured + omegaI,
so in fprlog's measured = gain * true + bias (gain 1) the bias is ``-omegaI``.

Time: each message's own clock (``time_boot_ms`` or boot ``time_usec``) on the
autopilot's boot clock, in seconds. ``time_usec`` given as Unix time (PX4 and
newer ArduPilot GPS_RAW_INT) is mapped to boot time through SYSTEM_TIME; zero
(no fix yet) or clockless messages (VFR_HUD, AHRS, SENSOR_OFFSETS, HEARTBEAT, WIND,
AIRSPEED_AUTOCAL, EXTENDED_SYS_STATE) take the latest boot stamp plus the receive-time
difference. A reboot (the boot clock
jumping back by more than 1 s) is bridged: later sessions are shifted so that
time keeps running with the receive clock, and each reboot is listed in
``meta["reboots"]``. Every stream keeps the receive time as ``wall_time``.

Decoders: both read the file with pymavlink's ``ardupilotmega`` MAVLink 2 definitions
from the first byte on, so MAVLink 1 packets get their extension fields zero-padded;
those zeros are read as "not sent" (NaN before conversion). The fast decoder gives the
same FlightLog bit for bit (``tests/io/test_fast_path_readers.py``); the reader uses
pymavlink when it raises :class:`~fprlog.errors.FastPathUnsupported` (here: a file whose
last message has an id the dialect lacks, or whose last record cannot be located), and
always with ``TlogReader(decoder="pymavlink")`` or ``FPRLOG_DECODER=pymavlink``.
``meta["decoder"]`` says which one ran. Messages of ids the dialect lacks (UNKNOWN)
count in neither the senders nor the file span.

Only the main vehicle's messages are kept: the system and component of the
first HEARTBEAT whose autopilot is not MAV_AUTOPILOT_INVALID (ground stations,
radios). Other senders are counted in ``meta["other_sources"]``. Packets
pymavlink rejects (bad CRC, bad prefix, truncated) are counted in
``FlightLog.corrupt_packets`` and, where the apparent message id is a kept
stream's, in that stream's ``repairs.corrupt_packets``.
"""

from __future__ import annotations

import functools
import logging
import math
import pathlib
import re
import struct
from collections import Counter

import numpy as np

from fprlog.errors import FastPathUnsupported, LogFormatError
from fprlog.flightlog import FlightLog, Repairs, Stream
from fprlog.io._compass import (
    MGAUSS_PER_GAUSS, MOTOR_LOAD, ardupilot_calibration, ardupilot_state_index, load_at, mag_stream, motor_load_stream,
    px4_calibration, undo_ardupilot, undo_px4,
)
from fprlog.io._mavlink_common import (
    G0, RowBuffer, bias_columns, captured_output, decoder_choice, interpolate_at, make_stream,
    ned_velocity,
)
from fprlog.io._vehicle_state import VEHICLE_STATE, state_stream
from fprlog.io.vehicle import (
    family_from_params, parse_ardupilot_firmware, type_from_ardupilot, type_from_mav_type, vehicle_class,
)
from fprlog.rotations import quat2euler
from fprlog.timestamps import time_outliers

__all__ = ["TlogReader", "MESSAGE_FIELDS", "REBOOT_JUMP_S"]

_logger = logging.getLogger(__name__)

#: A boot clock going back by more than this (s) is taken as a reboot.
REBOOT_JUMP_S = 1.0
_STALE_S = 0.5  # a boot stamp older than this (receive time) no longer dates a clockless message
_EPOCH_US = 1e15  # time_usec above this (year 2001 on) is Unix time, not boot time
_MAV_AUTOPILOT_INVALID = 8
_MAV_AUTOPILOT_ARDUPILOTMEGA = 3
_MAV_AUTOPILOT_PX4 = 12
#: HIGHRES_IMU.fields_updated bits of xmag, ymag, zmag (HIGHRES_IMU_UPDATED_XMAG..)
_HIGHRES_MAG_BITS = 64 | 128 | 256
_AUTOPILOT_NAMES = {0: "generic", 3: "ardupilot", 12: "px4", 8: "invalid"}

_IMU_FIELDS = ("xacc", "yacc", "zacc", "xgyro", "ygyro", "zgyro")
_MAG_FIELDS = ("xmag", "ymag", "zmag")
_GPS_FIELDS = ("time_usec", "fix_type", "lat", "lon", "alt", "eph", "epv", "vel", "cog",
               "satellites_visible", "alt_ellipsoid", "h_acc", "v_acc", "vel_acc")

#: message type -> the numeric fields read from it (in order)
MESSAGE_FIELDS: dict[str, tuple[str, ...]] = {
    "RAW_IMU": ("time_usec",) + _IMU_FIELDS + ("temperature",) + _MAG_FIELDS,
    "SCALED_IMU": ("time_boot_ms",) + _IMU_FIELDS + ("temperature",) + _MAG_FIELDS,
    "SCALED_IMU2": ("time_boot_ms",) + _IMU_FIELDS + ("temperature",) + _MAG_FIELDS,
    "SCALED_IMU3": ("time_boot_ms",) + _IMU_FIELDS + ("temperature",) + _MAG_FIELDS,
    "HIGHRES_IMU": ("time_usec",) + _IMU_FIELDS + ("id", "temperature") + _MAG_FIELDS
                   + ("fields_updated",),
    "GPS_RAW_INT": _GPS_FIELDS,
    "GPS2_RAW": _GPS_FIELDS,
    "GLOBAL_POSITION_INT": ("time_boot_ms", "lat", "lon", "alt", "relative_alt", "vx", "vy", "vz"),
    "ATTITUDE": ("time_boot_ms", "roll", "pitch", "yaw"),
    "ATTITUDE_QUATERNION": ("time_boot_ms", "q1", "q2", "q3", "q4"),
    "VFR_HUD": ("airspeed", "throttle"),
    "SYS_STATUS": ("current_battery",),
    "HEARTBEAT": ("type", "autopilot", "base_mode"),
    "EXTENDED_SYS_STATE": ("landed_state",),
    "SYSTEM_TIME": ("time_unix_usec", "time_boot_ms"),
    "SENSOR_OFFSETS": ("gyro_cal_x", "gyro_cal_y", "gyro_cal_z",
                       "accel_cal_x", "accel_cal_y", "accel_cal_z",
                       "mag_ofs_x", "mag_ofs_y", "mag_ofs_z"),
    "AHRS": ("omegaIx", "omegaIy", "omegaIz"),
    "SCALED_PRESSURE": ("time_boot_ms", "press_abs", "press_diff", "temperature",
                        "temperature_press_diff"),
    "WIND": ("direction", "speed", "speed_z"),
    "AIRSPEED_AUTOCAL": ("diff_pressure", "EAS2TAS", "ratio"),
    "AOA_SSA": ("time_usec", "AOA", "SSA"),
}
_MSG_IDS = {"RAW_IMU": 27, "SCALED_IMU": 26, "SCALED_IMU2": 116, "SCALED_IMU3": 129,
            "HIGHRES_IMU": 105, "GPS_RAW_INT": 24, "GPS2_RAW": 124, "GLOBAL_POSITION_INT": 33,
            "ATTITUDE": 30, "ATTITUDE_QUATERNION": 31, "VFR_HUD": 74, "AHRS": 163,
            "SENSOR_OFFSETS": 150, "EXTENDED_SYS_STATE": 245, "SCALED_PRESSURE": 29,
            "WIND": 168, "AIRSPEED_AUTOCAL": 174, "AOA_SSA": 11020, "SYS_STATUS": 1}
_BOOT_MS_TYPES = ("SCALED_IMU", "SCALED_IMU2", "SCALED_IMU3", "GLOBAL_POSITION_INT",
                  "ATTITUDE", "ATTITUDE_QUATERNION", "SYSTEM_TIME")
_BAD_ID_RE = re.compile(r"msgID (\d+)")
_HEAD = ("idx", "wall", "sys", "comp")
_MAV_TYPE_GCS = 6
_MAV_MODE_FLAG_SAFETY_ARMED = 128
#: EXTENDED_SYS_STATE.landed_state (MAV_LANDED_STATE) -> landed
_LANDED = {1: 1.0, 2: 0.0, 3: 0.0, 4: 0.0}
#: ArduPilot's default ARSPD_RATIO (AP_Airspeed), for the press_diff check without the parameter
_ARSPD_RATIO_DEFAULT = 1.9936
#: airspeeds (m/s) above this check that SCALED_PRESSURE.press_diff is the airspeed sensor's
_PITOT_CHECK_MPS = 5.0
#: press_diff is not interpolated across a gap longer than this (s)
_PITOT_MAX_GAP_S = 2.0


class TlogReader:
    """Reader for MAVLink telemetry logs (see the module docstring for fields and units)."""

    name = "tlog"
    extensions = (".tlog",)

    def sniff(self, head: bytes) -> bool:
        """An 8-byte big-endian µs time stamp, then a MAVLink start byte; when the first
        packet fits in ``head``, the next record must start right after it."""
        if len(head) < 10 or head[8] not in (0xFE, 0xFD):
            return False
        (usec,) = struct.unpack(">Q", head[:8])
        plen = head[9] + (8 if head[8] == 0xFE else 12)
        if head[8] == 0xFD and len(head) > 10 and head[10] & 0x01:
            plen += 13  # signed MAVLink 2 packet
        nxt = 8 + plen
        if len(head) >= nxt + 9:
            return head[nxt + 8] in (0xFE, 0xFD)
        return 0 < usec < 2**62

    def __init__(self, decoder: str | None = None) -> None:
        self.decoder = decoder

    def read(self, path: pathlib.Path) -> FlightLog:
        """Read ``path`` (the message types in :data:`MESSAGE_FIELDS`) with the fast decoder,
        or pymavlink when it cannot (or ``decoder="pymavlink"`` / ``FPRLOG_DECODER=pymavlink``)."""
        raw = _scan(pathlib.Path(path), decoder_choice(self.decoder))
        return _build(pathlib.Path(path), raw)


class _Raw:
    """What one pass over the file collected."""

    def __init__(self) -> None:
        self.cols: dict[str, dict[str, np.ndarray]] = {}          # type -> _HEAD + fields
        self.text: list[tuple[int, int, int, str]] = []          # (sys, comp, idx, text)
        self.params: list[tuple[int, int, str, float]] = []      # (sys, comp, name, value)
        self.bad = 0
        self.bad_ids: Counter = Counter()
        self.sources: Counter = Counter()
        self.first_wall = math.nan
        self.last_wall = math.nan
        self.output = ""
        self.tail_bytes = 0   # bytes after the last whole packet that formed no packet
        self.decoder = "fast"


@functools.lru_cache(maxsize=1)
def _extensions() -> dict[str, frozenset[str]]:
    """Per type, the fields of :data:`MESSAGE_FIELDS` that are MAVLink 2 extensions (in the
    v20 dialect but not in the v10 one)."""
    from pymavlink.dialects.v10 import ardupilotmega as v10
    from pymavlink.dialects.v20 import ardupilotmega as v20

    out = {}
    for name, fields in MESSAGE_FIELDS.items():
        mid = getattr(v20, f"MAVLINK_MSG_ID_{name}")
        base = set(getattr(v10.mavlink_map.get(mid), "fieldnames", ()))
        out[name] = frozenset(f for f in fields if f not in base)
    return out


def _unsent_extensions(name: str, cols: dict[str, np.ndarray], v1: np.ndarray) -> None:
    """Extension fields of MAVLink 1 packets hold pymavlink's zero padding: NaN (not sent)."""
    for f in _extensions()[name]:
        cols[f][v1 & (cols[f] == 0)] = np.nan


def _scan(path: pathlib.Path, decoder: str) -> _Raw:
    if decoder == "fast":
        try:
            return _scan_fast(path)
        except FastPathUnsupported as exc:
            _logger.info("%s: fast decoder not used (%s); decoding with pymavlink", path, exc.reason)
    return _scan_pymavlink(path)


def _scan_fast(path: pathlib.Path) -> _Raw:
    """One :func:`~fprlog.io.fast.decode_tlog` pass: the same _Raw as :func:`_scan_pymavlink`."""
    from fprlog.io.fast import decode_tlog

    res = decode_tlog(path)      # every type: the senders and the file span count all messages
    raw = _Raw()
    raw.bad, raw.bad_ids = res.bad_data, Counter(res.bad_crc_ids)
    nan = np.full(0, np.nan)
    for name, fields in MESSAGE_FIELDS.items():
        a = res.messages.get(name)
        if a is None:
            raw.cols[name] = {k: nan for k in _HEAD + fields}
            continue
        cols = {"idx": a["_index"].astype(float), "wall": a["_timestamp"].copy(),
                "sys": a["_sysid"].astype(float), "comp": a["_compid"].astype(float)}
        for f in fields:
            cols[f] = a[f].astype(float) if f in a.dtype.names else np.full(len(a), np.nan)
        _unsent_extensions(name, cols, a["_version"] == 1)
        raw.cols[name] = cols
    if "STATUSTEXT" in res.messages:
        a = res.messages["STATUSTEXT"]
        raw.text = list(zip(a["_sysid"].tolist(), a["_compid"].tolist(), a["_index"].tolist(),
                            res.text("STATUSTEXT", "text")))
    if "PARAM_VALUE" in res.messages:
        a = res.messages["PARAM_VALUE"]
        raw.params = list(zip(a["_sysid"].tolist(), a["_compid"].tolist(),
                              res.text("PARAM_VALUE", "param_id"),
                              a["param_value"].astype(float).tolist()))
    _fast_sources(raw, res)
    raw.tail_bytes = _fast_tail(path, res)
    return raw


def _fast_sources(raw: _Raw, res) -> None:
    """Senders (in order of first message), first and last receive time, from every type."""
    arrays = [a for a in res.messages.values() if len(a)]
    if not arrays:
        return
    idx = np.concatenate([a["_index"] for a in arrays])
    key = np.concatenate([a["_sysid"].astype(np.int64) * 256 + a["_compid"] for a in arrays])
    wall = np.concatenate([a["_timestamp"] for a in arrays])
    keys, first, n = np.unique(key, return_index=True, return_counts=True)
    for i in np.argsort(idx[first], kind="stable"):
        raw.sources[(int(keys[i]) // 256, int(keys[i]) % 256)] = int(n[i])
    raw.first_wall, raw.last_wall = float(wall[np.argmin(idx)]), float(wall[np.argmax(idx)])


def _fast_tail(path: pathlib.Path, res) -> int:
    """Bytes after the end of the last message when it was a good one (what pymavlink's file
    position says in :func:`_scan_pymavlink`), found from that message's record near the end."""
    last = res.total_messages - 1
    if last < 0:
        return res.size
    if len(res.events) and int(res.events["index"][-1]) == last:
        return 0
    name = next((n for n, a in res.messages.items() if len(a) and a["_index"][-1] == last), None)
    if name is None:
        raise FastPathUnsupported("the file ends with a message of an id the dialect lacks", path)
    end = _record_end(path, res.size, res.messages[name][-1], res.layouts[name])
    if end is None:
        raise FastPathUnsupported("the end of the last good message could not be located", path)
    return res.size - end


def _record_end(path: pathlib.Path, size: int, row, layout) -> int | None:
    """File offset just after the record (stamp + packet) of the decoded message ``row``, or
    None when the packet is not stored right after its stamp, or may have been followed by
    bytes pymavlink read ahead (a MAVLink 1 packet shorter than 12 bytes)."""
    n = min(size, 4096)    # a record and the part of one after it: < 600 bytes
    with path.open("rb") as f:
        f.seek(size - n)
        tail = f.read(n)
    v2 = int(row["_version"]) == 2
    head = struct.pack(">Q", int(row["_time_us"])) + (b"\xfd" if v2 else b"\xfe")
    want = (int(row["_seq"]), int(row["_sysid"]), int(row["_compid"]), layout.msgid)
    p = tail.rfind(head)
    while p >= 0:     # several messages may share a stamp: the last one that is this message
        end = _packet_end(tail, p + 8, v2, want, layout.crc_extra)
        if end is not None:
            return size - n + end
        p = tail.rfind(head, 0, p)
    return None


def _packet_end(buf: bytes, q: int, v2: bool, want: tuple, crc_extra: int) -> int | None:
    """End of the MAVLink packet at ``buf[q]`` if it is whole, has header ``want`` (seq,
    sysid, compid, msgid) and a good CRC; else None."""
    from pymavlink.generator.mavcrc import x25crc

    if q + 12 > len(buf):
        return None
    # marker, length, [incompat, compat,] seq, sysid, compid, msgid (3 bytes in MAVLink 2)
    sig = 13 if v2 and buf[q + 2] & 1 else 0
    plen = buf[q + 1] + (12 if v2 else 8) + sig
    if q + plen > len(buf) or (not v2 and plen < 12):
        return None
    if v2:
        got = tuple(buf[q + 4:q + 7]) + (int.from_bytes(buf[q + 7:q + 10], "little"),)
    else:
        got = tuple(buf[q + 2:q + 6])
    if got != want:
        return None
    crc = x25crc(buf[q + 1:q + plen - sig - 2])
    crc.accumulate(bytes([crc_extra]))
    if crc.crc != int.from_bytes(buf[q + plen - sig - 2:q + plen - sig], "little"):
        return None
    return q + plen


def _scan_pymavlink(path: pathlib.Path) -> _Raw:
    from pymavlink import mavutil
    from pymavlink.dialects.v20 import ardupilotmega as v20

    raw = _Raw()
    raw.decoder = "pymavlink"
    rows = {t: RowBuffer(_HEAD + f) for t, f in MESSAGE_FIELDS.items()}
    ext = _extensions()
    wanted = set(MESSAGE_FIELDS) | {"STATUSTEXT", "PARAM_VALUE"}
    nan = math.nan
    with captured_output() as out:
        # mavlogfile directly: mavlink_connection would pick DFReader for a tlog named .bin
        conn = mavutil.mavlogfile(str(path), robust_parsing=True)
        # the v20 dialect from the first byte on: mavlogfile keeps v10 definitions until it
        # first sees a MAVLink 2 packet in the process, which would make results depend on it
        conn.mav = v20.MAVLink(conn)
        conn.mav.robust_parsing = True
        conn.first_byte = False
        try:
            idx, good_end, bad_since_good = -1, 0, False
            while True:
                # every message is decoded anyway; filtering here keeps the tail check exact
                msg = conn.recv_msg()
                if msg is None:
                    break
                idx += 1
                mtype = msg.get_type()
                wall = float(msg._timestamp)
                if mtype == "BAD_DATA":
                    raw.bad += 1
                    bad_since_good = True
                    m = _BAD_ID_RE.search(str(getattr(msg, "reason", "")))
                    if m:
                        raw.bad_ids[int(m.group(1))] += 1
                    continue
                good_end, bad_since_good = conn.f.tell(), False
                if mtype.startswith("UNKNOWN_"):
                    continue
                if raw.first_wall != raw.first_wall:
                    raw.first_wall = wall
                raw.last_wall = wall
                src = (msg.get_srcSystem(), msg.get_srcComponent())
                raw.sources[src] += 1
                if mtype not in wanted:
                    continue
                if mtype == "STATUSTEXT":
                    raw.text.append((src[0], src[1], idx, str(msg.text)))
                elif mtype == "PARAM_VALUE":
                    raw.params.append((src[0], src[1], str(msg.param_id), float(msg.param_value)))
                else:
                    v1 = msg.get_msgbuf()[0] == 0xFE
                    values = tuple(getattr(msg, f, nan) for f in MESSAGE_FIELDS[mtype])
                    if v1 and ext[mtype]:
                        values = tuple(nan if f in ext[mtype] and v == 0 else v
                                       for f, v in zip(MESSAGE_FIELDS[mtype], values))
                    rows[mtype].append((idx, wall) + src + values)
            if not bad_since_good:
                raw.tail_bytes = conn.filesize - good_end
        finally:
            conn.close()
    raw.output = out.getvalue()
    raw.cols = {t: buf.arrays() for t, buf in rows.items()}
    return raw


def _main_source(raw: _Raw, path: pathlib.Path) -> tuple[int, int, int, int]:
    """(system, component, MAV_TYPE, MAV_AUTOPILOT) of the first autopilot HEARTBEAT."""
    hb = raw.cols["HEARTBEAT"]
    for s, c, mtype, autopilot in zip(hb["sys"], hb["comp"], hb["type"], hb["autopilot"]):
        if int(autopilot) != _MAV_AUTOPILOT_INVALID:
            return int(s), int(c), int(mtype), int(autopilot)
    if raw.sources:
        (s, c), _ = raw.sources.most_common(1)[0]
        _logger.warning("%s: no autopilot HEARTBEAT; using the busiest sender %d:%d", path, s, c)
        return s, c, 0, -1
    raise LogFormatError("no MAVLink messages could be decoded", path)


def _is_reboot(boot: np.ndarray, wall: np.ndarray, i: int, before: float,
               wall_before: float, window_s: float = 5.0) -> bool:
    """Tell a reboot from a burst of late packets after the boot clock fell back at ``i``.

    Over the next ``window_s`` of receive time, a new boot session follows the line
    ``boot[i] + dwall``; late packets are followed by stamps on the old line
    ``before + dwall``. The line the following stamps sit closer to wins.
    """
    j = i + 1 + np.flatnonzero(wall[i + 1:i + 400] - wall[i] <= window_s)
    if len(j) == 0:
        return True
    new = np.abs(boot[j] - (boot[i] + wall[j] - wall[i]))
    old = np.abs(boot[j] - (before + wall[j] - wall_before))
    return bool(np.median(new) < np.median(old))


def _continuous_loop(boot: np.ndarray, wall: np.ndarray, idx: np.ndarray, odd: np.ndarray
                     ) -> tuple[np.ndarray, list[float], list[float], list[dict]]:
    """:func:`_continuous` one sample at a time: the reference, used for non-finite stamps."""
    starts, offsets, reboots = [0.0], [0.0], []
    cont = np.empty(len(boot))
    off, bmax, wmax, last_t, last_wall = 0.0, -np.inf, np.nan, None, None
    for i, b in enumerate(boot):
        if odd[i]:
            cont[i] = b + off
            continue
        if (last_t is not None and bmax - b > REBOOT_JUMP_S
                and _is_reboot(boot, wall, i, bmax, wmax)):
            off = last_t + max(0.0, wall[i] - last_wall) - b
            starts.append(float(idx[i]))
            offsets.append(off)
            reboots.append({"time_s": float(b + off), "wall_time": float(wall[i]),
                            "boot_clock_before_s": float(bmax)})
            bmax = -np.inf
        if b > bmax:
            bmax, wmax = b, wall[i]
        cont[i] = b + off
        if last_t is None or cont[i] >= last_t:
            last_t, last_wall = cont[i], wall[i]
    return cont, starts, offsets, reboots


def _continuous(boot: np.ndarray, wall: np.ndarray, idx: np.ndarray, odd: np.ndarray
                ) -> tuple[np.ndarray, list[float], list[float], list[dict]]:
    """Boot stamps (in file order) onto one continuous base, bridging reboots.

    A stamp more than :data:`REBOOT_JUMP_S` below the highest one since the last reboot
    is a reboot when :func:`_is_reboot` says so; from it on the stamps are shifted to
    continue from the latest continuous time (plus the receive time since). ``odd``
    stamps (outliers) take part in nothing and are shifted by the offset of their
    session. Returns the continuous stamps and the sessions' first ``idx``, offsets
    and reboot records. Whole arrays at a time between reboots; the result is
    :func:`_continuous_loop`'s, value for value.
    """
    if len(boot) == 0 or not (np.isfinite(boot).all() and np.isfinite(wall).all()):
        return _continuous_loop(boot, wall, idx, odd)
    starts, offsets, reboots = [0.0], [0.0], []
    good = np.flatnonzero(~odd)
    bg, wg = boot[good], wall[good]
    cg = np.empty(len(good))
    off, seg, at = 0.0, 0, []          # at: positions in ``good`` where a session starts
    while seg < len(good):
        b = bg[seg:]
        run = np.maximum.accumulate(b)
        before = np.concatenate(([-np.inf], run[:-1]))     # highest stamp so far this session
        first = np.maximum.accumulate(np.where(b > before, np.arange(len(b)), 0))
        end = len(b)
        for c in np.flatnonzero(before - b > REBOOT_JUMP_S):
            i = int(good[seg + c])
            if _is_reboot(boot, wall, i, before[c], wg[seg + first[c - 1]]):
                end = int(c)
                break
        cg[seg:seg + end] = b[:end] + off
        if end == len(b):
            break
        p = seg + end                   # the reboot, as a position in ``good``
        done = cg[:p]
        ahead = np.flatnonzero(done >= np.concatenate(([-np.inf],
                                                       np.maximum.accumulate(done)[:-1])))
        last_t, last_wall = done[ahead[-1]], wg[ahead[-1]]
        i = int(good[p])
        off = last_t + max(0.0, wall[i] - last_wall) - boot[i]
        starts.append(float(idx[i]))
        offsets.append(off)
        reboots.append({"time_s": float(boot[i] + off), "wall_time": float(wall[i]),
                        "boot_clock_before_s": float(before[end])})
        at.append(i)
        seg = p
    cont = np.empty(len(boot))
    cont[good] = cg
    bad = np.flatnonzero(odd)
    cont[bad] = boot[bad] + np.asarray(offsets)[np.searchsorted(np.asarray(at, np.int64), bad,
                                                                side="right")]
    return cont, starts, offsets, reboots


class _Clock:
    """Maps message clocks onto one continuous boot-clock base (s), bridging reboots."""

    def __init__(self, idx: np.ndarray, wall: np.ndarray, boot: np.ndarray,
                 unix_idx: np.ndarray, unix_minus_boot: np.ndarray) -> None:
        order = np.argsort(idx, kind="stable")
        self.idx, self.wall, boot = idx[order], wall[order], boot[order]
        # a lone stamp far ahead (a damaged packet that passed its CRC) is no reboot
        odd = time_outliers(boot, REBOOT_JUMP_S)
        cont, self.starts, self.offsets, self.reboots = _continuous(boot, self.wall, self.idx,
                                                                    odd)
        if odd.any() and not odd.all():   # outliers date nothing: they take a neighbour's time
            good = np.flatnonzero(~odd)
            cont[odd] = cont[good[np.clip(np.searchsorted(good, np.flatnonzero(odd)) - 1, 0, None)]]
        self.cont = cont
        n = np.arange(len(cont))
        ahead = cont >= np.maximum.accumulate(cont) if len(cont) else np.ones(0, bool)
        self.lead = np.maximum.accumulate(np.where(ahead, n, 0)) if len(cont) else n
        self.starts_a = np.asarray(self.starts)
        self.offsets_a = np.asarray(self.offsets)
        self.unix_idx, self.unix_minus_boot = unix_idx, unix_minus_boot

    def _session(self, idx: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.starts_a, idx, side="right") - 1, 0, None)

    def _session_offset(self, idx: np.ndarray) -> np.ndarray:
        return self.offsets_a[self._session(idx)]

    def boot(self, idx: np.ndarray, boot_s: np.ndarray) -> np.ndarray:
        """Own boot-clock stamps (s) onto the continuous base."""
        return boot_s + self._session_offset(idx)

    def from_wall(self, idx: np.ndarray, wall: np.ndarray) -> np.ndarray:
        """Clockless samples: dated by the boot stamp of the nearest stamped message.

        Autopilots send clockless messages (VFR_HUD, AHRS) in the same bursts as
        stamped ones, so the stamp of the nearest (in receive time) stamped message
        before or after it in the file dates it to within the burst. When both are
        more than ``_STALE_S`` away, the receive time since the last stamp is added.
        """
        if len(self.cont) == 0:
            return wall - wall[0] if len(wall) else wall
        j = np.searchsorted(self.idx, idx, side="right") - 1
        jp = self.lead[np.clip(j, 0, None)]
        jn = np.clip(j + 1, 0, len(self.cont) - 1)
        d_prev = np.where(j >= 0, wall - self.wall[jp], np.inf)
        d_next = np.where(j + 1 < len(self.cont), self.wall[jn] - wall, np.inf)
        t_prev = self.cont[jp] + np.where(d_prev > _STALE_S, d_prev, 0.0)
        t_next = np.where(j >= 0, np.maximum(self.cont[jn], self.cont[jp]), self.cont[jn])
        t_next = t_next - np.where(d_next > _STALE_S, d_next, 0.0)
        return np.where(d_next < d_prev, t_next, t_prev)

    def from_unix(self, idx: np.ndarray, unix_s: np.ndarray, wall: np.ndarray) -> np.ndarray:
        """Unix-time stamps (s) through the latest SYSTEM_TIME offset; receive time without one."""
        if len(self.unix_idx) == 0:
            return self.from_wall(idx, wall)
        j = np.clip(np.searchsorted(self.unix_idx, idx, side="right") - 1, 0, None)
        return unix_s - self.unix_minus_boot[j] + self._session_offset(idx)

    def any_clock(self, idx: np.ndarray, usec: np.ndarray, wall: np.ndarray) -> np.ndarray:
        """``time_usec`` that may be boot time, Unix time, or 0 (unknown)."""
        t = self.from_wall(idx, wall)
        boot = (usec > 0) & (usec < _EPOCH_US)
        unix = usec >= _EPOCH_US
        t[boot] = self.boot(idx[boot], usec[boot] * 1e-6)
        t[unix] = self.from_unix(idx[unix], usec[unix] * 1e-6, wall[unix])
        return t


def _select(a: dict[str, np.ndarray], sysid: int, comp: int) -> dict[str, np.ndarray]:
    keep = (a["sys"] == sysid) & (a["comp"] == comp)
    return {k: v[keep] for k, v in a.items()}


def _make_clock(d: dict[str, dict[str, np.ndarray]]) -> _Clock:
    idx, wall, boot = [], [], []
    for t in _BOOT_MS_TYPES:
        a = d[t]
        idx.append(a["idx"]), wall.append(a["wall"]), boot.append(a["time_boot_ms"] * 1e-3)
    for t in ("RAW_IMU", "HIGHRES_IMU"):
        a = d[t]
        ok = (a["time_usec"] > 0) & (a["time_usec"] < _EPOCH_US)
        idx.append(a["idx"][ok]), wall.append(a["wall"][ok]), boot.append(a["time_usec"][ok] * 1e-6)
    st = d["SYSTEM_TIME"]
    ok = st["time_unix_usec"] > 0
    return _Clock(np.concatenate(idx), np.concatenate(wall), np.concatenate(boot),
                  st["idx"][ok], st["time_unix_usec"][ok] * 1e-6 - st["time_boot_ms"][ok] * 1e-3)


def _repairs(raw: _Raw, mtype: str) -> Repairs:
    r = Repairs()
    n = raw.bad_ids.get(_MSG_IDS.get(mtype, -1), 0)
    if n:
        r.corrupt_packets = n
        r.notes.append(f"{n} {mtype} packets failed their CRC")
    return r


def _add_temperature(cols: dict[str, np.ndarray], raw: np.ndarray, scale: float,
                     zero_unsent: bool) -> None:
    """``cols["temperature"]`` (degC) from ``raw`` * ``scale`` when any message sent one;
    0 is "not sent" in the centi-degree fields (NaN)."""
    t = np.asarray(raw, dtype=np.float64) * scale
    if zero_unsent:
        t = np.where(raw == 0, np.nan, t)
    if np.isfinite(t).any():
        cols["temperature"] = t


def _vehicle_state(d, clock: _Clock) -> Stream | None:
    """extra["vehicle_state"] from the main vehicle's HEARTBEAT and EXTENDED_SYS_STATE."""
    hb, ess = d["HEARTBEAT"], d["EXTENDED_SYS_STATE"]
    ok = (hb["type"] != _MAV_TYPE_GCS) & (hb["autopilot"] != _MAV_AUTOPILOT_INVALID) \
        & np.isfinite(hb["base_mode"])
    mode = np.nan_to_num(hb["base_mode"][ok]).astype(np.int64)
    armed = np.where(mode & _MAV_MODE_FLAG_SAFETY_ARMED, 1.0, 0.0)
    state = np.nan_to_num(ess["landed_state"], nan=0.0).astype(np.int64)
    landed = np.array([_LANDED.get(int(v), np.nan) for v in state])
    idx = np.concatenate([hb["idx"][ok], ess["idx"]])
    if not len(idx):
        return None
    wall = np.concatenate([hb["wall"][ok], ess["wall"]])
    order = np.argsort(idx, kind="stable")
    idx, wall = idx[order], wall[order]
    a = np.concatenate([armed, np.full(len(state), np.nan)])[order]
    g = np.concatenate([np.full(len(armed), np.nan), landed])[order]
    used = "+".join(n for n, k in (("HEARTBEAT", len(armed)), ("EXTENDED_SYS_STATE", len(state))) if k)
    return state_stream(clock.from_wall(idx, wall), a, g, source=used, carry={"wall_time": wall},
                        notes={"time_source": "receive",
                               "armed": "HEARTBEAT.base_mode & MAV_MODE_FLAG_SAFETY_ARMED"})


def _motor_load(d, clock: _Clock, raw: _Raw) -> Stream | None:
    """extra["motor_load"]: VFR_HUD.throttle (%) / 100 -> throttle, SYS_STATUS.current_battery
    (cA, -1 = not measured) / 100 -> current (A), interpolated onto the VFR_HUD times; the
    SYS_STATUS times when there is no VFR_HUD. Both messages are clockless: receive time."""
    hud, st = d["VFR_HUD"], d["SYS_STATUS"]
    t_st = clock.from_wall(st["idx"], st["wall"])
    amps = np.where(st["current_battery"] < 0, np.nan, st["current_battery"] * 1e-2)
    if len(hud["idx"]):
        t = clock.from_wall(hud["idx"], hud["wall"])
        cols = {"throttle": hud["throttle"] * 1e-2,
                "current": interpolate_at(t, t_st, amps, 2.0) if len(t_st) else np.full(len(t), np.nan)}
        source = "VFR_HUD" + ("+SYS_STATUS" if np.isfinite(cols["current"]).any() else "")
    else:
        t, cols, source = t_st, {"current": amps}, "SYS_STATUS"
    return motor_load_stream(t, cols, source=source,
                             notes={"time_source": "receive",
                                    "what": "throttle: VFR_HUD.throttle / 100; current: "
                                            "SYS_STATUS.current_battery (A)"})


def _mag_streams(d, clock: _Clock, raw: _Raw, autopilot: int, params: dict[str, float],
                 load: Stream | None, notes: list[str]) -> list[Stream]:
    """One ``mag`` stream per compass: RAW_IMU or SCALED_IMU (compass 0), SCALED_IMU2 (1),
    SCALED_IMU3 (2) xmag.. (mGauss), HIGHRES_IMU xmag.. (gauss, instance by ``id``; only the
    samples whose fields_updated marks the compass, when it marks any), the longest per
    instance; the autopilot's correction undone (:mod:`fprlog.io._compass`)."""
    found: list[Stream] = []
    for mtype, inst, tfield in (("RAW_IMU", 0, "time_usec"), ("SCALED_IMU", 0, "time_boot_ms"),
                                ("SCALED_IMU2", 1, "time_boot_ms"),
                                ("SCALED_IMU3", 2, "time_boot_ms")):
        a = d[mtype]
        if not len(a["idx"]) or (mtype == "RAW_IMU" and autopilot != _MAV_AUTOPILOT_ARDUPILOTMEGA):
            continue
        t = (clock.boot(a["idx"], a["time_boot_ms"] * 1e-3) if tfield == "time_boot_ms"
             else clock.any_clock(a["idx"], a["time_usec"], a["wall"]))
        logged = np.column_stack([a[f] for f in _MAG_FIELDS])
        s = _mag_one(t, logged, "mGauss", mtype, inst, autopilot, params, load, raw, a["wall"])
        if s is not None:
            found.append(s)
    a = d["HIGHRES_IMU"]
    if len(a["idx"]):
        fu = np.nan_to_num(a["fields_updated"], nan=0.0).astype(np.int64)
        marked = (fu & _HIGHRES_MAG_BITS) != 0
        ids = np.nan_to_num(a["id"], nan=0.0).astype(int)
        for inst in np.unique(ids):
            m = (ids == inst) & (marked if marked.any() else True)
            t = clock.any_clock(a["idx"][m], a["time_usec"][m], a["wall"][m])
            logged = np.column_stack([a[f][m] for f in _MAG_FIELDS]) * MGAUSS_PER_GAUSS
            s = _mag_one(t, logged, "gauss", "HIGHRES_IMU", int(inst), autopilot, params, load,
                         raw, a["wall"][m])
            if s is not None:
                s.notes["samples_not_updated"] = int(((ids == inst) & ~m).sum())
                found.append(s)
    chosen: dict[int, Stream] = {}
    for s in sorted(found, key=lambda s: (s.instance, -len(s))):
        chosen.setdefault(s.instance, s)
    for s in found:
        if chosen[s.instance] is not s:
            notes.append(f"compass {s.instance}: {s.source} not used ({chosen[s.instance].source} "
                         "has more samples)")
    return [chosen[i] for i in sorted(chosen)]


def _mag_one(t: np.ndarray, logged: np.ndarray, units: str, mtype: str, inst: int,
             autopilot: int, params: dict[str, float], load: Stream | None, raw: _Raw,
             wall: np.ndarray) -> Stream | None:
    """The raw field of one message's compass (``logged`` in mGauss) with the calibration in
    effect undone: ArduPilot's COMPASS_* (the motor term from the motor-load stream) or PX4's
    CAL_MAG{n}_*; as logged when the log holds no such parameters."""
    notes: dict = {"logged_units": units}
    field = logged
    if autopilot == _MAV_AUTOPILOT_ARDUPILOTMEGA:
        state = ardupilot_state_index(params, inst)
        cal = ardupilot_calibration(params, state)
        if state != inst:
            notes["parameter_set"] = state
        if cal:
            field, why = undo_ardupilot(logged, cal, state, load=load_at(load, t))
            notes["undo_notes"] = why
            if inst == 0 and params.get("COMPASS_PMOT_EN", 0) > 0:
                why.append("per-motor compensation (COMPASS_PMOT_EN 1) not undone")
        notes["correction"] = "ArduPilot: corrected = M (s (raw + OFS)) + MOT * thr_or_current"
    elif autopilot == _MAV_AUTOPILOT_PX4:
        cal = px4_calibration(params, inst)
        if cal:
            field = undo_px4(logged, cal, inst)
        notes["correction"] = "PX4: corrected = S (raw - OFF)"
    else:
        cal = {}
        notes["correction"] = "unknown autopilot: taken as logged"
    notes["calibration_in_effect"] = cal
    notes["undone"] = bool(cal) and autopilot in (_MAV_AUTOPILOT_ARDUPILOTMEGA, _MAV_AUTOPILOT_PX4)
    if not cal:
        notes["undo_notes"] = ["the log holds no compass calibration parameters: the field is "
                               "taken as raw"]
    return mag_stream(t, field, source=mtype, instance=inst, logged=logged,
                      int16=units == "mGauss", repairs=_repairs(raw, mtype), notes=notes,
                      carry={"wall_time": wall})


def _imu_streams(d, clock: _Clock, raw: _Raw, ardupilot: bool,
                 notes: list[str]) -> tuple[list[Stream], list[Stream]]:
    """(one stream per instance, the other candidates) from RAW/SCALED/HIGHRES_IMU."""
    candidates: list[tuple[int, int, Stream]] = []   # (instance, preference, stream)
    mg = G0 * 1e-3
    specs = [("RAW_IMU", 0, 1, "time_usec", mg, 1e-3), ("SCALED_IMU", 0, 2, "time_boot_ms", mg, 1e-3),
             ("SCALED_IMU2", 1, 2, "time_boot_ms", mg, 1e-3),
             ("SCALED_IMU3", 2, 2, "time_boot_ms", mg, 1e-3)]
    for mtype, inst, pref, tfield, acc_k, gyr_k in specs:
        a = d[mtype]
        if not len(a["idx"]):
            continue
        if mtype == "RAW_IMU" and not ardupilot:
            notes.append("RAW_IMU skipped: outside ArduPilot it holds raw sensor counts")
            continue
        if tfield == "time_boot_ms":
            t = clock.boot(a["idx"], a["time_boot_ms"] * 1e-3)
        else:
            t = clock.any_clock(a["idx"], a["time_usec"], a["wall"])
        cols = {"gyro_x": a["xgyro"] * gyr_k, "gyro_y": a["ygyro"] * gyr_k, "gyro_z": a["zgyro"] * gyr_k,
                "accel_x": a["xacc"] * acc_k, "accel_y": a["yacc"] * acc_k, "accel_z": a["zacc"] * acc_k,
                "wall_time": a["wall"]}
        _add_temperature(cols, a["temperature"], 1e-2, zero_unsent=True)
        unit = "milli-g and mrad/s"
        candidates.append((inst, pref, make_stream("imu", t, cols, source=mtype, instance=inst,
                                                   repairs=_repairs(raw, mtype),
                                                   notes={"source_units": unit}), ))
    a = d["HIGHRES_IMU"]
    if len(a["idx"]):
        ids = np.nan_to_num(a["id"], nan=0.0).astype(int)
        for inst in np.unique(ids):
            m = ids == inst
            t = clock.any_clock(a["idx"][m], a["time_usec"][m], a["wall"][m])
            cols = {"gyro_x": a["xgyro"][m], "gyro_y": a["ygyro"][m], "gyro_z": a["zgyro"][m],
                    "accel_x": a["xacc"][m], "accel_y": a["yacc"][m], "accel_z": a["zacc"][m],
                    "wall_time": a["wall"][m]}
            _add_temperature(cols, a["temperature"][m], 1.0, zero_unsent=False)
            candidates.append((int(inst), 0, make_stream(
                "imu", t, cols, source="HIGHRES_IMU", instance=int(inst),
                repairs=_repairs(raw, "HIGHRES_IMU"), notes={"source_units": "m/s^2 and rad/s"})))
    chosen: dict[int, Stream] = {}
    for inst, _, s in sorted(candidates, key=lambda c: (c[0], -len(c[2]), c[1])):
        chosen.setdefault(inst, s)
    return [chosen[i] for i in sorted(chosen)], [s for _, _, s in candidates
                                                 if chosen.get(s.instance) is not s]


def _gps_stream(a, clock: _Clock, raw: _Raw, mtype: str, inst: int) -> Stream:
    t = clock.any_clock(a["idx"], a["time_usec"], a["wall"])

    def known(x, scale):
        x = np.asarray(x, dtype=np.float64)
        return np.where((x > 0) & (x < 65535) & np.isfinite(x), x * scale, np.nan)

    vel = np.where(a["vel"] < 65535, a["vel"] * 1e-2, np.nan)
    cog = np.where(a["cog"] < 65535, a["cog"] * 1e-2, np.nan)
    vn, ve = ned_velocity(vel, cog)
    ell = np.nan_to_num(a["alt_ellipsoid"], nan=0.0)
    fix = a["fix_type"]
    use_ell = bool(np.any(fix >= 3)) and bool(np.all(ell[fix >= 3] != 0))
    height = ell * 1e-3 if use_ell else a["alt"] * 1e-3
    h_acc = np.where((a["h_acc"] > 0) & (a["h_acc"] < 2**32 - 1), a["h_acc"] * 1e-3, np.nan)
    v_acc = np.where((a["v_acc"] > 0) & (a["v_acc"] < 2**32 - 1), a["v_acc"] * 1e-3, np.nan)
    s_acc = np.where((a["vel_acc"] > 0) & (a["vel_acc"] < 2**32 - 1), a["vel_acc"] * 1e-3, np.nan)
    cols = {"lat": a["lat"] * 1e-7, "lon": a["lon"] * 1e-7, "height": height,
            "vel_n": vn, "vel_e": ve, "vel_d": np.full(len(t), np.nan),
            "fix_type": fix.astype(np.int64), "satellites": a["satellites_visible"].astype(np.int64),
            "h_acc": h_acc, "v_acc": v_acc, "s_acc": s_acc,
            "hdop": known(a["eph"], 1e-2), "vdop": known(a["epv"], 1e-2), "wall_time": a["wall"]}
    usec = a["time_usec"]
    clock_kind = ("unix" if np.any(usec >= _EPOCH_US) else "boot") if np.any(usec > 0) else "receive"
    notes = {"height_datum": "ellipsoid" if use_ell else "msl", "time_source": clock_kind,
             "samples_without_own_time": int(np.sum(usec <= 0))}
    return make_stream("gps", t, cols, source=mtype, instance=inst,
                       repairs=_repairs(raw, mtype), notes=notes)


def _attitude(d, clock: _Clock, raw: _Raw) -> Stream | None:
    a = d["ATTITUDE"]
    if len(a["idx"]):
        t = clock.boot(a["idx"], a["time_boot_ms"] * 1e-3)
        cols = {"roll": a["roll"], "pitch": a["pitch"], "yaw": a["yaw"], "wall_time": a["wall"]}
        return make_stream("attitude", t, cols, source="ATTITUDE", repairs=_repairs(raw, "ATTITUDE"))
    a = d["ATTITUDE_QUATERNION"]
    if len(a["idx"]):
        t = clock.boot(a["idx"], a["time_boot_ms"] * 1e-3)
        rpy = quat2euler(np.column_stack([a["q1"], a["q2"], a["q3"], a["q4"]]))
        cols = {"roll": rpy[:, 0], "pitch": rpy[:, 1], "yaw": rpy[:, 2], "wall_time": a["wall"]}
        return make_stream("attitude", t, cols, source="ATTITUDE_QUATERNION",
                           repairs=_repairs(raw, "ATTITUDE_QUATERNION"))
    return None


def _barometer(d, clock: _Clock, raw: _Raw) -> Stream | None:
    """extra["barometer"] from SCALED_PRESSURE: press_abs hPa -> pressure Pa, temperature
    cdegC -> degC."""
    a = d["SCALED_PRESSURE"]
    if not len(a["idx"]):
        return None
    t = clock.boot(a["idx"], a["time_boot_ms"] * 1e-3)
    cols = {"pressure": a["press_abs"] * 100.0, "temperature": a["temperature"] * 1e-2,
            "wall_time": a["wall"]}
    return make_stream("barometer", t, cols, source="SCALED_PRESSURE",
                       repairs=_repairs(raw, "SCALED_PRESSURE"))


def _add_pitot_pressure(air: Stream, a: dict[str, np.ndarray], clock: _Clock,
                        params: dict[str, float], notes: dict) -> None:
    """SCALED_PRESSURE.press_diff (hPa) as the airspeed stream's ``diff_pressure`` (Pa) and
    temperature_press_diff (cdegC, 0 = not sent) as its ``temperature`` (degC), interpolated
    onto the VFR_HUD times, when press_diff is the airspeed sensor's; the reason is put in
    the barometer's ``notes["press_diff"]`` either way.

    ArduPilot sends its airspeed sensor's pressure there (``GCS_MAVLINK::
    send_scaled_pressure_instance``: ``airspeed->get_differential_pressure() * 0.01f``), but
    older firmware (ArduCopter 3.x, ArduPlane 2.x, GCS_Common until AP_Airspeed was a
    singleton) sent the barometer's pressure minus its ground pressure. So the column is
    kept only where an airspeed sensor is configured or not ruled out (ARSPD_TYPE /
    ARSPD_ENABLE not 0) and the indicated airspeed agrees with it:
    ``VFR_HUD.airspeed^2 / (ARSPD_RATIO * press_diff)`` (1 for ArduPilot's
    ``airspeed = sqrt(ratio * pressure)``) has a median in [0.5, 2] over the samples above
    :data:`_PITOT_CHECK_MPS`."""
    t = clock.boot(a["idx"], a["time_boot_ms"] * 1e-3)
    dp = interpolate_at(air.time, t, a["press_diff"] * 100.0, _PITOT_MAX_GAP_S)
    sensor = params.get("ARSPD_TYPE", params.get("ARSPD_ENABLE"))
    ratio = params.get("ARSPD_RATIO", _ARSPD_RATIO_DEFAULT)
    v = np.asarray(air["airspeed"], dtype=np.float64)
    fast = (v >= _PITOT_CHECK_MPS) & np.isfinite(dp) & (dp > 0)
    agree = np.median(v[fast] ** 2 / (ratio * dp[fast])) if fast.sum() >= 10 else np.nan
    if sensor is not None and sensor <= 0:
        notes["press_diff"] = "not used: no airspeed sensor configured (ARSPD_TYPE 0)"
    elif not 0.5 <= agree <= 2.0:
        notes["press_diff"] = ("not used: not the airspeed sensor's (VFR_HUD airspeed^2 / "
                               f"(ARSPD_RATIO * press_diff) median {agree:.3g}, over "
                               f"{int(fast.sum())} samples above {_PITOT_CHECK_MPS:g} m/s)")
    else:
        air.columns["diff_pressure"] = dp
        tp = np.where(a["temperature_press_diff"] == 0, np.nan, a["temperature_press_diff"] * 1e-2)
        if np.isfinite(tp).any():
            air.columns["temperature"] = interpolate_at(air.time, t, tp, _PITOT_MAX_GAP_S)
        notes["press_diff"] = "the airspeed sensor's: the airspeed stream's diff_pressure"
        air.notes["diff_pressure_source"] = ("SCALED_PRESSURE.press_diff interpolated onto the "
                                             f"VFR_HUD times (airspeed^2 / (ratio * pressure) "
                                             f"median {agree:.3g})")


def _wind(d, clock: _Clock, raw: _Raw, ardupilot: bool) -> Stream | None:
    """extra["onboard_wind"] from WIND: the direction the wind comes FROM (deg) and its speed
    -> wind_n, wind_e (m/s), the NED components of the air's velocity over the ground.

    ArduPilot sends ``degrees(atan2f(-wind.y, -wind.x))`` and ``wind.length()`` of its wind
    estimate (``GCS_MAVLINK_Plane::send_wind``), so wind = -speed (cos dir, sin dir); its
    speed is the 3-D length, so the horizontal one is ``sqrt(speed^2 - speed_z^2)``."""
    a = d["WIND"]
    if not len(a["idx"]):
        return None
    speed = a["speed"]
    if ardupilot:
        speed = np.sqrt(np.maximum(speed ** 2 - np.nan_to_num(a["speed_z"]) ** 2, 0.0))
    rad = np.radians(a["direction"])
    cols = {"wind_n": -speed * np.cos(rad), "wind_e": -speed * np.sin(rad),
            "wind_d": a["speed_z"], "wall_time": a["wall"]}
    return make_stream("onboard_wind", clock.from_wall(a["idx"], a["wall"]), cols, source="WIND",
                       repairs=_repairs(raw, "WIND"),
                       notes={"source": "WIND (the autopilot's wind estimate)",
                              "time_source": "receive"})


def _airspeed_autocal(d, clock: _Clock, raw: _Raw, params: dict[str, float]) -> Stream | None:
    """extra["onboard_airspeed_scale"] from AIRSPEED_AUTOCAL: ratio (ArduPilot's estimate of
    ARSPD_RATIO), EAS2TAS -> eas2tas, diff_pressure (Pa)."""
    a = d["AIRSPEED_AUTOCAL"]
    if not len(a["idx"]):
        return None
    cols = {"ratio": a["ratio"], "eas2tas": a["EAS2TAS"], "diff_pressure": a["diff_pressure"],
            "wall_time": a["wall"]}
    notes = {"what": "ratio: ArduPilot's in-flight estimate of ARSPD_RATIO (AIRSPEED_AUTOCAL)",
             "time_source": "receive"}
    if "ARSPD_AUTOCAL" in params:
        notes["autocal_enabled"] = params["ARSPD_AUTOCAL"] > 0
    return make_stream("onboard_airspeed_scale", clock.from_wall(a["idx"], a["wall"]), cols,
                       source="AIRSPEED_AUTOCAL", repairs=_repairs(raw, "AIRSPEED_AUTOCAL"),
                       notes=notes)


def _aoa_ssa(d, clock: _Clock, raw: _Raw) -> Stream | None:
    """extra["onboard_flow_angles"] from AOA_SSA: AOA, SSA deg -> alpha, beta rad (ArduPilot
    computes them from airspeed, wind and velocity: a comparison, not a vane)."""
    a = d["AOA_SSA"]
    if not len(a["idx"]):
        return None
    cols = {"alpha": np.radians(a["AOA"]), "beta": np.radians(a["SSA"]), "wall_time": a["wall"]}
    return make_stream("onboard_flow_angles", clock.any_clock(a["idx"], a["time_usec"], a["wall"]),
                       cols, source="AOA_SSA", repairs=_repairs(raw, "AOA_SSA"),
                       notes={"what": "the autopilot's computed angle of attack and sideslip, "
                                      "not vane measurements"})


def _build(path: pathlib.Path, raw: _Raw) -> FlightLog:
    sysid, comp, mav_type, autopilot = _main_source(raw, path)
    d = {t: _select(a, sysid, comp) for t, a in raw.cols.items()}
    clock = _make_clock(d)
    ardupilot = autopilot == _MAV_AUTOPILOT_ARDUPILOTMEGA
    flog = FlightLog(path=str(path), format="tlog")
    notes: list[str] = []

    params: dict[str, float] = {}
    bad_params = 0
    for s, c, name, value in raw.params:
        if (s, c) == (sysid, comp):
            if math.isfinite(value):
                params[name] = value
            else:
                bad_params += 1
    flog.params = params
    if bad_params:
        notes.append(f"{bad_params} PARAM_VALUE messages with a NaN or infinite value skipped")

    flog.imu, spare_imu = _imu_streams(d, clock, raw, ardupilot, notes)
    for s in spare_imu:
        flog.extra[f"imu:{s.source}"] = s
    for mtype, inst in (("GPS_RAW_INT", 0), ("GPS2_RAW", 1)):
        if len(d[mtype]["idx"]):
            flog.gps.append(_gps_stream(d[mtype], clock, raw, mtype, inst))
    flog.attitude = _attitude(d, clock, raw)
    state = _vehicle_state(d, clock)
    if state is not None:
        flog.extra[VEHICLE_STATE] = state

    texts = [tx for s, c, _, tx in raw.text if (s, c) == (sysid, comp)]
    fw = next((p for p in map(parse_ardupilot_firmware, texts) if p), None)
    family = fw[0] if fw else (family_from_params(params) if ardupilot else None)
    firmware = next((tx for tx in texts if parse_ardupilot_firmware(tx)), None)
    frame_text = next((tx for tx in texts if tx.startswith("Frame:")), None)
    base = type_from_mav_type(mav_type)
    vtype = type_from_ardupilot(family, params, frame_text, base) if ardupilot else base

    a = d["VFR_HUD"]
    if len(a["idx"]):
        t = clock.from_wall(a["idx"], a["wall"])
        s = make_stream("airspeed", t, {"airspeed": a["airspeed"], "wall_time": a["wall"]},
                        source="VFR_HUD", repairs=_repairs(raw, "VFR_HUD"),
                        notes={"airspeed_kind": "indicated", "time_source": "receive"})
        has_sensor = params.get("ARSPD_TYPE", 0) > 0 or params.get("ARSPD_ENABLE", 0) > 0
        if vehicle_class(vtype) in ("multirotor", "helicopter") and not has_sensor:
            s.notes["why_extra"] = "no airspeed sensor configured: VFR_HUD airspeed is an estimate"
            flog.extra["vfr_hud_airspeed"] = s
        else:
            flog.airspeed = s

    baro = _barometer(d, clock, raw)
    if baro is not None:
        flog.extra["barometer"] = baro
        if flog.airspeed is not None and ardupilot:
            _add_pitot_pressure(flog.airspeed, d["SCALED_PRESSURE"], clock, params, baro.notes)
    for key, stream in (("onboard_wind", _wind(d, clock, raw, ardupilot)),
                        ("onboard_airspeed_scale", _airspeed_autocal(d, clock, raw, params)),
                        ("onboard_flow_angles", _aoa_ssa(d, clock, raw))):
        if stream is not None:
            flog.extra[key] = stream

    a = d["AHRS"]
    if len(a["idx"]):
        t = clock.from_wall(a["idx"], a["wall"])
        cols = bias_columns(len(t), {"gyro_bias_x": -a["omegaIx"], "gyro_bias_y": -a["omegaIy"],
                                     "gyro_bias_z": -a["omegaIz"]})
        cols["wall_time"] = a["wall"]
        flog.onboard_bias.append(make_stream(
            "onboard_bias", t, cols, source="AHRS", repairs=_repairs(raw, "AHRS"),
            notes={"sign": "gyro_bias = -AHRS.omegaI (ArduPilot's gyro drift)",
                   "time_source": "receive", "applies_to": "RAW_IMU (IMU 0) rates"}))

    load = _motor_load(d, clock, raw)
    if load is not None:
        flog.extra[MOTOR_LOAD] = load
    flog.mag = _mag_streams(d, clock, raw, autopilot, params, load, notes)

    a = d["GLOBAL_POSITION_INT"]
    if len(a["idx"]):
        t = clock.boot(a["idx"], a["time_boot_ms"] * 1e-3)
        cols = {"lat": a["lat"] * 1e-7, "lon": a["lon"] * 1e-7, "height": a["alt"] * 1e-3,
                "relative_height": a["relative_alt"] * 1e-3, "vel_n": a["vx"] * 1e-2,
                "vel_e": a["vy"] * 1e-2, "vel_d": a["vz"] * 1e-2, "wall_time": a["wall"]}
        flog.extra["global_position"] = make_stream(
            "global_position", t, cols, source="GLOBAL_POSITION_INT",
            repairs=_repairs(raw, "GLOBAL_POSITION_INT"),
            notes={"height_datum": "msl", "what": "the autopilot's fused position estimate"})

    a = d["SENSOR_OFFSETS"]
    if len(a["idx"]):
        t = clock.from_wall(a["idx"], a["wall"])
        cols = {k: a[k] for k in MESSAGE_FIELDS["SENSOR_OFFSETS"] if "_cal_" in k}
        cols["wall_time"] = a["wall"]
        flog.extra["sensor_offsets"] = make_stream(
            "sensor_offsets", t, cols, source="SENSOR_OFFSETS",
            notes={"what": "INS calibration offsets subtracted before RAW_IMU (rad/s, m/s^2)",
                   "time_source": "receive"})

    flog.corrupt_packets = raw.bad + (1 if raw.tail_bytes else 0)
    if raw.tail_bytes:
        flog.notes.append(f"file ends inside a record: the last {raw.tail_bytes} bytes were "
                          "not a whole packet (truncated log)")
    if raw.bad:
        flog.notes.append(f"{raw.bad} corrupt or undecodable packets skipped "
                          "(bad CRC, bad start byte or truncated)")
    if clock.reboots:
        flog.notes.append(f"the autopilot rebooted {len(clock.reboots)} time(s); later boot "
                          "sessions were shifted onto the first one with the receive clock")
    flog.notes.extend(notes)
    others = {f"{s}:{c}": n for (s, c), n in raw.sources.items() if (s, c) != (sysid, comp)}
    flog.meta.update({
        "vehicle_type": vtype,
        "vehicle_class": vehicle_class(vtype),
        "autopilot": _AUTOPILOT_NAMES.get(autopilot, f"mav_autopilot_{autopilot}"),
        "firmware": firmware,
        "firmware_family": family,
        "frame": frame_text,
        "system_id": sysid,
        "component_id": comp,
        "start_wall_time": raw.first_wall,
        "file_span_s": raw.last_wall - raw.first_wall if raw.sources else 0.0,
        "other_sources": others,
        "reboots": clock.reboots,
        "time_base": "autopilot boot clock (s)" if len(clock.cont) else "receive clock (s)",
        "decoder": raw.decoder,
    })
    if raw.output.strip():
        _logger.debug("pymavlink said: %s", raw.output.strip()[:500])
    return flog
