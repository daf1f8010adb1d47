"""Fault injection into a FlightLog: the bad data that :mod:`fprlog.faults` must catch.

Each helper returns a modified deep copy of the log (the input is left alone), so
one simulated flight can give several faulty variants. Times are seconds on the
log's time base; the faults are:

* :func:`gps_glitch` -- the GPS position jumps by ``offset_ned`` (m) for a while
  and comes back (a multipath or constellation-switch glitch; velocity unchanged);
* :func:`gps_dropout` -- no GPS fixes for a while;
* :func:`attitude_reset` -- the logged yaw (or another angle) steps by ``step``
  (rad): the EKF's yaw realignment, which puts right a heading that was off by
  ``-step`` until then (or, with ``realigns=False``, takes a right heading off by
  ``step`` from then on);
* :func:`imu_clipping` -- gyro or accelerometer axes flat-topped at ``limit``
  (sensor saturation);
* :func:`imu_death` -- an IMU instance that freezes, reads zero, gives NaN or
  stops logging from some time on.
"""

from __future__ import annotations

import copy
from typing import Sequence

import numpy as np

from fprlog.flightlog import FlightLog
from fprlog.geodesy import geodetic2ned, ned2geodetic
from fprlog.rotations import wrap_pi

__all__ = ["gps_glitch", "gps_dropout", "attitude_reset", "imu_clipping", "imu_death",
           "DEATH_MODES"]

#: how :func:`imu_death` kills the IMU
DEATH_MODES = ("frozen", "zero", "nan", "stopped")


def _span(time: np.ndarray, t0: float, duration_s: float) -> np.ndarray:
    return (time >= t0) & (time < t0 + duration_s)


def gps_glitch(log: FlightLog, t0: float, duration_s: float,
               offset_ned: Sequence[float] = (30.0, 0.0, 0.0), gps: int = 0) -> FlightLog:
    """Shift the GPS positions in ``[t0, t0 + duration_s)`` by ``offset_ned`` (m, NED).

    The shift is applied in a local NED frame about the first fix, so it is exact
    in metres; velocity, accuracy and fix type are left as they were (the
    receiver does not know it is wrong).
    """
    out = copy.deepcopy(log)
    g = out.gps[gps]
    m = _span(g.time, t0, duration_s)
    lat, lon, h = (np.asarray(g[c], dtype=np.float64).copy() for c in ("lat", "lon", "height"))
    ref = (lat[0], lon[0], h[0])
    n, e, d = geodetic2ned(lat[m], lon[m], h[m], *ref)
    lat[m], lon[m], h[m] = ned2geodetic(n + offset_ned[0], e + offset_ned[1],
                                        d + offset_ned[2], *ref)
    g.columns.update(lat=lat, lon=lon, height=h)
    return out


def gps_dropout(log: FlightLog, t0: float, duration_s: float, gps: int = 0) -> FlightLog:
    """Remove the GPS fixes in ``[t0, t0 + duration_s)``."""
    out = copy.deepcopy(log)
    g = out.gps[gps]
    out.gps[gps] = g.select(~_span(g.time, t0, duration_s))
    return out


def attitude_reset(log: FlightLog, t: float, step: float = np.radians(15.0),
                   angle: str = "yaw", realigns: bool = True) -> FlightLog:
    """Make the logged ``angle`` step by ``step`` (rad) at time ``t`` (yaw wrapped to +-pi).

    ``realigns`` (an EKF's in-flight yaw alignment, ArduPilot's "in-flight yaw
    alignment complete", PX4's ``quat_reset_counter``): the angle is off by
    ``-step`` before ``t`` and right from ``t`` on. Otherwise it is right before
    ``t`` and off by ``step`` after.
    """
    out = copy.deepcopy(log)
    a = out.attitude
    col = np.asarray(a[angle], dtype=np.float64).copy()
    m = a.time < t if realigns else a.time >= t
    col[m] += -step if realigns else step
    if angle == "yaw":
        col = wrap_pi(col)
    a.columns[angle] = col
    return out


def imu_clipping(log: FlightLog, limit: float, columns: Sequence[str] = ("gyro_x",),
                 imu: int = 0) -> FlightLog:
    """Flat-top ``columns`` of IMU ``imu`` at ``+-limit`` (rad/s or m/s^2)."""
    out = copy.deepcopy(log)
    s = out.imu[imu]
    for c in columns:
        s.columns[c] = np.clip(np.asarray(s[c], dtype=np.float64), -limit, limit)
    return out


def imu_death(log: FlightLog, t: float, mode: str = "frozen", imu: int = 0) -> FlightLog:
    """IMU ``imu`` dies at time ``t``: ``mode`` in :data:`DEATH_MODES`.

    ``frozen`` repeats the last good sample, ``zero`` reads 0 on every axis,
    ``nan`` gives NaN, ``stopped`` drops every later sample.
    """
    if mode not in DEATH_MODES:
        raise ValueError(f"mode must be one of {DEATH_MODES}, got {mode!r}")
    out = copy.deepcopy(log)
    s = out.imu[imu]
    m = s.time >= t
    if mode == "stopped":
        out.imu[imu] = s.select(~m)
        return out
    first = int(np.argmax(m)) if m.any() else len(s)
    for c in ("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"):
        col = np.asarray(s[c], dtype=np.float64).copy()
        fill = {"frozen": col[max(first - 1, 0)], "zero": 0.0, "nan": np.nan}[mode]
        col[m] = fill
        s.columns[c] = col
    return out
