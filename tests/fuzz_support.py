"""Mutation generators and the outcome check for fuzzing the log readers.

Shared by ``tests/test_fuzz_*.py`` (bounded CI runs) and ``benchmarks/fuzz_readers.py``
(the long recorded run). Three parts:

* record walkers that find the records of each format (tlog packets, DataFlash
  records and their FMT layouts, ULog records and their format definitions), so
  mutations can hit fields rather than random bytes only;
* mutators ``mutate(data, rng, fmt) -> bytes``: byte level (bit flips, truncation,
  duplicated, reordered and zero-filled chunks, garbage) and structure aware (huge
  length fields, non-UTF-8 strings, NaN/inf in float fields, time stamps jumping
  backwards and forwards, duplicated and reordered whole records). MAVLink packets
  edited by a structure-aware mutator get their CRC recomputed (X.25 with the
  message's CRC_EXTRA), so the damage reaches the reader instead of being rejected
  by the checksum;
* :func:`check_case`: read a mutated file with :func:`fprlog.io.read_log` and
  :func:`fprlog.prepare.prepare` and classify the outcome (``read``, ``refused`` or
  a failure kind), checking the invariants a successful read must keep.
"""

from __future__ import annotations

import contextlib
import os
import pathlib
import re
import signal
import struct
import traceback
from dataclasses import dataclass, field
from typing import Callable, Iterator

import numpy as np

from fprlog.errors import FprlogError

__all__ = [
    "FORMATS", "MUTATIONS", "Outcome", "check_case", "check_log", "format_of", "mutate",
    "real_seed_bytes", "simulated_seeds", "tlog_records", "dataflash_records", "ulog_records",
    "time_limit", "CaseTimeout",
]

FORMATS = ("tlog", "dataflash", "ulog", "csv")
#: bytes of each real log kept as a fuzzing seed (the readers take well under a second)
REAL_SLICE = {"tlog": 96 * 1024, "dataflash": 96 * 1024, "ulog": 256 * 1024}
_EXT_FORMAT = {".tlog": "tlog", ".bin": "dataflash", ".ulg": "ulog", ".csv": "csv"}
NASTY_FLOATS = (float("nan"), float("inf"), float("-inf"), 3.4e38, -3.4e38, 1e-45)
NON_UTF8 = (b"\xff", b"\xfe\xff", b"\xc3", b"\xed\xa0\x80", b"\x80\x80", b"\xf8\x88\x80\x80\x80")


def format_of(path: str | os.PathLike) -> str:
    """fprlog format name from a seed's extension."""
    return _EXT_FORMAT[pathlib.Path(path).suffix.lower()]


# --------------------------------------------------------------------------- walkers

@dataclass
class Record:
    """One record of a log: where it starts, its length and what it is."""

    start: int
    length: int
    kind: int                      # tlog msgid, DataFlash type, ULog record type
    body: int = 0                  # offset of the payload / fields from ``start``
    body_len: int = 0
    name: str = ""                 # DataFlash / ULog message name where known
    extra: dict = field(default_factory=dict)


def tlog_records(data: bytes) -> list[Record]:
    """MAVLink packets of a tlog (8-byte stamp + v1/v2 packet); resyncs over junk."""
    out, pos, n = [], 0, len(data)
    while pos + 8 + 8 <= n:
        m = data[pos + 8]
        if m == 0xFE:
            plen, hdr = data[pos + 9], 6
            msgid = data[pos + 8 + 5]
            total = 8 + hdr + plen + 2
        elif m == 0xFD:
            plen, hdr = data[pos + 9], 10
            if pos + 8 + hdr > n:
                break
            msgid = int.from_bytes(data[pos + 8 + 7:pos + 8 + 10], "little")
            total = 8 + hdr + plen + 2 + (13 if data[pos + 10] & 1 else 0)
        else:
            pos += 1
            continue
        if pos + total > n:
            break
        out.append(Record(pos, total, msgid, 8 + hdr, plen, extra={"hdr": hdr}))
        pos += total
    return out


def _mavlink_class(msgid: int):
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    return mavlink.mavlink_map.get(msgid)


def _struct_fields(fmt: str) -> list[tuple[int, str]]:
    """(offset, struct code with count) of each token of a little-endian struct format."""
    out, off = [], 0
    for count, code in re.findall(r"(\d*)([a-zA-Z?])", fmt.lstrip("<>=!@")):
        tok = f"{count}{code}"
        out.append((off, tok))
        off += struct.calcsize("<" + tok)
    return out


def tlog_fields(rec: Record) -> list[tuple[str, int, str]]:
    """(name, offset in the file, struct code) of a tlog packet's payload fields."""
    cls = _mavlink_class(rec.kind)
    if cls is None:
        return []
    toks = _struct_fields(cls.unpacker.format)
    return [(name, rec.start + rec.body + off, tok)
            for name, (off, tok) in zip(cls.ordered_fieldnames, toks)
            if off + struct.calcsize("<" + tok) <= rec.body_len]


def fix_tlog_crc(buf: bytearray, rec: Record) -> None:
    """Recompute the X.25 checksum of the packet ``rec`` in ``buf`` (in place)."""
    from pymavlink.generator.mavcrc import x25crc

    cls = _mavlink_class(rec.kind)
    if cls is None:
        return
    p0 = rec.start + 8
    end = rec.start + rec.body + rec.body_len
    crc = x25crc(bytes(buf[p0 + 1:end]))
    crc.accumulate(bytes([cls.crc_extra]))
    buf[end:end + 2] = struct.pack("<H", crc.crc)


_DF_FMT = struct.Struct("<BB4s16s64s")


def dataflash_records(data: bytes) -> tuple[list[Record], dict[int, tuple[int, str, str, list[str]]]]:
    """DataFlash records and the FMT table ``type -> (length, name, format, columns)``."""
    fmts: dict[int, tuple[int, str, str, list[str]]] = {0x80: (89, "FMT", "BBnNZ",
                                                                 "Type,Length,Name,Format,Columns".split(","))}
    out, pos, n = [], 0, len(data)
    while pos + 3 <= n:
        if data[pos] != 0xA3 or data[pos + 1] != 0x95 or data[pos + 2] not in fmts:
            pos += 1
            continue
        t = data[pos + 2]
        length = fmts[t][0]
        if length < 3 or pos + length > n:
            break
        name = fmts[t][1]
        if t == 0x80:
            typ, ln, nm, fm, cols = _DF_FMT.unpack_from(data, pos + 3)
            fmts[typ] = (ln, nm.rstrip(b"\0").decode("ascii", "replace"),
                         fm.rstrip(b"\0").decode("ascii", "replace"),
                         cols.rstrip(b"\0").decode("ascii", "replace").split(","))
        out.append(Record(pos, length, t, 3, length - 3, name=name))
        pos += length
    return out, fmts


def dataflash_fields(rec: Record, fmts) -> list[tuple[str, int, str]]:
    """(column, offset in the file, DataFlash format char) of a record."""
    from pymavlink.DFReader import FORMAT_TO_STRUCT

    if rec.kind not in fmts:
        return []
    _, _, fmt, cols = fmts[rec.kind]
    out, off = [], rec.body
    for ch, col in zip(fmt, cols):
        if ch not in FORMAT_TO_STRUCT:
            return out
        size = struct.calcsize("<" + FORMAT_TO_STRUCT[ch][0])
        if off + size > rec.length:
            return out
        out.append((col, rec.start + off, ch))
        off += size
    return out


_ULOG_TYPES = {"int8_t": ("b", 1), "uint8_t": ("B", 1), "int16_t": ("h", 2), "uint16_t": ("H", 2),
               "int32_t": ("i", 4), "uint32_t": ("I", 4), "int64_t": ("q", 8),
               "uint64_t": ("Q", 8), "float": ("f", 4), "double": ("d", 8), "bool": ("?", 1),
               "char": ("c", 1)}
_ULOG_HEADER = 16


def ulog_records(data: bytes) -> tuple[list[Record], dict[str, list[tuple[str, int, str]]]]:
    """ULog records after the 16-byte header, and the top-level field layout of each
    message format: ``name -> [(field, offset in the data payload after msg_id, type)]``."""
    out, pos, n = [], _ULOG_HEADER, len(data)
    defs: dict[str, list[tuple[str, int, str]]] = {}
    raw_defs: dict[str, list[tuple[str, int, str]]] = {}  # field, array length, type
    subs: dict[int, str] = {}
    while pos + 3 <= n:
        size, kind = struct.unpack_from("<HB", data, pos)
        if size == 0 or pos + 3 + size > n:
            break
        body = data[pos + 3:pos + 3 + size]
        rec = Record(pos, 3 + size, kind, 3, size)
        if kind == ord("F"):
            text = body.decode("ascii", "replace")
            name, _, rest = text.partition(":")
            fields = []
            for item in filter(None, rest.split(";")):
                typ, _, fname = item.strip().partition(" ")
                m = re.match(r"(\w+)(?:\[(\d+)\])?$", typ)
                if m:
                    fields.append((fname, int(m.group(2) or 1), m.group(1)))
            raw_defs[name] = fields
        elif kind == ord("A") and size >= 3:
            subs[struct.unpack_from("<H", body, 1)[0]] = body[3:].decode("ascii", "replace")
        elif kind == ord("D") and size >= 2:
            rec.name = subs.get(struct.unpack_from("<H", body, 0)[0], "")
            rec.body, rec.body_len = 5, size - 2
        out.append(rec)
        pos += 3 + size

    def sizeof(typ: str, depth: int = 0) -> int:
        if typ in _ULOG_TYPES:
            return _ULOG_TYPES[typ][1]
        if depth > 8 or typ not in raw_defs:
            return 0
        return sum(k * sizeof(t, depth + 1) for _, k, t in raw_defs[typ])

    for name, fields in raw_defs.items():
        off, layout = 0, []
        for fname, k, typ in fields:
            if typ in _ULOG_TYPES:
                for i in range(k):
                    layout.append((fname if k == 1 else f"{fname}[{i}]",
                                   off + i * _ULOG_TYPES[typ][1], typ))
            off += k * sizeof(typ)
        defs[name] = layout
    return out, defs


# --------------------------------------------------------------------------- byte mutators

def _span(rng: np.random.Generator, n: int, max_len: int | None = None) -> tuple[int, int]:
    max_len = max(1, min(n, max_len or n // 4 or 1))
    length = int(rng.integers(1, max_len + 1))
    a = int(rng.integers(0, max(1, n - length + 1)))
    return a, a + length


def bit_flips(data: bytes, rng: np.random.Generator, fmt: str) -> bytes:
    buf = bytearray(data)
    for _ in range(int(rng.integers(1, 33))):
        i = int(rng.integers(0, len(buf)))
        buf[i] ^= 1 << int(rng.integers(0, 8))
    return bytes(buf)


def truncate(data: bytes, rng: np.random.Generator, fmt: str) -> bytes:
    return data[:int(rng.integers(1, len(data)))]


def duplicate_chunk(data: bytes, rng: np.random.Generator, fmt: str) -> bytes:
    a, b = _span(rng, len(data), 8192)
    at = int(rng.integers(0, len(data) + 1))
    return data[:at] + data[a:b] * int(rng.integers(1, 4)) + data[at:]


def reorder_chunks(data: bytes, rng: np.random.Generator, fmt: str) -> bytes:
    a, b = _span(rng, len(data) // 2, 8192)
    c, d = _span(rng, len(data) - b, 8192)
    c, d = c + b, d + b
    return data[:a] + data[c:d] + data[b:c] + data[a:b] + data[d:]


def zero_fill(data: bytes, rng: np.random.Generator, fmt: str) -> bytes:
    a, b = _span(rng, len(data), 16384)
    return data[:a] + bytes(b - a) + data[b:]


def garbage(data: bytes, rng: np.random.Generator, fmt: str) -> bytes:
    a, b = _span(rng, len(data), 4096)
    return data[:a] + rng.integers(0, 256, b - a, dtype=np.uint8).tobytes() + data[b:]


# --------------------------------------------------------------------------- record helpers

def _records(data: bytes, fmt: str) -> list[Record]:
    if fmt == "tlog":
        return tlog_records(data)
    if fmt == "dataflash":
        return dataflash_records(data)[0]
    if fmt == "ulog":
        return ulog_records(data)[0]
    return _csv_lines(data)


def _csv_lines(data: bytes) -> list[Record]:
    out, pos = [], 0
    for line in data.splitlines(keepends=True):
        out.append(Record(pos, len(line), 0))
        pos += len(line)
    return out


def duplicate_records(data: bytes, rng: np.random.Generator, fmt: str) -> bytes:
    """Repeat a run of whole records (a radio or logger repeating a buffer)."""
    recs = _records(data, fmt)
    if len(recs) < 3:
        return duplicate_chunk(data, rng, fmt)
    i = int(rng.integers(1, len(recs)))
    j = min(len(recs), i + int(rng.integers(1, 40)))
    a, b = recs[i].start, recs[j - 1].start + recs[j - 1].length
    at = recs[int(rng.integers(i, j))].start if rng.random() < 0.5 else b
    return data[:at] + data[a:b] + data[at:]


def reorder_records(data: bytes, rng: np.random.Generator, fmt: str) -> bytes:
    """Swap two runs of whole records (out-of-order delivery)."""
    recs = _records(data, fmt)
    if len(recs) < 6:
        return reorder_chunks(data, rng, fmt)
    i = int(rng.integers(1, len(recs) - 4))
    j = int(rng.integers(i + 1, min(len(recs) - 2, i + 60) + 1))
    k = int(rng.integers(j + 1, min(len(recs) - 1, j + 60) + 1))
    a, b, c = recs[i].start, recs[j].start, recs[k].start
    return data[:a] + data[b:c] + data[a:b] + data[c:]


def huge_length(data: bytes, rng: np.random.Generator, fmt: str) -> bytes:
    """A length field set to an extreme value (0, 1, 2, 255, 65535, a huge array size)."""
    buf = bytearray(data)
    recs = _records(data, fmt)
    if not recs:
        return bit_flips(data, rng, fmt)
    if fmt == "tlog":
        r = recs[int(rng.integers(0, len(recs)))]
        buf[r.start + 9] = int(rng.choice([0, 1, 255, 254]))
    elif fmt == "dataflash":
        fmts = [r for r in recs if r.kind == 0x80]
        r = fmts[int(rng.integers(0, len(fmts)))] if fmts else recs[0]
        if rng.random() < 0.7:
            buf[r.start + 4] = int(rng.choice([0, 1, 2, 3, 255]))
        else:  # a format string asking for 16 strings of 64 bytes per record
            buf[r.start + 9:r.start + 25] = b"Z" * 16
    elif fmt == "ulog":
        r = recs[int(rng.integers(0, len(recs)))]
        roll = rng.random()
        if roll < 0.5:
            buf[r.start:r.start + 2] = struct.pack("<H", int(rng.choice([0, 1, 0xFFFF, 0x8000])))
        elif roll < 0.8 or r.kind != ord("F"):
            infos = [x for x in recs if x.kind in (ord("I"), ord("P"), ord("M"))]
            if infos:   # key length byte of an info / parameter record
                x = infos[int(rng.integers(0, len(infos)))]
                buf[x.start + 3 + (1 if x.kind == ord("M") else 0)] = 255
        else:           # an array size of a billion elements in a format definition
            text = bytes(buf[r.start + 3:r.start + r.length])
            new = re.sub(rb"\[\d+\]", b"[999999999]", text, count=1)
            if new == text:
                new = re.sub(rb"(float|uint64_t|int32_t) ", rb"\1[999999999] ", text, count=1)
            buf[r.start + 3:r.start + r.length] = new
            buf[r.start:r.start + 2] = struct.pack("<H", len(new) & 0xFFFF)
    else:
        i = int(rng.integers(0, len(recs)))
        cell = b"9" * int(rng.choice([400, 5000, 200_000])) if rng.random() < 0.5 else b"1e999999"
        r = recs[i]
        return data[:r.start] + cell + b"," + data[r.start:]
    return bytes(buf)


def _pack_value(code: str, value: float) -> bytes:
    if code in "fd":
        return struct.pack("<" + code, value)
    return b""


def nan_inf(data: bytes, rng: np.random.Generator, fmt: str) -> bytes:
    """NaN, +-inf or extreme values written into float fields of many records."""
    if fmt == "csv":
        return _csv_cells(data, rng, lambda r: str(r.choice(["nan", "inf", "-inf", "NaN", "1e400",
                                                              "-1e999", "Infinity", "3.4e38"])))
    buf = bytearray(data)
    edited = 0
    for rec, fields, fix in _field_sets(data, fmt):
        floats = [(name, off, code) for name, off, code in fields if code in ("f", "d", "float",
                                                                              "double", "4f")]
        if not floats or rng.random() > 0.2:
            continue
        name, off, code = floats[int(rng.integers(0, len(floats)))]
        code = {"float": "f", "double": "d", "4f": "f"}.get(code, code)
        value = float(rng.choice(NASTY_FLOATS))
        buf[off:off + struct.calcsize("<" + code)] = _pack_value(code, value)
        fix(buf, rec)
        edited += 1
        if edited >= 200:
            break
    return bytes(buf) if edited else bit_flips(data, rng, fmt)


_TIME_FIELDS = ("time_boot_ms", "time_usec", "TimeUS", "TimeMS", "timestamp")


def time_jumps(data: bytes, rng: np.random.Generator, fmt: str) -> bytes:
    """Time stamps jumping: one far-future or far-past outlier, a block shifted back or
    forward, or stamps stuck (repeated) over a run of records."""
    kind = str(rng.choice(["spike_future", "spike_past", "block_back", "block_forward", "stuck"]))
    if fmt == "csv":
        return _csv_time(data, rng, kind)
    buf = bytearray(data)
    sets = [(rec, [(n, o, c) for n, o, c in fields if n in _TIME_FIELDS], fix)
            for rec, fields, fix in _field_sets(data, fmt)]
    sets = [s for s in sets if s[1]]
    if fmt == "tlog" and rng.random() < 0.3:   # the receive stamp in front of each packet
        recs = tlog_records(data)
        sets = [(r, [("_wall", r.start, ">Q")], lambda b, r: None) for r in recs]
    if len(sets) < 2:
        return bit_flips(data, rng, fmt)
    i = int(rng.integers(0, len(sets)))
    span = 1 if kind.startswith("spike") else int(rng.integers(2, max(3, len(sets) - i)))
    delta = {"spike_future": float(rng.choice([3600.0, 1e6, 4e9])), "spike_past": -1e6,
             "block_back": -float(rng.choice([0.5, 5.0, 300.0])),
             "block_forward": float(rng.choice([0.5, 60.0, 3600.0])), "stuck": 0.0}[kind]
    first = None
    for rec, fields, fix in sets[i:i + span]:
        for name, off, code in fields:
            code = {"uint64_t": "<Q", "uint32_t": "<I"}.get(code, code)
            code = code if code[0] in "<>" else "<" + code
            size = struct.calcsize(code)
            (old,) = struct.unpack_from(code, buf, off)
            scale = 1e3 if name.endswith("_ms") or name == "TimeMS" else 1e6
            first = old if first is None else first
            new = first if kind == "stuck" else old + delta * scale
            limit = 2 ** (8 * size) - 1
            buf[off:off + size] = struct.pack(code, int(min(max(new, 0), limit)))
        fix(buf, rec)
    return bytes(buf)


def non_utf8(data: bytes, rng: np.random.Generator, fmt: str) -> bytes:
    """Invalid UTF-8 written into text: STATUSTEXT / PARAM_VALUE names, DataFlash MSG,
    PARM and FMT names, ULog info keys and values, CSV headers and cells."""
    bad = bytes(rng.choice(NON_UTF8))
    if fmt == "csv":
        lines = data.splitlines(keepends=True)
        for _ in range(int(rng.integers(1, 4))):
            i = int(rng.integers(0, min(len(lines), 40))) if rng.random() < 0.5 \
                else int(rng.integers(0, len(lines)))
            j = int(rng.integers(0, max(1, len(lines[i]))))
            lines[i] = lines[i][:j] + bad + lines[i][j:]
        return b"".join(lines)
    buf = bytearray(data)
    edited = 0
    for rec, fields, fix in _field_sets(data, fmt):
        texts = [(n, o, c) for n, o, c in fields if c in ("Z", "N", "n", "char") or c.endswith("s")]
        if not texts or rng.random() > 0.3:
            continue
        name, off, code = texts[int(rng.integers(0, len(texts)))]
        buf[off:off + len(bad)] = bad
        fix(buf, rec)
        edited += 1
    if fmt == "ulog":
        for rec in ulog_records(data)[0]:
            if rec.kind in (ord("I"), ord("P"), ord("F"), ord("A"), ord("L")) and rng.random() < 0.3:
                j = rec.start + 3 + int(rng.integers(0, max(1, rec.length - 3 - len(bad))))
                buf[j:j + len(bad)] = bad
                edited += 1
    return bytes(buf) if edited else garbage(data, rng, fmt)


def _field_sets(data: bytes, fmt: str) -> Iterator[tuple[Record, list, Callable]]:
    """(record, [(field, offset, code)], fix(buf, record)) for each decodable record."""
    if fmt == "tlog":
        for rec in tlog_records(data):
            yield rec, tlog_fields(rec), fix_tlog_crc
    elif fmt == "dataflash":
        recs, fmts = dataflash_records(data)
        for rec in recs:
            yield rec, dataflash_fields(rec, fmts), _no_fix
    elif fmt == "ulog":
        recs, defs = ulog_records(data)
        for rec in recs:
            if rec.kind == ord("D") and rec.name in defs:
                yield rec, [(n, rec.start + rec.body + o, t) for n, o, t in defs[rec.name]
                            if o + _ULOG_TYPES[t][1] <= rec.body_len], _no_fix


def _no_fix(buf: bytearray, rec: Record) -> None:
    return None


def _csv_cells(data: bytes, rng: np.random.Generator, value: Callable) -> bytes:
    lines = data.splitlines(keepends=True)
    body = [i for i, ln in enumerate(lines) if ln[:1] not in (b"#", b"t") and b"," in ln]
    for i in rng.choice(body, size=min(len(body), int(rng.integers(1, 60))), replace=False) \
            if body else []:
        cells = lines[i].rstrip(b"\r\n").split(b",")
        j = int(rng.integers(0, len(cells)))
        cells[j] = value(rng).encode()
        lines[i] = b",".join(cells) + b"\n"
    return b"".join(lines)


def _csv_time(data: bytes, rng: np.random.Generator, kind: str) -> bytes:
    lines = data.splitlines(keepends=True)
    body = [i for i, ln in enumerate(lines) if ln[:1].isdigit() or ln[:1] == b"-"]
    if len(body) < 2:
        return bit_flips(data, rng, "csv")
    i = int(rng.integers(0, len(body)))
    span = 1 if kind.startswith("spike") else int(rng.integers(2, len(body) - i + 1))
    delta = {"spike_future": 1e6, "spike_past": -1e6, "block_back": -5.0, "block_forward": 60.0,
             "stuck": 0.0}[kind]
    first = None
    for k in body[i:i + span]:
        cells = lines[k].rstrip(b"\r\n").split(b",")
        try:
            t = float(cells[0])
        except ValueError:
            continue
        first = t if first is None else first
        cells[0] = repr(first if kind == "stuck" else t + delta).encode()
        lines[k] = b",".join(cells) + b"\n"
    return b"".join(lines)


#: mutation name -> mutator(data, rng, fmt) -> bytes
MUTATIONS: dict[str, Callable[[bytes, np.random.Generator, str], bytes]] = {
    "bit_flips": bit_flips,
    "truncate": truncate,
    "duplicate_chunk": duplicate_chunk,
    "reorder_chunks": reorder_chunks,
    "zero_fill": zero_fill,
    "garbage": garbage,
    "duplicate_records": duplicate_records,
    "reorder_records": reorder_records,
    "huge_length": huge_length,
    "non_utf8": non_utf8,
    "nan_inf": nan_inf,
    "time_jumps": time_jumps,
}


def mutate(data: bytes, name: str, seed: int, fmt: str) -> bytes:
    """Apply mutation ``name`` with a generator seeded by ``seed`` (deterministic)."""
    out = MUTATIONS[name](data, np.random.default_rng(seed), fmt)
    return out if out else data[:1]


# --------------------------------------------------------------------------- seeds

def real_seed_bytes(path: pathlib.Path) -> bytes:
    """The first :data:`REAL_SLICE` bytes of a real log (never written back)."""
    with open(path, "rb") as f:
        return f.read(REAL_SLICE[format_of(path)])


def simulated_seeds(directory: pathlib.Path, duration_s: float = 8.0) -> list[pathlib.Path]:
    """Short simulated plane and copter flights as tlog, DataFlash and CSV files."""
    from fprlog.sim import simulate_flight
    from fprlog.sim.writers import write_log

    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for profile, seed in (("plane", 1), ("copter", 2)):
        flight = None
        for ext in (".tlog", ".bin", ".csv"):
            p = directory / f"sim_{profile}{ext}"
            if not p.exists():
                flight = flight or simulate_flight(profile, seed=seed, duration_s=duration_s)
                write_log(flight, p)
            paths.append(p)
    return paths


# --------------------------------------------------------------------------- outcome

class CaseTimeout(BaseException):
    """A case ran longer than its time limit (raised by :func:`time_limit`; a BaseException
    so that no reader's ``except Exception`` can take it for a decoding error)."""


@contextlib.contextmanager
def time_limit(seconds: float):
    """Raise :class:`CaseTimeout` in the main thread after ``seconds`` (SIGALRM)."""
    def on_alarm(signum, frame):
        raise CaseTimeout(f"case exceeded {seconds} s")

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@dataclass
class Outcome:
    """How one case ended.

    ``kind`` is ``read`` (a FlightLog that keeps the invariants), ``refused`` (an
    FprlogError with a clear one-line message), or a failure: ``crash`` (another
    exception), ``internal`` (an FprlogError wrapping a bug in fprlog's own code),
    ``invalid`` (a FlightLog breaking an invariant), ``unclear`` (an error message
    that does not name the file or spans lines), ``hang`` or ``memory``.
    """

    kind: str
    detail: str = ""
    error: str = ""
    repairs: int = 0

    @property
    def ok(self) -> bool:
        return self.kind in ("read", "refused")


def _innermost_frame(exc: BaseException) -> str:
    tb = traceback.extract_tb(exc.__traceback__)
    return tb[-1].filename if tb else ""


def _is_fprlog_bug(exc: BaseException) -> bool:
    """A wrapped cause raised inside fprlog's own code (not pymavlink, pyulog, numpy...)."""
    cause = exc.__cause__
    if cause is None or isinstance(cause, FprlogError):
        return False
    path = _innermost_frame(cause).replace("\\", "/")
    return "/fprlog/" in path and "/site-packages/" not in path


def check_log(flog) -> list[str]:
    """Invariants of a FlightLog read with ``clean=True``; the list of broken ones."""
    problems = []
    required = {"imu": ("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"),
                "attitude": ("roll", "pitch", "yaw"), "airspeed": ("airspeed",)}
    if not isinstance(flog.corrupt_packets, (int, np.integer)) or flog.corrupt_packets < 0:
        problems.append(f"corrupt_packets = {flog.corrupt_packets!r}")
    for label, s in flog.streams():
        t = np.asarray(s.time)
        if t.dtype != np.float64 or not np.all(np.isfinite(t)):
            problems.append(f"{label}: time not finite float64")
        elif len(t) > 1 and not np.all(np.diff(t) > 0):
            problems.append(f"{label}: time not strictly increasing")
        for name in required.get(s.kind, ()) if label in ("attitude", "airspeed") or \
                label.startswith("imu[") else ():
            if name in s and not np.all(np.isfinite(np.asarray(s[name], dtype=np.float64))):
                problems.append(f"{label}: non-finite {name} kept (not counted as repaired)")
        r = s.repairs
        if min(r.duplicate_timestamps, r.backward_timestamps, r.corrupt_packets,
               r.invalid_values) < 0:
            problems.append(f"{label}: negative repair count")
    for note in flog.notes:
        if not isinstance(note, str):
            problems.append(f"note {note!r} is not a string")
    return problems


def _repair_total(flog) -> int:
    return int(flog.corrupt_packets) + sum(s.repairs.total_dropped() + s.repairs.corrupt_packets
                                           for _, s in flog.streams())


def _message_problem(exc: FprlogError, path: pathlib.Path) -> str:
    text = str(exc)
    if not text.strip() or "\n" in text.strip():
        return "message empty or spans lines"
    if path.name not in text:
        return "message does not name the file"
    return ""


def check_case(path: pathlib.Path, *, prepare_too: bool = True) -> Outcome:
    """Read ``path`` (and prepare it) and classify the outcome (see :class:`Outcome`)."""
    from fprlog.io import read_log
    from fprlog.prepare import prepare

    path = pathlib.Path(path)
    try:
        flog = read_log(path)
    except CaseTimeout:
        raise
    except FprlogError as exc:
        err = f"{type(exc).__name__}: {exc}"
        if _is_fprlog_bug(exc):
            return Outcome("internal", _where(exc.__cause__), err)
        problem = _message_problem(exc, path)
        return Outcome("unclear", problem, err) if problem else Outcome("refused", "", err)
    except MemoryError as exc:
        return Outcome("memory", _where(exc), repr(exc))
    except Exception as exc:  # noqa: BLE001 - this is what the fuzzing looks for
        return Outcome("crash", _where(exc), f"{type(exc).__name__}: {exc}")
    problems = check_log(flog)
    if problems:
        return Outcome("invalid", "; ".join(problems[:3]))
    detail = ""
    if prepare_too:
        try:
            prepare(flog)
            detail = "prepared"
        except CaseTimeout:
            raise
        except FprlogError as exc:
            detail = f"prepare refused: {type(exc).__name__}"
            if "\n" in str(exc).strip():
                return Outcome("unclear", "prepare message spans lines", str(exc))
        except MemoryError as exc:
            return Outcome("memory", _where(exc), repr(exc))
        except Exception as exc:  # noqa: BLE001
            return Outcome("crash", "prepare: " + _where(exc), f"{type(exc).__name__}: {exc}")
    return Outcome("read", detail, "", _repair_total(flog))


def _where(exc: BaseException | None) -> str:
    if exc is None:
        return ""
    tb = traceback.extract_tb(exc.__traceback__)
    if not tb:
        return type(exc).__name__
    f = tb[-1]
    return f"{type(exc).__name__} at {pathlib.Path(f.filename).name}:{f.lineno} ({f.name})"
