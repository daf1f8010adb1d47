"""Time histories for the post-flight report: measured and reconstructed outputs, residuals,
parameter histories.

Two ways, one result type (:class:`fprlog.calibrate.result.Histories`):

* :func:`histories_of` a :class:`~fprlog.calibrate.result.Calibration` just run: each used
  segment's outputs from the joint problem at the final estimate (every state, attitude
  offset and nuisance value as fitted), exactly the residuals the fit saw; the UKF's
  histories from its run.
* :func:`build_histories` from a saved ``fprlog.calibration/1`` result and its log (``fprlog
  report RESULT.json``): the JSON keeps numbers, not series, so the log is read and prepared
  again, each used segment's output-error problem rebuilt with the sensor parameters held at
  the result's estimates and its nine initial states fitted (a few model runs by the
  default optimizer plugin); the UKF is re-run when asked.

The onboard estimator's bias histories come from the log's ``onboard_bias`` streams and the
health notes from :func:`fprlog.inspect.summarize`.
"""

from __future__ import annotations

import logging
import os
from typing import Any, Mapping

import numpy as np

from fprlog.calibrate.result import BiasTrace, Calibration, Histories, OutputTrace, SegmentWindow
from fprlog.flightlog import BIAS_COLUMNS, FlightLog
from fprlog.model.channels import ANGLE_CHANNELS, CHANNEL_UNITS
from fprlog.model.parameters import IMU_PARAMS, state_names
from fprlog.model.problem import OutputErrorProblem
from fprlog.model.segment import MeasurementGroup, Segment, segment_from_prepared

__all__ = ["histories_of", "build_histories", "imu_instance", "used_windows"]

_logger = logging.getLogger(__name__)
_STATES = state_names(True)
_NUISANCE = ("gps_time_offset", "wind_n", "wind_e", "wind_d")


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


def _segment_traces(seg: Segment, k: int, values: dict[str, float], label: int
                    ) -> list[OutputTrace]:
    fixed = {n: values[n] for n in (*IMU_PARAMS, *_NUISANCE) if n in values}
    given = {s: values.get(f"seg{k}.{s}") for s in _STATES}
    prob = OutputErrorProblem(seg, estimate=[f"seg0.{s}" for s in _STATES], nominal=fixed)
    if all(v is not None for v in given.values()):
        x = np.array([given[s] for s in _STATES])
    else:
        from fprlog.optimizers import DEFAULT_METHOD, minimize

        x = minimize(prob, prob.x_nominal, method=DEFAULT_METHOD,
                     options={"max_iter": 15}).x
    return _traces(prob, x, label)


def _traces(prob: OutputErrorProblem, x: np.ndarray, label: int) -> list[OutputTrace]:
    """Measured, reconstructed and residual series of a one-segment problem at ``x``."""
    y_model = prob.predict(x)
    y_meas = prob.measurements()
    valid = prob.valid
    traces = []
    for ch, t, sl in prob.output_rows():
        ok = valid[sl]
        res = y_model[sl] - y_meas[sl]
        if ch in ANGLE_CHANNELS:
            res = (res + np.pi) % (2 * np.pi) - np.pi
        traces.append(OutputTrace(ch, CHANNEL_UNITS[ch], label, t[ok], y_meas[sl][ok],
                                  y_model[sl][ok], res[ok]))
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


def histories_of(cal: Calibration) -> Histories:
    """The histories of a calibration just run, from its own joint problem and estimate.

    Each used segment's outputs are its problem's prediction at the final estimate (the
    residuals the fit saw, robust weights aside), in the result's segment order.
    """
    from fprlog.inspect import summarize

    result, prep, problem = cal.report, cal.prepared, cal.problem
    windows = _segment_windows(result)
    used = [w for w in windows if w.used]
    theta = np.atleast_2d(np.asarray(cal.x, float))
    outputs: list[OutputTrace] = []
    notes: list[str] = []
    for k, (p, w) in enumerate(zip(problem.problems, used)):
        x_k = problem.segment_theta(theta, k)[0]
        outputs += _traces(p, x_k, w.index)
    if len(problem.problems) != len(used):
        notes.append(f"{len(used)} used segments, {len(problem.problems)} in the fit")
    ukf = _ukf_trace(cal.ukf) if cal.ukf is not None else None
    return Histories(track_time=prep.t_gps, track_ned=prep.pos_ned, segments=windows,
                     outputs=outputs, ukf=ukf, onboard=_onboard_traces(prep.log),
                     summary=summarize(prep.log), notes=notes)

