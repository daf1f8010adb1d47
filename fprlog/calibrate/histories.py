"""Time histories for the post-flight report: measured and reconstructed outputs, residuals,
parameter histories.

Two ways, one result type (:class:`fprlog.calibrate.result.Histories`):

* :func:`histories_of` a :class:`~fprlog.calibrate.result.Calibration` just run: each used
  segment's outputs from the joint problem at the final estimate (every state, attitude
  offset and nuisance value as fitted), exactly the residuals the fit saw; the UKF's
  histories from its run, with a NaN row in each gap between the segments it ran on (a
  plotted line breaks there).
* :func:`build_histories` from a saved ``fprlog.calibration/1`` result and its log (``fprlog
  report RESULT.json``): the JSON keeps numbers, not series, so the log is read and prepared
  again, each used segment's output-error problem rebuilt with the sensor parameters held at
  the result's estimates and its nine initial states and the logged attitude's roll, pitch
  and yaw offsets fitted (a few model runs by the default optimizer plugin; the JSON keeps
  neither, and without the offsets a degree of EKF heading error left metres of position
  misfit the fit itself did not have); the UKF is re-run when asked.

Where a segment has airspeed or vanes, the same path gives the model's air-relative motion
(:class:`~fprlog.calibrate.result.AirTrace`: true airspeed, angle of attack, sideslip): the
segment's IMU and initial state with one probe group at the air-data sample times whose
``airspeed``, ``alpha`` and ``beta`` values are missing, so that
:meth:`~fprlog.model.problem.OutputErrorProblem.predict` returns the model's values there,
with the fitted wind and without any sensor's gain and bias. A saved result keeps the
air-data sensors' gains and biases in its ``air_data`` block (the pitot's zero offset per
indicated airspeed squared, :mod:`fprlog.calibrate.air_data`): they are taken from there.

The onboard estimator's bias histories come from the log's ``onboard_bias`` streams, its
wind from ``extra["onboard_wind"]``, and the health notes from
:func:`fprlog.inspect.summarize`. The compass traces are the calibration's own
(:mod:`fprlog.calibrate.compass`) or, from a saved result, its ``magnetometer`` parameters
applied to the log's compass samples again against the logged attitude
(:func:`fprlog.calibrate.compass.compass_traces`).
"""

from __future__ import annotations

import logging
import os
from typing import Any, Mapping

import numpy as np

from fprlog.calibrate.reconstruction import probe_outputs
from fprlog.calibrate.result import (AirTrace, BiasTrace, Calibration, Histories, OutputTrace,
                                     SegmentWindow)
from fprlog.flightlog import BIAS_COLUMNS, FlightLog
from fprlog.model.channels import ANGLE_CHANNELS, CHANNEL_UNITS
from fprlog.model.parameters import GPS_LEVER_PARAMS, IMU_PARAMS, state_names
from fprlog.model.problem import OutputErrorProblem
from fprlog.model.segment import MeasurementGroup, Segment, segment_from_prepared

__all__ = ["histories_of", "build_histories", "imu_instance", "used_windows", "air_trace",
           "air_output_values", "lever_values"]

_logger = logging.getLogger(__name__)
_STATES = state_names(True)
_NUISANCE = ("gps_time_offset", "wind_n", "wind_e", "wind_d", *GPS_LEVER_PARAMS)
#: the groups whose sample times the air-relative motion is evaluated at, by preference
_AIR_GROUPS = ("air", "vane")
_AIR_CHANNELS = ("airspeed", "alpha", "beta")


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


def air_output_values(result: Mapping[str, Any], prep) -> dict[str, float]:
    """The air-data sensors' fitted output gains and biases of a saved result, in the fit's
    units: ``out.pitot_airspeed.gain`` (the pressure scale), ``out.pitot_airspeed.bias``
    (m^2/s^2 of true airspeed squared: the JSON's ``offset_ias2`` times the mean
    EAS2TAS^2 of the prepared flight's airspeed samples, as
    :mod:`fprlog.calibrate.air_data` divided it) and ``out.alpha|beta.gain|bias``."""
    air = result.get("air_data") or {}
    out: dict[str, float] = {}
    asp = air.get("airspeed") or {}
    if asp.get("channel") == "pitot_airspeed" and asp.get("pressure_scale"):
        out["out.pitot_airspeed.gain"] = float(asp["pressure_scale"]["value"])
        off = (asp.get("offset_ias2") or {}).get("value")
        dens = getattr(prep, "airspeed_density", None)
        if off is not None and dens is not None:
            out["out.pitot_airspeed.bias"] = float(off) * float(np.mean(dens.eas2tas ** 2))
    for ch, vane in (air.get("flow_angles") or {}).items():
        for key in ("gain", "bias"):
            v = (vane.get(key) or {}).get("value")
            if v is not None:
                out[f"out.{ch}.{key}"] = float(v)
    return out


def lever_values(result: Mapping[str, Any]) -> dict[str, float]:
    """The GPS lever arm of a saved result's ``gps_lever`` block (m, body axes): the
    estimate where the flight identified it, the configured value where it was held (none
    for a result of before the lever arm)."""
    out: dict[str, float] = {}
    for name, p in ((result.get("gps_lever") or {}).get("parameters") or {}).items():
        v = p.get("estimate") if p.get("identifiable") else p.get("configured")
        if v is not None:
            out[name] = float(v)
    return out


def _segment_traces(seg: Segment, k: int, values: dict[str, float], label: int
                    ) -> tuple[list[OutputTrace], AirTrace | None]:
    chans = {ch for g in seg.groups for ch in g.values}
    fixed = {n: v for n, v in values.items() if n in (*IMU_PARAMS, *_NUISANCE)
             or (n.startswith("out.") and n.split(".")[1] in chans)}
    given = {s: values.get(f"seg{k}.{s}") for s in _STATES}
    offsets = [f"out.{c}.bias" for c in ("roll", "pitch", "yaw") if c in chans]
    if all(v is not None for v in given.values()):
        prob = OutputErrorProblem(seg, estimate=[f"seg0.{s}" for s in _STATES], nominal=fixed)
        x = np.array([given[s] for s in _STATES])
    else:
        prob = OutputErrorProblem(seg, estimate=[f"seg0.{s}" for s in _STATES] + offsets,
                                  nominal=fixed)
        from fprlog.optimizers import DEFAULT_METHOD, minimize

        x = minimize(prob, prob.x_nominal, method=DEFAULT_METHOD,
                     options={"max_iter": 15}).x
    return _traces(prob, x, label), air_trace(prob, x, label)


def air_trace(prob: OutputErrorProblem, x: np.ndarray, label: int) -> AirTrace | None:
    """The model's true airspeed and flow angles of a one-segment problem at ``x``, at its
    airspeed sensor's sample times (the vanes' without airspeed); None when the segment has
    neither (:func:`probe_outputs`)."""
    seg = prob.segments[0]
    times = next((g.time for name in _AIR_GROUPS for g in seg.groups if g.name == name), None)
    if times is None:
        return None
    times = times[(times >= seg.t[0]) & (times <= seg.t[-1])]
    if times.size == 0:
        return None
    rows = probe_outputs(prob, x, times, _AIR_CHANNELS)
    return AirTrace(label, times, rows["airspeed"], rows["alpha"], rows["beta"])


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
    """The UKF's smoothed parameter histories, one NaN row between two segments it ran on
    that a gap separates (at the middle of the gap), so that a plot breaks its line there
    instead of drawing a straight one across time the filter did not see."""
    names = list(ukf_result.param_names)
    t = np.asarray(ukf_result.times, float)
    values = np.asarray(ukf_result.bias_history, float)
    sigma = np.asarray(ukf_result.bias_sigma_history, float)
    segs = list(getattr(ukf_result, "segments", None) or [])
    mids = [0.5 * (b0 + a1) for (_, b0), (a1, _) in zip(segs, segs[1:]) if a1 > b0]
    at = np.searchsorted(t, mids)
    if len(mids):
        t = np.insert(t, at, mids)
        values = np.insert(values, at, np.nan, axis=0)
        sigma = np.insert(sigma, at, np.nan, axis=0)
    return BiasTrace("UKF + RTS smoother", t, {n: values[:, i] for i, n in enumerate(names)},
                     {n: sigma[:, i] for i, n in enumerate(names)})


def _onboard_traces(flog: FlightLog) -> list[BiasTrace]:
    out = []
    for s in flog.onboard_bias:
        cols = {c: np.asarray(s[c], float) for c in BIAS_COLUMNS
                if c in s and np.any(np.isfinite(np.asarray(s[c], float)))}
        if cols and len(s):
            est = s.notes.get("estimator")
            out.append(BiasTrace(f"{est} {s.source}" if est else s.source, s.time, cols))
    return out


def _onboard_wind(flog: FlightLog) -> BiasTrace | None:
    """The autopilot's wind estimate over time (m/s, NED toward), or None."""
    s = flog.extra.get("onboard_wind")
    if s is None or len(s) == 0 or "wind_n" not in s or "wind_e" not in s:
        return None
    return BiasTrace(str(s.notes.get("source") or s.source), s.time,
                     {c: np.asarray(s[c], float) for c in ("wind_n", "wind_e")})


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
    values = {**_values(result), **air_output_values(result, prep), **lever_values(result)}
    channels = _fitted_channels(result)
    notes: list[str] = []
    outputs: list[OutputTrace] = []
    air: list[AirTrace] = []
    for k, w in enumerate([w for w in windows if w.used]):
        try:
            seg = _restrict(segment_from_prepared(prep, w.t_start, w.t_end, label=f"seg{k}"),
                            channels)
            traces, air_k = _segment_traces(seg, k, values, w.index)
            outputs += traces
            air += [air_k] if air_k is not None else []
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
    compass = []
    if result.get("magnetometer"):
        from fprlog.calibrate.compass import compass_traces

        try:
            compass = compass_traces(result, flog, prep)
        except Exception as exc:  # noqa: BLE001 - the compass must not lose the report
            notes.append(f"compass histories not rebuilt: {exc}")
    return Histories(track_time=prep.t_gps, track_ned=prep.pos_ned, segments=windows,
                     outputs=outputs, ukf=ukf, onboard=_onboard_traces(flog),
                     summary=summarize(flog), notes=notes, air=air,
                     onboard_wind=_onboard_wind(flog), compass=compass)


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
    air: list[AirTrace] = []
    notes: list[str] = []
    for k, (p, w) in enumerate(zip(problem.problems, used)):
        x_k = problem.segment_theta(theta, k)[0]
        outputs += _traces(p, x_k, w.index)
        air_k = air_trace(p, x_k, w.index)
        air += [air_k] if air_k is not None else []
    if len(problem.problems) != len(used):
        notes.append(f"{len(used)} used segments, {len(problem.problems)} in the fit")
    ukf = _ukf_trace(cal.ukf) if cal.ukf is not None else None
    return Histories(track_time=prep.t_gps, track_ned=prep.pos_ned, segments=windows,
                     outputs=outputs, ukf=ukf, onboard=_onboard_traces(prep.log),
                     summary=summarize(prep.log), notes=notes, air=air,
                     onboard_wind=_onboard_wind(prep.log), compass=list(cal.compass))

