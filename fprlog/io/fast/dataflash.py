"""Columnar decoding of ArduPilot binary DataFlash logs (``.bin``), value for value DFReader's.

:func:`decode_dataflash` indexes the records as pymavlink's ``dfindexer`` does
(:mod:`fprlog.io.fast.dataflash_scan`), builds the formats from the FMT, UNIT,
MULT and FMTU records with pymavlink's own ``DFFormat`` in the order
``DFReader_binary.init_arrays_fast`` does, and decodes each requested type
with a numpy structured dtype of its ``msg_struct``. Columns come out as
``DFMessage.__getattr__`` returns them: format characters ``c C e E L`` as
float64 divided by ``1 / mult`` (DFReader's own arithmetic, so the floats are
bit-identical), ``a`` as 32 int16, strings as bytes (:func:`dataflash_text`
decodes them as DFReader does), the rest as stored; instance fields are
ordinary columns and named in ``formats[name].instance_field``.

The messages are those ``DFReader_binary.recv_match(type=[...])`` returns: the
indexed records of each type, less a last record cut by the end of the file.
Files where DFReader's behaviour depends on the order it happened to parse
records in (a type defined by two different FMT records, a format whose
length disagrees with its struct) raise :class:`~fprlog.errors.FastPathUnsupported`
so the caller can use DFReader itself.

An FMT record holding a format character DFReader does not know (a damaged FMT,
or a newer firmware's type) makes DFReader refuse the whole file. Both decoders
here build formats with :class:`TolerantFormat` instead (:func:`tolerant_dfreader`
lends it to DFReader): such a type gets a placeholder format of opaque bytes of
the record's length, so the index and every other type are unaffected; it is
named in ``DataFlashColumns.skipped`` and not decoded.
"""

from __future__ import annotations

import contextlib
import io
import logging
import os
import struct
import threading
import time
from dataclasses import dataclass, field
from typing import Iterable

import numpy as np

from numba import types as nb_types
from numba.typed import List

from fprlog.errors import FastPathUnsupported, LogFormatError
from fprlog.io.fast import dataflash_scan as ds
from fprlog.io.fast.dtypes import DataFlashLayout, dataflash_layout, half_to_float
from fprlog.io.fast.mapping import DEFAULT_CHUNK_BYTES, MappedFile

__all__ = ["DataFlashColumns", "decode_dataflash", "dataflash_text", "STOP_REASONS",
           "TolerantFormat", "tolerant_dfreader", "unsupported_formats", "SKIPPED_SUFFIX"]

_logger = logging.getLogger(__name__)

#: stop code -> why pymavlink's index ends before the end of the file
STOP_REASONS = {ds.STOP_UNKNOWN_TYPE: "record of a type no FMT defined",
                ds.STOP_BAD_FMT_LENGTH: "FMT record with a length below 3",
                ds.STOP_CUT_FMT: "FMT record cut by the end of the file"}
# DFReader.recv_match without strict=True also visits these types
_ALWAYS_VISITED = ("MODE", "MSG", "PARM", "STAT", "ORGN", "VER")
_META = ("UNIT", "MULT", "FMTU")
_ROWS = 1 << 14  # rows decoded per step


def dataflash_text(values: Iterable[bytes]) -> list[str]:
    """String columns as DFReader gives them: UTF-8 (Latin-1 if that fails), cut at the first NUL."""
    out = []
    for v in values:
        v = bytes(v)
        try:
            s = v.decode("utf-8")
        except UnicodeDecodeError:
            s = v.decode("ISO-8859-1")
        k = s.find("\0")
        out.append(s if k < 0 else s[:k])
    return out


@dataclass
class DataFlashColumns:
    """What :func:`decode_dataflash` found in a DataFlash log.

    Attributes
    ----------
    path : str
    size : int
        File size, bytes.
    messages : dict
        Message name -> structured array, one row per record in file order: ``_offset``
        (the record's byte offset) then the columns with DFReader's names and values.
        Only the requested types.
    counts : dict
        Message name -> records indexed, for every type (pymavlink's ``DFReader.counts``).
    formats : dict
        Message name -> pymavlink ``DFFormat`` (``columns``, ``format``, ``units``,
        ``msg_mults``, ``instance_field``), as DFReader holds them.
    layouts : dict
        Message name -> :class:`~fprlog.io.fast.dtypes.DataFlashLayout` of the decoded types.
    bad_bytes : int
        Bytes skipped where no record header was found.
    bad_header_reports : int
        Of those, the ones pymavlink reports ("bad header", not in the last 528 bytes).
    bad_runs : int
        Runs of consecutive skipped bytes (corrupt stretches).
    stopped : dict or None
        ``{"offset", "reason"}`` when the index ended before the end of the file (as
        pymavlink's does: an undefined type, an FMT length below 3); else None.
    cut_records : int
        Decoded-type records dropped because the file ends inside them.
    skipped : dict
        Message name -> why its FMT record could not be used (an unknown format
        character): its records are indexed and counted (in ``counts`` and
        ``formats`` under the name + :data:`SKIPPED_SUFFIX`) but not decoded.
    stats : dict
        ``elapsed_s``, ``windows``, ``chunk_bytes``.
    """

    path: str
    size: int
    messages: dict[str, np.ndarray]
    counts: dict[str, int]
    formats: dict = field(repr=False)
    layouts: dict[str, DataFlashLayout] = field(repr=False)
    bad_bytes: int = 0
    bad_header_reports: int = 0
    bad_runs: int = 0
    stopped: dict | None = None
    cut_records: int = 0
    skipped: dict[str, str] = field(default_factory=dict)
    stats: dict = field(default_factory=dict)

    def text(self, name: str, column: str) -> list[str]:
        """A string column of ``messages[name]`` decoded as DFReader does."""
        return dataflash_text(self.messages[name][column])

    @property
    def nbytes(self) -> int:
        """Bytes held by the decoded columns."""
        return int(sum(a.nbytes for a in self.messages.values()))


class _Index:
    """One pass of :func:`fprlog.io.fast.dataflash_scan.index` over the file; with
    ``columns`` (type id -> int64 array) it writes each type's record offsets there."""

    def __init__(self, mf: MappedFile, chunk: int, columns: dict[int, np.ndarray] | None = None) -> None:
        self.st, self.lengths = ds.new_state()
        self.counts = np.zeros(256, np.int64)
        self.fmt_off = np.zeros(256, np.int64)
        slot_of = np.full(256, -1, np.int64)
        targets = List.empty_list(nb_types.Array(nb_types.int64, 1, "A"))
        for s, (tid, col) in enumerate((columns or {}).items()):
            slot_of[tid] = s
            targets.append(col)
        if not columns:
            targets.append(np.zeros(0, np.int64))
        self.count = np.zeros(len(targets), np.int64)
        self.windows = 0
        while True:
            start = int(self.st[0])
            with mf.window(start, start + chunk) as (win, wstart):
                code = ds.index(win, wstart, mf.size, self.st, self.lengths, self.counts,
                                self.fmt_off, slot_of, targets, self.count, columns is not None)
            self.windows += 1
            if code == ds.DONE:
                break
            if code == ds.FMT_FULL:
                self.fmt_off = np.concatenate([self.fmt_off, np.zeros_like(self.fmt_off)])


def _dfformat_class():
    from pymavlink import DFReader

    return getattr(DFReader.DFFormat, "_original", DFReader.DFFormat)


class TolerantFormat:
    """Factory of pymavlink ``DFFormat`` objects that survives an unknown format character.

    Called like ``DFFormat(type, name, flen, format, columns, oldfmt=None)``. When
    DFFormat raises ``Unsupported format char``, the result is a placeholder
    DFFormat of ``flen - 3`` opaque ``B`` bytes and no columns, named ``name`` +
    :data:`SKIPPED_SUFFIX` (so that no reader, nor DFReader's own handling of
    PARM, MODE, MSG..., takes its records for the real type), with the attribute
    ``unsupported`` holding DFReader's message; for a record that
    redefines FMT itself (type 0x80) it is the FMT format in force, so the other
    FMT records are still read (the index never uses a redefinition).
    """

    def __new__(cls, type, name, flen, format, columns, oldfmt=None):  # noqa: A002 - DFFormat's
        base = _dfformat_class()
        try:
            with contextlib.redirect_stdout(io.StringIO()):   # DFFormat prints its complaint
                return base(type, name, flen, format, columns, oldfmt=oldfmt)
        except Exception as exc:  # noqa: BLE001 - DFFormat raises a bare Exception
            why = str(exc)
            if "Unsupported format char" not in why or not isinstance(flen, int):
                raise
        if type == 0x80 and oldfmt is not None:
            oldfmt.unsupported = why
            return oldfmt
        fmt = base(type, name + SKIPPED_SUFFIX, flen, "B" * max(flen - 3, 0), "")
        fmt.unsupported, fmt.unsupported_name = why, fmt.name[:-len(SKIPPED_SUFFIX)]
        fmt.set_unit_ids = fmt.set_mult_ids = _ignore     # FMTU records of the type
        return fmt


def _ignore(*_args) -> None:
    return None


_PATCH_LOCK = threading.RLock()
#: appended to the name of a type whose FMT record cannot be used (its placeholder format)
SKIPPED_SUFFIX = "?"


@contextlib.contextmanager
def tolerant_dfreader():
    """Within the block pymavlink's DFReader builds its formats with :class:`TolerantFormat`
    (one block at a time across threads)."""
    from pymavlink import DFReader

    with _PATCH_LOCK:
        original = DFReader.DFFormat
        patched = type("DFFormat", (), {"__new__": TolerantFormat.__new__,
                                        "_original": _dfformat_class()})
        DFReader.DFFormat = patched
        try:
            yield
        finally:
            DFReader.DFFormat = original


def unsupported_formats(formats: Iterable) -> dict[str, str]:
    """Message name (as its FMT record gave it) -> reason, for the formats
    :class:`TolerantFormat` replaced."""
    return {getattr(f, "unsupported_name", f.name): f.unsupported for f in formats
            if getattr(f, "unsupported", None)}


class _Formats:
    """DFReader's format table, built as ``init_arrays_fast`` builds it."""

    def __init__(self, mf: MappedFile, fmt_offsets: np.ndarray) -> None:
        from pymavlink.DFReader import null_term

        self._null_term = null_term
        fmt_fmt = _dfformat_class()(0x80, "FMT", 89, "BBnNZ", "Type,Length,Name,Format,Columns")
        self.by_id = {0x80: fmt_fmt}
        self.name_to_id: dict[str, int] = {}
        self.definitions: dict[int, set] = {}
        unpack = struct.Struct(fmt_fmt.msg_struct).unpack
        for ofs in fmt_offsets:
            body = mf.read(int(ofs) + 3, fmt_fmt.len - 3)
            if len(body) + 3 < fmt_fmt.len:
                break
            el = list(unpack(body))
            try:
                mfmt = TolerantFormat(el[0], null_term(el[2]), el[1], null_term(el[3]),
                                      null_term(el[4]), oldfmt=self.by_id.get(el[0]))
            except Exception as exc:  # noqa: BLE001 - DFReader fails on it the same way
                raise LogFormatError(f"FMT record at byte {int(ofs)}: {exc} (pymavlink cannot "
                                     "read this file either)", mf.path) from None
            self.by_id[el[0]] = mfmt
            self.name_to_id[mfmt.name] = mfmt.type
            self.definitions.setdefault(el[0], set()).add(body)

    def apply_units(self, mf: MappedFile, offsets: dict[str, np.ndarray]) -> None:
        """UNIT, MULT then FMTU records, as ``init_arrays_fast`` applies them."""
        units, mults = {}, {}
        for name in _META:
            tid = self.name_to_id.get(name)
            if tid is None or name not in offsets:
                continue
            fmt = self.by_id[tid]
            rec = struct.Struct(fmt.msg_struct)
            if rec.size != fmt.len - 3:
                raise LogFormatError(f"the FMT record of {name} is damaged: its columns take "
                                     f"{rec.size + 3} bytes, its length says {fmt.len} (pymavlink "
                                     "cannot read this file either)", mf.path)
            for ofs in offsets[name]:
                body = mf.read(int(ofs) + 3, fmt.len - 3)
                if len(body) + 3 < fmt.len:
                    break
                el = list(rec.unpack(body))
                try:
                    self._apply(name, fmt, el, units, mults)
                except Exception as exc:  # noqa: BLE001 - DFReader fails on it the same way
                    raise LogFormatError(f"{name} record at byte {int(ofs)}: {exc!r} (pymavlink "
                                         "cannot read this file either)", mf.path) from None

    def _apply(self, name: str, fmt, el: list, units: dict, mults: dict) -> None:
        null_term = self._null_term
        if name == "UNIT":
            units[chr(el[1])] = null_term(el[2])
        elif name == "MULT":
            mults[chr(el[1])] = float("%.7g" % (el[2]))
        else:
            target = self.by_id.get(int(el[1]))
            if target is None:
                return
            if "UnitIds" in fmt.colhash:
                target.set_unit_ids(null_term(el[fmt.colhash["UnitIds"]]), units)
            if "MultIds" in fmt.colhash:
                target.set_mult_ids(null_term(el[fmt.colhash["MultIds"]]), mults)


def _check_supported(formats: _Formats, counts: np.ndarray, names: Iterable[str], path) -> None:
    for name in names:
        tid = formats.name_to_id.get(name)
        if tid is None or counts[tid] == 0 or hasattr(formats.by_id[tid], "unsupported"):
            continue
        fmt = formats.by_id[tid]
        if len(formats.definitions.get(tid, ())) > 1:
            raise FastPathUnsupported(f"type {tid} ({name}) is defined by {len(formats.definitions[tid])} "
                                      "different FMT records", path)
        if struct.calcsize(fmt.msg_struct) != fmt.len - 3:
            raise FastPathUnsupported(f"{name}: FMT length {fmt.len} does not fit format "
                                      f"{fmt.format!r}", path)


def _record_dtype(lay: DataFlashLayout, name: str, path) -> np.dtype:
    names = list(lay.decoded.names)
    if "_offset" in names:
        raise FastPathUnsupported(f"{name} has a column named _offset", path)
    return np.dtype([("_offset", "<i8")] + [(n, lay.decoded.fields[n][0]) for n in names])


def _decode_rows(mf: MappedFile, out: np.ndarray, fmt, lay: DataFlashLayout, chunk: int) -> None:
    """Fill the columns of ``out`` from the records at ``out["_offset"]``."""
    names = list(lay.decoded.names)
    offsets = out["_offset"]
    width = fmt.len - 3
    a = 0
    while a < len(offsets):
        ahead = offsets[a:a + _ROWS]  # a short slice: searchsorted copies a strided array
        b = a + max(1, int(np.searchsorted(ahead, offsets[a] + chunk - fmt.len, "right")))
        with mf.window(int(offsets[a]), int(offsets[b - 1]) + fmt.len) as (win, wstart):
            scratch = np.empty((b - a, width), np.uint8)
            ds.gather(win, wstart, offsets[a:b], 3, scratch)
        raw = scratch.view(lay.raw).reshape(b - a)
        for n in names:
            dst = out[n][a:b]
            if lay.raw.fields[n][0] == np.float16:
                dst[...] = half_to_float(raw[n])
            elif n in lay.scaled:
                mult, divide = lay.scaled[n]
                if divide:
                    np.divide(raw[n], 1 / mult, out=dst)
                else:
                    np.multiply(raw[n], mult, out=dst)
            else:
                dst[...] = raw[n]
        a = b


def _result(mf: MappedFile, index: _Index, formats: _Formats, messages: dict, layouts: dict,
            cut: int) -> DataFlashColumns:
    st = index.st
    stopped = {"offset": int(st[2]), "reason": STOP_REASONS[int(st[1])]} if st[1] else None
    counts = {formats.by_id[int(t)].name: int(index.counts[t]) for t in np.flatnonzero(index.counts)
              if int(t) in formats.by_id}
    return DataFlashColumns(
        path=mf.path, size=mf.size, messages=messages, counts=counts,
        formats={n: formats.by_id[i] for n, i in formats.name_to_id.items()}, layouts=layouts,
        bad_bytes=int(st[3]), bad_header_reports=int(st[4]), bad_runs=int(st[5]),
        stopped=stopped, cut_records=cut)


def decode_dataflash(path: str | os.PathLike, types: Iterable[str] | None = None, *,
                     chunk_bytes: int = DEFAULT_CHUNK_BYTES) -> DataFlashColumns:
    """Decode a binary DataFlash log into per-type numpy structured arrays, as DFReader reads it.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.bin`` log.
    types : iterable of str, optional
        Message names to materialise (``"IMU"``, ``"XKF1"``...); every type with an FMT
        record when omitted. Names the log has no FMT record for are left out of
        ``messages`` (DFReader returns nothing for them).
    chunk_bytes : int
        Bytes of the file mapped at a time (at least 4096).

    Returns
    -------
    DataFlashColumns

    Raises
    ------
    LogFormatError
        Unreadable or empty file, or an FMT record DFReader cannot parse either.
    FastPathUnsupported
        DFReader's result would depend on its parse order here (see the module notes).
    """
    t0 = time.perf_counter()
    chunk = max(int(chunk_bytes), 4096)
    try:
        mf = MappedFile(path)
    except OSError as exc:
        raise LogFormatError(f"cannot open: {exc.strerror or exc}", path) from None
    with mf:
        if mf.size == 0:
            raise LogFormatError("empty file", path)
        first = _Index(mf, chunk)
        formats = _Formats(mf, first.fmt_off[:int(first.st[7])])
        wanted = list(formats.name_to_id) if types is None else list(dict.fromkeys(
            [types] if isinstance(types, str) else types))
        _check_supported(formats, first.counts, list(wanted) + list(_ALWAYS_VISITED), mf.path)
        skipped = unsupported_formats(formats.by_id.values())
        decode = [n for n in wanted if n in formats.name_to_id and n not in skipped]
        collect = list(dict.fromkeys(decode + [n for n in _META if n in formats.name_to_id]))
        layouts = {n: dataflash_layout(formats.by_id[formats.name_to_id[n]]) for n in decode}
        tables = {n: (np.empty(first.counts[formats.name_to_id[n]],
                               _record_dtype(layouts[n], n, mf.path)) if n in layouts
                      else np.empty(first.counts[formats.name_to_id[n]], [("_offset", "<i8")]))
                  for n in collect}
        second = _Index(mf, chunk, {formats.name_to_id[n]: tables[n]["_offset"] for n in collect})
        if not np.array_equal(second.count[:len(collect)], [len(tables[n]) for n in collect]):
            raise LogFormatError("the file changed while it was being read", mf.path)
        formats.apply_units(mf, {n: tables[n]["_offset"] for n in collect})
        messages, cut = {}, 0
        for name in decode:
            fmt = formats.by_id[formats.name_to_id[name]]
            out = tables[name]
            if len(out) and out["_offset"][-1] + fmt.len > mf.size:
                out, cut = out[:-1], cut + 1
            _decode_rows(mf, out, fmt, layouts[name], chunk)
            messages[name] = out
    res = _result(mf, first, formats, messages, layouts, cut)
    res.skipped = skipped
    res.stats = {"elapsed_s": time.perf_counter() - t0, "windows": first.windows + second.windows,
                 "chunk_bytes": chunk}
    _logger.debug("%s: %d records indexed, %d bad bytes, %.3f s", path, sum(res.counts.values()),
              res.bad_bytes, res.stats["elapsed_s"])
    return res
