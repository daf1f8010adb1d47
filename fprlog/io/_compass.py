"""The compass streams' shared rules: the raw field under the autopilots' in-flight
correction, the screening of the samples, and the motor-load stream.

Units: the field in milligauss (mGauss, :data:`fprlog.flightlog.MAG_UNIT`); throttle 0..1;
current in A.

What ArduPilot and PX4 apply and its inverse are in :mod:`fprlog.compass_calibration`
(re-exported here for the readers). ArduPilot logs and sends the corrected field
(RAW_IMU / SCALED_IMU2 / SCALED_IMU3 ``xmag..``, DataFlash MAG ``MagX..``); DataFlash MAG
also logs the motor offset it added (``MOX..`` / ``MOfsX..``), a tlog needs the throttle or
the current at each sample (:func:`motor_load_stream`, :func:`load_at`). PX4 >= 1.12 logs
the raw field in ``sensor_mag`` (gauss) and applies ``CAL_MAG{n}_*`` only when it makes
``vehicle_magnetometer``; its HIGHRES_IMU ``xmag..`` is that corrected field.
"""

from __future__ import annotations

import numpy as np

from fprlog.compass_calibration import (  # noqa: F401  (the readers' one import place)
    MGAUSS_PER_GAUSS, ardupilot_calibration, ardupilot_matrix, ardupilot_state_index, px4_calibration,
    px4_rotation, undo_ardupilot, undo_px4,
)
from fprlog.flightlog import MAG_COLUMNS, Repairs, Stream
from fprlog.io._mavlink_common import interpolate_at

__all__ = [
    "MGAUSS_PER_GAUSS",
    "SATURATION_MGAUSS",
    "ardupilot_state_index",
    "ardupilot_calibration",
    "ardupilot_matrix",
    "undo_ardupilot",
    "px4_calibration",
    "undo_px4",
    "px4_rotation",
    "mag_stream",
    "motor_load_stream",
    "MOTOR_LOAD",
    "load_at",
    "INT16_LIMIT",
]

#: a field component beyond this (mGauss) is a saturated or broken sensor: the widest full
#: scale among the magnetometers ArduPilot and PX4 drive is the IST8310's +-1600 uT
SATURATION_MGAUSS = 16000.0
#: the limit of the int16 fields MAVLink and DataFlash carry the field in (mGauss)
INT16_LIMIT = 32767.0
#: a sample whose field length leaves the running median of :data:`_SPIKE_WINDOW` samples by
#: more than this fraction of it (and :data:`_SPIKE_FLOOR_MGAUSS`) is a spike
_SPIKE_FRACTION = 0.5
_SPIKE_FLOOR_MGAUSS = 100.0
_SPIKE_WINDOW = 9
#: the motor load is not interpolated across a gap longer than this (s)
_LOAD_MAX_GAP_S = 2.0
#: the key of the motor-load stream in ``FlightLog.extra``
MOTOR_LOAD = "motor_load"
def _running_median(x: np.ndarray, width: int) -> np.ndarray:
    if len(x) < width:
        return np.full(len(x), np.median(x)) if len(x) else x
    h = width // 2
    pad = np.concatenate([np.full(h, x[0]), x, np.full(h, x[-1])])
    return np.median(np.lib.stride_tricks.sliding_window_view(pad, width), axis=1)


def mag_stream(time: np.ndarray, raw: np.ndarray, *, source: str, instance: int,
               logged: np.ndarray | None = None, int16: bool = False,
               unhealthy: np.ndarray | None = None,
               repairs: Repairs | None = None, notes: dict | None = None,
               carry: dict[str, np.ndarray] | None = None) -> Stream | None:
    """A ``mag`` stream of the raw field ``raw`` (n, 3) (mGauss) at ``time`` (s), screened.

    Dropped, counted in ``repairs.invalid_values`` and in ``notes``: samples whose time or
    field is not finite; ``unhealthy`` ones (the autopilot's health flag 0, DataFlash MAG
    Health); samples whose logged field is exactly (0, 0, 0) (``not_sent``: what
    ArduPilot sends without a compass); ``saturated`` ones (a logged component at the int16
    limit when ``int16``, or a raw one beyond :data:`SATURATION_MGAUSS`); ``spikes`` (the field
    length off the running median of 9 samples by more than half of it and 100 mGauss).
    Returns None when no sample is left or none was ever sent.

    ``logged`` is the field as logged (same units; default ``raw``); ``carry`` further columns
    (e.g. ``wall_time``) kept beside the field.
    """
    repairs = repairs if repairs is not None else Repairs()
    notes = dict(notes or {})
    t = np.asarray(time, dtype=np.float64)
    raw = np.asarray(raw, dtype=np.float64).reshape(-1, 3)
    logged = raw if logged is None else np.asarray(logged, dtype=np.float64).reshape(-1, 3)
    finite = np.isfinite(t) & np.isfinite(raw).all(axis=1)
    zero = np.all(logged == 0.0, axis=1)
    if not len(t) or zero.all():
        return None
    limit = INT16_LIMIT if int16 else np.inf
    sat = finite & ~zero & ((np.abs(logged) >= limit).any(axis=1)
                            | (np.abs(raw) > SATURATION_MGAUSS).any(axis=1))
    sick = np.zeros(len(t), bool) if unhealthy is None else np.asarray(unhealthy, bool) & ~zero
    sat &= ~sick
    ok = finite & ~zero & ~sat & ~sick
    spike = np.zeros(len(t), bool)
    if ok.sum() >= _SPIKE_WINDOW:
        length = np.linalg.norm(raw[ok], axis=1)
        med = _running_median(length, _SPIKE_WINDOW)
        spike[np.flatnonzero(ok)] = np.abs(length - med) > np.maximum(_SPIKE_FRACTION * med,
                                                                       _SPIKE_FLOOR_MGAUSS)
    ok &= ~spike
    counts = {"not_finite": int((~finite).sum()), "not_sent": int((finite & zero).sum()),
              "saturated": int(sat.sum()), "spikes": int(spike.sum())}
    if unhealthy is not None:
        counts["unhealthy"] = int(sick.sum())
    notes.update(counts)
    for what, n in counts.items():
        if n:
            repairs.invalid_values += n
            repairs.notes.append(f"{n} {what.replace('_', ' ')} compass samples dropped")
    if not ok.any():
        return None
    cols = {c: raw[ok, i] for i, c in enumerate(MAG_COLUMNS)}
    for k, v in (carry or {}).items():
        cols[k] = np.asarray(v)[ok]
    return Stream("mag", t[ok], cols, source=source, instance=instance, repairs=repairs,
                  notes=notes)


def motor_load_stream(time: np.ndarray, columns: dict[str, np.ndarray], *, source: str,
                      notes: dict | None = None) -> Stream | None:
    """``extra["motor_load"]``: the ``throttle`` (0..1) and/or ``current`` (A) columns given
    that hold any finite value (others omitted), at ``time`` (s); None when none does."""
    t = np.asarray(time, dtype=np.float64)
    cols = {k: np.asarray(v, dtype=np.float64) for k, v in columns.items()
            if len(v) and np.isfinite(np.asarray(v, dtype=np.float64)).any()}
    if not len(t) or not any(k in cols for k in ("throttle", "current")):
        return None
    ok = np.isfinite(t)
    return Stream(MOTOR_LOAD, t[ok], {k: v[ok] for k, v in cols.items()}, source=source,
                  notes=dict(notes or {}))


def load_at(load: Stream | None, t: np.ndarray) -> dict[str, np.ndarray]:
    """The motor-load columns interpolated at ``t`` (s) (edge values held outside the
    stream's span; NaN across a gap longer than 2 s): {} without a stream."""
    if load is None or not len(load):
        return {}
    out = {}
    for k in ("throttle", "current"):
        if k in load:
            v = np.asarray(load[k], dtype=np.float64)
            ok = np.isfinite(v)
            if not ok.any():
                continue
            tt = np.clip(t, load.time[ok][0], load.time[ok][-1])
            out[k] = interpolate_at(tt, load.time[ok], v[ok], _LOAD_MAX_GAP_S)
    return out
