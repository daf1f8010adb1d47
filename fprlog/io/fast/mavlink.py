"""Columnar decoding of MAVLink telemetry logs (``.tlog``), value for value pymavlink's.

:func:`decode_tlog` makes two passes of :func:`fprlog.io.fast.mavlink_scan.scan`
over memory-mapped windows of the file: the first counts the messages of each
type (and records every BAD_DATA), the second copies the requested types'
packets straight into preallocated numpy structured arrays whose dtypes come
from the pymavlink dialect's message classes (:mod:`fprlog.io.fast.dtypes`).
Field values are the raw wire values pymavlink returns (its ``float`` of a
float32, its ``int``); char arrays stay bytes, :func:`mavlink_text` decodes
them as pymavlink's message classes do.

The scan is pymavlink's ``mavlogfile.recv_msg`` loop, so a corrupt file yields
the same messages, the same BAD_DATA records and the same UNKNOWN messages as
``mavutil.mavlogfile(path, robust_parsing=True)`` with the same dialect module.
"""

from __future__ import annotations

import functools
import logging
import os
import time
from collections import Counter
from dataclasses import dataclass, field
from types import ModuleType
from typing import Iterable

import numpy as np

from fprlog.errors import LogFormatError
from fprlog.io.fast import mavlink_scan as ms
from fprlog.io.fast.dtypes import MavlinkLayout, dialect_module, mavlink_layouts
from fprlog.io.fast.mapping import DEFAULT_CHUNK_BYTES, MappedFile

__all__ = ["TlogColumns", "decode_tlog", "mavlink_text", "EVENT_DTYPE", "BAD_KINDS"]

_logger = logging.getLogger(__name__)

_IDS = 1 << 16  # message ids tabulated (every id of pymavlink's dialects is below this)
#: one record per BAD_DATA pymavlink returns
EVENT_DTYPE = np.dtype([("index", "<i8"), ("offset", "<i8"), ("kind", "u1"), ("msgid", "<i8"),
                        ("length", "<i8")])
#: event ``kind`` code -> pymavlink's BAD_DATA reason
BAD_KINDS = {ms.BAD_PREFIX: "Bad prefix", ms.BAD_FLAGS: "invalid incompat_flags",
             ms.BAD_CRC: "invalid MAVLink CRC"}


def mavlink_text(values: Iterable[bytes]) -> list[str]:
    """char-array values as pymavlink's message classes give them: up to the first NUL, ASCII
    with undecodable bytes replaced (``text.split(b"\\x00", 1)[0].decode("ascii", "replace")``)."""
    return [bytes(v).split(b"\x00", 1)[0].decode("ascii", errors="replace") for v in values]


@dataclass
class TlogColumns:
    """What :func:`decode_tlog` found in a tlog.

    Attributes
    ----------
    path : str
    size : int
        File size, bytes.
    dialect : str
        The pymavlink dialect module the file was decoded with.
    messages : dict
        Message name -> structured array (one row per good message, in file order):
        ``_time_us`` (receive stamp, µs), ``_timestamp`` (s, pymavlink's
        ``msg._timestamp``), ``_index`` (ordinal among all messages pymavlink returns,
        BAD_DATA included), ``_sysid``, ``_compid``, ``_seq``, ``_version``,
        ``_incompat_flags``, then the message fields with pymavlink's names (array
        fields as subarrays, char arrays as bytes). Only the requested types.
    counts : dict
        Message name -> number of good messages, for every type in the file.
    unknown : dict
        Message id -> number of UNKNOWN_<id> messages (ids the dialect lacks, returned
        by pymavlink without a CRC check).
    bad_data : int
        BAD_DATA messages, as pymavlink returns them; split into ``bad_prefix``,
        ``bad_crc`` and ``bad_flags``.
    bad_crc_ids : dict
        Message id -> CRC failures (pymavlink's "invalid MAVLink CRC in msgID N").
    events : numpy.ndarray
        One row per BAD_DATA (:data:`EVENT_DTYPE`): ordinal, file offset reached when it
        was returned, kind (:data:`BAD_KINDS`), apparent id (CRC failures), bytes.
    total_messages : int
        Everything pymavlink's ``recv_msg`` returns: good, UNKNOWN and BAD_DATA.
    layouts : dict
        Message name -> :class:`~fprlog.io.fast.dtypes.MavlinkLayout` of the decoded types.
    stats : dict
        ``elapsed_s``, ``passes_s``, ``windows``, ``chunk_bytes``.
    """

    path: str
    size: int
    dialect: str
    messages: dict[str, np.ndarray]
    counts: dict[str, int]
    unknown: dict[int, int]
    bad_data: int
    bad_prefix: int
    bad_crc: int
    bad_flags: int
    bad_crc_ids: dict[int, int]
    events: np.ndarray
    total_messages: int
    layouts: dict[str, MavlinkLayout] = field(repr=False)
    stats: dict = field(default_factory=dict)

    def text(self, name: str, column: str) -> list[str]:
        """A char-array column of ``messages[name]`` decoded as pymavlink does."""
        return mavlink_text(self.messages[name][column])

    @property
    def nbytes(self) -> int:
        """Bytes held by the decoded columns."""
        return int(sum(a.nbytes for a in self.messages.values()))


@dataclass(frozen=True)
class _Tables:
    module: ModuleType
    layouts: dict[int, MavlinkLayout]
    by_name: dict[str, int]
    crc_extra: np.ndarray
    known: np.ndarray
    payload_size: np.ndarray


@functools.lru_cache(maxsize=8)
def _tables(module: ModuleType) -> _Tables:
    layouts = mavlink_layouts(module)
    crc = np.zeros(_IDS, np.uint8)
    known = np.zeros(_IDS, np.bool_)
    psize = np.zeros(_IDS, np.int64)
    for mid, lay in layouts.items():
        crc[mid], known[mid], psize[mid] = lay.crc_extra, True, lay.payload_size
    return _Tables(module, layouts, {lay.name: mid for mid, lay in layouts.items()}, crc, known, psize)


class _Pass:
    """State and outputs of one scan over the file."""

    def __init__(self, events: int) -> None:
        self.ist, self.ust, self.fst, self.buf = ms.new_state()
        self.counts = np.zeros(_IDS, np.int64)
        self.ev = np.zeros(max(events, 64), EVENT_DTYPE)
        self.windows = 0

    def grow_events(self) -> None:
        new = np.zeros(2 * len(self.ev), EVENT_DTYPE)
        new[:len(self.ev)] = self.ev
        self.ev = new


def _run(mf: MappedFile, t: _Tables, p: _Pass, chunk: int, slot_of, out, base, stride, cap,
         count, write: bool) -> None:
    while True:
        start = int(p.ist[0])
        with mf.window(start, start + chunk) as (win, wstart):
            ev = p.ev
            code = ms.scan(win, wstart, mf.size, p.ist, p.ust, p.fst, p.buf, t.crc_extra, t.known,
                           t.payload_size, p.counts, ev["index"], ev["offset"],
                           ev["kind"], ev["msgid"], ev["length"], slot_of, out, base, stride,
                           cap, count, write)
        p.windows += 1
        if code == ms.DONE:
            return
        if code == ms.EVENTS_FULL:
            p.grow_events()
        elif code != ms.NEED_BYTES:
            raise LogFormatError(f"internal scanner error {code} at byte {p.ist[0]}", mf.path)


def _wanted(t: _Tables, types: Iterable[str] | None, counts: np.ndarray) -> list[int]:
    if types is None:
        return [int(i) for i in np.flatnonzero(counts)]
    if isinstance(types, str):
        types = [types]
    missing = sorted(set(types) - set(t.by_name))
    if missing:
        raise ValueError(f"message types not in dialect {t.module.__name__}: {', '.join(missing)}")
    return sorted({t.by_name[n] for n in types})


def _second_pass(mf: MappedFile, t: _Tables, p1: _Pass, ids: list[int],
                 chunk: int) -> dict[str, np.ndarray]:
    """Allocate the requested types' arrays (sizes from pass 1) and fill them in pass 2."""
    n = np.array([p1.counts[i] for i in ids], np.int64)
    stride = np.array([t.layouts[i].dtype.itemsize for i in ids], np.int64)
    base = np.concatenate([[0], np.cumsum(n * stride)]).astype(np.int64)
    out = np.zeros(max(int(base[-1]), 1), np.uint8)
    slot_of = np.full(_IDS, -1, np.int32)
    for k, i in enumerate(ids):
        slot_of[i] = k
    count = np.zeros(len(ids), np.int64)
    if n.sum():
        p2 = _Pass(int(p1.ist[7]) + 1)
        _run(mf, t, p2, chunk, slot_of, out, base[:-1].copy(), stride, n, count, True)
        if not np.array_equal(count, n) or p2.ist[6] != p1.ist[6]:
            raise LogFormatError("the file changed while it was being read", mf.path)
    messages = {}
    for k, i in enumerate(ids):
        arr = np.ndarray((int(n[k]),), dtype=t.layouts[i].dtype, buffer=out, offset=int(base[k]))
        np.multiply(arr["_time_us"], 1.0e-6, out=arr["_timestamp"])
        messages[t.layouts[i].name] = arr
    return messages


def _result(mf: MappedFile, t: _Tables, p1: _Pass, messages: dict) -> TlogColumns:
    allev = p1.ev[:int(p1.ist[7])]
    unknown = Counter(allev["msgid"][allev["kind"] == ms.UNKNOWN].tolist())
    ev = allev[allev["kind"] != ms.UNKNOWN]
    kinds = ev["kind"]
    crc_ids = Counter(ev["msgid"][kinds == ms.BAD_CRC].tolist())
    return TlogColumns(
        path=mf.path, size=mf.size, dialect=t.module.__name__, messages=messages,
        counts={t.layouts[int(i)].name: int(p1.counts[i]) for i in np.flatnonzero(p1.counts)},
        unknown=dict(sorted(unknown.items())), bad_data=len(ev),
        bad_prefix=int((kinds == ms.BAD_PREFIX).sum()), bad_crc=int((kinds == ms.BAD_CRC).sum()),
        bad_flags=int((kinds == ms.BAD_FLAGS).sum()), bad_crc_ids=dict(sorted(crc_ids.items())),
        events=ev.copy(), total_messages=int(p1.ist[6]),
        layouts={name: t.layouts[t.by_name[name]] for name in messages})


def decode_tlog(path: str | os.PathLike, types: Iterable[str] | None = None, *,
                dialect: str | ModuleType = "ardupilotmega", mavlink2: bool = True,
                chunk_bytes: int = DEFAULT_CHUNK_BYTES) -> TlogColumns:
    """Decode a tlog into per-type numpy structured arrays, exactly as pymavlink reads it.

    Parameters
    ----------
    path : str or os.PathLike
        The tlog (8-byte big-endian µs stamp + one MAVLink v1 or v2 packet per record).
    types : iterable of str, optional
        Message names to materialise (pymavlink names, e.g. ``"RAW_IMU"``); all types
        present when omitted. Every type is counted either way.
    dialect : str or module
        pymavlink dialect name, or a dialect module (``pymavlink.dialects.v20.ardupilotmega``).
    mavlink2 : bool
        Use the v20 module of the dialect (extension fields, ids above 255), as pymavlink
        does once it has seen a MAVLink 2 packet; False for the v10 module.
    chunk_bytes : int
        Bytes of the file mapped at a time (at least 4096).

    Returns
    -------
    TlogColumns

    Raises
    ------
    LogFormatError
        The file cannot be opened.
    ValueError
        A requested type is not in the dialect.

    Notes
    -----
    pymavlink's per-message CRC (X.25, CRC_EXTRA from the message class), MAVLink 2
    signing (13 bytes, not verified, as pymavlink without a key), truncated payloads
    (zero-padded) and its resynchronisation (see :mod:`fprlog.io.fast.mavlink_scan`)
    are reproduced exactly, so the decoded values, counts and BAD_DATA counts equal
    ``mavutil.mavlogfile(path, robust_parsing=True)`` with the same dialect module.
    """
    t0 = time.perf_counter()
    t = _tables(dialect_module(dialect, mavlink2))
    chunk = max(int(chunk_bytes), 4096)
    try:
        mf = MappedFile(path)
    except OSError as exc:
        raise LogFormatError(f"cannot open: {exc.strerror or exc}", path) from None
    with mf:
        zero = np.zeros(1, np.int64)
        p1 = _Pass(64)
        _run(mf, t, p1, chunk, np.full(_IDS, -1, np.int32), np.zeros(1, np.uint8), zero, zero,
             zero, zero.copy(), False)
        t1 = time.perf_counter()
        ids = _wanted(t, types, p1.counts)
        messages = _second_pass(mf, t, p1, ids, chunk)
    t2 = time.perf_counter()
    res = _result(mf, t, p1, messages)
    res.stats = {"elapsed_s": time.perf_counter() - t0, "passes_s": (t1 - t0, t2 - t1),
                 "windows": p1.windows, "chunk_bytes": chunk}
    _logger.debug("%s: %d messages (%d BAD_DATA) in %.3f s", path, res.total_messages, res.bad_data,
              res.stats["elapsed_s"])
    return res
