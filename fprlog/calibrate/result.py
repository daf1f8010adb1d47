"""The result of a calibration: :class:`Calibration`, and the time histories a report plots
(:class:`Histories`, built by :mod:`fprlog.calibrate.histories`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fprlog.flightlog import FlightLog
from fprlog.model.joint import JointProblem, RobustFit
from fprlog.prepare import PreparedFlight
from fprlog.rest import RestReference
from fprlog.rest_fusion import RestFusion

__all__ = ["Calibration", "Histories", "OutputTrace", "BiasTrace", "SegmentWindow", "AirTrace",
           "CompassTrace"]


@dataclass
class Calibration:
    """Everything a calibration produced, and so everything a report needs.

    Attributes
    ----------
    report : dict
        The ``fprlog.calibration/1`` dictionary (:mod:`fprlog.calibrate.summary`): estimates,
        sigmas, identifiability, per-segment excitation, references, fit RMSEs, warnings.
    log, prepared : FlightLog, PreparedFlight
        The log as read and as prepared for the model.
    segments : list of FoundSegment
        Every segment found, used or not.
    problem, x, fit : JointProblem, ndarray, RobustFit
        The final joint problem, its estimate and the fit's record.
    assessment : Assessment
        Identifiability, sigmas and their parts (:mod:`fprlog.calibrate.identify`).
    ukf : UkfResult or None
        The UKF baseline.
    timing : dict
        Seconds per stage.
    rest, fusion : RestReference, RestFusion or None
        The rest windows and their update of the estimate.
    compass : list of CompassTrace
        One per compass calibrated (:mod:`fprlog.calibrate.compass`).
    imus : list of ImuFit
        One per further IMU instance calibrated against the same flight
        (:mod:`fprlog.calibrate.imus`), empty unless asked for.

    The series a report plots (residuals from ``problem`` at ``x``, the UKF's and the onboard
    estimator's parameter histories, the log's health) are
    :func:`fprlog.calibrate.histories.histories_of` of it.
    """

    report: dict[str, Any]
    log: FlightLog
    prepared: PreparedFlight
    segments: list[Any]
    problem: JointProblem
    x: np.ndarray
    fit: RobustFit
    assessment: Any
    ukf: Any
    timing: dict[str, float]
    rest: RestReference | None = None
    fusion: RestFusion | None = None
    compass: list["CompassTrace"] = field(default_factory=list)
    imus: list[Any] = field(default_factory=list)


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
class AirTrace:
    """The model's air-relative motion over one used segment, at the airspeed sensor's
    sample times (the vanes' without airspeed).

    From the reconstructed velocity and attitude and the fitted wind ``w``: the true
    airspeed ``V_T = |v - w|`` and the flow angles of the air-relative body velocity
    ``(u, v, w)``, ``alpha = atan2(w, u)``, ``beta = atan2(v, sqrt(u^2 + w^2))``
    (:mod:`fprlog.model.channels` ``airspeed``, ``alpha``, ``beta``), before any sensor's
    gain and bias.

    Attributes
    ----------
    segment : int
        The segment's index in the result's time-ordered list.
    time : ndarray (k,)
        s, log time base.
    airspeed : ndarray (k,)
        True airspeed (m/s).
    alpha, beta : ndarray (k,)
        Angle of attack and sideslip (rad).
    """

    segment: int
    time: np.ndarray
    airspeed: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray


@dataclass
class CompassTrace:
    """One compass's samples as the report plots them (mGauss, deg, s).

    Attributes
    ----------
    instance : int
    source : str
    time : ndarray (k,)
        Sample times (s, log time base) of the samples the fit used.
    heading_deg : ndarray (k,)
        The reference heading (the reconstructed yaw, deg).
    raw, logged, corrected : ndarray (k, 3)
        The raw field, the field with the calibration in effect during the flight, and
        the field with the new correction (mGauss, body axes).
    heading_error_before_deg, heading_error_after_deg : ndarray (k,)
        The compass's tilt-compensated heading minus the reference heading, with the
        calibration in effect and with the new one (deg).
    reference_total_mgauss : float
        The reference field's intensity (mGauss).
    attitude : str
        What the reference heading and the tilt compensation come from (the reconstructed
        attitude of a calibration just run; the logged one rebuilt from a saved result).
    """

    instance: int
    source: str
    time: np.ndarray
    heading_deg: np.ndarray
    raw: np.ndarray
    logged: np.ndarray
    corrected: np.ndarray
    heading_error_before_deg: np.ndarray
    heading_error_after_deg: np.ndarray
    reference_total_mgauss: float
    attitude: str = "the reconstructed attitude"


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
    air : list of AirTrace
        Per used segment with airspeed or vanes: the model's true airspeed and flow angles.
    onboard_wind : BiasTrace or None
        The autopilot's own wind estimate over time (``wind_n``, ``wind_e``, m/s toward;
        ``FlightLog.extra["onboard_wind"]``).
    compass : list of CompassTrace
        Per compass calibrated: its samples raw, as logged and corrected.
    """

    track_time: np.ndarray
    track_ned: np.ndarray
    segments: list[SegmentWindow]
    outputs: list[OutputTrace]
    ukf: BiasTrace | None
    onboard: list[BiasTrace]
    summary: dict[str, Any]
    notes: list[str] = field(default_factory=list)
    air: list[AirTrace] = field(default_factory=list)
    onboard_wind: BiasTrace | None = None
    compass: list[CompassTrace] = field(default_factory=list)

    def channels(self) -> list[str]:
        """Output channels present, in first-seen order."""
        return list(dict.fromkeys(o.channel for o in self.outputs))
