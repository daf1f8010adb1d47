"""Helpers shared by the two pymavlink-based readers (tlog and DataFlash).

Unit conversions live here once; each reader's docstring says which source
fields feed which helper.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
import tempfile
from typing import Sequence

import numpy as np

from fprlog.flightlog import BIAS_COLUMNS, IMU_COLUMNS, Repairs, Stream

__all__ = [
    "G0",
    "ned_velocity",
    "RowBuffer",
    "make_stream",
    "captured_output",
    "nearest_match",
    "interpolate_at",
    "bias_columns",
    "DECODER_ENV",
    "DECODERS",
    "decoder_choice",
]

#: Standard gravity (m/s^2), the constant ArduPilot uses for milli-g (GRAVITY_MSS).
G0 = 9.80665

#: Environment variable that picks the tlog/DataFlash decoder when the reader is not told.
DECODER_ENV = "FPRLOG_DECODER"
#: ``"fast"``: :mod:`fprlog.io.fast` (pymavlink when it cannot); ``"pymavlink"``: pymavlink only.
DECODERS = ("fast", "pymavlink")

# Columns that must be finite for a sample to be kept.
_REQUIRED = {"imu": IMU_COLUMNS, "attitude": ("roll", "pitch", "yaw"), "airspeed": ("airspeed",)}


def ned_velocity(speed: np.ndarray, course_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """North and east velocity (m/s) from ground speed (m/s) and course over ground (deg)."""
    c = np.radians(np.asarray(course_deg, dtype=np.float64))
    s = np.asarray(speed, dtype=np.float64)
    return s * np.cos(c), s * np.sin(c)


class RowBuffer:
    """Rows of one message type collected during a pass over a log, turned into arrays at the end."""

    def __init__(self, names: Sequence[str]) -> None:
        self.names = tuple(names)
        self.rows: list[tuple] = []

    def append(self, row: tuple) -> None:
        self.rows.append(row)

    def __len__(self) -> int:
        return len(self.rows)

    def arrays(self) -> dict[str, np.ndarray]:
        """Columns as float64 arrays (empty arrays when no rows)."""
        if not self.rows:
            return {n: np.empty(0) for n in self.names}
        a = np.array(self.rows, dtype=np.float64)
        return {n: a[:, i] for i, n in enumerate(self.names)}


def make_stream(kind: str, time: np.ndarray, columns: dict[str, np.ndarray], *, source: str,
                instance: int = 0, repairs: Repairs | None = None,
                notes: dict | None = None) -> Stream:
    """A Stream, dropping (and counting in ``repairs.invalid_values``) rows whose time or
    required columns are not finite. Row order is kept as read."""
    repairs = repairs if repairs is not None else Repairs()
    time = np.asarray(time, dtype=np.float64)
    ok = np.isfinite(time)
    for name in _REQUIRED.get(kind, ()):
        if name in columns:
            ok &= np.isfinite(columns[name])
    bad = int((~ok).sum())
    if bad:
        repairs.invalid_values += bad
        repairs.notes.append(f"{bad} samples without a valid time or value dropped")
        time = time[ok]
        columns = {k: np.asarray(v)[ok] for k, v in columns.items()}
    return Stream(kind, time, columns, source=source, instance=instance, repairs=repairs,
                  notes=dict(notes or {}))


def nearest_match(t_ref: np.ndarray, t: np.ndarray, values: np.ndarray,
                  tol: float) -> np.ndarray:
    """``values`` (sampled at ``t``) at each ``t_ref``: the nearest sample within ``tol`` s, else NaN."""
    out = np.full(len(t_ref), np.nan)
    if len(t) == 0 or len(t_ref) == 0:
        return out
    order = np.argsort(t, kind="stable")
    ts, vs = t[order], np.asarray(values, dtype=np.float64)[order]
    j = np.clip(np.searchsorted(ts, t_ref), 1, len(ts) - 1) if len(ts) > 1 else np.zeros(len(t_ref), int)
    if len(ts) > 1:
        left = j - 1
        pick = np.where(np.abs(ts[left] - t_ref) <= np.abs(ts[j] - t_ref), left, j)
    else:
        pick = j
    close = np.abs(ts[pick] - t_ref) <= tol
    out[close] = vs[pick][close]
    return out


def interpolate_at(t_ref: np.ndarray, t: np.ndarray, values: np.ndarray,
                   max_gap: float) -> np.ndarray:
    """``values`` (sampled at ``t``, s) linearly interpolated at each ``t_ref`` (s); NaN outside
    ``[t[0], t[-1]]`` and inside an interval between samples longer than ``max_gap`` (s).
    Non-finite samples are left out."""
    t_ref = np.asarray(t_ref, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    ok = np.isfinite(t) & np.isfinite(v)
    order = np.argsort(t[ok], kind="stable")
    ts, vs = t[ok][order], v[ok][order]
    out = np.full(len(t_ref), np.nan)
    if len(ts) == 0 or len(t_ref) == 0:
        return out
    out = np.interp(t_ref, ts, vs, left=np.nan, right=np.nan)
    if len(ts) > 1:
        j = np.clip(np.searchsorted(ts, t_ref, side="right"), 1, len(ts) - 1)
        out[(ts[j] - ts[j - 1] > max_gap) & (t_ref != ts[j - 1]) & (t_ref != ts[j])] = np.nan
    return out


@contextlib.contextmanager
def captured_output():
    """Capture what pymavlink prints so the library never prints.

    pymavlink reports skipped bytes with ``print`` and its C indexer writes to the
    process's stdout directly, so both ``sys.stdout``/``sys.stderr`` and file
    descriptors 1 and 2 are redirected. Yields a StringIO that holds everything
    once the block has ended.
    """
    buf = io.StringIO()
    saved = []
    with tempfile.TemporaryFile(mode="w+b") as sink:
        try:
            for fd in (1, 2):
                try:
                    saved.append((fd, os.dup(fd)))
                    os.dup2(sink.fileno(), fd)
                except OSError:
                    pass
            with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(buf):
                yield buf
        finally:
            for stream in (sys.__stdout__, sys.__stderr__):
                with contextlib.suppress(Exception):
                    stream.flush()
            for fd, copy in saved:
                os.dup2(copy, fd)
                os.close(copy)
            sink.seek(0)
            buf.write(sink.read().decode("utf-8", errors="replace"))


def bias_columns(n: int, values: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The six onboard-bias columns, NaN where ``values`` lacks an axis."""
    return {c: np.asarray(values[c], dtype=np.float64) if c in values else np.full(n, np.nan)
            for c in BIAS_COLUMNS}


def decoder_choice(decoder: str | None = None) -> str:
    """The decoder to use: ``decoder`` if given, else ``$FPRLOG_DECODER``, else ``"fast"``.

    Raises
    ------
    ValueError
        Neither ``"fast"`` nor ``"pymavlink"``.
    """
    choice = (decoder or os.environ.get(DECODER_ENV) or "fast").strip().lower()
    if choice not in DECODERS:
        where = "decoder" if decoder else DECODER_ENV
        raise ValueError(f"{where}={choice!r}: use one of {', '.join(DECODERS)}")
    return choice
