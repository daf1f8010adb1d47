"""What the user asked for: :class:`CalibrationOptions` and the parsers of ``--params`` and
``--outputs``."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

from fprlog.model.parameters import BIASES, IMU_PARAMS
from fprlog.rest import RestOptions

__all__ = ["CalibrationOptions", "parse_params", "parse_outputs", "PARAM_PRESETS", "OUTPUTS",
           "STAGES"]

#: ``--params`` presets
PARAM_PRESETS: dict[str, tuple[str, ...]] = {
    "all": IMU_PARAMS,
    "biases": BIASES,
    "gyro": tuple(n for n in IMU_PARAMS if n.startswith("gyro")),
    "accel": tuple(n for n in IMU_PARAMS if n.startswith("accel")),
    "gyro_bias": tuple(n for n in IMU_PARAMS if n.startswith("gyro_bias")),
    "accel_bias": tuple(n for n in IMU_PARAMS if n.startswith("accel_bias")),
}
#: ``--outputs`` names (as :mod:`fprlog.segments.excitation` calls them, and the
#: angle-of-attack and sideslip vanes, which segment selection does not score)
OUTPUTS = ("position", "velocity", "attitude", "airspeed", "flow_angles")
#: the stages, in order (the keys of the report's ``timing``)
STAGES = ("read", "prepare", "segments", "noise", "fit", "identifiability", "imus", "rest",
          "ukf",
          "onboard", "compass", "report")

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
        IMU instance: the primary, whose fit chooses the segments and gives the
        top-level parameters.
    all_imus : bool
        Also calibrate every other IMU instance of the log against the same flight
        (:mod:`fprlog.calibrate.imus`; CLI ``--imu all``, the CLI's default).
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
    estimator : str
        ``"output-error"`` (default: residuals weighted as white) or ``"gls"``
        (generalised least squares under the error model,
        :mod:`fprlog.calibrate.efficient`); CLI ``--estimator``. GLS is ahead on every
        class of the 3-minute JSBSim target group
        (``benchmarks/results/bench_accuracy_issue33_gls.md``) and on all but the
        quadrotors' accelerometer biases of the own and shared flights
        (``bench_accuracy_issue33_gls_sigma.md``), but not yet the default: its sigmas
        are short on the multirotor calibration flight ``copter_cal`` (RMS error / sigma
        1.2-1.5 on the gains and accelerometer biases over ten seeds,
        ``bench_gls_sigma.md``; accel_bias_x 3.4 sigmas off on the acceptance flight of
        ``tests/test_calibrate.py``; docs/model.md).
    """

    method: str | None = None
    method_options: dict[str, Any] = field(default_factory=dict)
    params: Sequence[str] = IMU_PARAMS
    outputs: str | Sequence[str] = "auto"
    segments: str | list[tuple[float, float]] = "auto"
    imu: int = 0
    all_imus: bool = False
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
    estimator: str = "output-error"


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
