"""The reader registry: readers are plugins found through the ``fprlog.readers`` entry points.

A reader is any object with the :class:`Reader` shape. Built-in readers register
through the same entry points as third-party ones (see ``pyproject.toml``), found
by the mechanism the optimizer plugins use (:class:`fprlog.plugins.PluginRegistry`):
a reader that fails to import, whose factory raises or that lacks part of the
:class:`Reader` shape is reported as a :class:`~fprlog.errors.PluginError` naming its
entry point and distribution (logged, and listed by :func:`reader_errors`) and never
stops the others.

:func:`read_log` picks the reader by content: each reader's :meth:`Reader.sniff`
looks at the first 4096 bytes (ULog ``"ULog\\x01\\x12\\x35"``, DataFlash
``0xA3 0x95``, tlog an 8-byte big-endian microsecond stamp followed by a MAVLink
``0xFE``/``0xFD`` start byte, CSV text with a header row). The file extension
only breaks ties between readers that both accept the content.
"""

from __future__ import annotations

import logging
import os
import pathlib
from typing import Any, Protocol, runtime_checkable

from fprlog.errors import FprlogError, LogFormatError, PluginError
from fprlog.flightlog import FlightLog
from fprlog.plugins import PluginRegistry
from fprlog.timestamps import clean_timestamps as _clean

__all__ = [
    "Reader",
    "ENTRY_POINT_GROUP",
    "HEAD_BYTES",
    "available_readers",
    "reader_errors",
    "refresh",
    "validate_reader",
    "get_reader",
    "choose_reader",
    "read_log",
    "clean_log",
    "EVENT_KINDS",
]

_logger = logging.getLogger(__name__)

ENTRY_POINT_GROUP = "fprlog.readers"
#: How many leading bytes ``sniff`` sees.
HEAD_BYTES = 4096
# Order used when several readers accept the content and the extension does not
# decide: the most specific magic first, CSV (any text with a header) last.
_PRIORITY = ("ulog", "dataflash", "tlog", "csv")


@runtime_checkable
class Reader(Protocol):
    """What a log reader provides.

    Attributes
    ----------
    name : str
        Format name, e.g. ``"tlog"``, ``"dataflash"``, ``"ulog"``, ``"csv"``.
    extensions : tuple of str
        File name endings (lower case, with the dot) the format usually has.
    """

    name: str
    extensions: tuple[str, ...]

    def sniff(self, head: bytes) -> bool:
        """True when ``head`` (the first 4096 bytes) looks like this format."""
        ...

    def read(self, path: pathlib.Path) -> FlightLog:
        """Read the whole log into a FlightLog (SI units, boot-clock seconds)."""
        ...


#: what :func:`validate_reader` requires of a reader object
_SHAPE = ("name", "extensions", "sniff", "read")


def validate_reader(obj: Any) -> list[str]:
    """Contract violations of a reader object (empty when it has the :class:`Reader` shape)."""
    missing = [a for a in _SHAPE if not hasattr(obj, a)]
    return [f"missing {', '.join(missing)}"] if missing else []


#: the reader plugins (the shared mechanism of :mod:`fprlog.plugins`)
READERS: PluginRegistry[Reader] = PluginRegistry(ENTRY_POINT_GROUP, "reader",
                                                 validate=validate_reader, logger=_logger)
# the readers by their own name, for READERS.generation (a name clash is warned about once)
_by_name: tuple[int, dict[str, Reader]] | None = None


def available_readers(*, refresh: bool = False) -> dict[str, Reader]:
    """The readers that loaded, by name. ``refresh=True`` re-scans the entry points.

    The name is the reader's own ``name``; a second reader of a name already taken is
    ignored (with a warning).
    """
    global _by_name
    if refresh:
        READERS.refresh()
    generation = READERS.generation
    if _by_name is None or _by_name[0] != generation:
        readers: dict[str, Reader] = {}
        for plugin in READERS.loaded():
            reader = plugin.obj
            if reader.name in readers:
                _logger.warning("reader %r from %s ignored: the name is already taken", reader.name,
                            plugin.entry_point)
                continue
            readers[reader.name] = reader
        _by_name = (generation, readers)
    return dict(_by_name[1])


def reader_errors() -> list[PluginError]:
    """The readers that failed to load (one PluginError each, naming distribution and entry point)."""
    return READERS.errors()


def refresh() -> None:
    """Forget the readers found (e.g. after installing a reader plugin in a running process)."""
    READERS.refresh()


def get_reader(name: str) -> Reader:
    """The reader called ``name``; LogFormatError listing the known ones otherwise."""
    readers = available_readers()
    if name not in readers:
        broken = [e.entry_point for e in reader_errors() if e.entry_point.startswith(f"{name} =")]
        why = f" (it failed to load: {broken[0]})" if broken else ""
        raise LogFormatError(f"unknown log format {name!r}{why}; known: "
                             f"{', '.join(sorted(readers)) or 'none'}")
    return readers[name]


def _check_file(path: pathlib.Path) -> bytes:
    if not path.exists():
        raise LogFormatError("no such file", path)
    if path.is_dir():
        raise LogFormatError("is a directory, not a log file", path)
    try:
        with path.open("rb") as f:
            head = f.read(HEAD_BYTES)
    except OSError as exc:
        raise LogFormatError(f"cannot be read: {exc.strerror or exc}", path) from exc
    if not head:
        raise LogFormatError("is empty", path)
    return head


def _describe(head: bytes) -> str:
    text = sum(32 <= b < 127 or b in (9, 10, 13) for b in head[:512]) / max(1, len(head[:512]))
    kind = "text" if text > 0.95 else "binary data"
    return f"{kind} starting {head[:8]!r}"


def choose_reader(path: pathlib.Path, head: bytes) -> Reader:
    """The reader for a file whose first bytes are ``head``: by content, extension as tie-breaker."""
    readers = available_readers()
    accepting = []
    for reader in readers.values():
        try:
            if reader.sniff(head):
                accepting.append(reader)
        except Exception as exc:  # noqa: BLE001 - a sniffer bug must not hide the other formats
            _logger.warning("reader %r failed to sniff %s: %s", reader.name, path, exc)
    suffix = path.suffix.lower()
    if not accepting:
        expected = [r.name for r in readers.values() if suffix in r.extensions]
        hint = (f"; the extension says {expected[0]} but the content does not match"
                if expected else "")
        known = ", ".join(sorted(readers)) or "none"
        raise LogFormatError(f"not a recognised log ({_describe(head)}){hint}; formats: {known}",
                             path)

    def rank(r: Reader) -> tuple[int, int]:
        by_ext = 0 if suffix in tuple(e.lower() for e in r.extensions) else 1
        by_priority = _PRIORITY.index(r.name) if r.name in _PRIORITY else len(_PRIORITY)
        return by_ext, by_priority

    return min(accepting, key=rank)


#: stream kinds that are event series, built with strictly increasing time stamps: the
#: timestamp cleaning (whose outlier and gap tests assume a sampled signal) leaves them alone
EVENT_KINDS = ("vehicle_state",)


def clean_log(flog: FlightLog) -> FlightLog:
    """Apply the timestamp cleaning to every stream of ``flog`` (in place; returned), except
    the event series (:data:`EVENT_KINDS`)."""
    flog.imu = [_clean(s) for s in flog.imu]
    flog.gps = [_clean(s) for s in flog.gps]
    flog.attitude = _clean(flog.attitude) if flog.attitude is not None else None
    flog.airspeed = _clean(flog.airspeed) if flog.airspeed is not None else None
    flog.onboard_bias = [_clean(s) for s in flog.onboard_bias]
    flog.mag = [_clean(s) for s in flog.mag]
    flog.extra = {k: s if s.kind in EVENT_KINDS else _clean(s) for k, s in flog.extra.items()}
    return flog


def read_log(path: str | os.PathLike, *, format: str | None = None,
             clean: bool = True) -> FlightLog:
    """Read any supported log into a :class:`~fprlog.flightlog.FlightLog`.

    Parameters
    ----------
    path : str or PathLike
        The log file.
    format : str, optional
        Reader name (``"tlog"``, ``"dataflash"``, ``"ulog"``, ``"csv"``); chosen from
        the content when omitted.
    clean : bool
        Drop repeated and backward time stamps in every stream (counted in each
        stream's ``repairs``); ``False`` keeps the streams exactly as read.

    Raises
    ------
    LogFormatError
        Missing, a directory, empty, unreadable, not a known format, or corrupt
        beyond recovery; the message names the file.
    """
    path = pathlib.Path(path)
    head = _check_file(path)
    reader = get_reader(format) if format else choose_reader(path, head)
    _logger.info("reading %s as %s", path, reader.name)
    try:
        flog = reader.read(path)
    except FprlogError as exc:
        if exc.path is None and not isinstance(exc, PluginError):
            raise type(exc)(exc.reason, path) from exc
        raise
    except MemoryError:
        raise
    except Exception as exc:  # noqa: BLE001 - any decoder failure becomes one clear line
        raise LogFormatError(f"cannot be read as {reader.name}: {type(exc).__name__}: {exc}",
                             path) from exc
    if not any(len(s) for _, s in flog.streams()) and not flog.params:
        raise LogFormatError(f"nothing could be decoded as {reader.name} "
                             f"({flog.corrupt_packets} damaged records)", path)
    return clean_log(flog) if clean else flog
