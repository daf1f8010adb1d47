"""The autopilot's own IMU bias estimates, summarised over the segments a calibration used.

The readers already put every onboard estimator's output into fprlog's names,
units and sign convention (``FlightLog.onboard_bias``: ``gyro_bias_x|y|z``
rad/s, ``accel_bias_x|y|z`` m/s^2, measured = gain * true + bias):

==========================  ===============================================
log                         estimator streams (reader)
==========================  ===============================================
ArduPilot EKF3              XKF1 GX..GZ + XKF2 AX..AZ, one stream per core
ArduPilot EKF2              NKF1 GX..GZ + NKF2 AZbias, one per core
ArduPilot NavEKF (<= 3.3)   EKF1 GX..GZ + EKF2 AZ1bias
ArduPilot tlog              AHRS omegaI (bias = -omegaI)
PX4                         estimator_sensor_bias gyro_bias / accel_bias
==========================  ===============================================

See ``docs/calibrate.md`` for how each autopilot defines its bias and why
these map onto ``measured = gain * true + bias`` unchanged (or negated for the
tlog's omegaI). :func:`onboard_summary` averages each core over the used time
windows and picks the core that ran on the calibrated IMU when the log says
which one that is.
"""

from __future__ import annotations

import logging
from typing import Any, Sequence

import numpy as np

from fprlog.flightlog import BIAS_COLUMNS, UNITS, FlightLog, Stream

__all__ = ["onboard_summary", "core_summary", "describe_source"]

_logger = logging.getLogger(__name__)


def _in_windows(t: np.ndarray, windows: Sequence[tuple[float, float]]) -> np.ndarray:
    mask = np.zeros(t.shape, bool)
    for a, b in windows:
        mask |= (t >= a) & (t <= b)
    return mask


def describe_source(stream: Stream) -> str:
    """A readable name of an onboard-bias stream, e.g. ``"EKF3 XKF1+XKF2[0]"``."""
    est = stream.notes.get("estimator", "")
    return f"{est} {stream.source}".strip() if est and est not in stream.source else stream.source


def core_summary(stream: Stream, windows: Sequence[tuple[float, float]] | None) -> dict[str, Any]:
    """Mean and spread of one core's estimates inside ``windows`` (whole log when None).

    Returns
    -------
    dict
        ``source``, ``instance``, ``imu_instance`` (or None), ``samples`` and
        ``parameters``: name -> {value, std, unit} for each axis the core gives.
    """
    t = stream.time
    mask = np.ones(t.shape, bool) if windows is None else _in_windows(t, windows)
    params: dict[str, dict[str, Any]] = {}
    for name in BIAS_COLUMNS:
        if name not in stream:
            continue
        v = np.asarray(stream[name], float)[mask]
        v = v[np.isfinite(v)]
        if v.size == 0:
            continue
        params[name] = {"value": float(np.mean(v)), "std": float(np.std(v)),
                        "unit": UNITS[name]}
    imu = stream.notes.get("imu_instance")
    out = {"source": describe_source(stream), "instance": int(stream.instance),
           "imu_instance": imu if isinstance(imu, int) else None,
           "samples": int(np.count_nonzero(mask)), "parameters": params}
    if imu is not None and not isinstance(imu, int):
        out["imu_note"] = str(imu)
    return out


def onboard_summary(log: FlightLog, windows: Sequence[tuple[float, float]] | None = None,
                    imu_instance: int = 0) -> dict[str, Any] | None:
    """The onboard estimator's bias estimates over the used windows, as the JSON ``onboard``.

    Parameters
    ----------
    log : FlightLog
        As read; ``onboard_bias`` holds one stream per estimator core.
    windows : list of (t0, t1), optional
        Time windows (s) to average over, normally the used segments.
    imu_instance : int
        The IMU the calibration used: the core that ran on it is preferred.

    Returns
    -------
    dict or None
        None when the log holds no onboard estimate in the windows; else
        ``source`` (the chosen core), ``selection`` (why that core), ``parameters``
        (name -> {value, std, unit}, SI, fprlog's sign convention) and ``cores``
        (every core's own summary).
    """
    cores = [core_summary(s, windows) for s in log.onboard_bias]
    cores = [c for c in cores if c["parameters"]]
    if not cores:
        return None
    same = [c for c in cores if c["imu_instance"] == imu_instance]
    if same:
        chosen, why = same[0], f"core {same[0]['instance']} runs on IMU {imu_instance}"
    elif any(c["imu_instance"] is not None for c in cores):
        chosen, why = cores[0], (f"no core is logged as running on IMU {imu_instance}; "
                                 f"first core shown")
    else:
        idx = min(imu_instance, len(cores) - 1)
        chosen, why = cores[idx], ("the log does not say which IMU each core uses; "
                                   f"core {cores[idx]['instance']} shown")
    _logger.debug("onboard estimate from %s (%s)", chosen["source"], why)
    if "imu_note" in chosen:
        why += f"; its IMU: {chosen['imu_note']}"
    out = {"source": chosen["source"], "selection": why, "samples": chosen["samples"],
           "parameters": chosen["parameters"], "cores": cores}
    if "imu_note" in chosen:
        out["imu_note"] = chosen["imu_note"]
    return out
