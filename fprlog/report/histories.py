"""Time histories for the post-flight report, rebuilt from a calibration result and its log.

The JSON report (schema ``fprlog.calibration/1``) keeps numbers, not series.
:func:`build_histories` re-reads the log (:func:`fprlog.io.read_log`), prepares
it (:func:`fprlog.prepare.prepare`), rebuilds each used segment's output-error
problem (:class:`fprlog.model.problem.OutputErrorProblem`) with the sensor
parameters held at the result's estimates, and re-simulates the kinematic
model there: the measured vs reconstructed outputs and their residuals. Each
segment's initial state is taken from the result when it holds
``seg<k>.<state>`` values, else fitted with the sensor parameters fixed (nine
parameters per segment, a few model runs). The UKF's smoothed parameter
histories come from a :class:`fprlog.ukf.UkfResult` passed in (or a re-run of
:func:`fprlog.ukf.run_ukf` when asked), the onboard estimator's bias histories
from the log's ``onboard_bias`` streams, and the health notes from
:func:`fprlog.inspect.summarize`.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from fprlog.flightlog import BIAS_COLUMNS, FlightLog
from fprlog.model.channels import ANGLE_CHANNELS, CHANNEL_UNITS
from fprlog.model.fit import least_squares_fit
from fprlog.model.parameters import IMU_PARAMS, state_names
from fprlog.model.problem import OutputErrorProblem
from fprlog.model.segment import MeasurementGroup, Segment, segment_from_prepared

__all__ = ["OutputTrace", "BiasTrace", "SegmentWindow", "Histories", "build_histories",
           "imu_instance", "used_windows"]

_logger = logging.getLogger(__name__)
_STATES = state_names(True)
_NUISANCE = ("gps_time_offset", "wind_n", "wind_e", "wind_d")


@dataclass
class OutputTrace:
    """One output channel of one segment: measured, reconstructed, residual (channel unit).

    ``segment`` is the segment's index in the result's time-ordered list;
    ``residual = model - measured``, wrapped to [-pi, pi) for angle channels.
    """

    channel: str
    unit: str
    segment: int
    time: np.ndarray
    measured: np.ndarray
    model: np.ndarray
    residual: np.ndarray

    @property
    def rmse(self) -> float:
        """RMS residual (channel unit)."""
        return float(np.sqrt(np.mean(self.residual ** 2))) if self.residual.size else float("nan")


@dataclass
class BiasTrace:
    """Parameter histories of one estimator: values (and 1-sigma) per name, SI units."""

    source: str
    time: np.ndarray
    values: dict[str, np.ndarray]
    sigma: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass
class SegmentWindow:
    """A segment of the result: window (s), maneuver, used or not."""

    index: int
    t_start: float
    t_end: float
    kind: str
    used: bool
    reason: str = ""


@dataclass
class Histories:
    """Everything the report plots.

    Attributes
    ----------
    track_time : ndarray (k,)
        GPS times (s, log time base).
    track_ned : ndarray (k, 3)
        GPS positions north, east, down (m) about the first fix.
    segments : list of SegmentWindow
        The result's segments in time order.
    outputs : list of OutputTrace
        Per used segment and channel.
    ukf : BiasTrace or None
        The UKF's smoothed parameter estimates and sigmas.
    onboard : list of BiasTrace
        One per onboard estimator core.
    summary : dict
        :func:`fprlog.inspect.summarize` of the log.
    notes : list of str
        What could not be rebuilt, and why.
    """

    track_time: np.ndarray
    track_ned: np.ndarray
    segments: list[SegmentWindow]
    outputs: list[OutputTrace]
    ukf: BiasTrace | None
    onboard: list[BiasTrace]
    summary: dict[str, Any]
    notes: list[str] = field(default_factory=list)

    def channels(self) -> list[str]:
        """Output channels present, in first-seen order."""
        return list(dict.fromkeys(o.channel for o in self.outputs))


def imu_instance(result: Mapping[str, Any]) -> int:
    """The IMU instance a result was computed on (``imu``, ``log.imu`` or
    ``method.options.imu``; default 0)."""
    for where in (result, result.get("log") or {}, (result.get("method") or {}).get("options") or {}):
        for key in ("imu", "imu_instance"):
            if isinstance(where, Mapping) and where.get(key) is not None:
                return int(where[key])
    return 0


def _segment_windows(result: Mapping[str, Any]) -> list[SegmentWindow]:
    segs = sorted(result.get("segments") or [], key=lambda s: float(s["t_start"]))
    return [SegmentWindow(k, float(s["t_start"]), float(s["t_end"]), str(s.get("kind", "")),
                          bool(s.get("used", True)), str(s.get("reason", "")))
            for k, s in enumerate(segs)]


def used_windows(result: Mapping[str, Any]) -> list[tuple[float, float]]:
    """(t_start, t_end) of the result's used segments, in time order (s)."""
    return [(w.t_start, w.t_end) for w in _segment_windows(result) if w.used]


def _values(result: Mapping[str, Any]) -> dict[str, float]:
    out = {}
    for name, p in (result.get("parameters") or {}).items():
        v = p.get("value") if isinstance(p, Mapping) else p
        if v is not None and np.isfinite(float(v)):
            out[name] = float(v)
    return out


def _fitted_channels(result: Mapping[str, Any]) -> set[str] | None:
    fit = result.get("fit") or {}
    names = {k.split(".", 1)[1] if k.startswith("seg") and "." in k else k for k in fit}
    names &= set(CHANNEL_UNITS)
    return names or None


def _restrict(seg: Segment, channels: set[str] | None) -> Segment:
    if channels is None:
        return seg
    groups = []
    for g in seg.groups:
        vals = {c: v for c, v in g.values.items() if c in channels}
        if vals:
            groups.append(MeasurementGroup(g.name, g.time, vals,
                                           {c: s for c, s in g.sigma.items() if c in vals}))
    return Segment(seg.t, seg.gyro, seg.accel, seg.gravity, seg.initial_state, groups or seg.groups,
                   seg.label, earth_rate_ned=seg.earth_rate_ned)


def _row_times(seg: Segment) -> list[tuple[str, np.ndarray]]:
    """(channel, times) in the problem's residual-row order (groups, then channels)."""
    rows = []
    for grp in seg.groups:
        g = grp.window(seg.t[0], seg.t[-1])
        if g.time.size == 0:
            continue
        rows += [(ch, g.time) for ch in g.channels]
    return rows


def _segment_traces(seg: Segment, k: int, values: dict[str, float], label: int
                    ) -> list[OutputTrace]:
    fixed = {n: values[n] for n in (*IMU_PARAMS, *_NUISANCE) if n in values}
    given = {s: values.get(f"seg{k}.{s}") for s in _STATES}
    prob = OutputErrorProblem(seg, estimate=[f"seg0.{s}" for s in _STATES], nominal=fixed)
    if all(v is not None for v in given.values()):
        x = np.array([given[s] for s in _STATES])
    else:
        x = least_squares_fit(prob, prob.x_nominal, max_nfev=30)
    y_model = prob.predict(x)
    y_meas = prob.measurements()
    valid = prob.valid
    traces, row = [], 0
    for ch, t in _row_times(seg):
        sl = slice(row, row + t.size)
        row += t.size
        ok = valid[sl]
        res = y_model[sl] - y_meas[sl]
        if ch in ANGLE_CHANNELS:
            res = (res + np.pi) % (2 * np.pi) - np.pi
        traces.append(OutputTrace(ch, CHANNEL_UNITS[ch], label, t[ok], y_meas[sl][ok],
                                  y_model[sl][ok], res[ok]))
    if row != prob.n_residuals:
        raise RuntimeError(f"segment {k}: {row} rows mapped, the problem has {prob.n_residuals}")
    return traces


def _ukf_trace(ukf_result) -> BiasTrace:
    names = list(ukf_result.param_names)
    return BiasTrace("UKF + RTS smoother", np.asarray(ukf_result.times, float),
                     {n: ukf_result.bias_history[:, i] for i, n in enumerate(names)},
                     {n: ukf_result.bias_sigma_history[:, i] for i, n in enumerate(names)})


def _onboard_traces(flog: FlightLog) -> list[BiasTrace]:
    out = []
    for s in flog.onboard_bias:
        cols = {c: np.asarray(s[c], float) for c in BIAS_COLUMNS
                if c in s and np.any(np.isfinite(np.asarray(s[c], float)))}
        if cols and len(s):
            est = s.notes.get("estimator")
            out.append(BiasTrace(f"{est} {s.source}" if est else s.source, s.time, cols))
    return out


def _rerun_ukf(prep, result: Mapping[str, Any], windows) -> BiasTrace:
    from fprlog.ukf import run_ukf

    ukf = result.get("ukf") or {}
    names = [n for n, p in (ukf.get("parameters") or {}).items() if n in IMU_PARAMS] or None
    opts = ukf.get("options")
    # the windows the calibration's UKF ran on (its best segments), so that the histories
    # end at the values in the parameter table
    ran = [(float(a), float(b)) for a, b in ukf.get("segments") or []]
    kwargs = {"segments": ran or windows or None, "options": opts}
    if names:
        kwargs["params"] = names
    return _ukf_trace(run_ukf(prep, **kwargs))


def build_histories(result: Mapping[str, Any], log: FlightLog | str | os.PathLike | None = None,
                    *, prepared=None, ukf_result=None, rerun_ukf: bool = False) -> Histories:
    """Rebuild the report's time histories from a result and its log.

    Parameters
    ----------
    result : mapping
        A ``fprlog.calibration/1`` JSON report (as loaded by ``json.load``).
    log : FlightLog or path, optional
        The log; default ``result["log"]["path"]``.
    prepared : PreparedFlight, optional
        Reuse an already prepared flight (e.g. from the calibrate run).
    ukf_result : fprlog.ukf.UkfResult, optional
        The UKF run of the calibration, for its parameter histories.
    rerun_ukf : bool
        Without ``ukf_result``, re-run the UKF (seconds per minute of flight) when
        the result has a ``ukf`` section.

    Returns
    -------
    Histories

    Raises
    ------
    LogFormatError, MissingStreamError
        As :func:`fprlog.io.read_log` and :func:`fprlog.prepare.prepare`.
    """
    from fprlog.inspect import summarize
    from fprlog.io import read_log
    from fprlog.prepare import prepare

    if prepared is not None:
        flog = prepared.log
    elif isinstance(log, FlightLog):
        flog = log
    else:
        path = log if log is not None else (result.get("log") or {}).get("path")
        if not path:
            raise ValueError("the result names no log path: give the log")
        flog = read_log(path, format=(result.get("log") or {}).get("format") if log is None else None)
    prep = prepared if prepared is not None else prepare(flog, imu=imu_instance(result))
    windows = _segment_windows(result)
    values = _values(result)
    channels = _fitted_channels(result)
    notes: list[str] = []
    outputs: list[OutputTrace] = []
    for k, w in enumerate([w for w in windows if w.used]):
        try:
            seg = _restrict(segment_from_prepared(prep, w.t_start, w.t_end, label=f"seg{k}"),
                            channels)
            outputs += _segment_traces(seg, k, values, w.index)
        except Exception as exc:  # noqa: BLE001 - one bad segment must not lose the report
            notes.append(f"segment {w.t_start:.1f}-{w.t_end:.1f} s not reconstructed: {exc}")
            _logger.warning("segment %.1f-%.1f s not reconstructed: %s", w.t_start, w.t_end, exc)
    ukf = None
    if ukf_result is not None:
        ukf = _ukf_trace(ukf_result)
    elif rerun_ukf and result.get("ukf"):
        try:
            ukf = _rerun_ukf(prep, result, [(w.t_start, w.t_end) for w in windows if w.used])
        except Exception as exc:  # noqa: BLE001
            notes.append(f"UKF histories not rebuilt: {exc}")
    elif result.get("ukf"):
        notes.append("UKF parameter histories not included (not passed in and not re-run)")
    return Histories(track_time=prep.t_gps, track_ned=prep.pos_ned, segments=windows,
                     outputs=outputs, ukf=ukf, onboard=_onboard_traces(flog),
                     summary=summarize(flog), notes=notes)
