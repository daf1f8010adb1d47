"""pymavlink as the reference for the fast decoders: read a log the way the readers do and
compare every field of every message with the columnar result."""

from __future__ import annotations

import array
import contextlib
import io
from collections import Counter, defaultdict

import numpy as np
from pymavlink import DFReader, mavutil

from fprlog.io.fast import dataflash_text, mavlink_text

#: message types fprlog's tlog reader uses
TLOG_TYPES = ("RAW_IMU", "SCALED_IMU", "SCALED_IMU2", "SCALED_IMU3", "HIGHRES_IMU", "GPS_RAW_INT",
              "GPS2_RAW", "GLOBAL_POSITION_INT", "ATTITUDE", "ATTITUDE_QUATERNION", "VFR_HUD",
              "HEARTBEAT", "STATUSTEXT", "PARAM_VALUE", "SENSOR_OFFSETS", "AHRS", "SYSTEM_TIME")
#: message types fprlog's DataFlash reader uses
DF_TYPES = ("IMU", "IMU2", "IMU3", "GPS", "GPS2", "GPA", "GPA2", "ATT", "ARSP", "ASP2", "PARM",
            "MSG", "VER", "EKF1", "EKF2", "EKF3", "EKF4", "NKF1", "NKF2", "NKF6", "NKF7",
            "XKF1", "XKF2", "XKF6", "XKF7")


def pymavlink_tlog(path, module) -> list:
    """Every message ``mavutil.mavlogfile(path, robust_parsing=True).recv_msg()`` returns,
    with the dialect module fixed (no switch on the first MAVLink 2 packet)."""
    saved = mavutil.mavlink
    mavutil.mavlink = module
    try:
        conn = mavutil.mavlogfile(str(path), robust_parsing=True)
        conn.first_byte = False
        msgs = []
        try:
            while (m := conn.recv_msg()) is not None:
                msgs.append(m)
        finally:
            conn.close()
    finally:
        mavutil.mavlink = saved
    return msgs


def pymavlink_dataflash(path, types) -> tuple[dict[str, list], str]:
    """Messages ``DFReader_binary.recv_match(type=types)`` returns, per type, and what it printed."""
    out = defaultdict(list)
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(buf):
        reader = DFReader.DFReader_binary(str(path), zero_time_base=False)
        while (m := reader.recv_match(type=list(types))) is not None:
            out[m.get_type()].append(m)
    return dict(out), buf.getvalue()


def _bits(values) -> np.ndarray:
    with np.errstate(invalid="ignore"):  # signalling NaNs quieten when widened, as in struct
        return np.ascontiguousarray(np.asarray(values, dtype=np.float64)).view(np.uint64)


def same_column(mine: np.ndarray, theirs: list, text=None) -> bool:
    """True when a decoded column equals pymavlink's values: bit-identical floats, equal
    integers, equal strings/bytes, equal arrays."""
    if len(mine) != len(theirs):
        return False
    if not len(theirs):
        return True
    first = theirs[0]
    if isinstance(first, str):
        return text(mine) == list(theirs)
    if isinstance(first, bytes):
        return [bytes(v) for v in mine] == list(theirs)
    if isinstance(first, array.array):
        theirs = [list(v) for v in theirs]
    if mine.dtype.kind == "f" or mine.dtype.base.kind == "f":
        a, b = _bits(mine), _bits(theirs)
        return a.shape == b.shape and bool(np.array_equal(a, b))
    return mine.tolist() == [list(v) if isinstance(v, list) else v for v in theirs]


def compare_tlog(res, msgs) -> list[str]:
    """Differences between a TlogColumns and pymavlink's message list (empty when equal)."""
    problems = []
    by_type = defaultdict(list)
    idx = defaultdict(list)
    for k, m in enumerate(msgs):
        by_type[m.get_type()].append(m)
        idx[m.get_type()].append(k)
    good = {t: len(v) for t, v in by_type.items() if t != "BAD_DATA" and not t.startswith("UNKNOWN_")}
    if good != res.counts:
        problems.append(f"counts differ: {set(good.items()) ^ set(res.counts.items())}")
    if len(by_type.get("BAD_DATA", [])) != res.bad_data:
        problems.append(f"BAD_DATA {len(by_type.get('BAD_DATA', []))} != {res.bad_data}")
    unknown = {int(t[8:]): len(v) for t, v in by_type.items() if t.startswith("UNKNOWN_")}
    if unknown != res.unknown:
        problems.append(f"UNKNOWN {unknown} != {res.unknown}")
    if len(msgs) != res.total_messages:
        problems.append(f"total {len(msgs)} != {res.total_messages}")
    bad_idx = [k for k, m in enumerate(msgs) if m.get_type() == "BAD_DATA"]
    if bad_idx != res.events["index"].tolist():
        problems.append("BAD_DATA positions differ")
    crc_ids = Counter(int(m.reason.split("msgID ")[1].split()[0]) for m in by_type.get("BAD_DATA", [])
                      if "invalid MAVLink CRC" in m.reason)
    if dict(crc_ids) != res.bad_crc_ids:
        problems.append(f"bad CRC ids {dict(crc_ids)} != {res.bad_crc_ids}")
    for name, arr in res.messages.items():
        ms = by_type.get(name, [])
        if len(ms) != len(arr):
            problems.append(f"{name}: {len(arr)} rows, pymavlink {len(ms)}")
            continue
        checks = {
            "_timestamp": [m._timestamp for m in ms], "_sysid": [m.get_srcSystem() for m in ms],
            "_compid": [m.get_srcComponent() for m in ms], "_seq": [m.get_seq() for m in ms],
            "_index": idx.get(name, []),
        }
        for f in res.layouts[name].dtype.names:
            if not f.startswith("_"):
                checks[f] = [getattr(m, f) for m in ms]
        for f, theirs in checks.items():
            if not same_column(arr[f], theirs, mavlink_text):
                problems.append(f"{name}.{f} differs")
    return problems


def compare_dataflash(res, ref: dict[str, list]) -> list[str]:
    """Differences between a DataFlashColumns and pymavlink's messages per type."""
    problems = []
    for name in set(ref) | set(n for n, a in res.messages.items() if len(a)):
        ms = ref.get(name, [])
        arr = res.messages.get(name)
        if arr is None or len(arr) != len(ms):
            problems.append(f"{name}: {None if arr is None else len(arr)} rows, pymavlink {len(ms)}")
            continue
        for f in arr.dtype.names:
            if f == "_offset":
                continue
            if not same_column(arr[f], [getattr(m, f) for m in ms], dataflash_text):
                problems.append(f"{name}.{f} differs")
    return problems
