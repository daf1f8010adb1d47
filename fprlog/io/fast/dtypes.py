"""numpy structured dtypes built from pymavlink's own message definitions.

MAVLink: each message class of a pymavlink dialect module carries its wire
layout -- ``unpacker.format`` (a ``struct`` format in wire order, fields
sorted by type size), ``ordered_fieldnames`` (the names in that order),
``fieldnames`` (declared order, the order pymavlink reports) and
``crc_extra``. :func:`mavlink_layouts` turns each into a :class:`MavlinkLayout`
whose record dtype puts per-record header columns first and the payload
fields at their wire offsets.

DataFlash: each FMT record becomes a pymavlink ``DFReader.DFFormat`` (its
``msg_struct``, ``msg_mults``, ``columns``); :func:`dataflash_dtypes` gives
the raw (on-disk) dtype and the decoded dtype, in which the format
characters DFReader scales (``c C e E L``: x 0.01 or x 1e-7) become float64.
"""

from __future__ import annotations

import functools
import importlib
import re
import struct
from dataclasses import dataclass
from types import ModuleType

import numpy as np

__all__ = [
    "HEADER_FIELDS",
    "HEADER_BYTES",
    "MavlinkLayout",
    "dialect_module",
    "mavlink_layouts",
    "DataFlashLayout",
    "dataflash_layout",
    "half_to_float",
]

_TOKEN = re.compile(r"(\d*)([a-zA-Z?])")
# struct code -> numpy scalar code (little-endian, as both formats are)
_NUMPY = {"b": "i1", "B": "u1", "h": "<i2", "H": "<u2", "i": "<i4", "I": "<u4",
          "q": "<i8", "Q": "<u8", "e": "<f2", "f": "<f4", "d": "<f8", "c": "S1"}

#: per-record columns of a decoded tlog message (name, dtype, byte offset)
HEADER_FIELDS: tuple[tuple[str, str, int], ...] = (
    ("_time_us", "<u8", 0),     # the tlog's 8-byte big-endian receive stamp, µs
    ("_timestamp", "<f8", 8),   # _time_us * 1e-6, pymavlink's msg._timestamp (s)
    ("_index", "<i8", 16),      # ordinal of the message in pymavlink's recv_msg() sequence
    ("_sysid", "u1", 24),
    ("_compid", "u1", 25),
    ("_seq", "u1", 26),
    ("_version", "u1", 27),     # 1 or 2 (MAVLink wire protocol of the packet)
    ("_incompat_flags", "u1", 28),
)
#: bytes before the payload in a decoded tlog record
HEADER_BYTES = 32


def _tokens(fmt: str) -> list[tuple[int, str]]:
    body = fmt.lstrip("<>=!@")
    out = []
    for count, code in _TOKEN.findall(body):
        out.append((int(count) if count else 1, code))
    return out


def _numpy_field(count: int, code: str):
    if code == "s":
        return f"S{count}"
    base = _NUMPY[code]
    return base if count == 1 else (base, (count,))


@dataclass(frozen=True)
class MavlinkLayout:
    """Wire layout of one MAVLink message type.

    Attributes
    ----------
    msgid, name : int, str
        Message id and pymavlink name (``msgname``).
    crc_extra : int
        The per-message CRC seed byte (MAVLink CRC_EXTRA).
    payload_size : int
        Full payload length in bytes (with MAVLink 2 extensions, when the dialect has them);
        shorter payloads are zero-padded, longer ones cut, as pymavlink does.
    dtype : numpy.dtype
        Record dtype: :data:`HEADER_FIELDS` then the payload fields in pymavlink's
        declared order (``fieldnames``) at their wire offsets + :data:`HEADER_BYTES`.
    text_fields : tuple of str
        char-array fields pymavlink turns into ``str`` (split at the first NUL, ASCII).
    """

    msgid: int
    name: str
    crc_extra: int
    payload_size: int
    dtype: np.dtype
    text_fields: tuple[str, ...]


def dialect_module(dialect: str | ModuleType = "ardupilotmega", mavlink2: bool = True) -> ModuleType:
    """The pymavlink dialect module: ``pymavlink.dialects.v20.<dialect>`` (or ``v10``).

    The v20 modules hold the MAVLink 2 extension fields and the message ids above 255;
    pymavlink's ``mavutil`` switches to them on the first MAVLink 2 packet it sees.
    """
    if isinstance(dialect, ModuleType):
        return dialect
    return importlib.import_module(f"pymavlink.dialects.{'v20' if mavlink2 else 'v10'}.{dialect}")


def _mavlink_layout(cls) -> MavlinkLayout:
    fmt = cls.unpacker.format
    fmt = fmt.decode() if isinstance(fmt, bytes) else fmt
    toks = _tokens(fmt)
    if len(toks) != len(cls.ordered_fieldnames):
        raise ValueError(f"{cls.msgname}: {len(toks)} struct fields for "
                         f"{len(cls.ordered_fieldnames)} names")
    offsets, formats, off = {}, {}, 0
    for (count, code), name in zip(toks, cls.ordered_fieldnames):
        offsets[name] = HEADER_BYTES + off
        formats[name] = _numpy_field(count, code)
        off += struct.calcsize("<" + (f"{count}{code}" if count > 1 else code))
    if off != cls.unpacker.size:
        raise ValueError(f"{cls.msgname}: field sizes {off} != struct size {cls.unpacker.size}")
    names = [n for n, _, _ in HEADER_FIELDS] + list(cls.fieldnames)
    dtype = np.dtype({
        "names": names,
        "formats": [f for _, f, _ in HEADER_FIELDS] + [formats[n] for n in cls.fieldnames],
        "offsets": [o for _, _, o in HEADER_FIELDS] + [offsets[n] for n in cls.fieldnames],
        "itemsize": HEADER_BYTES + off,
    })
    text = tuple(n for n, t in zip(cls.fieldnames, cls.fieldtypes)
                 if t == "char" and isinstance(formats[n], str) and formats[n].startswith("S"))
    return MavlinkLayout(cls.id, cls.msgname, int(cls.crc_extra), off, dtype, text)


@functools.lru_cache(maxsize=8)
def _layouts_cached(module: ModuleType) -> dict[int, MavlinkLayout]:
    return {int(mid): _mavlink_layout(cls) for mid, cls in module.mavlink_map.items()}


def mavlink_layouts(module: ModuleType) -> dict[int, MavlinkLayout]:
    """msgid -> :class:`MavlinkLayout` for every message of a pymavlink dialect module."""
    return _layouts_cached(module)


@functools.lru_cache(maxsize=1)
def _half_table() -> np.ndarray:
    bits = np.arange(1 << 16, dtype="<u2").tobytes()
    return np.array(struct.unpack(f"<{1 << 16}e", bits), dtype=np.float64)


def half_to_float(raw: np.ndarray) -> np.ndarray:
    """IEEE half floats (as ``<f2`` or ``<u2``) widened exactly as ``struct.unpack("<e")``
    widens them (a table of all 65536 values, so NaNs come out as Python makes them)."""
    return _half_table()[np.ascontiguousarray(raw).view("<u2")]


@dataclass(frozen=True)
class DataFlashLayout:
    """Byte layout of one DataFlash message type, from its pymavlink ``DFFormat``.

    Attributes
    ----------
    raw : numpy.dtype
        The record body (after the 3-byte header) as stored: ``fmt.msg_struct``.
    decoded : numpy.dtype
        Named columns as DFReader returns them: scaled characters as float64
        (value / (1 / mult), DFReader's arithmetic), ``g`` (half) as float64 through
        :func:`half_to_float`, ``a`` as 32 int16, FILE's ``Z`` as
        64 raw bytes (``V64``, as DFReader returns it), the rest as stored.
    scaled : dict
        column -> (mult, divide): DFReader divides by ``1 / mult`` when 0 < mult < 1,
        else multiplies by ``mult``.
    text_fields : tuple of str
        Columns DFReader decodes to ``str`` (``n N Z``).
    """

    raw: np.dtype
    decoded: np.dtype
    scaled: dict
    text_fields: tuple[str, ...]


def dataflash_layout(fmt) -> DataFlashLayout:
    """The :class:`DataFlashLayout` of a pymavlink ``DFReader.DFFormat``.

    Columns beyond the format string are left out (DFReader cannot return them);
    of repeated column names only the last is kept (``DFFormat.colhash`` keeps the
    last); unnamed columns are kept as padding.
    """
    from pymavlink.DFReader import FORMAT_TO_STRUCT

    chars = list(fmt.msg_fmts)
    raw_fmts, offsets, off = [], [], 0
    for c in chars:
        code = FORMAT_TO_STRUCT[c][0]
        (count, scode), = _tokens(code)
        if c == "a":
            raw_fmts.append(("<i2", (32,)))
        elif c == "Z" and fmt.name == "FILE":  # DFReader returns FILE contents as raw bytes
            raw_fmts.append("V64")
        else:
            raw_fmts.append(_numpy_field(count, scode))
        offsets.append(off)
        off += struct.calcsize("<" + code)
    last = {}
    for i, name in enumerate(fmt.columns[:len(chars)]):
        if name:
            last[name] = i
    keep = sorted(last.values())
    names = [fmt.columns[i] for i in keep]
    raw = np.dtype({"names": names, "formats": [raw_fmts[i] for i in keep],
                    "offsets": [offsets[i] for i in keep], "itemsize": off})
    scaled, dec_formats, text = {}, [], []
    for i in keep:
        mult = fmt.msg_mults[i]
        name = fmt.columns[i]
        if mult is not None:
            scaled[name] = (float(mult), bool(0.0 < mult < 1.0))
            dec_formats.append("<f8")
        elif chars[i] == "g":  # half floats: as Python's struct widens them (see half_to_float)
            dec_formats.append("<f8")
        else:
            dec_formats.append(raw_fmts[i])
        if fmt.msg_types[i] is str and not (fmt.name == "FILE" and chars[i] == "Z"):
            text.append(name)
    decoded = np.dtype({"names": names, "formats": dec_formats})
    return DataFlashLayout(raw, decoded, scaled, tuple(text))
