"""The orchestration behind ``fprlog calibrate``: from a log file to a calibration report.

Stages (each timed; the times go into the report's ``timing``):

1. **read** the log (:func:`fprlog.io.read_log`) and check that it can give a
   calibration at all: an IMU fast enough to integrate (>= ``min_imu_rate_hz``),
   a GPS 3D fix, enough time with both;
2. **prepare** it (:func:`fprlog.prepare.prepare`), block-averaging the IMU down
   to at most ``max_imu_rate_hz`` (the model is integrated on the IMU clock);
3. **segments**: airborne pieces short enough for open-loop integration, scored
   and chosen (:func:`fprlog.segments.find_segments`);
4. **fit**: one :class:`fprlog.joint.JointProblem` over the used segments (sensor
   parameters, GPS time offset and wind common to all; initial states and the
   attitude estimate's roll / pitch offsets per segment), fitted by the chosen
   optimizer with Huber reweighting (:func:`fprlog.joint.robust_fit`);
5. **identifiability**: the sensor parameters the flight cannot determine are
   held at nominal and the fit repeated (:func:`screen`, :func:`uncertainty`); the 1-sigma of the rest
   combines the coloured-residual covariance (Morelli & Klein 1997) with the
   effect of the IMU's own noise, which output error leaves out;
6. **ukf**: the filter baseline (:func:`fprlog.ukf.run_ukf`) on the best
   segments (at most ``ukf_max_s`` seconds of them);
7. **onboard**: the autopilot's own bias estimates over the used segments
   (:func:`fprlog.onboard.onboard_summary`) and their comparison;
8. **report**: the ``fprlog.calibration/1`` dictionary
   (:func:`fprlog.report.json_report.build_report`).

Logs that cannot be calibrated raise :class:`~fprlog.errors.InsufficientDataError`
or :class:`~fprlog.errors.MissingStreamError` (exit code 3) with one line saying
what is missing and what would fix it.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator, Sequence

import numpy as np

from fprlog.errors import InsufficientDataError, MissingStreamError
from fprlog.faults import (detect_faults, drop_faulty_gps, excluded_spans, has_yaw_reset,
                           realign_attitude, yaw_offset_warnings)
from fprlog.flightlog import FlightLog
from fprlog.joint import JointProblem, RobustFit, robust_fit
from fprlog.model.parameters import IMU_PARAMS, THETA1
from fprlog.model.problem import IMU_REPLAYS
from fprlog.model.segment import GPS_GROUP, Segment, segment_from_prepared
from fprlog.model.uncertainty import identifiability
from fprlog.prepare import PreparedFlight, prepare
from fprlog.rest import RestOptions, RestReference, rest_reference
from fprlog.rest_fusion import RestFusion, fuse_rest, stability_sigma
from fprlog.ukf.noise import white_noise_sigma

__all__ = ["CalibrationOptions", "Calibration", "calibrate", "calibrate_log", "parse_params",
           "parse_outputs", "PARAM_PRESETS", "OUTPUTS", "STAGES"]

_logger = logging.getLogger(__name__)

#: ``--params`` presets
PARAM_PRESETS: dict[str, tuple[str, ...]] = {
    "all": IMU_PARAMS,
    "biases": THETA1,
    "gyro": tuple(n for n in IMU_PARAMS if n.startswith("gyro")),
    "accel": tuple(n for n in IMU_PARAMS if n.startswith("accel")),
    "gyro_bias": tuple(n for n in IMU_PARAMS if n.startswith("gyro_bias")),
    "accel_bias": tuple(n for n in IMU_PARAMS if n.startswith("accel_bias")),
    "theta1": THETA1,
    "theta2": IMU_PARAMS,
}
#: ``--outputs`` names (as :mod:`fprlog.segments.excitation` calls them)
OUTPUTS = ("position", "velocity", "attitude", "airspeed")
#: the stages, in order (the keys of the report's ``timing``)
STAGES = ("read", "prepare", "segments", "fit", "identifiability", "rest", "ukf", "onboard",
          "report")
#: a sensor parameter is identifiable when its 1-sigma is at most this fraction of its range
REL_SIGMA_MAX = 0.1
#: an IMU passes the rate check when its median rate is at most this fraction below the
#: rate needed: time stamps rounded to the logger's tick and clock drift make a stream
#: logged at exactly that rate measure a little under it (a 20 Hz one 19.9-19.99 Hz)
IMU_RATE_TOLERANCE = 0.05
#: the parts of a reported 1-sigma (:func:`uncertainty`), as the reasons name them
_SIGMA_PARTS = {"sigma_output_noise": "the output errors", "sigma_imu_noise": "the IMU noise",
                "sigma_held": "the held parameters' ranges"}

ProgressCallback = Callable[[str], Any]


@dataclass
class CalibrationOptions:
    """Settings of :func:`calibrate` (SI units).

    Attributes
    ----------
    method : str or None
        Optimizer name (None: :data:`fprlog.optimizers.DEFAULT_METHOD`).
    method_options : dict
        Options for the optimizer (merged over the defaults chosen here).
    params : sequence of str
        Sensor parameters to estimate.
    outputs : "auto" or sequence of str
        Observed outputs among :data:`OUTPUTS` (position is always used).
    segments : "auto" or list of (t0, t1)
        Segment selection.
    imu : int
        IMU instance.
    ukf : bool
        Run the UKF baseline.
    seed : int
        Seed of stochastic optimizers.
    gps_time_offset : float or None
        Fixed GPS time offset (s, GPS stamp minus the true time of the fix); None estimates it.
    segment_length, min_segment_length : float
        Target and shortest segment length (s).
    max_segments : int or None
        Use at most this many segments (the best-scored); None (the default) uses every
        segment that passes the excitation and fault checks: the climbs and speed
        changes that rank last by excitation are what separates the z accelerometer's
        bias from its gain. A cap drops the rest with a warning.
    min_imu_rate_hz : float
        Slowest IMU that can be integrated (Hz; a median rate up to
        :data:`IMU_RATE_TOLERANCE` below it passes, see :func:`check_imu_rate`).
    max_imu_rate_hz : float
        The IMU is block-averaged down to at most this rate.
    min_flight_s : float
        Shortest span of IMU and GPS data worth trying.
    ukf_max_s : float
        Seconds of the best segments the UKF runs on.
    robust_rounds : int
        Huber reweighting rounds after the first fit.
    detect_faults : bool
        Find GPS glitches and dropouts, attitude resets, IMU clipping and a dead IMU
        (:mod:`fprlog.faults`), report them in ``warnings`` and keep them out of the fit
        (on by default; CLI ``--no-fault-detection`` turns it off).
    earth_rotation : bool
        Model the Earth's rotation (the 7.3e-5 rad/s every real gyro senses, and the
        Coriolis acceleration) at the flight's latitude; False for logs made by a
        generator with a flat, non-rotating Earth (CLI ``--no-earth-rotation``).
    rest : bool
        Find the rest windows (vehicle still on the ground, :mod:`fprlog.rest`) and
        report their gyro-bias reading beside the UKF and onboard ones (CLI ``--no-rest``
        turns it off).
    rest_fit : bool
        Add the rest windows to the estimate as zero-motion measurements of the gyro
        biases (:mod:`fprlog.rest_fusion`; CLI ``--rest-fit/--no-rest-fit``).
    rest_stability : float or None
        1-sigma (rad/s) of the gyro bias's difference between ground and flight that the
        rest windows cannot show; None: from the IMU temperature's change where logged
        (:func:`fprlog.rest_fusion.stability_sigma`).
    bias_drift : bool
        Estimate a linear gyro-bias drift from rest windows before and after the flight
        (CLI ``--bias-drift``); identifiability decides whether it is reported.
    rest_options : RestOptions
        Thresholds of rest detection.
    """

    method: str | None = None
    method_options: dict[str, Any] = field(default_factory=dict)
    params: Sequence[str] = IMU_PARAMS
    outputs: str | Sequence[str] = "auto"
    segments: str | list[tuple[float, float]] = "auto"
    imu: int = 0
    ukf: bool = True
    seed: int = 0
    gps_time_offset: float | None = None
    segment_length: float = 30.0
    min_segment_length: float = 10.0
    max_segments: int | None = None
    min_imu_rate_hz: float = 20.0
    max_imu_rate_hz: float = 50.0
    min_flight_s: float = 20.0
    ukf_max_s: float = 60.0
    robust_rounds: int = 1
    detect_faults: bool = True
    earth_rotation: bool = True
    rest: bool = True
    rest_fit: bool = True
    rest_stability: float | None = None
    bias_drift: bool = False
    rest_options: RestOptions = field(default_factory=RestOptions)


@dataclass
class Calibration:
    """Everything a calibration produced; ``report`` is the JSON-ready result."""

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


def parse_params(text: str | Sequence[str]) -> tuple[str, ...]:
    """``--params``: a preset (:data:`PARAM_PRESETS`) or a comma list of parameter names.

    Raises
    ------
    ValueError
        Naming the unknown entries and the valid ones.
    """
    items = [text] if isinstance(text, str) else list(text)
    names: list[str] = []
    for item in items:
        for part in filter(None, (p.strip() for p in item.split(","))):
            if part in PARAM_PRESETS:
                names += PARAM_PRESETS[part]
            elif part in IMU_PARAMS:
                names.append(part)
            else:
                raise ValueError(f"--params: unknown {part!r}; use a preset "
                                 f"({', '.join(PARAM_PRESETS)}) or names such as gyro_bias_x")
    if not names:
        raise ValueError("--params: nothing to estimate")
    return tuple(n for n in IMU_PARAMS if n in set(names))


def parse_outputs(text: str | Sequence[str]) -> str | tuple[str, ...]:
    """``--outputs``: ``auto`` or a comma list of :data:`OUTPUTS` (position is added)."""
    if isinstance(text, str) and text.strip().lower() == "auto":
        return "auto"
    items = text.split(",") if isinstance(text, str) else list(text)
    outs = [p.strip() for p in items if p.strip()]
    bad = [o for o in outs if o not in OUTPUTS]
    if bad:
        raise ValueError(f"--outputs: unknown {bad}; choose from {', '.join(OUTPUTS)} or auto")
    return tuple(o for o in OUTPUTS if o in set(outs) | {"position"})


class _Clock:
    """Stage timer that also reports each stage to an optional progress callback."""

    def __init__(self, progress: ProgressCallback | None) -> None:
        self.timing: dict[str, float] = {}
        self.progress = progress

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        if self.progress is not None:
            self.progress(name)
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.timing[name] = round(time.perf_counter() - t0, 4)
            _logger.info("stage %s: %.2f s", name, self.timing[name])

    def note(self, text: str) -> None:
        """How far along the running stage is, to a progress object with ``detail``."""
        detail = getattr(self.progress, "detail", None)
        if detail is not None:
            detail(text)


# ------------------------------------------------------------------ checks
def check_imu_rate(log: FlightLog, imu: int, min_rate_hz: float, *,
                   tolerance: float = IMU_RATE_TOLERANCE) -> None:
    """Raise InsufficientDataError when the IMU is logged too slowly to integrate.

    The IMU's median sample rate must be at least ``min_rate_hz * (1 - tolerance)``
    (Hz): a stream logged at the nominal ``min_rate_hz`` passes although its time
    stamps make it measure a little under it (:data:`IMU_RATE_TOLERANCE`).
    """
    if not log.imu:
        raise MissingStreamError("no IMU stream (gyro and accelerometer) in the log: "
                                 "log the raw IMU (ArduPilot IMU / RAW_IMU, PX4 sensor_combined)",
                                 log.path)
    if not 0 <= imu < len(log.imu):
        raise MissingStreamError(f"IMU instance {imu} not in the log (it has {len(log.imu)}: "
                                 f"0..{len(log.imu) - 1}); choose another with --imu", log.path)
    s = log.imu[imu]
    rate = s.median_rate_hz
    if rate < min_rate_hz * (1.0 - tolerance):
        hint = ("raise the telemetry rate of RAW_IMU (ArduPilot SRn_RAW_SENS) or use the "
                "autopilot's onboard log" if log.format == "tlog"
                else "log the IMU at a higher rate")
        raise InsufficientDataError(
            f"IMU {s.source or imu} is logged at {rate:.1f} Hz, too slow to integrate: "
            f"need >= {min_rate_hz:g} Hz ({hint})", log.path)


def _prepare(log: FlightLog, imu: int) -> PreparedFlight:
    try:
        return prepare(log, imu=imu)
    except MissingStreamError as exc:
        reason = exc.reason
        if "fix" in reason:
            reason += ": calibration needs GPS positions with a 3D fix in flight (fly with a " \
                      "GPS lock, or use a log that records the GPS)"
        raise MissingStreamError(reason, log.path) from exc


def check_duration(prep: PreparedFlight, min_s: float) -> None:
    """Raise InsufficientDataError when IMU and GPS overlap for less than ``min_s`` seconds."""
    lo = max(prep.t_imu[0], prep.t_gps[0])
    hi = min(prep.t_imu[-1], prep.t_gps[-1])
    span = max(hi - lo, 0.0)
    if span < min_s:
        raise InsufficientDataError(
            f"too short: IMU and GPS overlap for {span:.1f} s; need at least {min_s:g} s of "
            "flight (a few steady stretches of >= 10 s with turns and attitude changes)",
            prep.log.path)


def decimate_imu(prep: PreparedFlight, max_rate_hz: float) -> tuple[PreparedFlight, int]:
    """Block-average the IMU by the smallest integer factor that brings it to <= max_rate_hz.

    Averaging ``k`` consecutive samples is the rate / specific-force average over
    the block (what a delta-angle / delta-velocity logger gives), stamped at the
    block's mean time. Returns the new flight and the factor (1: unchanged).
    """
    dt = float(np.median(np.diff(prep.t_imu)))
    k = int(np.ceil((1.0 / dt) / max_rate_hz - 1e-9)) if dt > 0 else 1
    if k <= 1:
        return prep, 1
    n = (prep.t_imu.size // k) * k

    def avg(a: np.ndarray) -> np.ndarray:
        return a[:n].reshape(n // k, k, *a.shape[1:]).mean(axis=1)

    t = avg(prep.t_imu)
    keep = np.concatenate([[True], np.diff(t) > 0])
    return dataclasses.replace(prep, t_imu=t[keep], gyro=avg(prep.gyro)[keep],
                               accel=avg(prep.accel)[keep]), k


# ------------------------------------------------------------------ model
def _used_outputs(prep: PreparedFlight, outputs: str | Sequence[str]) -> tuple[str, ...]:
    have = ["position"]
    if prep.vel_ned is not None:
        have.append("velocity")
    if prep.euler is not None:
        have.append("attitude")
    if prep.airspeed is not None and prep.vel_ned is not None:
        have.append("airspeed")
    if outputs == "auto":
        return tuple(have)
    missing = [o for o in outputs if o not in have]
    if missing:
        raise MissingStreamError(f"--outputs asks for {', '.join(missing)}, which the log "
                                 f"does not have (it has {', '.join(have)})", prep.log.path)
    return tuple(o for o in OUTPUTS if o in outputs)


def build_problem(prep: PreparedFlight, windows: Sequence[tuple[float, float]],
                  params: Sequence[str], outputs: Sequence[str],
                  gps_time_offset: float | None, *, yaw_reset: bool = False,
                  earth_rotation: bool = True) -> JointProblem:
    """The joint problem over ``windows``: common sensor parameters, per-segment states.

    Common: ``params``, ``gps_time_offset`` (unless given) and, with airspeed,
    ``wind_n``, ``wind_e``. Per segment: the nine initial states and, with
    attitude, the roll, pitch and yaw offsets of the logged attitude
    (``out.roll.bias``, ``out.pitch.bias``, ``out.yaw.bias``): an EKF's attitude
    error is slowly varying (its heading error, from the magnetometer or from GPS
    course alignment, a degree or more), so a constant per segment absorbs it and
    leaves the attitude to inform the rotations, while the GPS velocity gives the
    heading. Without the yaw offsets the slow heading error of a JSBSim flight
    (1 deg, 30 s) left 1.3 m of north position misfit and 0.3 m/s of velocity
    misfit, three times the GPS noise. After a detected yaw reset (``yaw_reset``),
    which :func:`fprlog.faults.realign_attitude` has taken out of the logged yaw, the
    yaw offset is one for all segments instead (``out.yaw.bias`` common): the realigned
    heading is right only if the realignment was, and a common offset at its bound
    says when it was not (:func:`fprlog.faults.yaw_offset_warnings`).
    """
    segs = [_with_climb_rate(segment_from_prepared(
                prep, a, b, use_velocity="velocity" in outputs, use_attitude="attitude" in outputs,
                use_airspeed="airspeed" in outputs, label=f"seg{k}",
                earth_rotation=earth_rotation))
            for k, (a, b) in enumerate(windows)]
    common = list(params)
    fixed: dict[str, float] = {}
    if gps_time_offset is None:
        common.append("gps_time_offset")
    else:
        fixed["gps_time_offset"] = float(gps_time_offset)
    if "airspeed" in outputs:
        common += ["wind_n", "wind_e"]
    local = ["out.roll.bias", "out.pitch.bias"] if "attitude" in outputs else []
    if local and yaw_reset:
        common.append("out.yaw.bias")
    elif local:
        local.append("out.yaw.bias")
    return JointProblem(segs, common, local=local, fixed=fixed)


def _with_climb_rate(seg: Segment, span_s: float = 5.0) -> Segment:
    """Nominal initial vertical velocity from the GPS height when the log has no vel_d.

    MAVLink's GPS_RAW_INT (a tlog) has no vertical velocity, and the nominal
    initial ``vel_d`` would be 0 m/s: the centre of its +-5 m/s bounds
    (:func:`fprlog.model.parameters.nuisance_spec`). A segment that starts in a
    climb faster than 5 m/s then has its true initial state out of bounds, and the
    fit makes up the difference with the accelerometer's z bias and gain (on the
    simulated 3-minute plane flight: a segment starting in a 6 deg climb at
    -5.4 m/s; z bias 0.10 m/s^2 and z gain 0.008 off, 3.3 sigmas). The slope at
    the segment start of a quadratic through the first ``span_s`` seconds of GPS
    height (at least 5 fixes) is within about 0.3 m/s of the truth for 0.5 m of
    white height noise at 5 Hz: well inside the bounds, and the fit does the rest.
    """
    gps = next((g for g in seg.groups if g.name == GPS_GROUP), None)
    if gps is None or "vel_d" in gps.values or "pos_d" not in gps.values:
        return seg
    d = np.asarray(gps.values["pos_d"], float)
    ok = np.isfinite(d)
    t, d = gps.time[ok] - seg.t[0], d[ok]
    if t.size < 5:
        return seg
    use = t <= max(span_s, t[4])
    state = seg.initial_state.copy()
    state[2] = float(np.polyfit(t[use], d[use], 2)[1])       # d(pos_d)/dt at the start
    return dataclasses.replace(seg, initial_state=state)


def _method_options(method: str, user: dict[str, Any]) -> dict[str, Any]:
    """Looser stopping tolerances for the derivative methods (the estimate is noise-limited)."""
    from fprlog.optimizers import get

    opt = get(method)
    known = opt.options() if hasattr(opt, "options") else {}
    ours = {"ftol": 1e-7, "xtol": 1e-7, "max_iter": 40}
    return {**{k: v for k, v in ours.items() if k in known}, **user}


def screen(problem: JointProblem, x: np.ndarray, params: Sequence[str], *,
           rel_sigma_max: float = REL_SIGMA_MAX) -> tuple[dict[str, bool], dict[str, str], float]:
    """Identifiability screening of the free sensor parameters, nuisance projected out.

    :func:`fprlog.model.uncertainty.identifiability` on the sensor parameters'
    information with every nuisance parameter (initial states, attitude offsets,
    wind, time offset) free: no sensitivity, 1-sigma beyond ``rel_sigma_max`` x the
    instrument range, correlation beyond 0.999 with another one once each gain is
    centred about its mean specific force or rate (so that gravity alone does not tie a
    z bias to its gain), or a numerically singular information matrix.

    Returns (identifiable, reasons, condition number) for the sensor parameters
    that are free in ``problem``.
    """
    from fprlog.joint import project_out

    J, r, slices = problem.weighted_system(x)
    names = [n for n in problem.param_names if n in set(params)]
    keep = np.array([n in set(names) for n in problem.param_names])
    ident = identifiability(project_out(J, keep), r, names, problem.scale[keep], slices,
                            rel_sigma_max=rel_sigma_max)
    return ({n: bool(v) for n, v in zip(names, ident.identifiable)}, dict(ident.reasons),
            ident.condition_number)


def uncertainty(problem: JointProblem, x: np.ndarray, imu_sigma: tuple[np.ndarray, np.ndarray],
                *, held: Sequence[str] = (), held_sigma: dict[str, float] | None = None,
                replays: int = IMU_REPLAYS,
                seed: int = 0) -> tuple[dict[str, dict[str, float]], list, np.ndarray]:
    """1-sigma of every free common parameter: output errors, IMU noise and held parameters.

    :func:`fprlog.joint.joint_covariance` with the error model of
    :meth:`fprlog.joint.JointProblem.error_model` (see
    :mod:`fprlog.model.uncertainty`), whose parts are reported apart:

    * output errors: the Gauss-Markov attitude and GPS errors (correlated across
      segments), each at the level the residuals show
      (:func:`fprlog.model.uncertainty.markov_levels`), and the white measurement
      noise left in the residuals;
    * IMU noise, which output error leaves out: ``replays`` Monte-Carlo replays of
      the IMU's white noise at the measured per-axis level ``imu_sigma``;
    * held parameters: each sensor parameter held at its nominal value is a
      *consider parameter* (Maine & Iliff, NASA RP-1168, 1986, sec. 5.3): its prior
      uncertainty (uniform over its instrument range, sigma = range / sqrt(3))
      propagates into the estimates through ``d theta / d h = -(J^T J)^-1 J^T J_h``.
      An accelerometer bias whose gain the flight cannot give is then as
      uncertain as the gain's range times the specific force allows.

      A held parameter known better than its range (a gyro bias held at its rest-window
      value) has its own 1-sigma in ``held_sigma``.

    Returns
    -------
    (dict, list of MarkovLevel, ndarray)
        name -> {"sigma", "sigma_output_noise", "sigma_imu_noise", "sigma_held",
        "sigma_held_same_axis"} (SI); the last is the part of ``sigma_held`` due to held
        parameters of the parameter's own sensor axis (a z gain for a z bias). Then the
        level found for each slow output error. Then the covariance of every parameter
        of ``problem`` (``param_names`` order: output errors and IMU noise, plus the held
        parameters' variance on the common parameters' diagonal).
    """
    from fprlog.joint import joint_covariance

    names = list(problem.common)
    cov = joint_covariance(problem, x, problem.param_names, imu_sigma=np.concatenate(imu_sigma),
                           replays=replays, seed=seed)
    nc = len(names)
    parts = cov.components
    c_out = np.diag(parts["white"] + parts["markov"])[:nc]
    c_imu = np.diag(parts["process"])[:nc]
    held = list(held)
    parts_held = _consider_parts(problem, x, names, held, held_sigma or {})
    c_held = parts_held.sum(axis=1)
    same = np.array([[_sensor_axis(h) == _sensor_axis(n) for h in held] for n in names],
                    dtype=bool).reshape(len(names), len(held))
    c_same = (parts_held * same).sum(axis=1)
    total = np.sqrt(np.clip(c_out + c_imu + c_held, 0.0, None))
    full = parts["white"] + parts["markov"] + parts["process"]
    full[np.arange(nc), np.arange(nc)] += c_held
    return ({n: {"sigma": float(t), "sigma_output_noise": float(np.sqrt(max(so, 0.0))),
                 "sigma_imu_noise": float(np.sqrt(max(si, 0.0))),
                 "sigma_held": float(np.sqrt(max(sh, 0.0))),
                 "sigma_held_same_axis": float(np.sqrt(max(ss, 0.0)))}
             for n, t, so, si, sh, ss in zip(names, total, c_out, c_imu, c_held, c_same)},
            cov.markov_levels, full)


def _consider_parts(problem: JointProblem, x: np.ndarray, names: list[str],
                    held: list[str], held_sigma: dict[str, float]) -> np.ndarray:
    """Variance of each of ``names`` (rows) due to each held parameter (columns): prior
    sigma range / sqrt(3), or ``held_sigma``."""
    if not held:
        return np.zeros((len(names), 0))
    wide = problem.with_common(list(problem.common) + held, {})
    xw = np.concatenate([x[:problem.n_common], wide.x_nominal[problem.n_common:
                                                              problem.n_common + len(held)],
                         x[problem.n_common:]])
    J, _, _ = wide.weighted_system(xw)
    h = np.array([n in set(held) for n in wide.param_names])
    Jf, Jh = J[:, ~h], J[:, h]
    norms = np.linalg.norm(Jf, axis=0)
    norms[norms == 0] = 1.0
    Jn = Jf / norms
    K = -(np.linalg.pinv(Jn.T @ Jn, rcond=1e-12, hermitian=True) @ (Jn.T @ Jh)) / norms[:, None]
    free_names = [n for n in wide.param_names if n not in set(held)]
    rows = [free_names.index(n) for n in names]
    held_names = [n for n in wide.param_names if n in set(held)]
    prior = np.array([held_sigma.get(n, sc / np.sqrt(3.0))
                      for n, sc in zip(held_names, wide.scale[h])]) ** 2
    return K[rows] ** 2 * prior[None, :]


def _sensor_axis(name: str) -> str:
    """``gyro_x`` for ``gyro_bias_x`` / ``gyro_gain_x``; the name itself otherwise."""
    parts = name.split("_")
    return f"{parts[0]}_{parts[2]}" if len(parts) == 3 and parts[1] in ("bias", "gain") else name


@dataclass
class Assessment:
    """Identifiability and uncertainty of the sensor parameters at the final estimate.

    Attributes
    ----------
    identifiable : dict of str -> bool
    reasons : dict of str -> str
        Why each non-identifiable parameter is not.
    sigma : dict of str -> dict
        :func:`uncertainty` of the free common parameters.
    condition_number : float
        Of the scaled information of the identifiable sensor parameters.
    error_levels : list of MarkovLevel
        The level of each slow output error found in the residuals, as a factor of its
        prior (:func:`fprlog.model.uncertainty.markov_levels`).
    effective : list of str
        Biases that are not identifiable but stay free in the fit as effective biases,
        their gain held (:func:`_effective_biases`).
    covariance : ndarray (n, n) or None
        Of every parameter of the final problem (:func:`uncertainty`).
    sources : dict of str -> str
        What determined each sensor parameter whose estimate is not the flight's alone:
        ``"flight and rest windows"`` or ``"rest windows"`` (:func:`_use_rest`).
    """

    identifiable: dict[str, bool]
    reasons: dict[str, str]
    sigma: dict[str, dict[str, float]]
    condition_number: float
    error_levels: list = field(default_factory=list)
    effective: list[str] = field(default_factory=list)
    covariance: np.ndarray | None = None
    sources: dict[str, str] = field(default_factory=dict)


# ------------------------------------------------------------------ the run
def calibrate_log(log: FlightLog, options: CalibrationOptions | None = None, *,
                  progress: ProgressCallback | None = None,
                  clock: _Clock | None = None) -> Calibration:
    """Calibrate from an already read FlightLog (see :func:`calibrate`)."""
    from fprlog.optimizers import DEFAULT_METHOD
    from fprlog.report.json_report import build_report
    from fprlog.segments import find_segments, require_usable

    o = options or CalibrationOptions()
    clock = clock or _Clock(progress)
    method = o.method or DEFAULT_METHOD
    params = tuple(o.params)
    warnings: list[str] = []
    check_imu_rate(log, o.imu, o.min_imu_rate_hz)
    with clock.stage("prepare"):
        prep = _prepare(log, o.imu)
        faults = detect_faults(prep) if o.detect_faults else []
        warnings += [f.message for f in faults]
        unaligned = drop_faulty_gps(prep, faults)
        prep = realign_attitude(unaligned, faults)
        check_duration(prep, o.min_flight_s)
        prep, factor = decimate_imu(prep, o.max_imu_rate_hz)
        if factor > 1:
            _logger.info("IMU block-averaged by %d to %.1f Hz", factor,
                         1.0 / float(np.median(np.diff(prep.t_imu))))
        outputs = _used_outputs(prep, o.outputs)
    with clock.stage("segments"):
        segs = find_segments(prep, segments=o.segments, length=o.segment_length,
                             min_length=min(o.min_segment_length, o.segment_length),
                             params=params, outputs=outputs,
                             max_segments=o.max_segments if o.segments == "auto" else None,
                             exclude=excluded_spans(faults))
        used = require_usable(segs, log.path)
        windows = [(s.t_start, s.t_end) for s in used]
        capped = [s for s in segs if not s.used and "max_segments" in (s.reason or "")]
        if capped:
            warnings.append(f"{len(capped)} usable segment(s) dropped by max_segments="
                            f"{o.max_segments} ({sum(s.duration for s in capped):.0f} s of "
                            f"flight): the estimate uses {len(used)}")
    with clock.stage("fit"):
        problem = build_problem(prep, windows, params, outputs, o.gps_time_offset,
                                yaw_reset=has_yaw_reset(faults),
                                earth_rotation=o.earth_rotation)
        mopts = _method_options(method, o.method_options)
        fit = robust_fit(problem, problem.x_nominal, method=method, rng=o.seed, options=mopts,
                         rounds=o.robust_rounds, callback=lambda k: clock.note(
                             f"{len(windows)} segment(s), robust round {k + 1} of at most "
                             f"{o.robust_rounds + 1}"))
        x = fit.x
        if yaw_offset_warnings(problem, x, faults):
            # the heading kept from the last yaw realignment is off: try the one before
            alt = dataclasses.replace(prep, euler=realign_attitude(unaligned, faults,
                                                                   "first").euler)
            alt_problem = build_problem(alt, windows, params, outputs, o.gps_time_offset,
                                        yaw_reset=True, earth_rotation=o.earth_rotation)
            alt_fit = robust_fit(alt_problem, alt_problem.x_nominal, method=method, rng=o.seed,
                                 options=mopts, rounds=o.robust_rounds)
            if not yaw_offset_warnings(alt_problem, alt_fit.x, faults):
                warnings.append("fault: the logged heading before the first yaw reset fits "
                                "the GPS, the one after it does not: realigned to it")
                prep, problem, fit, x = alt, alt_problem, alt_fit, alt_fit.x
    with clock.stage("identifiability"):
        problem, x, a = _identify(problem, x, fit, params, prep, method, mopts, o, log.path)
        free = [n for n in params if a.identifiable[n]]
        warnings += yaw_offset_warnings(problem, x, faults)
    rest, fusion = None, None
    with clock.stage("rest"):
        flight = (min(w[0] for w in windows), max(w[1] for w in windows))
        if o.rest:
            rest = rest_reference(log, o.imu, flight=flight, options=o.rest_options)
        if rest is not None and o.rest_fit:
            problem, x, a, fusion = _use_rest(problem, x, a, rest, flight, fit, prep, method,
                                              mopts, o)
        elif o.bias_drift:
            warnings.append("--bias-drift: " + ("no rest window found" if rest is None else
                                                "needs --rest-fit") + ", no drift estimated")
    ukf_res = None
    with clock.stage("ukf"):
        if o.ukf:
            ukf_res = _run_ukf(prep, used, free, o.ukf_max_s, warnings, clock.note,
                               earth_rotation=o.earth_rotation)
    with clock.stage("onboard"):
        from fprlog.onboard import onboard_summary

        onboard = onboard_summary(log, windows, o.imu)
    with clock.stage("report"):
        report = build_report(log=log, prepared=prep, segments=segs, problem=problem, x=x,
                              fit=fit, assessment=a, params=params,
                              method=method, method_options=mopts, ukf=ukf_res,
                              onboard=onboard, warnings=warnings, timing=clock.timing,
                              options=o, outputs=outputs, imu_decimation=factor,
                              rest=rest, fusion=fusion)
    return Calibration(report, log, prep, segs, problem, x, fit, a, ukf_res, clock.timing,
                       rest, fusion)


def _held_for_sigma(s: dict[str, float]) -> float:
    """The 1-sigma that decides whether a parameter is held: its information (output
    errors, IMU noise) and the held parameters of its own sensor axis. Held parameters
    of other axes widen the reported sigma but do not make a parameter unknowable;
    holding it for them would cascade (each hold widening the others' sigmas)."""
    return float(np.sqrt(s["sigma_output_noise"] ** 2 + s["sigma_imu_noise"] ** 2
                         + s["sigma_held_same_axis"] ** 2))


#: added to the reason of a bias fitted as an effective bias (:func:`_effective_biases`)
EFFECTIVE_NOTE = ("; its gain is held too: fitted as the effective bias at the flight's mean "
                  "specific force (effective_value), which keeps the fit right")


def _effective_biases(held: dict[str, float], ok: dict[str, bool],
                      mean_force: dict[str, float], gravity: float) -> list[str]:
    """Biases to keep free although not identifiable: those whose gain is held as well on
    an axis whose mean specific force ``mean_force`` (m/s^2, per accelerometer axis) is
    at least half of ``gravity``, where the gain error acts as a bias.

    For ``measured = gain * true + bias`` a flight whose specific force on an axis hardly
    varies (a z accelerometer near -g) determines ``bias + (gain - 1) * mean(f)`` well and
    neither term alone. Holding both at nominal then leaves that whole error in the model
    (metres of altitude misfit on a 3-minute flight, which the other parameters absorb);
    holding only the gain and fitting the bias as the effective bias at the flight's mean
    specific force keeps the fit, and the consider covariance of the held gain keeps its
    sigma honest. The bias is still reported not identifiable.
    """
    out = []
    for n in held:
        if "_bias_" not in n or abs(mean_force.get(n, 0.0)) < 0.5 * gravity:
            continue
        gain = n.replace("_bias_", "_gain_", 1)
        if gain in held or not ok.get(gain, True):
            out.append(n)
    return out


def _identify(problem: JointProblem, x: np.ndarray, fit: RobustFit, params: Sequence[str],
              prep: PreparedFlight, method: str, mopts: dict, o: CalibrationOptions,
              path: str) -> tuple[JointProblem, np.ndarray, Assessment]:
    """Screen, hold the non-identifiable at nominal, refit, until the free set is stable."""
    imu_sigma = (white_noise_sigma(prep.gyro), white_noise_sigma(prep.accel))
    scale = dict(zip(problem.param_names, problem.scale))
    ok = {n: True for n in params}
    reasons: dict[str, str] = {}
    effective: set[str] = set()
    mean_force = {f"accel_bias_{a}": float(np.mean(prep.accel[:, i])) for i, a in enumerate("xyz")}
    for _ in range(4):
        good, why, cond = screen(problem, x, params)
        sig, levels, cov = uncertainty(problem, x, imu_sigma, seed=o.seed,
                                       held=[n for n in params if not ok[n]
                                             and n not in effective])
        for n in good:
            if good[n] and _held_for_sigma(sig[n]) > REL_SIGMA_MAX * scale[n]:
                good[n] = False
                shares = {k: sig[n][k] for k in _SIGMA_PARTS}
                shares["sigma_held"] = sig[n]["sigma_held_same_axis"]
                part = max(shares, key=shares.get)
                why[n] = (f"1-sigma (mostly {_SIGMA_PARTS[part]}) is "
                          f"{_held_for_sigma(sig[n]) / scale[n]:.2g} x its range "
                          f"(limit {REL_SIGMA_MAX:g})")
        held = {n: (1.0 if "_gain_" in n else 0.0) for n, v in good.items()
                if not v and n not in effective}
        for n in held:
            ok[n], reasons[n] = False, why.get(n, "not identifiable")
        for n in _effective_biases(held, ok, mean_force, prep.gravity):
            del held[n]
            effective.add(n)
            reasons[n] += EFFECTIVE_NOTE
        if not held:
            return problem, x, Assessment(ok, reasons, sig, cond, levels, sorted(effective),
                                          cov)
        if not any(ok.values()):
            raise InsufficientDataError(
                "no excitation for the requested parameters (" + "; ".join(
                    f"{n}: {reasons[n]}" for n in list(reasons)[:3])
                + "): fly turns, climbs and attitude changes", path)
        old = problem
        problem = old.with_common([c for c in old.common if c not in held], held)
        keep = [i for i, n in enumerate(old.param_names) if n not in held]
        refit = robust_fit(problem, x[keep], method=method, rng=o.seed, options=mopts, rounds=0)
        fit.results += refit.results
        fit.nfev += refit.nfev
        x = refit.x
    raise InsufficientDataError("the identifiable parameter set did not settle in 4 rounds",
                                path)


def _use_rest(problem: JointProblem, x: np.ndarray, a: Assessment, rest: RestReference,
              flight: tuple[float, float], fit: RobustFit, prep: PreparedFlight, method: str,
              mopts: dict, o: CalibrationOptions
              ) -> tuple[JointProblem, np.ndarray, Assessment, RestFusion]:
    """The rest windows in the estimate (:mod:`fprlog.rest_fusion`).

    A gyro bias the flight alone could not identify is held at the rest windows' value
    instead of nominal, with their 1-sigma (and the ground-to-flight stability), and the
    fit is repeated; the free gyro biases, and everything correlated with them, are then
    updated with the windows' readings.
    """
    stab = o.rest_stability if o.rest_stability is not None else stability_sigma(rest)
    from_rest = {n: rest.parameters[n] for n in rest.parameters
                 if n in a.identifiable and not a.identifiable[n] and n not in a.effective
                 and n.startswith("gyro_bias")}
    if from_rest:
        fixed = {n: float(v["value"]) for n, v in from_rest.items()}
        problem = problem.with_common(problem.common, fixed)
        refit = robust_fit(problem, x, method=method, rng=o.seed, options=mopts, rounds=0)
        fit.results += refit.results
        fit.nfev += refit.nfev
        x = refit.x
        held_sigma = {n: float(np.hypot(v["sigma"], stab)) for n, v in from_rest.items()}
        imu_sigma = (white_noise_sigma(prep.gyro), white_noise_sigma(prep.accel))
        held = [n for n, ok in a.identifiable.items() if not ok and n not in a.effective]
        sig, levels, cov = uncertainty(problem, x, imu_sigma, seed=o.seed, held=held,
                                       held_sigma=held_sigma)
        for n, s in held_sigma.items():
            sig[n] = {"sigma": s, "sigma_output_noise": 0.0, "sigma_imu_noise": 0.0,
                      "sigma_held": 0.0, "sigma_held_same_axis": 0.0, "sigma_rest": s}
            a.identifiable[n] = True
            a.sources[n] = "rest windows"
            a.reasons[n] = ("from the rest windows alone; the flight could not give it: "
                            + a.reasons.get(n, ""))
        a.sigma, a.error_levels, a.covariance = sig, levels, cov
    scale = dict(zip(problem.param_names, problem.scale))
    fusion = fuse_rest(problem.param_names, x, a.covariance, rest, flight=flight,
                       stability=stab, drift=o.bias_drift,
                       bias_scale=float(scale.get("gyro_bias_x", 0.0)) or 0.05,
                       rel_sigma_max=REL_SIGMA_MAX)
    sd = np.sqrt(np.clip(np.diag(fusion.cov), 0.0, None))
    for n, s_new in zip(problem.param_names[:problem.n_common], sd):
        if n in a.sigma:
            a.sigma[n] = {**a.sigma[n], "sigma_flight_only": a.sigma[n]["sigma"],
                          "sigma": float(s_new)}
    for n in fusion.used:
        a.sources[n] = "flight and rest windows"
    if not fusion.used:
        return problem, x, a, fusion
    # The update's other parameters move along the covariance's correlations, which for
    # coloured errors are not the data's: hold the updated biases and refit the rest so
    # that the reported trajectory, residuals and nuisance values fit the data.
    names = problem.param_names
    fixed = {n: float(fusion.x[names.index(n)]) for n in fusion.used}
    keep = [i for i, n in enumerate(names) if n not in fixed]
    held_problem = problem.with_common([c for c in problem.common if c not in fixed], fixed)
    refit = robust_fit(held_problem, x[keep], method=method, rng=o.seed, options=mopts,
                       rounds=0)
    fit.results += refit.results
    fit.nfev += refit.nfev
    a.covariance = fusion.cov[np.ix_(keep, keep)]
    return held_problem, refit.x, a, fusion


def _run_ukf(prep: PreparedFlight, used: list, params: Sequence[str], max_s: float,
             warnings: list[str], note: Callable[[str], Any] | None = None, *,
             earth_rotation: bool = True):
    """The UKF on the best-scored used segments, at most ``max_s`` seconds of them."""
    from fprlog.errors import FprlogError
    from fprlog.ukf import run_ukf

    ranked = sorted(used, key=lambda s: -s.mean_score)
    chosen, total = [], 0.0
    for s in ranked:
        if chosen and total + s.duration > max_s:
            continue
        chosen.append(s)
        total += s.duration
    windows = sorted((s.t_start, s.t_end) for s in chosen)
    try:
        return run_ukf(prep, segments=windows, params=params,
                       options={"rate_hz": 10.0, "earth_rotation": earth_rotation},
                       progress=None if note is None else lambda f: note(
                           f"{total:.0f} s of flight at 10 Hz, {100 * f:.0f} % filtered"))
    except (FprlogError, ValueError, np.linalg.LinAlgError) as exc:
        warnings.append(f"UKF baseline not run: {exc}")
        _logger.warning("UKF failed: %s", exc)
        return None


def calibrate(path: str, options: CalibrationOptions | None = None, *,
              progress: ProgressCallback | None = None) -> Calibration:
    """Read a log and calibrate its IMU.

    Parameters
    ----------
    path : str
        The log file (tlog, DataFlash .bin/.log, ULog, CSV).
    options : CalibrationOptions, optional
    progress : callable, optional
        Called with each stage name (:data:`STAGES`) as it starts.

    Returns
    -------
    Calibration
        ``report`` is the ``fprlog.calibration/1`` dictionary.

    Raises
    ------
    LogFormatError
        The file cannot be read (exit code 2).
    MissingStreamError, InsufficientDataError
        The log cannot give a calibration; the message says why and what would fix it
        (exit code 3).
    """
    from fprlog.io import read_log

    clock = _Clock(progress)
    with clock.stage("read"):
        log = read_log(path)
    return calibrate_log(log, options, clock=clock)


def _single_threaded_blas(func):
    """Run with one BLAS thread: the least-squares steps are small dense problems, and a
    multithreaded BLAS competing with numba's threads is several times slower."""
    import functools

    from threadpoolctl import threadpool_limits

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with threadpool_limits(1, user_api="blas"):
            return func(*args, **kwargs)
    return wrapper


calibrate_log = _single_threaded_blas(calibrate_log)
