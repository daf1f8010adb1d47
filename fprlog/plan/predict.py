"""The predicted 1-sigma of a flight's calibration: the one place the plan's bound is made.

:func:`predict` runs the calibrate pipeline's own problem on a (simulated) log -- preparation,
segment selection, :func:`fprlog.calibrate.problem.build_problem`, the robust fit -- and
returns :func:`fprlog.calibrate.identify.uncertainty`'s 1-sigma of every sensor parameter with
none held (the airspeed sensor's zero offset held as the pipeline holds it, a consider
parameter): white output noise, the Gauss-Markov attitude and GPS errors and the IMU noise as
replays (:mod:`fprlog.model.uncertainty`). A parameter is predicted identifiable when that
sigma is at most :data:`fprlog.calibrate.identify.REL_SIGMA_MAX` times its instrument range,
the rule ``calibrate`` applies. The same call also gives each segment's information
(:func:`segment_information`), which the greedy design adds up.

A coloured-noise Cramer-Rao bound can replace the covariance here without touching the
design: :func:`predict` is the only caller of :func:`~fprlog.calibrate.identify.uncertainty`
in this package.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from fprlog.calibrate.checks import prepare_or_refuse
from fprlog.calibrate.identify import REL_SIGMA_MAX, uncertainty
from fprlog.calibrate.options import CalibrationOptions
from fprlog.calibrate.problem import build_problem, decimate_imu, method_options, used_outputs
from fprlog.flightlog import FlightLog
from fprlog.model.joint import JointProblem, common_system, robust_fit
from fprlog.model.parameters import IMU_PARAMS
from fprlog.noise import white_noise_sigma
from fprlog.threads import single_blas_thread

__all__ = ["Prediction", "predict", "segment_information", "thresholds", "PITOT_BIAS"]

PITOT_BIAS = "out.pitot_airspeed.bias"


@dataclass
class Prediction:
    """What :func:`predict` found.

    Attributes
    ----------
    sigma : dict of str -> float
        Predicted 1-sigma (SI) of each free common parameter (the 12 IMU parameters, the
        pressure scale ``out.pitot_airspeed.gain`` where the log has an airspeed sensor,
        the wind, the GPS time offset).
    threshold : dict of str -> float
        The 1-sigma at which each sensor parameter stops being identifiable (SI).
    windows : list of (float, float)
        The segments used (s, log time).
    information : list of ndarray (n_common, n_common)
        Each segment's white-noise information of the common parameters, its own initial
        states and attitude offsets projected out (:func:`segment_information`).
    common : list of str
        The order of ``information``'s rows and columns.
    white_sigma : dict of str -> float
        1-sigma of the summed white information alone: ``sigma / white_sigma`` is what the
        coloured errors and the IMU noise add.
    scale : dict of str -> float
        The identifiability scale (instrument range, SI) of each common parameter.
    """

    sigma: dict[str, float]
    threshold: dict[str, float]
    windows: list[tuple[float, float]]
    information: list[np.ndarray] = field(default_factory=list)
    common: list[str] = field(default_factory=list)
    white_sigma: dict[str, float] = field(default_factory=dict)
    scale: dict[str, float] = field(default_factory=dict)

    def identifiable(self, name: str) -> bool:
        """The parameter's predicted sigma is within the identifiability threshold."""
        return self.sigma.get(name, np.inf) <= self.threshold.get(name, np.inf)


def thresholds(problem: JointProblem, names: Sequence[str]) -> dict[str, float]:
    """``REL_SIGMA_MAX`` x the instrument range of each of ``names`` (SI)."""
    scale = dict(zip(problem.param_names, problem.scale))
    return {n: REL_SIGMA_MAX * float(scale[n]) for n in names if n in scale}


def segment_information(problem: JointProblem, x: np.ndarray) -> list[np.ndarray]:
    """Each segment's information ``J_k^T J_k`` of the common parameters (white weights, the
    segment's local parameters projected out: :func:`fprlog.model.joint.common_system`).

    Over segments these add up to the flight's white-noise information: the Schur
    complement of block-angular normal equations is the sum of the blocks' own.
    """
    Jp, _, _, local = common_system(problem, x)
    return [Jp[rows].T @ Jp[rows] for rows in local.rows]


def predict(log: FlightLog, *, windows: Sequence[tuple[float, float]] | None = None,
            options: CalibrationOptions | None = None, replays: int | None = None
            ) -> Prediction:
    """Predicted 1-sigma of the calibration of ``log`` (module docstring).

    Parameters
    ----------
    log : FlightLog
        Usually a simulated flight of a plan.
    windows : list of (t0, t1), optional
        Segments to use (s, log time); default: the ones ``calibrate`` would choose.
    options : CalibrationOptions, optional
        The calibration's options (default: ``calibrate``'s).
    replays : int, optional
        IMU-noise replays of the error model (default: the pipeline's).

    Raises
    ------
    MissingStreamError, InsufficientDataError
        The log cannot give a calibration (as ``calibrate`` would say).
    """
    from fprlog.model.problem import IMU_REPLAYS
    from fprlog.optimizers import DEFAULT_METHOD
    from fprlog.segments import find_segments, require_usable

    o = options or CalibrationOptions()
    params = tuple(o.params)
    prep = prepare_or_refuse(log, o.imu)
    prep, _ = decimate_imu(prep, o.max_imu_rate_hz)
    outputs = used_outputs(prep, o.outputs)
    if windows is None:
        segs = find_segments(prep, segments=o.segments, length=o.segment_length,
                             min_length=min(o.min_segment_length, o.segment_length),
                             params=params, outputs=outputs,
                             max_segments=o.max_segments if o.segments == "auto" else None)
        windows = [(s.t_start, s.t_end) for s in require_usable(segs, log.path)]
    windows = [(float(a), float(b)) for a, b in windows]
    with single_blas_thread():
        problem = build_problem(prep, windows, params, outputs, o.gps_time_offset,
                                earth_rotation=o.earth_rotation)
        held = [PITOT_BIAS] if PITOT_BIAS in problem.common else []
        if held:
            nominal = dict(zip(problem.param_names, problem.x_nominal))
            problem = problem.with_common([c for c in problem.common if c not in held],
                                          {h: float(nominal[h]) for h in held})
        method = DEFAULT_METHOD
        fit = robust_fit(problem, problem.x_nominal, method=method, rng=o.seed,
                         options=method_options(method, o.method_options),
                         rounds=o.robust_rounds)
        x = fit.x
        imu_sigma = (white_noise_sigma(prep.gyro), white_noise_sigma(prep.accel))
        sig, _, _ = uncertainty(problem, x, imu_sigma, held=held, seed=o.seed,
                                replays=IMU_REPLAYS if replays is None else replays)
        info = segment_information(problem, x)
    total = np.sum(info, axis=0)
    scale = np.asarray(problem.scale[:problem.n_common], float)
    cov = np.linalg.pinv(total * np.outer(scale, scale), hermitian=True) * np.outer(scale, scale)
    white = {n: float(np.sqrt(max(cov[i, i], 0.0))) for i, n in enumerate(problem.common)}
    return Prediction(sigma={n: float(v["sigma"]) for n, v in sig.items()},
                      threshold=thresholds(problem, [n for n in IMU_PARAMS
                                                     if n in problem.param_names]),
                      windows=windows, information=info, common=list(problem.common),
                      white_sigma=white,
                      scale={n: float(v) for n, v in zip(problem.common, scale)})
