"""Time-stamp cleaning of one stream: outlying, repeated and backward stamps; gaps.

The source study's helper ``pretmedicoes`` removed "repeated (t(i) == t(i+1)) or
inconsistent (t(i) > t(i+1)) measurements" before anything else (dissertation
ch. 5, Auxiliares); :func:`clean_timestamps` does the same, counting what it
drops. The readers apply it to every stream they read
(:func:`fprlog.io.registry.clean_log`) and :mod:`fprlog.prepare` re-exports it; this
module sits in the bottom layer (it needs only :mod:`fprlog.flightlog`) so that
both can use it without the readers importing ``prepare``.

Units: s.
"""

from __future__ import annotations

import copy

import numpy as np

from fprlog.flightlog import Repairs, Stream

__all__ = [
    "GAP_FACTOR",
    "MAX_OUTLIER_RUN",
    "clean_timestamps",
    "time_outliers",
    "data_gaps",
    "find_gaps",
    "gap_threshold",
]

#: a gap is an interval longer than this many median sample intervals
GAP_FACTOR = 5.0
#: the longest run of samples :func:`time_outliers` can take as outlying stamps
MAX_OUTLIER_RUN = 8


def _repairs_copy(stream: Stream) -> Repairs:
    return copy.deepcopy(stream.repairs)


def _with(stream: Stream, mask: np.ndarray, repairs: Repairs) -> Stream:
    out = stream.select(mask)
    out.repairs = repairs
    return out


def gap_threshold(time: np.ndarray, factor: float = GAP_FACTOR, floor_s: float = 0.0) -> float:
    """Gap threshold (s): ``factor`` times the median sample interval, at least ``floor_s``.

    The one gap rule: cleaning records gaps of ``GAP_FACTOR`` median intervals
    (:func:`clean_timestamps`); segment selection and fault detection pass their
    own ``factor`` and ``floor_s``.

    Parameters
    ----------
    time : ndarray, shape (n,)
        Sample times (s).
    factor : float
        Multiple of the median positive sample interval.
    floor_s : float
        Smallest threshold returned (s).

    Returns
    -------
    float
        The threshold (s); inf when no positive finite interval defines it.
    """
    dt = np.diff(np.asarray(time, dtype=np.float64))
    dt = dt[np.isfinite(dt) & (dt > 0)]
    return max(float(factor * np.median(dt)), floor_s) if dt.size else float("inf")


def data_gaps(time: np.ndarray, threshold_s: float) -> list[tuple[float, float]]:
    """Intervals between consecutive samples longer than ``threshold_s``.

    Parameters
    ----------
    time : ndarray, shape (n,)
        Increasing sample times (s).
    threshold_s : float
        Shortest interval counted as a gap (s).

    Returns
    -------
    list of (float, float)
        (time of the sample before the gap s, time of the sample after it s), in
        time order.
    """
    t = np.asarray(time, dtype=np.float64)
    if t.size < 2:
        return []
    idx = np.flatnonzero(np.diff(t) > threshold_s)
    return [(float(t[i]), float(t[i + 1])) for i in idx]


def find_gaps(time: np.ndarray, threshold_s: float) -> list[tuple[float, float]]:
    """:func:`data_gaps` as (start, length), the form of ``Repairs.gaps``.

    Parameters
    ----------
    time : ndarray, shape (n,)
        Increasing sample times (s).
    threshold_s : float
        Shortest interval counted as a gap (s).

    Returns
    -------
    list of (float, float)
        (time of the sample before the gap s, gap length s), in time order.
    """
    return [(a, b - a) for a, b in data_gaps(time, threshold_s)]


def time_outliers(time: np.ndarray, threshold_s: float | None = None,
                  max_run: int = MAX_OUTLIER_RUN) -> np.ndarray:
    """Mark isolated time stamps far out of line with their neighbours.

    A run of at most ``max_run`` consecutive samples is an outlier when

    * the samples on both sides of it are in order with each other, while the run
      lies more than ``threshold_s`` ahead of the sample after it, and dropping the
      run loses fewer samples than dropping what comes after it (a stamp far in
      the future would otherwise, through the running maximum of
      :func:`clean_timestamps`, remove the rest of the stream); or
    * it opens or closes the stream and is separated from the other samples by a
      jump longer than both ``threshold_s`` and the span of those samples.

    A clock that restarts (every earlier sample ahead of the later ones, a reboot)
    is not an outlier: the run before the fall is longer than ``max_run``.

    Parameters
    ----------
    time : ndarray, shape (n,)
        Finite time stamps (s) in file order.
    threshold_s : float, optional
        Smallest jump counted (s); default :func:`gap_threshold`.
    max_run : int
        Longest run of samples that can be an outlier.

    Returns
    -------
    ndarray of bool, shape (n,)
        True for the outlying samples.
    """
    t = np.asarray(time, dtype=np.float64)
    n = t.size
    out = np.zeros(n, bool)
    if n < 3:
        return out
    thr = gap_threshold(t) if threshold_s is None else threshold_s
    if not np.isfinite(thr):
        return out
    for j in np.flatnonzero(np.diff(t) < -thr) + 1:
        r = j - 1
        while r >= max(0, j - max_run - 1) and t[r] > t[j]:
            r -= 1
        run = j - 1 - r
        if not 0 < run <= max_run or (r >= 0 and t[r] > t[j]):
            continue
        after = t[j:j + run + 1] > t[r + 1:j].max()
        if not after.any() or int(np.argmax(after)) > run:
            out[r + 1:j] = True
    kept = np.flatnonzero(~out)
    for ends in (kept[:max_run + 1], kept[::-1][:max_run + 1]):
        if len(kept) <= 2 * (max_run + 1):
            break
        step = np.abs(np.diff(t[ends]))
        k = int(np.argmax(step))
        rest = t[kept[max_run + 1:-max_run - 1]]
        span = float(rest.max() - rest.min()) if rest.size else 0.0
        if step[k] > max(thr, span):
            out[ends[:k + 1]] = True
    return out


def clean_timestamps(stream: Stream, gap_threshold_s: float | None = None) -> Stream:
    """Drop non-finite, outlying, repeated and backward time stamps; record gaps.

    Isolated stamps far out of line with their neighbours (:func:`time_outliers`)
    are dropped first and counted as ``invalid_values``. Then a sample is kept
    only when its stamp is later than every stamp before it (the running maximum),
    as the study's ``pretmedicoes`` did; a stamp equal to that maximum counts as
    ``duplicate_timestamps``, an earlier one as ``backward_timestamps``, a NaN/inf
    stamp as ``invalid_values``. Gaps longer than ``gap_threshold_s`` (default
    :func:`gap_threshold`) are added to ``repairs.gaps``.

    Parameters
    ----------
    stream : Stream
        Any stream; it is not modified.
    gap_threshold_s : float, optional
        Gap threshold (s).

    Returns
    -------
    Stream
        A new stream with strictly increasing ``time`` and its own ``repairs``.
    """
    t = stream.time
    finite = np.isfinite(t)
    outlier = np.zeros(len(t), bool)
    outlier[np.flatnonzero(finite)] = time_outliers(t[finite])
    tf = np.where(finite & ~outlier, t, -np.inf)
    prev_max = np.concatenate(([-np.inf], np.maximum.accumulate(tf)[:-1])) if len(t) else tf
    keep = finite & ~outlier & (tf > prev_max)
    finite &= ~outlier
    repairs = _repairs_copy(stream)
    repairs.invalid_values += int(np.count_nonzero(~finite))
    if outlier.any():
        repairs.notes.append(f"{int(outlier.sum())} samples with time stamps far out of line "
                             "with their neighbours dropped")
    repairs.duplicate_timestamps += int(np.count_nonzero(finite & (tf == prev_max)))
    repairs.backward_timestamps += int(np.count_nonzero(finite & (tf < prev_max)))
    out = _with(stream, keep, repairs)
    threshold = gap_threshold(out.time) if gap_threshold_s is None else gap_threshold_s
    for gap in find_gaps(out.time, threshold):
        if gap not in repairs.gaps:
            repairs.gaps.append(gap)
    return out
