"""Fault detection on a prepared flight: bad data found, reported and kept out of the fit.

:func:`detect_faults` looks for, on a :class:`~fprlog.prepare.PreparedFlight`
(before any IMU decimation) and the raw IMU streams of its log:

* **GPS glitches**: position increments that the GPS's own velocity does not
  explain (velocity consistency, ``dp_k - (v_k + v_k+1) dt / 2``); the fixes
  between a jump away and the jump back are a glitch, and are removed from the
  fit (:func:`drop_faulty_gps`); a jump that does not come back within
  ``max_glitch_s`` is a position step, and segments are cut at it;
* **GPS dropouts**: gaps in the fixes (segments never straddle them); a gap of the
  whole log (no IMU samples either, e.g. logging paused between a rest on the ground
  and the flight) is not a GPS fault;
* **attitude resets**: steps of the logged roll, pitch or yaw that the gyro does
  not explain (the logged angle's increment minus the integral of the Euler
  rates from the measured body rates, Etkin's kinematic equations). A yaw
  reset (the EKF's yaw realignment: instantaneous, and only the logged heading
  moves) is measured and taken out of the logged yaw before it
  (:func:`realign_attitude`), so segments may span it and the fit adds one yaw
  offset of the logged attitude for the whole flight; segments are cut at a
  roll or pitch reset. Attitude intervals the gyro cannot check are skipped:
  an IMU gap, the IMU beyond its range, a rotation too fast for the attitude
  rate (the tolerance grows with the rotation in the interval);
* **IMU clipping**: an axis flat-topped at its extreme (>= ``clip_run`` samples in
  a row at exactly the largest value): the stretch is excluded;
* **a dead IMU instance**: all six channels frozen (or zero) for
  >= ``frozen_run`` samples, NaN samples, a stream that stops or starts while the
  GPS still runs.

Each finding is a :class:`Fault` with its time span, kind, one-line message and
the action taken; :func:`excluded_spans` gives the spans segments must avoid.
Thresholds are in :class:`FaultConfig`.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from fprlog.noise import robust_sigma
from fprlog.prepare import PreparedFlight
from fprlog.rotations import wrap_pi
from fprlog.segments.splitting import overrange_gaps
from fprlog.timestamps import data_gaps, gap_threshold

__all__ = ["Fault", "FaultConfig", "KINDS", "detect_faults", "gps_glitches", "gps_dropouts",
           "attitude_resets", "imu_clipping", "imu_dead", "excluded_spans", "drop_faulty_gps",
           "realign_attitude", "has_yaw_reset", "yaw_offset_warnings"]

_logger = logging.getLogger(__name__)

#: fault kinds, as in :attr:`Fault.kind`
KINDS = ("gps_glitch", "gps_step", "gps_dropout", "attitude_reset", "imu_clipping",
         "imu_frozen", "imu_nan", "imu_stopped")
_IMU_COLS = ("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z")


@dataclass(frozen=True)
class FaultConfig:
    """Detection thresholds (SI units).

    Attributes
    ----------
    gps_jump_m : float
        Smallest GPS position inconsistency taken as a jump (m).
    gps_jump_sigmas : float
        ... and at least this many robust sigmas of the inconsistencies.
    max_glitch_s : float
        A jump not undone within this time is a position step (s).
    gps_gap_s : float
        Shortest GPS dropout reported (s; also 3 median fix intervals).
    reset_rad : float
        Smallest unexplained attitude step (rad).
    reset_sigmas : float
        ... and at least this many robust sigmas of the unexplained increments.
    reset_rel : float
        ... plus this fraction of the rotation the gyro measured in the interval
        (time-stamp jitter and interpolation errors grow with the rotation rate).
    max_pitch_rad : float
        Euler rates are not formed beyond this pitch (rad; gimbal lock).
    clip_run : int
        Samples in a row at an axis's extreme that make it clipped.
    frozen_run : int
        Samples in a row with all six IMU channels identical that make it frozen.
    stop_s : float
        IMU missing for this long while GPS runs at the start or end: stopped (s).
    pad_s : float
        Excluded margin around a clipped, frozen or reset stretch (s).
    """

    gps_jump_m: float = 10.0
    gps_jump_sigmas: float = 8.0
    max_glitch_s: float = 30.0
    gps_gap_s: float = 2.0
    reset_rad: float = float(np.radians(3.0))
    reset_sigmas: float = 8.0
    reset_rel: float = 0.25
    max_pitch_rad: float = float(np.radians(80.0))
    clip_run: int = 3
    frozen_run: int = 5
    stop_s: float = 5.0
    pad_s: float = 1.0


@dataclass(frozen=True)
class Fault:
    """One stretch of bad data.

    Attributes
    ----------
    kind : str
        One of :data:`KINDS`.
    t_start, t_end : float
        Its span (s, the log's time base).
    stream : str
        Which stream (``gps[0]``, ``attitude``, ``imu[1]``...).
    message : str
        One line for the report's ``warnings``, with what was done about it.
    exclude : bool
        Whether segments must avoid the span (padded by ``pad``).
    pad : float
        Margin (s) added on both sides of the excluded span.
    step : float
        An attitude reset's unexplained step (rad; 0 for the other kinds).
    """

    kind: str
    t_start: float
    t_end: float
    stream: str
    message: str
    exclude: bool = False
    pad: float = 0.0
    step: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready view."""
        return dataclasses.asdict(self)


def _robust_sigma(x: np.ndarray) -> float:
    """:func:`fprlog.noise.robust_sigma` of the finite values of ``x``; 0 when there are none."""
    x = x[np.isfinite(x)]
    return float(robust_sigma(x)) if x.size else 0.0


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) indices of the runs of True in ``mask``."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    d = np.diff(m.astype(np.int8))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1))


def _group(times: np.ndarray, join_s: float) -> list[tuple[float, float]]:
    """Sorted times grouped into (first, last) where neighbours are closer than ``join_s``."""
    if times.size == 0:
        return []
    br = np.flatnonzero(np.diff(times) > join_s)
    return list(zip(times[np.r_[0, br + 1]], times[np.r_[br, times.size - 1]]))


# ------------------------------------------------------------------ GPS
def gps_glitches(flight: PreparedFlight, config: FaultConfig = FaultConfig()) -> list[Fault]:
    """GPS position jumps the GPS velocity does not explain (glitches and steps).

    The inconsistency of fix ``k -> k+1`` is ``e_k = dp_k - (v_k + v_k+1) dt_k / 2``
    (m, NED; the vertical only where ``vel_d`` is logged). A jump is
    ``|e_k| > max(gps_jump_m, gps_jump_sigmas x robust sigma)``; the fixes whose
    accumulated jump is above half the threshold are glitched. Without GPS
    velocity nothing is detected here (the robust fit still rejects outliers).
    Increments across a GPS gap (:func:`gps_dropouts`' threshold) are not checked:
    the velocity at its two ends says nothing of the motion in between.
    """
    t, p, v = flight.t_gps, flight.pos_ned, flight.vel_ned
    if v is None or t.size < 3:
        return []
    dt = np.diff(t)
    e = np.diff(p, axis=0) - 0.5 * (v[1:] + v[:-1]) * dt[:, None]
    e = np.where(np.isfinite(e), e, 0.0)
    e[dt > gap_threshold(t, 3.0, config.gps_gap_s)] = 0.0
    mag = np.linalg.norm(e, axis=1)
    thr = max(config.gps_jump_m, config.gps_jump_sigmas * _robust_sigma(mag))
    jumps = np.flatnonzero(mag > thr)
    faults: list[Fault] = []
    off = np.zeros(3)
    start = None
    src = f"gps[{0}]"
    for k in jumps:
        if start is not None and t[k] - t[start] > config.max_glitch_s:
            faults.append(_gps_step(t, start - 1, off, src))
            off, start = np.zeros(3), None
        off = off + e[k]
        if start is None:
            start = k + 1
        elif np.linalg.norm(off) < 0.5 * thr:
            faults.append(_glitch(t, start, k, e[start - 1], src))
            off, start = np.zeros(3), None
    if start is not None:
        faults.append(_gps_step(t, start - 1, off, src))
    return faults


def _glitch(t, i0, i1, jump, src) -> Fault:
    n = i1 - i0 + 1
    return Fault("gps_glitch", float(t[i0]), float(t[i1]), src,
                 f"fault: GPS glitch (jump of {np.linalg.norm(jump):.0f} m, not in the GPS "
                 f"velocity) at {t[i0]:.1f}-{t[i1]:.1f} s: {n} fix{'es' if n > 1 else ''} "
                 "excluded from the fit")


def _gps_step(t, k, jump, src) -> Fault:
    return Fault("gps_step", float(t[k]), float(t[k + 1]), src,
                 f"fault: GPS position step of {np.linalg.norm(jump):.0f} m (not in the GPS "
                 f"velocity) at {t[k]:.1f} s: segments are cut there", exclude=True)


def gps_dropouts(flight: PreparedFlight, config: FaultConfig = FaultConfig()) -> list[Fault]:
    """Gaps in the GPS fixes longer than 3 median intervals and ``gps_gap_s``.

    A gap in which the IMU has no sample either (more than a second in from both
    ends) is a gap of the log, not of the GPS (e.g. logging paused between a rest
    on the ground and the flight): it is no fault, and segments avoid it anyway
    (:func:`fprlog.segments.selection.find_segments` never straddles a data gap).
    """
    t, ti = flight.t_gps, flight.t_imu
    out = []
    for a, b in data_gaps(t, gap_threshold(t, 3.0, config.gps_gap_s)):
        m = min(1.0, 0.25 * (b - a))
        if ti is not None and ti.size and not np.any((ti > a + m) & (ti < b - m)):
            _logger.info("log gap of %.1f s at %.1f s (no GPS and no IMU samples)", b - a, a)
            continue
        out.append(Fault("gps_dropout", a, b, "gps[0]",
                         f"fault: GPS dropout of {b - a:.1f} s at {a:.1f} s: segments do not "
                         "straddle it", exclude=True))
    return out


# ------------------------------------------------------------------ attitude
def _euler_rates(phi: np.ndarray, theta: np.ndarray, w: np.ndarray) -> np.ndarray:
    """ZYX Euler angle rates (rad/s) from body rates ``w`` (n, 3) (Etkin, eq. 4.4,4)."""
    sp, cp, tt, ct = np.sin(phi), np.cos(phi), np.tan(theta), np.cos(theta)
    p, q, r = w.T
    return np.column_stack([p + (q * sp + r * cp) * tt, q * cp - r * sp, (q * sp + r * cp) / ct])


def attitude_resets(flight: PreparedFlight, config: FaultConfig = FaultConfig()) -> list[Fault]:
    """Steps of the logged attitude that the measured body rates do not explain.

    For each attitude interval the logged increment of roll, pitch and yaw
    (wrapped) minus the integral of the Euler rates formed from the gyro
    (trapezoidal on the IMU clock) is the unexplained step; above
    ``max(reset_rad, reset_sigmas x robust sigma) + reset_rel x rotation`` (the
    integral of ``|omega|`` over the interval) it is a reset. Gyro biases and
    gains of MEMS size leave well under a degree per interval. Intervals the gyro
    cannot check are skipped: pitch beyond ``max_pitch_rad``, an IMU gap (more
    than 3 median IMU intervals) and the IMU beyond its range
    (:func:`fprlog.segments.splitting.overrange_gaps`, as segment selection uses).

    A yaw reset is not excluded (:func:`realign_attitude` takes its ``step`` out of
    the logged yaw); a roll or pitch reset is, with 0.5 s either side.
    """
    if flight.t_att is None or flight.t_att.size < 3 or flight.t_imu.size < 3:
        return []
    ta, eul, ti = flight.t_att, flight.euler, flight.t_imu
    phi = np.interp(ti, ta, np.unwrap(eul[:, 0]))
    theta = np.interp(ti, ta, eul[:, 1])
    rates = _euler_rates(phi, theta, flight.gyro)
    dti = np.diff(ti)[:, None]
    integral = np.vstack([np.zeros(3), np.cumsum(0.5 * (rates[1:] + rates[:-1]) * dti, axis=0)])
    pred = np.column_stack([np.interp(ta, ti, integral[:, j]) for j in range(3)])
    w = np.linalg.norm(flight.gyro, axis=1)
    turned = np.interp(ta, ti, np.r_[0.0, np.cumsum(0.5 * (w[1:] + w[:-1]) * dti[:, 0])])
    meas = np.diff(eul, axis=0)
    meas = wrap_pi(meas)
    e = meas - np.diff(pred, axis=0)
    inside = (ta[:-1] >= ti[0]) & (ta[1:] <= ti[-1]) & \
        (np.abs(eul[:-1, 1]) < config.max_pitch_rad) & (np.abs(eul[1:, 1]) < config.max_pitch_rad)
    unseen = data_gaps(ti, gap_threshold(ti, 3.0)) + overrange_gaps(ti, flight.gyro, flight.accel)
    for g0, g1 in unseen:
        inside &= (ta[1:] <= g0) | (ta[:-1] >= g1)
    tol = config.reset_rel * np.diff(turned)
    faults = []
    for j, name in enumerate(("roll", "pitch", "yaw")):
        thr = max(config.reset_rad, config.reset_sigmas * _robust_sigma(e[inside, j]))
        idx = np.flatnonzero(inside & (np.abs(e[:, j]) > thr + tol))
        drift = float(np.median(e[inside, j])) if inside.any() else 0.0   # the gyro's bias
        for a, b in _runs_of_indices(idx):
            faults.append(_reset(name, float(np.sum(e[a:b + 1, j] - drift)), float(ta[a]),
                                 float(ta[b + 1])))
    return faults


def _reset(name: str, step: float, t0: float, t1: float) -> Fault:
    head = f"fault: {name} reset of {np.degrees(step):+.1f} deg at {t0:.1f} s, not in the gyro: "
    if name == "yaw":
        return Fault("attitude_reset", t0, t1, "attitude.yaw", head + "the logged yaw before "
                     "it is realigned by the step and one yaw offset is fitted", step=step)
    return Fault("attitude_reset", t0, t1, f"attitude.{name}", head + "segments are cut there",
                 exclude=True, pad=0.5, step=step)


def realign_attitude(flight: PreparedFlight, faults: Sequence[Fault],
                     reference: str = "last") -> PreparedFlight:
    """``flight`` with the yaw resets' steps taken out of the logged yaw.

    ``reference="last"`` adds each step to the logged yaw before its reset: the
    logged heading is then continuous, in the frame of the last realignment (an
    EKF realigns because its heading was wrong). ``"first"`` subtracts each step
    from the yaw after it instead (the heading before the first reset is kept).
    The fit's yaw offset of the logged attitude (``out.yaw.bias``) absorbs what is
    left common to all of it.
    """
    if reference not in ("last", "first"):
        raise ValueError(f"reference must be 'last' or 'first', got {reference!r}")
    resets = [f for f in faults if f.kind == "attitude_reset" and f.stream == "attitude.yaw"]
    if not resets or flight.euler is None:
        return flight
    euler = flight.euler.copy()
    for f in resets:
        before = flight.t_att < f.t_end
        m, step = (before, f.step) if reference == "last" else (~before, -f.step)
        euler[m, 2] = wrap_pi(euler[m, 2] + step)
    return dataclasses.replace(flight, euler=euler)


def _runs_of_indices(idx: np.ndarray) -> list[tuple[int, int]]:
    if idx.size == 0:
        return []
    br = np.flatnonzero(np.diff(idx) > 1)
    return list(zip(idx[np.r_[0, br + 1]], idx[np.r_[br, idx.size - 1]]))


def has_yaw_reset(faults: Sequence[Fault]) -> bool:
    """Whether ``faults`` holds a yaw reset."""
    return any(f.kind == "attitude_reset" and f.stream == "attitude.yaw" for f in faults)


# ------------------------------------------------------------------ IMU
def imu_clipping(t: np.ndarray, data: np.ndarray, names: Sequence[str] = _IMU_COLS,
                 config: FaultConfig = FaultConfig(), stream: str = "imu[0]") -> list[Fault]:
    """Axes flat-topped at their extreme value: saturation.

    An axis is clipped at ``+-m`` when it holds >= ``clip_run`` consecutive samples
    exactly at its largest (or smallest) value; every sample at that value is
    clipped, and stretches of them closer than ``2 pad_s`` are grouped.
    """
    faults = []
    for j, name in enumerate(names):
        x = data[:, j]
        ok = np.isfinite(x)
        if not ok.any():
            continue
        for extreme in (np.max(x[ok]), np.min(x[ok])):
            at = x == extreme
            if extreme == 0 or max((b - a + 1 for a, b in _runs(at)), default=0) < config.clip_run:
                continue
            for a, b in _group(t[at], 2.0 * config.pad_s):
                faults.append(Fault(
                    "imu_clipping", float(a), float(b), stream,
                    f"fault: {stream} {name} clipped at {extreme:+.3g} (saturation) at "
                    f"{a:.1f}-{b:.1f} s: excluded", exclude=True, pad=config.pad_s))
    return faults


def imu_dead(log, index: int, flight: PreparedFlight | None = None,
             config: FaultConfig = FaultConfig()) -> list[Fault]:
    """A dying IMU instance ``index`` of ``log``: frozen or zero data, NaN, a stopped stream.

    ``flight`` (optional) gives the GPS span the IMU should cover; other IMU
    instances that run longer are named in the message.
    """
    s = log.imu[index]
    src = f"imu[{index}]"
    if len(s) < 2:
        return []
    t = s.time
    data = s.stack(_IMU_COLS)
    faults = []
    finite = np.all(np.isfinite(data), axis=1)
    for a, b in _runs(~finite):
        faults.append(Fault("imu_nan", float(t[a]), float(t[b]), src,
                            f"fault: {src} gives NaN for {b - a + 1} samples at "
                            f"{t[a]:.1f}-{t[b]:.1f} s: dropped, segments do not straddle it",
                            exclude=True, pad=config.pad_s))
    same = np.r_[False, np.all(data[1:] == data[:-1], axis=1) & finite[1:]]
    for a, b in _runs(same):
        if b - a + 2 >= config.frozen_run:
            what = "reads zero" if not np.any(data[b]) else "is frozen"
            faults.append(Fault("imu_frozen", float(t[a - 1]), float(t[b]), src,
                                f"fault: {src} {what} (all axes constant) at {t[a - 1]:.1f}-"
                                f"{t[b]:.1f} s: excluded{_others(log, index, t[a - 1])}",
                                exclude=True, pad=config.pad_s))
    if flight is not None:
        faults += _stopped(log, index, t[finite], flight, src, config)
    return faults


def _stopped(log, index, t, flight, src, config) -> list[Fault]:
    if t.size == 0:
        return []
    g0, g1 = flight.t_gps[0], flight.t_gps[-1]
    out = []
    if g1 - t[-1] > config.stop_s:
        out.append(Fault("imu_stopped", float(t[-1]), float(g1), src,
                         f"fault: {src} stops at {t[-1]:.1f} s, {g1 - t[-1]:.0f} s before the "
                         f"GPS does: the rest of the flight is lost{_others(log, index, t[-1])}"))
    if t[0] - g0 > config.stop_s:
        out.append(Fault("imu_stopped", float(g0), float(t[0]), src,
                         f"fault: {src} starts at {t[0]:.1f} s, {t[0] - g0:.0f} s after the GPS"))
    return out


def _others(log, index: int, t_dead: float) -> str:
    """A hint naming other IMU instances with good data after ``t_dead``."""
    alive = [k for k, s in enumerate(log.imu) if k != index and len(s) > 1
             and s.time[-1] > t_dead + 1.0]
    return f" (IMU {alive[0]} runs on: try --imu {alive[0]})" if alive else ""


# ------------------------------------------------------------------ all together
def detect_faults(flight: PreparedFlight, config: FaultConfig = FaultConfig()) -> list[Fault]:
    """All faults of a prepared flight (IMU at its logged rate), in time order.

    Attitude "resets" inside a frozen, NaN or clipped IMU stretch are the gyro's
    fault, not the attitude's, and are left out.

    Parameters
    ----------
    flight : PreparedFlight
        From :func:`fprlog.prepare.prepare`, before decimation.
    config : FaultConfig
        Thresholds.

    Returns
    -------
    list of Fault
    """
    src = f"imu[{flight.imu_instance}]"
    faults = (gps_glitches(flight, config) + gps_dropouts(flight, config)
              + attitude_resets(flight, config)
              + imu_clipping(flight.t_imu, np.hstack([flight.gyro, flight.accel]),
                             config=config, stream=src))
    if flight.log is not None and 0 <= flight.imu_instance < len(flight.log.imu):
        faults += imu_dead(flight.log, flight.imu_instance, flight, config)
    dead = [(f.t_start - f.pad, f.t_end + f.pad) for f in faults
            if f.kind in ("imu_frozen", "imu_nan", "imu_clipping")]
    faults = [f for f in faults if f.kind != "attitude_reset"
              or not any(f.t_end >= a and f.t_start <= b for a, b in dead)]
    faults.sort(key=lambda f: (f.t_start, f.kind))
    for f in faults:
        _logger.info("%s", f.message)
    return faults


def excluded_spans(faults: Sequence[Fault]) -> list[tuple[float, float]]:
    """The (padded) spans (s) that segments must not overlap."""
    return [(f.t_start - f.pad, f.t_end + f.pad) for f in faults if f.exclude]


def drop_faulty_gps(flight: PreparedFlight, faults: Sequence[Fault]) -> PreparedFlight:
    """``flight`` without the GPS fixes inside a ``gps_glitch`` span."""
    bad = np.zeros(flight.t_gps.size, bool)
    for f in faults:
        if f.kind == "gps_glitch":
            bad |= (flight.t_gps >= f.t_start) & (flight.t_gps <= f.t_end)
    if not bad.any():
        return flight
    keep = ~bad

    def take(a):
        return None if a is None else a[keep]

    return dataclasses.replace(flight, t_gps=flight.t_gps[keep], pos_ned=flight.pos_ned[keep],
                               vel_ned=take(flight.vel_ned), gps_h_acc=take(flight.gps_h_acc),
                               gps_v_acc=take(flight.gps_v_acc),
                               gps_s_acc=take(flight.gps_s_acc))


def yaw_offset_warnings(problem, x: np.ndarray, faults: Sequence[Fault]) -> list[str]:
    """A warning when a fitted yaw offset of the realigned logged heading (the per-segment
    ``seg<k>.out.yaw.bias`` of ``problem`` at ``x``) sits at its bound: a yaw reset then
    moved the heading by more than the offset can absorb (an EKF that realigned onto a
    wrong heading)."""
    if not has_yaw_reset(faults):
        return []
    names = list(problem.param_names)
    at_bound = []
    for k, name in enumerate(names):
        if not name.endswith("out.yaw.bias"):
            continue
        lo, hi = problem.bounds[0][k], problem.bounds[1][k]
        value = float(x[k])
        if min(value - lo, hi - value) <= 0.02 * (hi - lo):
            at_bound.append((lo, hi))
    if not at_bound:
        return []
    lo, hi = at_bound[0]
    at = ", ".join(f"{f.t_start:.1f} s" for f in faults
                   if f.kind == "attitude_reset" and f.stream == "attitude.yaw")
    return [f"fault: the logged heading needs a yaw offset beyond {np.degrees(hi - lo) / 2:.1f} "
            f"deg after realigning the yaw reset at {at}: the reset may have made the "
            "heading worse; calibrate the part before it (--segments) or without attitude "
            "(--outputs position,velocity,airspeed)"]
