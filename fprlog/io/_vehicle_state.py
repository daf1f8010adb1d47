"""The ``vehicle_state`` stream: armed and landed state, one row per change.

Every reader that finds the autopilot's arming or landing state in a log adds
``FlightLog.extra["vehicle_state"]`` (kind ``vehicle_state``) with the columns

==========  ==============================================================
column      meaning
==========  ==============================================================
``armed``   1.0 armed, 0.0 disarmed, NaN before the log first says
``landed``  1.0 on the ground, 0.0 in the air (taking off, flying,
            landing), NaN where the log does not say
==========  ==============================================================

Each row holds the whole state *after* the message at its time, and the state
holds until the next row (sample and hold: look a time up with
``np.searchsorted(s.time, t, side="right") - 1``). A row is written only where
the state changes; messages that repeat the state (HEARTBEAT every second) add
none. Time is the log's usual clock (the boot clock, as every other stream).

Sources by format (the reader module docstrings give the details):

* DataFlash: ``EV`` records (ArduPilot ``LogEvent``, AP_Logger.h: ARMED = 10,
  DISARMED = 11, AUTO_ARMED = 15 -> armed; LAND_COMPLETE = 18 -> landed;
  NOT_LANDED = 28 -> in the air; LAND_COMPLETE_MAYBE = 17 changes nothing, as
  ArduCopter itself does not count it as landed) and ``ARM`` records (ArmState).
* ULog: ``vehicle_status.arming_state`` (2 = armed) and
  ``vehicle_land_detected.landed``; without them the logged messages
  ("Armed by", "Disarmed", "Takeoff detected", "Landing detected").
* tlog: HEARTBEAT ``base_mode & 128`` (MAV_MODE_FLAG_SAFETY_ARMED) of the
  autopilot (never a ground station's, MAV_TYPE_GCS = 6) and
  EXTENDED_SYS_STATE ``landed_state`` (1 on ground -> 1; 2 in air, 3 takeoff,
  4 landing -> 0; 0 undefined -> no information).

This stream is an event series: :func:`fprlog.io.registry.clean_log` leaves it
as built (its time stamps are strictly increasing by construction, and gap or
outlier tests mean nothing for a few events minutes apart).
"""

from __future__ import annotations

import numpy as np

from fprlog.flightlog import Stream

__all__ = ["VEHICLE_STATE", "VEHICLE_STATE_COLUMNS", "state_stream"]

#: the key in ``FlightLog.extra`` and the stream kind
VEHICLE_STATE = "vehicle_state"
VEHICLE_STATE_COLUMNS = ("armed", "landed")


def _ffill(x: np.ndarray) -> np.ndarray:
    """NaNs replaced by the last finite value before them (NaN before the first)."""
    ok = np.isfinite(x)
    idx = np.where(ok, np.arange(len(x)), -1)
    np.maximum.accumulate(idx, out=idx)
    out = np.where(idx >= 0, x[np.clip(idx, 0, None)], np.nan)
    return out


def _changes(cols: list[np.ndarray]) -> np.ndarray:
    """Rows whose state differs from the row before (NaN equal to NaN); the first row always."""
    n = len(cols[0])
    keep = np.zeros(n, bool)
    if n:
        keep[0] = True
        for c in cols:
            a, b = c[1:], c[:-1]
            keep[1:] |= ~((a == b) | (np.isnan(a) & np.isnan(b)))
    return keep


def state_stream(time: np.ndarray, armed: np.ndarray, landed: np.ndarray, *, source: str,
                 notes: dict | None = None,
                 carry: dict[str, np.ndarray] | None = None) -> Stream | None:
    """The ``vehicle_state`` stream from per-message observations.

    Parameters
    ----------
    time : ndarray, shape (n,)
        Message times (s, the log's clock), in the order the messages were logged.
    armed, landed : ndarray, shape (n,)
        What each message says (1.0 / 0.0), NaN where it says nothing about that column.
    source : str
        The messages used, e.g. ``"EV+ARM"``.
    notes : dict, optional
        Stream notes.
    carry : dict of str -> ndarray, optional
        Other per-message columns kept at the rows written (e.g. ``wall_time``).

    Returns
    -------
    Stream or None
        One row per change of (armed, landed), times strictly increasing (of messages
        sharing a time stamp the last one's state is kept); None when no message says
        anything.
    """
    t = np.asarray(time, dtype=np.float64)
    a = np.asarray(armed, dtype=np.float64)
    g = np.asarray(landed, dtype=np.float64)
    carry = {k: np.asarray(v, dtype=np.float64) for k, v in (carry or {}).items()}
    said = np.isfinite(t) & (np.isfinite(a) | np.isfinite(g))
    if not said.any():
        return None
    order = np.flatnonzero(said)
    order = order[np.argsort(t[order], kind="stable")]      # file order among equal times
    t, a, g = t[order], _ffill(a[order]), _ffill(g[order])
    carry = {k: v[order] for k, v in carry.items()}
    last = np.append(t[1:] != t[:-1], True)                  # the last message of each time
    t, a, g = t[last], a[last], g[last]
    carry = {k: v[last] for k, v in carry.items()}
    keep = _changes([a, g])
    cols = {"armed": a[keep], "landed": g[keep]}
    cols.update({k: v[keep] for k, v in carry.items()})
    return Stream(VEHICLE_STATE, t[keep], cols, source=source, notes=dict(notes or {}))
