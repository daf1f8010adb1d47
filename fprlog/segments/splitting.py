"""Cutting airborne time into segments short enough for open-loop integration.

The kinematic model integrates the corrected IMU signals from each segment's
initial state with no feedback, so errors grow with time (a gyro bias ``b``
tilts the attitude by ``b t`` and moves the position by ``g b t^3 / 6``): segments
of tens of seconds keep the linearisation honest. An IMU gap cannot be
integrated across and a long GPS (or attitude) gap leaves the integration
unobserved, so segments never straddle one.

Each usable interval of length ``L`` is cut into ``ceil(L / length)`` equal
pieces, so every piece is at most ``length`` and, when ``L >= length``, at least
``length / 2`` long; pieces shorter than ``min_length`` are returned too, flagged
by the caller as unusable.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["overrange_gaps", "subtract_gaps", "split_interval", "split_intervals", "GYRO_LIMIT",
           "ACCEL_LIMIT"]

#: body rate (rad/s) beyond which the IMU is taken as saturated: 0.86 x the usual +-2000 deg/s
GYRO_LIMIT = 30.0
#: specific force (m/s^2) beyond which a sample is an impact (5 g: no multirotor, and no
#: aeroplane in the maneuvers a calibration uses, pulls that much)
ACCEL_LIMIT = 5.0 * 9.80665


def overrange_gaps(t: np.ndarray, gyro: np.ndarray, accel: np.ndarray, *,
                   gyro_limit: float = GYRO_LIMIT, accel_limit: float = ACCEL_LIMIT,
                   pad_s: float = 1.0) -> list[tuple[float, float]]:
    """(start, end) times (s) around IMU samples beyond the limits (impact or saturation).

    A sample counts when any gyro axis exceeds ``gyro_limit`` (rad/s) or any
    accelerometer axis ``accel_limit`` (m/s^2); such samples closer than
    ``2 pad_s`` are grouped, and each group is padded by ``pad_s`` on both sides.
    """
    t = np.asarray(t, dtype=np.float64)
    bad = (np.max(np.abs(gyro), axis=1) > gyro_limit) | \
        (np.max(np.abs(accel), axis=1) > accel_limit)
    tb = t[bad]
    if tb.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(tb) > 2.0 * pad_s)
    starts = np.r_[tb[0], tb[breaks + 1]]
    ends = np.r_[tb[breaks], tb[-1]]
    return [(float(a - pad_s), float(b + pad_s)) for a, b in zip(starts, ends)]


def subtract_gaps(interval: tuple[float, float], gaps: list[tuple[float, float]]
                  ) -> list[tuple[float, float]]:
    """The parts of ``interval`` (s) outside every gap (s), in time order."""
    pieces = [interval]
    for g0, g1 in sorted(gaps):
        out = []
        for a, b in pieces:
            if g1 <= a or g0 >= b:
                out.append((a, b))
                continue
            if g0 > a:
                out.append((a, g0))
            if g1 < b:
                out.append((g1, b))
        pieces = out
    return [(a, b) for a, b in pieces if b > a]


def split_interval(t0: float, t1: float, length: float) -> list[tuple[float, float]]:
    """``[t0, t1]`` (s) cut into ``ceil((t1 - t0) / length)`` equal consecutive pieces."""
    if not length > 0:
        raise ValueError(f"segment length must be > 0 s, got {length}")
    span = t1 - t0
    if span <= 0:
        return []
    n = max(int(math.ceil(span / length - 1e-9)), 1)
    edges = t0 + span * np.arange(n + 1) / n
    edges[-1] = t1
    return [(float(a), float(b)) for a, b in zip(edges[:-1], edges[1:])]


def split_intervals(intervals: list[tuple[float, float]], gaps: list[tuple[float, float]],
                    length: float) -> list[tuple[float, float]]:
    """Airborne intervals minus the data gaps, each cut by :func:`split_interval`."""
    out: list[tuple[float, float]] = []
    for iv in intervals:
        for a, b in subtract_gaps(iv, gaps):
            out.extend(split_interval(a, b, length))
    return out
