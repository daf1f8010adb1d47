"""ArduPilot DataFlash logs (binary ``.bin`` and text ``.log``).

Binary logs are decoded by :func:`fprlog.io.fast.decode_dataflash` (DFReader's values,
columnar), or by pymavlink's DFReader_binary when the fast decoder raises
:class:`~fprlog.errors.FastPathUnsupported` (a type defined by two different FMT
records, an FMT length that disagrees with its format, an index whose record lengths do
not add up) and always with
``DataFlashReader(decoder="pymavlink")`` or ``FPRLOG_DECODER=pymavlink``; text logs by
DFReader_text. ``meta["decoder"]`` says which one ran; both give the same FlightLog
bit for bit (``tests/io/test_fast_path_readers.py``).

Fields kept and their source units (pymavlink applies the format's scaling, so
``c``-typed fields arrive divided by 100):

===================  ========================================================
message              FlightLog use (conversion)
===================  ========================================================
IMU (I field), or    imu instances: GyrX..Z rad/s, AccX..Z m/s^2 (no change);
IMU, IMU2, IMU3      T (Copter >= 3.4, FMTU "degC") or Temp (older) ->
                     temperature (degC), where the format has it
GPS (I field), or    gps instances: Lat/Lng deg, Alt m MSL; Spd m/s and GCrs
GPS, GPS2            deg -> vel_n, vel_e; VZ m/s (down positive) -> vel_d;
                     Status (AP_GPS fix status, same numbers as MAVLink
                     GPS_FIX_TYPE) -> fix_type; NSats; HDop -> column hdop
GPA / GPA2           h_acc, v_acc (HAcc, VAcc m), s_acc (SAcc m/s), vdop,
                     matched to GPS by instance and time stamp
GPS GWk, GMS         meta["start_wall_time"] (Unix s of the boot clock's zero,
(Week, TimeMS)       UTC): GPS week and ms of the first 3D fix minus its boot
                     time and the leap seconds (the compass's WMM date)
ATT                  attitude: Roll, Pitch, Yaw deg -> rad (yaw wrapped to
                     [-pi, pi))
ARSP (I field), or   airspeed (instance 0; others in extra["airspeed[i]"]):
ARSP, ASP2           Airspeed m/s (ArduPilot's raw indicated airspeed,
                     sqrt(ARSPD_RATIO * DiffPress): notes airspeed_kind
                     "indicated"); DiffPress Pa -> diff_pressure; Temp
                     (int16 100 * degC) -> temperature degC, 0 (logged when
                     the sensor has none, AP_Airspeed::Log_Airspeed) -> NaN
BARO (I field), or   extra["barometer"] (instance 0; others in
BARO, BAR2, BAR3     extra["barometer[i]"]): Press Pa -> pressure; Temp
                     (int16 100 * degC) -> temperature degC
AOA                  extra["onboard_flow_angles"]: AOA, SSA deg -> alpha,
                     beta rad; ArduPlane *computes* them from its airspeed,
                     wind and velocity estimates (no vane): comparison only
MAG (I field), or    mag instances (int16 mGauss): MagX..Z is ArduPilot's
MAG, MAG2, MAG3      CORRECTED field (compass.get_field(i)); the correction
                     is undone (:mod:`fprlog.io._compass`) with PARM
                     COMPASS_DIA/ODI/SCALE/OFS{n} and the logged motor offset
                     MOX..Z (MOfsX..Z in old logs); OfsX..Z replace
                     COMPASS_OFS per sample where they moved in flight
                     (learning); Health 0 samples dropped and counted
CTUN, BAT (or CURR)  extra["motor_load"]: CTUN ThO (Copter 0..1, Plane %) or
                     old ThrOut (0..1000) -> throttle 0..1; BAT Curr A (old
                     CURR Curr int16 cA) -> current A, onto the CTUN times
EV, ARM              extra["vehicle_state"] (:mod:`fprlog.io._vehicle_state`):
                     EV Id (ArduPilot LogEvent, AP_Logger.h) ARMED 10,
                     AUTO_ARMED 15 -> armed 1; DISARMED 11 -> armed 0;
                     LAND_COMPLETE 18 -> landed 1; NOT_LANDED 28 -> landed 0
                     (LAND_COMPLETE_MAYBE 17 is not "landed"); ARM ArmState
                     (0/1) -> armed. Old EV records have no time field: they
                     take the time of the last timed record before them
                     (IMU, ATT, EKF...: within one IMU interval)
PARM                 params (last value of every parameter: ARSPD_RATIO,
                     ARSPD_OFFSET, ARSPD_AUTOCAL, ARSPD_TYPE, ARSPD2_* ...)
MSG, VER             meta firmware ("ArduCopter V4.3.6 (0c5e999c)"), frame
EKF1 + EKF2          onboard_bias[0] (NavEKF, Copter <= 3.3): gyro_bias from
                     EKF1 GX..GZ (deg/s -> rad/s); accel_bias_z from EKF2
                     AZ1bias (int8 cm/s^2 -> m/s^2)
NKF1 + NKF2          onboard_bias per core (EKF2; core from the C field, or
(NKF6 + NKF7)        NKF6/NKF7 for core 1 in older logs): GX..GZ deg/s;
                     AZbias int8 cm/s^2 -> accel_bias_z
XKF1 + XKF2          onboard_bias per core (EKF3): GX..GZ deg/s; AX, AY, AZ
(XKF6 + XKF7)        (int16 of 100 * m/s^2, arriving in m/s^2) -> accel_bias
EKF2, NKF2 / NKF7,   extra["onboard_wind"]: VWN, VWE (int16 of 100 * m/s,
XKF2 / XKF7          arriving in m/s) -> wind_n, wind_e, the EKF's NED wind
                     velocity (the air's velocity over the ground), of the
                     estimator and core of onboard_bias[0]
===================  ========================================================

Units of the EKF fields, from ArduPilot's logging code: ``gyrX =
(int16_t)(100*degrees(gyroBias.x))`` "cd/sec, displayed as deg/sec due to
format string", ``AZ1bias = (int8_t)(100*az1bias)`` (m/s^2 -> cm/s^2) and
``accBiasX = (int16_t)(100*accelBias.x)`` (AP_NavEKF*_Logging.cpp). Where a
log carries FMTU units they are checked (``deg/s`` or ``rad/s``).

Sign: ArduPilot's EKF states that its "sign convention ... is bias =
measurement - truth" (AP_AHRS_NavEKF.cpp) and corrects ``delAng -=
gyro_bias``, ``delVel -= accel_bias``; that is fprlog's measured = gain * true +
bias with gain 1, so the values map over unchanged.

Time: ``TimeUS`` / 1e6 or ``TimeMS`` / 1e3 on the boot clock; the old GPS
message (where ``TimeMS`` is GPS time of week) uses its boot-clock ``T`` field.
Corruption is read off the record index (pymavlink's ``dfindexer`` rules, which
both decoders follow) and counted in ``FlightLog.corrupt_packets``: each run of bad
bytes the index skipped, an index that ends early (a record of a type no FMT
defined: the rest of the file is not read), a last record cut by the end of the file,
records DFReader cannot unpack, and PARM values that are NaN or infinite. A type whose
FMT record holds a format character DFReader does not know (pymavlink alone would refuse
the whole file) is skipped: its records are counted as corrupt, a note names it, and
``meta["skipped_types"]`` maps it to the reason (both decoders alike, see
:class:`fprlog.io.fast.dataflash.TolerantFormat`).
"""

from __future__ import annotations

import logging
import math
import pathlib
from collections import defaultdict

import numpy as np

from fprlog.errors import FastPathUnsupported
from fprlog.flightlog import FlightLog, Repairs, Stream
from fprlog.io._compass import (
    MOTOR_LOAD, ardupilot_calibration, ardupilot_state_index, load_at, mag_stream,
    motor_load_stream, undo_ardupilot,
)
from fprlog.io._mavlink_common import (
    bias_columns, captured_output, decoder_choice, interpolate_at, make_stream, ned_velocity,
    nearest_match,
)
from fprlog.io._vehicle_state import VEHICLE_STATE, state_stream
from fprlog.io.vehicle import (
    family_from_params, parse_ardupilot_firmware, type_from_ardupilot, vehicle_class,
)
from fprlog.rotations import wrap_pi

__all__ = ["DataFlashReader", "MESSAGE_TYPES"]

_logger = logging.getLogger(__name__)

_IMU_NAMES = {"IMU": 0, "IMU2": 1, "IMU3": 2}
_GPS_NAMES = {"GPS": 0, "GPS2": 1}
_GPA_NAMES = {"GPA": 0, "GPA2": 1}
_ARSP_NAMES = {"ARSP": 0, "ASP2": 1}
_BARO_NAMES = {"BARO": 0, "BAR2": 1, "BAR3": 2}
_MAG_NAMES = {"MAG": 0, "MAG2": 1, "MAG3": 2}
# estimator message -> (generation, core for logs without a C field, role)
_EKF_NAMES = {
    "EKF1": ("EKF1", 0, "gyro"), "EKF2": ("EKF1", 0, "accel"),
    "NKF1": ("EKF2", 0, "gyro"), "NKF2": ("EKF2", 0, "accel"),
    "NKF6": ("EKF2", 1, "gyro"), "NKF7": ("EKF2", 1, "accel"),
    "XKF1": ("EKF3", 0, "gyro"), "XKF2": ("EKF3", 0, "accel"),
    "XKF6": ("EKF3", 1, "gyro"), "XKF7": ("EKF3", 1, "accel"),
}
#: the DataFlash message types read
MESSAGE_TYPES = tuple(_IMU_NAMES) + tuple(_GPS_NAMES) + tuple(_GPA_NAMES) + tuple(_ARSP_NAMES) \
    + ("ATT", "PARM", "MSG", "VER") + tuple(_EKF_NAMES) + ("EV", "ARM") + tuple(_BARO_NAMES) \
    + ("AOA",) + tuple(_MAG_NAMES) + ("CTUN", "BAT", "CURR")
_FMT_LENGTH = 89  # DFReader's length of FMT records until one says otherwise
_IMU_F = ("GyrX", "GyrY", "GyrZ", "AccX", "AccY", "AccZ")
# every field read from any of the types (others are not fetched)
_FIELDS = frozenset(("TimeUS", "TimeMS", "T", "I", "Instance", "C") + _IMU_F + (
    "Status", "NSats", "HDop", "Lat", "Lng", "Alt", "Spd", "GCrs", "VZ",
    "HAcc", "VAcc", "SAcc", "VDop", "Roll", "Pitch", "Yaw", "Airspeed",
    "GX", "GY", "GZ", "AX", "AY", "AZ", "AZbias", "AZ1bias", "Temp", "Id", "ArmState",
    "DiffPress", "Press", "VWN", "VWE", "AOA", "SSA",
    "MagX", "MagY", "MagZ", "OfsX", "OfsY", "OfsZ", "MOX", "MOY", "MOZ", "MOfsX", "MOfsY",
    "MOfsZ", "Health", "ThO", "ThrOut", "Curr", "GWk", "GMS", "Week"))
#: ArduPilot LogEvent ids (libraries/AP_Logger/AP_Logger.h) -> (armed, landed) they set
_EV_STATE = {10: (1.0, np.nan), 11: (0.0, np.nan), 15: (1.0, np.nan),
             18: (np.nan, 1.0), 28: (np.nan, 0.0)}
#: types whose old formats have no time field, dated by the record before them
_UNTIMED = ("EV",)
#: a record's own time stamp dates the untimed ones (not GPS: its TimeMS may be GPS time)
_PREV_TIME = "_prev_time"


class DataFlashReader:
    """Reader for ArduPilot DataFlash logs (see the module docstring for fields and units)."""

    name = "dataflash"
    extensions = (".bin", ".log")

    def sniff(self, head: bytes) -> bool:
        """Binary: the 0xA3 0x95 record header (first record FMT, type 0x80). Text: a
        first line starting ``FMT,``."""
        if head[:2] == b"\xa3\x95":
            return len(head) < 3 or head[2] == 0x80
        return head.lstrip(b"\xef\xbb\xbf \t\r\n").startswith(b"FMT,")

    def __init__(self, decoder: str | None = None) -> None:
        self.decoder = decoder

    def read(self, path: pathlib.Path) -> FlightLog:
        """Read ``path`` (the message types in :data:`MESSAGE_TYPES`): binary logs with the fast
        decoder, or DFReader when it cannot (or ``decoder="pymavlink"`` /
        ``FPRLOG_DECODER=pymavlink``); text logs with DFReader_text."""
        path = pathlib.Path(path)
        with path.open("rb") as f:
            binary = f.read(2) == b"\xa3\x95"
        got = None
        if binary and decoder_choice(self.decoder) == "fast":
            try:
                got = _decode_fast(path)
            except FastPathUnsupported as exc:
                _logger.info("%s: fast decoder not used (%s); decoding with DFReader", path, exc.reason)
        if got is None:
            got = _decode_dfreader(path, binary)
        return _build(path, *got)


class _Damage:
    """What the record index passed over: runs of bad bytes, where it stopped early, the bytes
    a last record lacks (cut by the end of the file), the bytes left after the last record."""

    def __init__(self, runs: int = 0, nbytes: int = 0, stopped: dict | None = None,
                 lacking: int = 0, leftover: int = 0, size: int = 0) -> None:
        self.runs, self.nbytes, self.stopped = runs, nbytes, stopped
        self.lacking, self.leftover, self.size = lacking, leftover, size

    def events(self) -> tuple[int, list[str]]:
        """(corrupt-record count, notes)."""
        events, notes = 0, []
        if self.runs:
            events += self.runs
            notes.append(f"{self.runs} runs of bad bytes skipped ({self.nbytes} bytes)")
        if self.stopped:
            events += 1
            at = self.stopped["offset"]
            notes.append(f"the record index ends at byte {at} ({self.stopped['reason']}): the "
                         f"last {self.size - at} bytes were not read")
        if self.lacking:
            events += 1
            notes.append(f"file ends inside a record: the last record lacks {self.lacking} bytes "
                         "(truncated log)")
        elif self.leftover:
            notes.append(f"{self.leftover} bytes after the last record were not a record")
        return events, notes


def _texts(ver: list[str], msg: list[str]) -> list[str]:
    """VER firmware strings (the latest first), then the MSG texts in file order."""
    return [v for v in reversed(ver) if v] + msg


def _params(names: list[str], values) -> tuple[dict[str, float], int]:
    """PARM records -> (last finite value of each, count of NaN/infinite values)."""
    params, bad = {}, 0
    for name, value in zip(names, values):
        value = float(value)
        if math.isfinite(value):
            params[name] = value
        else:
            bad += 1
    return params, bad


def _decode_fast(path: pathlib.Path):
    """Tables, formats, texts, params, damage from :func:`~fprlog.io.fast.decode_dataflash`."""
    from fprlog.io.fast import decode_dataflash
    from fprlog.io.fast.dataflash import SKIPPED_SUFFIX

    res = decode_dataflash(path, MESSAGE_TYPES)
    skipped = {n: (why, 1 if n == "FMT" else res.counts.get(n + SKIPPED_SUFFIX, 0))
               for n, why in res.skipped.items()}
    tables, fmt = {}, {}
    found = [(int(a["_offset"][0]), name) for name, a in res.messages.items()
             if len(a) and name not in ("PARM", "MSG", "VER")]
    for _, name in sorted(found):     # in order of first record, as DFReader returns them
        a = res.messages[name]
        tables[name] = {c: a[c].astype(float) for c in a.dtype.names
                        if c in _FIELDS and a.dtype[c].kind in "iuf" and a.dtype[c].shape == ()}
        f = res.formats[name]
        fmt[name] = (list(f.columns), f.format, list(getattr(f, "units", None) or []))

    def text(name: str, col: str) -> list[str]:
        a = res.messages.get(name)
        return res.text(name, col) if a is not None and col in a.dtype.names else []

    for name in _UNTIMED:
        if name in tables and _time(name, tables[name]) is None:
            tables[name][_PREV_TIME] = _fast_prev_time(res, res.messages[name]["_offset"])
    parm = res.messages.get("PARM")
    values = parm["Value"] if parm is not None and "Value" in parm.dtype.names else []
    params, bad_params = _params(text("PARM", "Name"), values)
    damage = _fast_damage(res, path)
    texts = _texts(text("VER", "FWS"), text("MSG", "Message"))
    return tables, fmt, texts, params, bad_params, damage, 0, "", "fast", skipped


def _own_time(name: str, columns) -> tuple[str, float] | None:
    """(field, s per unit) of a record's own boot-clock stamp, for dating untimed records."""
    if name in ("PARM", "MSG", "VER") or name in _GPS_NAMES or name in _UNTIMED:
        return None
    if "TimeUS" in columns:
        return "TimeUS", 1e-6
    if "TimeMS" in columns:
        return "TimeMS", 1e-3
    return None


def _fast_prev_time(res, offsets: np.ndarray) -> np.ndarray:
    """Time (s) of the last timed record before each of ``offsets`` (NaN before the first)."""
    offs, times = [], []
    for name, a in res.messages.items():
        own = _own_time(name, a.dtype.names)
        if own is not None and len(a):
            offs.append(a["_offset"])
            times.append(a[own[0]].astype(float) * own[1])
    if not offs:
        return np.full(len(offsets), np.nan)
    o = np.concatenate(offs)
    order = np.argsort(o, kind="stable")
    o, t = o[order], np.concatenate(times)[order]
    j = np.searchsorted(o, offsets) - 1
    return np.where(j >= 0, t[np.clip(j, 0, None)], np.nan)


def _fast_damage(res, path: pathlib.Path) -> _Damage:
    """The index is contiguous (records and skipped bytes), so it ended at ``bad_bytes`` plus
    every indexed record's length: past the end of the file when the last record is cut."""
    lengths = {n: f.len for n, f in res.formats.items()}
    lengths.setdefault("FMT", _FMT_LENGTH)     # no FMT record has redefined FMT itself
    if not set(res.counts) <= set(lengths):
        raise FastPathUnsupported("indexed records of a type without a format", path)
    end = res.bad_bytes + sum(lengths[n] * k for n, k in res.counts.items())
    d = _Damage(res.bad_runs, res.bad_bytes, res.stopped, size=res.size)
    if res.stopped:
        ok = end == res.stopped["offset"]
    elif end > res.size:
        d.lacking, ok = end - res.size, True
    else:
        d.leftover, ok = res.size - end, res.size - end <= 3
    if not ok:
        raise FastPathUnsupported("record lengths changed during the log (the index does not "
                                  "add up)", path)
    return d


def _decode_dfreader(path: pathlib.Path, binary: bool):
    """The same, from pymavlink's DFReader_binary (or DFReader_text for a text log)."""
    from pymavlink import DFReader

    from fprlog.io.fast.dataflash import tolerant_dfreader

    rows: dict[str, list] = defaultdict(list)
    fmt: dict[str, tuple[list[str], str, list]] = {}
    ver: list[str] = []
    msg: list[str] = []
    pnames: list[str] = []
    pvalues: list[float] = []
    wanted: dict[str, list[str]] = {}
    stamp: dict[str, tuple[str, float] | None] = {}
    untimed: dict[str, bool] = {}
    last_t = math.nan
    with captured_output() as out, tolerant_dfreader():
        cls = DFReader.DFReader_binary if binary else DFReader.DFReader_text
        reader = cls(str(path), zero_time_base=False)
        try:
            while True:
                m = reader.recv_match(type=list(MESSAGE_TYPES))
                if m is None:
                    break
                name = m.get_type()
                if name == "PARM":     # a damaged FMT may lack the columns: as the fast path
                    if "Name" in m.fmt.colhash and "Value" in m.fmt.colhash:
                        pnames.append(str(m.Name))
                        pvalues.append(float(m.Value))
                    continue
                if name == "MSG":
                    if "Message" in m.fmt.colhash:
                        msg.append(str(m.Message))
                    continue
                if name == "VER":
                    fws = getattr(m, "FWS", None)
                    ver.append(str(fws) if fws else "")
                    continue
                if name not in fmt:
                    f = m.fmt
                    fmt[name] = (list(f.columns), f.format, list(getattr(f, "units", None) or []))
                    wanted[name] = [c for c in f.columns if c in _FIELDS]
                    stamp[name] = _own_time(name, f.columns)
                    untimed[name] = name in _UNTIMED and not ("TimeUS" in f.columns
                                                              or "TimeMS" in f.columns)
                row = [getattr(m, c) for c in wanted[name]]
                if untimed[name]:
                    row.append(last_t)
                rows[name].append(row)
                if stamp[name] is not None:
                    last_t = getattr(m, stamp[name][0]) * stamp[name][1]
            damage = _index_damage(reader) if binary else _Damage()
            skipped = _skipped_types(reader, binary)
        finally:
            _close(reader)
    printed = out.getvalue()
    tables = {name: _table(wanted[name] + ([_PREV_TIME] if untimed[name] else []), r)
              for name, r in rows.items()}
    params, bad_params = _params(pnames, pvalues)
    failed = printed.count("Failed to parse")
    return (tables, fmt, _texts(ver, msg), params, bad_params, damage, failed, printed,
            "pymavlink", skipped)


def _skipped_types(reader, binary: bool) -> dict[str, tuple[str, int]]:
    """Name -> (reason, records) of the types whose FMT had an unknown format character,
    their records counted by DFReader's index (a list by type id in binary logs, a dict by
    the name on the line in text logs)."""
    from fprlog.io.fast.dataflash import SKIPPED_SUFFIX, unsupported_formats

    formats = getattr(reader, "formats", {})
    counts = getattr(reader, "counts", None)
    ids = {f.name: t for t, f in formats.items()}

    def count(name: str) -> int:
        if name == "FMT":
            return 1                 # the one record redefining FMT, ignored
        if counts is None:
            return 0
        if binary:
            return int(counts[ids[name + SKIPPED_SUFFIX]])
        return int(counts.get(name, 0))

    return {n: (why, count(n)) for n, why in unsupported_formats(formats.values()).items()}


def _index_damage(reader) -> _Damage:
    """Runs of bad bytes, the stop and a cut record, from DFReader's record index.

    The gaps between indexed records are the bytes pymavlink's indexer skipped; after
    the last record it skips on to the next 0xA3 0x95 (where it stops: that record's
    type has no FMT) or to 3 bytes before the end, as :mod:`fprlog.io.fast.dataflash_scan`
    describes.
    """
    from fprlog.io.fast import dataflash_scan as ds
    from fprlog.io.fast.dataflash import STOP_REASONS

    size = int(reader.data_len)
    formats = getattr(reader, "formats", {})
    offsets = getattr(reader, "offsets", None) or []
    spans = sorted((int(o), formats[t].len) for t, offs in enumerate(offsets)
                   if t in formats for o in offs)
    d = _Damage(size=size)
    pos = 0
    for o, n in spans:
        if o > pos:
            d.runs, d.nbytes = d.runs + 1, d.nbytes + o - pos
        pos = max(pos, o + n)
    if pos > size:
        d.lacking = pos - size
    elif pos < size - 3:
        data = reader.data_map
        k = data.find(b"\xa3\x95", pos, size - 2)
        stop = k if k >= 0 else size - 3
        if stop > pos:
            d.runs, d.nbytes = d.runs + 1, d.nbytes + stop - pos
        if k >= 0:
            if data[k + 2] != 0x80:
                why = ds.STOP_UNKNOWN_TYPE
            else:
                why = ds.STOP_CUT_FMT if k + 4 >= size else ds.STOP_BAD_FMT_LENGTH
            d.stopped = {"offset": int(k), "reason": STOP_REASONS[why]}
        else:
            d.leftover = 3
    else:
        d.leftover = size - pos
    return d


def _close(reader) -> None:
    close = getattr(reader, "close", None)
    if close is not None:
        try:
            close()
        except Exception:  # noqa: BLE001 - closing a half-read file must not hide the data
            pass


def _table(columns: list[str], rows: list) -> dict[str, np.ndarray]:
    out = {}
    for i, c in enumerate(columns):
        col = [r[i] for r in rows]
        try:
            out[c] = np.asarray(col, dtype=np.float64)
        except (TypeError, ValueError):
            continue  # strings and arrays are not needed
    return out


def _time(name: str, t: dict[str, np.ndarray]) -> np.ndarray | None:
    if "TimeUS" in t:
        return t["TimeUS"] * 1e-6
    if name in _GPS_NAMES and "T" in t:
        return t["T"] * 1e-3
    if "TimeMS" in t:
        return t["TimeMS"] * 1e-3
    if _PREV_TIME in t:
        return t[_PREV_TIME]
    return None


def _instances(name: str, t: dict[str, np.ndarray], fixed: dict[str, int]):
    """(instance, row mask) pairs: from the I/Instance/C field, else the message name."""
    n = len(next(iter(t.values()))) if t else 0
    for field in ("I", "Instance", "C"):
        if field in t:
            ids = t[field].astype(int)
            return [(int(i), ids == i) for i in np.unique(ids)]
    return [(fixed[name], np.ones(n, bool))]


def _imu(tables) -> list[Stream]:
    out: dict[int, Stream] = {}
    for name in _IMU_NAMES:
        t = tables.get(name)
        if not t or not all(f in t for f in _IMU_F):
            continue
        time = _time(name, t)
        for inst, m in _instances(name, t, _IMU_NAMES):
            cols = {"gyro_x": t["GyrX"][m], "gyro_y": t["GyrY"][m], "gyro_z": t["GyrZ"][m],
                    "accel_x": t["AccX"][m], "accel_y": t["AccY"][m], "accel_z": t["AccZ"][m]}
            temp = "T" if "T" in t else "Temp" if "Temp" in t else None
            if temp is not None:
                cols["temperature"] = t[temp][m]
            src = f"{name}[{inst}]"
            out.setdefault(inst, make_stream("imu", time[m], cols, source=src, instance=inst))
    return [out[i] for i in sorted(out)]


#: GPS time (1980-01-06T00:00:00Z) in Unix seconds
_GPS_EPOCH_UNIX = 315964800.0
#: GPS - UTC (s) from these Unix times on: the leap seconds since 2006 (IERS Bulletin C)
_LEAP_SECONDS = ((1136073600.0, 14.0), (1230768000.0, 15.0), (1341100800.0, 16.0),
                 (1435708800.0, 17.0), (1483228800.0, 18.0))


def _start_wall_time(tables) -> float | None:
    """Unix time (s) of the boot clock's zero, from the first GPS record with a 3D fix and a
    GPS week: ``GWk`` and ``GMS`` (ms of the week; ``Week`` and ``TimeMS`` in logs before
    2016, whose boot time is ``T``), minus its boot time, GPS time turned into UTC by the
    leap seconds (:data:`_LEAP_SECONDS`). None without such a record."""
    for name in _GPS_NAMES:
        t = tables.get(name)
        if not t or "Status" not in t:
            continue
        week = t.get("GWk", t.get("Week"))
        ms = t.get("GMS", t.get("TimeMS") if "T" in t else None)
        boot = _time(name, t)
        if week is None or ms is None or boot is None:
            continue
        ok = np.flatnonzero((np.asarray(t["Status"]) >= 3) & (np.asarray(week) > 0))
        if ok.size == 0:
            continue
        i = int(ok[0])
        gps_s = _GPS_EPOCH_UNIX + float(week[i]) * 604800.0 + float(ms[i]) * 1e-3
        leap = next((v for since, v in reversed(_LEAP_SECONDS) if gps_s >= since), 13.0)
        return gps_s - leap - float(boot[i])
    return None


def _gps(tables) -> list[Stream]:
    acc: dict[int, tuple[np.ndarray, dict[str, np.ndarray]]] = {}
    for name in _GPA_NAMES:
        t = tables.get(name)
        if not t:
            continue
        time = _time(name, t)
        for inst, m in _instances(name, t, _GPA_NAMES):
            acc.setdefault(inst, (time[m], {k: t[k][m] for k in ("HAcc", "VAcc", "SAcc", "VDop")
                                            if k in t}))
    out: dict[int, Stream] = {}
    for name in _GPS_NAMES:
        t = tables.get(name)
        if not t or "Lat" not in t:
            continue
        time = _time(name, t)
        for inst, m in _instances(name, t, _GPS_NAMES):
            n = int(m.sum())
            tt = time[m]
            vn, ve = ned_velocity(t["Spd"][m], t["GCrs"][m])
            cols = {"lat": t["Lat"][m], "lon": t["Lng"][m], "height": t["Alt"][m],
                    "vel_n": vn, "vel_e": ve,
                    "vel_d": t["VZ"][m] if "VZ" in t else np.full(n, np.nan),
                    "fix_type": t["Status"][m].astype(np.int64),
                    "satellites": t["NSats"][m].astype(np.int64),
                    "h_acc": np.full(n, np.nan), "v_acc": np.full(n, np.nan),
                    "s_acc": np.full(n, np.nan),
                    "hdop": t["HDop"][m] if "HDop" in t else np.full(n, np.nan),
                    "vdop": np.full(n, np.nan)}
            if inst in acc:
                ta, va = acc[inst]
                for src_col, dst in (("HAcc", "h_acc"), ("VAcc", "v_acc"), ("SAcc", "s_acc"),
                                     ("VDop", "vdop")):
                    if src_col in va:
                        cols[dst] = nearest_match(tt, ta, va[src_col], tol=1e-4)
            notes = {"height_datum": "msl", "accuracy_source": "GPA" if inst in acc else None}
            out.setdefault(inst, make_stream("gps", tt, cols, source=f"{name}[{inst}]",
                                             instance=inst, notes=notes))
    return [out[i] for i in sorted(out)]


def _attitude(tables) -> Stream | None:
    t = tables.get("ATT")
    if not t or "Roll" not in t:
        return None
    cols = {"roll": np.radians(t["Roll"]), "pitch": np.radians(t["Pitch"]),
            "yaw": wrap_pi(np.radians(t["Yaw"]))}
    return make_stream("attitude", _time("ATT", t), cols, source="ATT")


def _instance_streams(names: dict[str, int], tables, fmt, build) -> list[Stream]:
    """One stream per instance (lowest first) of the message types ``names`` (the I field, or
    the name: ARSP/ASP2, BARO/BAR2/BAR3): ``build(name, t, time, mask, instance)`` each."""
    found: dict[int, Stream] = {}
    for name in names:
        t = tables.get(name)
        if not t:
            continue
        time = _time(name, t)
        for inst, m in _instances(name, t, names):
            if inst not in found:
                found[inst] = build(name, t, time, m, inst)
    return [found[i] for i in sorted(found)]


def _temperature(fmt, name: str, t, m) -> np.ndarray:
    """A ``Temp`` field (int16 of 100 * degC, ``c``) in degC; 0, which ArduPilot logs when the
    sensor gives no temperature (AP_Airspeed::Log_Airspeed), is NaN."""
    temp = t["Temp"][m] * _centi_scale(_field_info(fmt, name, "Temp")[1])
    return np.where(temp == 0.0, np.nan, temp)


def _airspeed(tables, fmt) -> list[Stream]:
    """ARSP/ASP2 instances: Airspeed (m/s, indicated), DiffPress (Pa), Temp (degC)."""
    def build(name, t, time, m, inst):
        cols = {"airspeed": t["Airspeed"][m]}
        if "DiffPress" in t:
            cols["diff_pressure"] = t["DiffPress"][m]
        if "Temp" in t:
            cols["temperature"] = _temperature(fmt, name, t, m)
        return make_stream("airspeed", time[m], cols, source=f"{name}[{inst}]", instance=inst,
                           notes={"airspeed_kind": "indicated"})

    usable = {n: tables[n] for n in _ARSP_NAMES if n in tables and "Airspeed" in tables[n]}
    return _instance_streams(_ARSP_NAMES, usable, fmt, build)


def _barometers(tables, fmt) -> list[Stream]:
    """BARO/BAR2/BAR3 instances: Press (Pa), Temp (degC)."""
    def build(name, t, time, m, inst):
        n = int(m.sum())
        cols = {"pressure": t["Press"][m],
                "temperature": (t["Temp"][m] * _centi_scale(_field_info(fmt, name, "Temp")[1])
                                if "Temp" in t else np.full(n, np.nan))}
        return make_stream("barometer", time[m], cols, source=f"{name}[{inst}]", instance=inst)

    usable = {n: tables[n] for n in _BARO_NAMES if n in tables and "Press" in tables[n]}
    return _instance_streams(_BARO_NAMES, usable, fmt, build)


def _wind(tables, fmt, estimator: str, core: int) -> Stream | None:
    """extra["onboard_wind"]: VWN, VWE (m/s, int16 of 100 * m/s) of one EKF core, from the
    message that holds them (EKF2 for NavEKF, NKF2/NKF7 for EKF2, XKF2/XKF7 for EKF3)."""
    for name, (gen, core0, role) in _EKF_NAMES.items():
        t = tables.get(name)
        if gen != estimator or role != "accel" or not t or "VWN" not in t or "VWE" not in t:
            continue
        if "C" in t:
            m = t["C"].astype(int) == core
        elif core0 == core:
            m = np.ones(len(t["VWN"]), bool)
        else:
            continue
        if not m.any():
            continue
        cols = {c: t[f][m] * _centi_scale(_field_info(fmt, name, f)[1])
                for c, f in (("wind_n", "VWN"), ("wind_e", "VWE"))}
        return make_stream("onboard_wind", _time(name, t)[m], cols, source=f"{name}[{core}]",
                           instance=core, notes={"source": f"{estimator} wind state, core {core}",
                                                 "estimator": estimator})
    return None


def _onboard_flow_angles(tables) -> Stream | None:
    """extra["onboard_flow_angles"]: AOA, SSA (deg -> rad), which ArduPlane computes from its
    airspeed, wind and velocity estimates (no vane): a comparison, not a sensor."""
    t = tables.get("AOA")
    if not t or "AOA" not in t or "SSA" not in t:
        return None
    return make_stream("onboard_flow_angles", _time("AOA", t),
                       {"alpha": np.radians(t["AOA"]), "beta": np.radians(t["SSA"])},
                       source="AOA", notes={"what": "the autopilot's computed angle of attack and "
                                                    "sideslip (AP_AHRS), not vane measurements"})


def _deg_scale(unit: str | None, fmt_char: str) -> float:
    """rad/s per logged unit of an EKF gyro-bias field."""
    if unit == "rad/s":
        return 1.0
    if fmt_char in "hH":          # raw centi-degrees per second, unscaled by pymavlink
        return np.pi / 180.0 / 100.0
    return np.pi / 180.0


def _centi_scale(fmt_char: str) -> float:
    """SI per logged unit of a field ArduPilot logs as an integer of 100 * value (EKF accel
    bias and wind, temperatures): 1 where the format scales it (``c``, ``C``) or it is a
    float, 0.01 for a plain integer."""
    return 1.0 if fmt_char in "cCfd" else 0.01


def _field_info(fmt, name: str, col: str) -> tuple[str | None, str]:
    cols, chars, units = fmt[name]
    i = cols.index(col)
    unit = units[i] if i < len(units) else None
    # FMT format strings carry no char for the message header; TimeUS etc. line up with cols
    return unit, chars[i] if i < len(chars) else "f"


def _bias(tables, fmt, params) -> list[Stream]:
    gyro: dict[tuple[str, int], tuple[np.ndarray, dict, str]] = {}
    accel: dict[tuple[str, int], tuple[np.ndarray, dict, str]] = {}
    for name, (gen, core0, role) in _EKF_NAMES.items():
        t = tables.get(name)
        if not t:
            continue
        time = _time(name, t)
        pairs = _instances(name, t, {name: core0}) if "C" in t else [(core0, np.ones(len(time), bool))]
        for core, m in pairs:
            if role == "gyro" and all(c in t for c in ("GX", "GY", "GZ")):
                unit, ch = _field_info(fmt, name, "GX")
                k = _deg_scale(unit, ch)
                gyro[(gen, core)] = (time[m], {"gyro_bias_x": t["GX"][m] * k, "gyro_bias_y": t["GY"][m] * k,
                                               "gyro_bias_z": t["GZ"][m] * k}, name)
            elif role == "accel":
                vals = {}
                for col, dst in (("AX", "accel_bias_x"), ("AY", "accel_bias_y"), ("AZ", "accel_bias_z"),
                                 ("AZbias", "accel_bias_z"), ("AZ1bias", "accel_bias_z")):
                    if col in t and dst not in vals:
                        vals[dst] = t[col][m] * _centi_scale(_field_info(fmt, name, col)[1])
                if vals:
                    accel[(gen, core)] = (time[m], vals, name)
    out = []
    for key in sorted(set(gyro) | set(accel), key=lambda k: (k[1], k[0])):
        gen, core = key
        if key in gyro:
            time, vals, gname = gyro[key]
        else:
            time, vals, gname = accel[key][0], {}, None
        vals = dict(vals)
        aname = None
        if key in accel:
            ta, va, aname = accel[key]
            for col, v in va.items():
                vals[col] = v if ta is time else nearest_match(time, ta, v, tol=0.05)
        src = "+".join(n for n in (gname, aname) if n) + f"[{core}]"
        notes = {"estimator": gen, "units_from": "ArduPilot AP_NavEKF logging (deg/s, 100*m/s^2)"}
        mask = params.get("EK3_IMU_MASK" if gen == "EKF3" else "EK2_IMU_MASK")
        if mask is not None and gen != "EKF1":
            imus = [i for i in range(8) if int(mask) >> i & 1]
            if core < len(imus):
                notes["imu_instance"] = imus[core]
        elif gen == "EKF1":
            notes["imu_instance"] = "blend of IMU 0 and 1 (accel_bias_z is IMU 0's)"
        out.append(make_stream("onboard_bias", time, bias_columns(len(time), vals), source=src,
                               instance=core, notes=notes))
    # one estimator generation: the one the autopilot used (AHRS_EKF_TYPE), else the newest logged
    gens = {s.notes["estimator"] for s in out}
    if len(gens) > 1:
        want = {2: "EKF2", 3: "EKF3"}.get(int(params.get("AHRS_EKF_TYPE", 0)))
        keep = want if want in gens else max(gens)
        out = [s for s in out if s.notes["estimator"] == keep] + \
              [s for s in out if s.notes["estimator"] != keep]
    return out


def _throttle(t: dict[str, np.ndarray]) -> np.ndarray | None:
    """CTUN's throttle output as 0..1: ThO (Copter 0..1, Plane percent) or the old ThrOut
    (Copter int16 0..1000); the scale is told from the largest value (<= 1.5: as is, <= 150:
    percent, else per mille)."""
    col = "ThO" if "ThO" in t else "ThrOut" if "ThrOut" in t else None
    if col is None:
        return None
    x = np.abs(t[col])
    top = np.nanmax(x) if np.isfinite(x).any() else 0.0
    return x if top <= 1.5 else x * 1e-2 if top <= 150.0 else x * 1e-3


def _motor_load(tables, fmt) -> Stream | None:
    """extra["motor_load"]: CTUN throttle (0..1, :func:`_throttle`) and battery 0's current
    (BAT.Curr A; the old CURR.Curr int16 cA), the current interpolated onto the CTUN times
    (its own times without CTUN)."""
    ctun = tables.get("CTUN")
    thr = _throttle(ctun) if ctun else None
    t_thr = _time("CTUN", ctun) if thr is not None else None
    t_cur = cur = None
    for name in ("BAT", "CURR"):
        b = tables.get(name)
        if b and "Curr" in b and _time(name, b) is not None:
            m = _instances(name, b, {name: 0})[0][1]
            t_cur = _time(name, b)[m]
            cur = b["Curr"][m] * _centi_scale(_field_info(fmt, name, "Curr")[1])
            src_cur = name
            break
    if thr is not None:
        cols = {"throttle": thr}
        if cur is not None:
            cols["current"] = interpolate_at(t_thr, t_cur, cur, 2.0)
        source = "CTUN" + (f"+{src_cur}" if cur is not None else "")
        return motor_load_stream(t_thr, cols, source=source)
    if cur is not None:
        return motor_load_stream(t_cur, {"current": cur}, source=src_cur)
    return None


def _mags(tables, params: dict[str, float], load: Stream | None) -> list[Stream]:
    """One ``mag`` stream per compass from MAG (I field) or MAG/MAG2/MAG3: MagX.. is ArduPilot's
    corrected field (``compass.get_field(i)``, int16 mGauss), undone with COMPASS_DIA/ODI/SCALE
    from PARM, the logged motor offset MOX.. (MOfsX.. in old logs) and the offsets: the PARM
    COMPASS_OFS values, or the logged OfsX.. per sample where those moved in flight (learning)
    by more than their 1 mGauss rounding. Health 0 samples are dropped and counted."""
    def build(name, t, time, m, inst):
        logged = np.column_stack([t[f"Mag{a}"][m] for a in "XYZ"])
        state = ardupilot_state_index(params, inst)
        cal = ardupilot_calibration(params, state)
        mo_cols = [c for c in (("MOX", "MOY", "MOZ"), ("MOfsX", "MOfsY", "MOfsZ"))
                   if all(f in t for f in c)]
        mo = np.column_stack([t[f][m] for f in mo_cols[0]]) if mo_cols else None
        notes: dict = {"logged_units": "mGauss", "calibration_in_effect": cal,
                       "correction": "ArduPilot: corrected = M (s (raw + OFS)) + MO (MAG MOX..)"}
        if state != inst:
            notes["parameter_set"] = state
        ofs = None
        if all(f"Ofs{a}" in t for a in "XYZ"):
            logged_ofs = np.column_stack([t[f"Ofs{a}"][m] for a in "XYZ"])
            param_ofs = np.array([cal.get(f"COMPASS_OFS{'' if state == 0 else state + 1}_{a}",
                                          0.0) for a in "XYZ"])
            if np.any(np.abs(logged_ofs - param_ofs) > 1.0):
                ofs = logged_ofs
                notes["offsets"] = "logged OfsX.. per sample (they differ from COMPASS_OFS)"
        raw, why = logged, []
        if cal or ofs is not None:
            raw, why = undo_ardupilot(logged, cal, state, motor_offset=mo,
                                      load=load_at(load, time[m]) if mo is None else None,
                                      offsets=ofs)
        else:
            why = ["the log holds no compass calibration parameters: the field is taken as raw"]
        notes["undone"] = bool(cal) or ofs is not None
        notes["undo_notes"] = why
        sick = t["Health"][m] == 0 if "Health" in t else None
        return mag_stream(time[m], raw, source=f"{name}[{inst}]", instance=inst, logged=logged,
                          int16=True, unhealthy=sick, repairs=Repairs(), notes=notes)

    usable = {n: tables[n] for n in _MAG_NAMES if n in tables}
    return [s for s in _instance_streams(_MAG_NAMES, usable, None, build) if s is not None]


def _vehicle_state(tables) -> Stream | None:
    """extra["vehicle_state"] from EV and ARM records (see the module docstring)."""
    times, armed, landed, used = [], [], [], []
    ev = tables.get("EV")
    if ev and "Id" in ev:
        ids = ev["Id"].astype(int)
        times.append(_time("EV", ev))
        armed.append(np.array([_EV_STATE.get(i, (np.nan, np.nan))[0] for i in ids]))
        landed.append(np.array([_EV_STATE.get(i, (np.nan, np.nan))[1] for i in ids]))
        used.append("EV")
    arm = tables.get("ARM")
    if arm and "ArmState" in arm:
        times.append(_time("ARM", arm))
        armed.append(np.where(arm["ArmState"] != 0, 1.0, 0.0))
        landed.append(np.full(len(arm["ArmState"]), np.nan))
        used.append("ARM")
    if not times:
        return None
    notes = {"events": "ArduPilot LogEvent ids (AP_Logger.h), ARM.ArmState"}
    if ev and "TimeUS" not in ev and "TimeMS" not in ev:
        notes["time_source"] = "EV has no time field: the time of the last timed record before it"
    return state_stream(np.concatenate(times), np.concatenate(armed), np.concatenate(landed),
                        source="+".join(used), notes=notes)


_NEEDED = {"GPS": ("Lat", "Lng", "Alt", "Spd", "GCrs", "Status", "NSats"),
           "ATT": ("Roll", "Pitch", "Yaw"), "ARSP": ("Airspeed",), "ASP": ("Airspeed",),
           "BARO": ("Press",), "BAR": ("Press",), "AOA": ("AOA", "SSA"),
           "MAG": ("MagX", "MagY", "MagZ")}


def _usable(tables: dict, notes: list[str]) -> dict:
    """The tables that have a time column and the columns their stream needs; the others
    (an FMT record damaged in its column names) are left out and named in ``notes``."""
    out = {}
    for name, t in tables.items():
        missing = [c for c in _NEEDED.get(name.rstrip("0123456789"), ()) if c not in t]
        if _time(name, t) is None:
            notes.append(f"{name} records skipped: their FMT has no TimeUS/TimeMS column")
        elif missing:
            notes.append(f"{name} records skipped: their FMT lacks {', '.join(missing)}")
        else:
            out[name] = t
    return out


def _build(path, tables, fmt, texts, params, bad_params, damage, failed, printed,
           decoder, skipped) -> FlightLog:
    flog = FlightLog(path=str(path), format="dataflash")
    tables = _usable(tables, flog.notes)
    flog.imu = _imu(tables)
    flog.gps = _gps(tables)
    flog.attitude = _attitude(tables)
    airspeed = _airspeed(tables, fmt)
    flog.airspeed = airspeed[0] if airspeed else None
    for s in airspeed[1:]:
        flog.extra[f"airspeed[{s.instance}]"] = s
    for k, s in enumerate(_barometers(tables, fmt)):
        flog.extra["barometer" if k == 0 else f"barometer[{s.instance}]"] = s
    bias = _bias(tables, fmt, params)
    primary = bias[0].notes["estimator"] if bias else None
    flog.onboard_bias = [s for s in bias if s.notes["estimator"] == primary]
    for s in bias:
        if s.notes["estimator"] != primary:
            flog.extra[f"onboard_bias:{s.source}"] = s
    wind = _wind(tables, fmt, primary, bias[0].instance) if bias else None
    if wind is not None:
        flog.extra["onboard_wind"] = wind
    angles = _onboard_flow_angles(tables)
    if angles is not None:
        flog.extra["onboard_flow_angles"] = angles
    state = _vehicle_state(tables)
    if state is not None:
        flog.extra[VEHICLE_STATE] = state
    load = _motor_load(tables, fmt)
    if load is not None:
        flog.extra[MOTOR_LOAD] = load
    flog.mag = _mags(tables, params, load)
    flog.params = params
    fw = next((p for p in map(parse_ardupilot_firmware, texts) if p), None)
    firmware = next((tx for tx in texts if parse_ardupilot_firmware(tx)), None)
    frame_text = next((tx for tx in texts if tx.startswith("Frame:")), None)
    family = fw[0] if fw else family_from_params(params)
    vtype = type_from_ardupilot(family, params, frame_text)
    corrupt, notes = damage.events()
    if failed:
        corrupt += failed
        notes.append(f"{failed} records could not be unpacked")
    if bad_params:
        corrupt += bad_params
        notes.append(f"{bad_params} PARM records with a NaN or infinite value skipped")
    for name, (why, count) in sorted(skipped.items()):
        corrupt += count
        notes.append(f"FMT: a record redefining FMT itself cannot be decoded ({why}): ignored"
                     if name == "FMT" else
                     f"{name}: {count} records skipped, its FMT record cannot be decoded "
                     f"({why})")
    flog.corrupt_packets = corrupt
    flog.notes.extend(notes)
    flog.meta.update({
        "vehicle_type": vtype,
        "vehicle_class": vehicle_class(vtype),
        "autopilot": "ardupilot",
        "firmware": firmware,
        "firmware_family": family,
        "frame": frame_text,
        "onboard_estimator": primary,
        "time_base": "autopilot boot clock (s)",
        "messages": {name: len(next(iter(t.values()))) if t else 0 for name, t in tables.items()},
        "decoder": decoder,
        "skipped_types": {name: why for name, (why, _) in sorted(skipped.items())},
    })
    start = _start_wall_time(tables)
    if start is not None:
        flog.meta["start_wall_time"] = start
    if printed.strip():
        _logger.debug("pymavlink said: %s", printed.strip()[:500])
    return flog
