"""ArduPilot DataFlash (.bin) writer.

Every record is ``0xA3 0x95 <msg id> <payload>``; the payload is packed
little-endian from the message's FMT format string with the same
character -> struct mapping pymavlink's DFReader uses
(``DFReader.FORMAT_TO_STRUCT``), fixed-point fields multiplied by the inverse
of its scale (``c`` int16 x100, ``C`` uint16 x100, ``e`` int32 x100, ``L``
int32 deg x1e7). The file opens with the FMT record describing FMT itself and
one FMT per message, as ArduPilot writes it; FMTU/UNIT/MULT are omitted
(optional).

Message layouts are those of ArduPilot 4.3 - 4.5 (copied from the FMT records
of a real ArduCopter 4.3.6 log; later ArduPilot adds ``AltAMSL`` after ``Alt`` in
BARO, so readers take fields by name), so readers see exactly what a flight
controller writes. ArduPilot logs no vane angles (its ``AOA`` message is computed
from airspeed, wind and velocity): a flight with vanes cannot be written here
(:class:`~fprlog.errors.UnsupportedOutputError`).

====  ==================  ==============================================
msg   format              fields used (units)
====  ==================  ==============================================
IMU   QBffffffIIfBBHH     TimeUS, I, GyrX..Z rad/s, AccX..Z m/s^2 (float32)
GPS   QBBIHBcLLeffffB     Status 3, GMS/GWk GPS time, NSats, HDop, Lat/Lng,
                          Alt m (cm resolution), Spd m/s, GCrs deg, VZ m/s down
GPA   QBCCCCfBIHf         VDop, HAcc, VAcc m, SAcc m/s (cm resolution)
ATT   QccccCCCCB          Roll, Pitch deg, Yaw deg [0, 360) (0.01 deg resolution)
ARSP  QBffcffBBffB        Airspeed m/s (indicated), DiffPress Pa, Temp degC
                          (0.01 degC), RawPress = DiffPress + Offset Pa,
                          Offset = ARSPD_OFFSET Pa (fixed wing only)
BARO  QBffcfIffB          Alt m above the first sample's ground (the home),
                          Press Pa (static), Temp degC (0.01 degC), CRt m/s
                          up, SMS ms, Offset 0, GndTemp degC, Health 1
PARM  QNff                INS_* calibration in effect, ARSPD_TYPE, and on a fixed
                          wing ARSPD_RATIO (the configured ratio), ARSPD_OFFSET,
                          ARSPD_AUTOCAL 0
MSG   QZ                  firmware string, frame, simulator note
MODE  QMBB                AUTO
MAG   QBhhhhhhhhhBI       with a simulated compass only (:data:`COMPASS_MESSAGES`): MagX..
                          int16 mGauss, the raw field corrected with the in-effect
                          COMPASS_* (as ``compass.get_field``), OfsX.. = COMPASS_OFS, MOX..
                          = COMPASS_MOT x throttle (the motor offset applied), Health 1
CTUN  Qffffffefffhh       with a compass: ArduCopter's layout, ThO throttle 0..1
      (Copter) or         (quadrotor); ArduPlane's, ThO throttle % (fixed wing)
      Qccccffff (Plane)
====  ==================  ==============================================
"""

from __future__ import annotations

import io
import struct

import numpy as np
from pymavlink.DFReader import FORMAT_TO_STRUCT

from fprlog.compass_calibration import apply_ardupilot
from fprlog.flightlog import MAG_COLUMNS
from fprlog.sim.flight import WALL_EPOCH
from fprlog.sim.writers.formats import check_format_holds

__all__ = ["dataflash_bytes", "MESSAGES", "HEAD"]

HEAD = b"\xa3\x95"
_FMT_ID = 128
#: name -> (id, format, columns) as ArduPilot 4.3 writes them
MESSAGES: dict[str, tuple[int, str, str]] = {
    "PARM": (32, "QNff", "TimeUS,Name,Value,Default"),
    "MSG": (59, "QZ", "TimeUS,Message"),
    "ATT": (68, "QccccCCCCB", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw,AEKF"),
    "GPS": (87, "QBBIHBcLLeffffB", "TimeUS,I,Status,GMS,GWk,NSats,HDop,Lat,Lng,Alt,Spd,GCrs,VZ,Yaw,U"),
    "GPA": (88, "QBCCCCfBIHf", "TimeUS,I,VDop,HAcc,VAcc,SAcc,YAcc,VV,SMS,Delta,Und"),
    "BARO": (64, "QBffcfIffB", "TimeUS,I,Alt,Press,Temp,CRt,SMS,Offset,GndTemp,Health"),
    "ARSP": (107, "QBffcffBBffB", "TimeUS,I,Airspeed,DiffPress,Temp,RawPress,Offset,U,H,Hp,TR,Pri"),
    "MODE": (115, "QMBB", "TimeUS,Mode,ModeNum,Rsn"),
    "IMU": (162, "QBffffffIIfBBHH", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T,GH,AH,GHz,AHz"),
}
#: written only for a flight with a compass (so logs without one keep their bytes)
COMPASS_MESSAGES: dict[str, tuple[int, str, str]] = {
    "MAG": (140, "QBhhhhhhhhhBI", "TimeUS,I,MagX,MagY,MagZ,OfsX,OfsY,OfsZ,MOX,MOY,MOZ,Health,S"),
    "CTUN": (5, "Qffffffefffhh", "TimeUS,ThI,ABst,ThO,ThH,DAlt,Alt,BAlt,DSAlt,SAlt,TAlt,DCRt,CRt"),
    "CTUN_PLANE": (5, "Qccccffff", "TimeUS,NavRoll,Roll,NavPitch,Pitch,ThO,RdrOut,ThD,As"),
}
_FMT_FORMAT, _FMT_COLUMNS = "BBnNZ", "Type,Length,Name,Format,Columns"
_GPS_EPOCH_UNIX = 315964800.0      # 1980-01-06T00:00:00Z
_GPS_LEAP_S = 18.0                 # GPS - UTC since 2017
_MODE_AUTO = {"fixed_wing": 10, "quadrotor": 3}


def _struct(fmt: str) -> struct.Struct:
    return struct.Struct("<" + "".join(FORMAT_TO_STRUCT[c][0] for c in fmt))


def _scale(fmt: str) -> list[float | None]:
    return [None if FORMAT_TO_STRUCT[c][1] is None else 1.0 / FORMAT_TO_STRUCT[c][1] for c in fmt]


class _Encoder:
    """Packs records of the messages in :data:`MESSAGES` (fixed-point fields rounded)."""

    def __init__(self, messages: dict[str, tuple[int, str, str]] = MESSAGES) -> None:
        self.messages = messages
        self.packers = {name: (mid, _struct(fmt), _scale(fmt), fmt)
                        for name, (mid, fmt, _) in messages.items()}
        self.fmt = _struct(_FMT_FORMAT)

    def fmt_record(self, mid: int, name: str, fmt: str, cols: str) -> bytes:
        length = 3 + (self.fmt.size if mid == _FMT_ID else _struct(fmt).size)
        return HEAD + bytes([_FMT_ID]) + self.fmt.pack(
            mid, length, name.encode(), fmt.encode(), cols.encode())

    def header(self) -> bytes:
        out = [self.fmt_record(_FMT_ID, "FMT", _FMT_FORMAT, _FMT_COLUMNS)]
        out += [self.fmt_record(mid, name.split("_")[0], fmt, cols)
                for name, (mid, fmt, cols) in self.messages.items()]
        return b"".join(out)

    def record(self, name: str, values: tuple) -> bytes:
        mid, st, scale, fmt = self.packers[name]
        vals = []
        for v, s, c in zip(values, scale, fmt):
            if isinstance(v, str):
                vals.append(v.encode())
            elif s is not None:
                vals.append(int(round(float(v) * s)))
            elif c in "fd":
                vals.append(float(v))
            else:
                vals.append(int(v))
        return HEAD + bytes([mid]) + st.pack(*vals)


def _us(t: np.ndarray) -> np.ndarray:
    return np.rint(np.asarray(t) * 1e6).astype(np.int64)


def _imu_records(flight) -> list:
    """IMU records of every simulated IMU instance (field I = the instance)."""
    recs = []
    for imu in flight.log.imu[:3]:
        g = imu.stack(("gyro_x", "gyro_y", "gyro_z"))
        a = imu.stack(("accel_x", "accel_y", "accel_z"))
        rate = int(round(imu.median_rate_hz))
        temp = (np.asarray(imu["temperature"], float) if "temperature" in imu
                else np.full(len(imu), 40.0))
        recs += [(int(us), 5, "IMU", (int(us), imu.instance, *g[k], *a[k], 0, 0, temp[k], 1, 1,
                                      rate, rate))
                 for k, us in enumerate(_us(imu.time))]
    return recs


def _gps_records(flight) -> list:
    gps = flight.log.gps[0]
    us = _us(gps.time)
    gps_time = WALL_EPOCH + gps.time - _GPS_EPOCH_UNIX + _GPS_LEAP_S
    week = np.floor(gps_time / 604800.0).astype(np.int64)
    ms = np.rint((gps_time - week * 604800.0) * 1000.0).astype(np.int64)
    vn, ve, vd = gps["vel_n"], gps["vel_e"], gps["vel_d"]
    spd = np.hypot(vn, ve)
    crs = np.degrees(np.arctan2(ve, vn)) % 360.0
    recs = []
    for k in range(len(gps)):
        recs.append((int(us[k]), 3, "GPS", (
            int(us[k]), 0, int(gps["fix_type"][k]), int(ms[k]), int(week[k]),
            int(gps["satellites"][k]), 0.8, gps["lat"][k], gps["lon"][k], gps["height"][k],
            spd[k], crs[k], vd[k], 0.0, 1)))
        recs.append((int(us[k]), 4, "GPA", (
            int(us[k]), 0, 1.2, gps["h_acc"][k], gps["v_acc"][k], gps["s_acc"][k], 0.0, 1,
            int(ms[k]) % 2**32, 200, 0.0)))
    return recs


def _att_records(flight) -> list:
    att = flight.log.attitude
    r, p = np.degrees(att["roll"]), np.degrees(att["pitch"])
    y = np.degrees(att["yaw"]) % 360.0
    y = np.where(np.rint(y * 100) >= 36000, 0.0, y)
    return [(int(us), 6, "ATT", (int(us), r[k], r[k], p[k], p[k], y[k], y[k], 0.02, 0.05, 3))
            for k, us in enumerate(_us(att.time))]


def _arsp_records(flight) -> list:
    s = flight.log.airspeed
    if s is None:
        return []
    v, dp, temp = s["airspeed"], s["diff_pressure"], s["temperature"]
    off = float(flight.log.params.get("ARSPD_OFFSET", 0.0))
    return [(int(us), 7, "ARSP", (int(us), 0, v[k], dp[k], temp[k], dp[k] + off, off, 1, 1, 1.0,
                                  0.0, 1))
            for k, us in enumerate(_us(s.time))]


def _baro_records(flight) -> list:
    s = flight.log.extra["barometer"]
    gp = flight.extras["global_position"]
    alt = np.interp(s.time, gp.time, gp["height"]) - flight.truth["home_height_m"]
    climb = -np.interp(s.time, gp.time, gp["vel_d"])
    temp = s["temperature"]
    us = _us(s.time)
    return [(int(us[k]), 8, "BARO", (int(us[k]), 0, alt[k], s["pressure"][k], temp[k], climb[k],
                                     int(us[k] // 1000) % 2**32, 0.0, temp[0], 1))
            for k in range(len(s))]


def _compass_records(flight) -> list:
    """MAG (corrected field, offsets, motor offset) and CTUN (throttle) of a simulated compass."""
    if not flight.log.mag:
        return []
    mag, load = flight.log.mag[0], flight.log.extra["motor_load"]
    cal = mag.notes["calibration_in_effect"]
    thr = np.interp(mag.time, load.time, load["throttle"])
    field = apply_ardupilot(mag.stack(MAG_COLUMNS), cal, 0, load={"throttle": thr})
    ofs = [cal.get(f"COMPASS_OFS_{a}", 0.0) for a in "XYZ"]
    mot = np.array([cal.get(f"COMPASS_MOT_{a}", 0.0) for a in "XYZ"])
    mo = thr[:, None] * mot if cal.get("COMPASS_MOTCT", 0.0) == 1.0 else np.zeros((len(thr), 3))
    i16 = lambda x: int(np.clip(np.rint(x), -32768, 32767))  # noqa: E731
    us = _us(mag.time)
    recs = [(int(us[k]), 9, "MAG", (int(us[k]), 0, *map(i16, field[k]), *map(i16, ofs),
                                    *map(i16, mo[k]), 1, int(us[k]) % 2**32))
            for k in range(len(mag))]
    us_l = _us(load.time)
    th = load["throttle"]
    if flight.truth["vehicle"] == "fixed_wing":
        recs += [(int(us_l[k]), 10, "CTUN_PLANE", (int(us_l[k]), 0.0, 0.0, 0.0, 0.0,
                                                   100.0 * th[k], 0.0, 100.0 * th[k], 0.0))
                 for k in range(len(load))]
    else:
        recs += [(int(us_l[k]), 10, "CTUN", (int(us_l[k]), th[k], 0.0, th[k], 0.45, 0.0, 0.0,
                                             0.0, 0.0, 0.0, 0.0, 0, 0))
                 for k in range(len(load))]
    return recs


def _start_records(flight) -> list:
    us0 = int(_us(flight.log.imu[0].time[0]))
    vehicle = flight.truth["vehicle"]
    texts = [flight.log.meta["firmware"],
             "Frame: QUAD/X" if vehicle == "quadrotor" else "Frame: PLANE",
             f"fprlog simulator: profile {flight.truth['profile']}, seed {flight.truth['seed']}"]
    recs = [(us0, 0, "MSG", (us0, t)) for t in texts]
    recs += [(us0, 1, "PARM", (us0, name, float(v), float(v)))
             for name, v in sorted(flight.log.params.items())]
    recs.append((us0, 2, "MODE", (us0, _MODE_AUTO[vehicle], _MODE_AUTO[vehicle], 0)))
    return recs


def dataflash_bytes(flight) -> tuple[bytes, dict]:
    """Encode ``flight`` as DataFlash bytes; returns (bytes, details for the truth file).

    Raises
    ------
    UnsupportedOutputError
        The flight has vanes (``log.extra["flow_angles"]``): ArduPilot logs none.
    """
    check_format_holds("bin", vanes="flow_angles" in flight.log.extra)
    messages = dict(MESSAGES)
    if flight.log.mag:
        plane = flight.truth["vehicle"] == "fixed_wing"
        messages["MAG"] = COMPASS_MESSAGES["MAG"]
        key = "CTUN_PLANE" if plane else "CTUN"
        messages[key] = COMPASS_MESSAGES[key]
    enc = _Encoder(messages)
    recs = (_start_records(flight) + _imu_records(flight) + _gps_records(flight)
            + _att_records(flight) + _arsp_records(flight) + _baro_records(flight)
            + _compass_records(flight))
    recs.sort(key=lambda r: (r[0], r[1]))
    buf = io.BytesIO()
    buf.write(enc.header())
    for _, _, name, values in recs:
        buf.write(enc.record(name, values))
    counts: dict[str, int] = {}
    for _, _, name, _ in recs:
        counts[name] = counts.get(name, 0) + 1
    details = {"messages": counts,
               "quantisation": {"IMU": "float32", "ATT": "0.01 deg", "GPS.Alt": "1 cm",
                                "GPS.Lat/Lng": "1e-7 deg", "GPA.HAcc/VAcc/SAcc": "1 cm(/s)",
                                "ARSP": "float32, Temp 0.01 degC",
                                "BARO": "float32, Temp 0.01 degC"},
               "formats": {k.split("_")[0]: v[1] for k, v in messages.items()}}
    if flight.log.mag:
        details["quantisation"]["MAG"] = "1 mGauss (int16)"
        counts["CTUN"] = counts.pop("CTUN_PLANE", counts.get("CTUN", 0))
    return buf.getvalue(), details
