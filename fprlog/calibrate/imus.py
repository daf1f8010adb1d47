"""Every further IMU instance calibrated against the one reconstructed flight, and the
differences between the IMUs with their sigma.

The primary IMU's fit (:func:`fprlog.calibrate.pipeline.calibrate_log`) has chosen the
segments and their windows, rejected the faulty GPS and realigned the attitude. Each further
instance is fitted over the same windows, to the same measurements (GPS, attitude,
airspeed: the :class:`fprlog.prepare.PreparedFlight` with only the IMU swapped,
:func:`fprlog.prepare.with_imu`), by the same estimator (:func:`build_problem`,
:func:`robust_fit`, :func:`identify` with the instance's own rest-window noise,
:func:`fprlog.calibrate.efficient.efficient_estimate`: its Cramer-Rao bound and, with
``--estimator gls``, the GLS estimate), started from the primary's estimate. The nuisance
parameters (GPS time offset, wind, the air-data sensor, the per-segment initial states and
attitude offsets) are free in every instance's fit, not held at the primary's values: held,
the primary's error in them would enter the further IMU's estimate as a systematic error
that no sigma holds; free, every instance's estimate is a linear function of the same
measurement errors, so the correlation of two instances through the common flight is known
exactly. The instance's own GPS time offset and wind are reported in its ``parameters``:
they should agree with the primary's within their sigmas.

The difference of a parameter between instance ``k`` and the primary ``p``,
``d = theta_k - theta_p``, both from the flight alone (the primary's reported parameters
may also use the rest windows), has the variance

    var(d) = (S_k - S_p)^T C (S_k - S_p) + s_imu,k^2 + s_imu,p^2 + s_held,k^2 + s_held,p^2

* ``S`` each fit's sensitivity to the measurement errors
  (:func:`fprlog.model.joint.estimate_sensitivity`: the output-error estimate's, under
  either estimator), ``C`` their covariance: the slow
  attitude and GPS errors of the error model at the levels the primary's residuals showed
  (:func:`fprlog.model.joint.output_errors`, :attr:`Assessment.error_levels`), plus white
  noise at the primary's residual variance per output (an upper bound: the residuals hold
  part of the slow errors too). The two fits see the same errors through nearly the same
  sensitivities, so most of each one's output-error sigma cancels in the difference;
* the IMU-noise parts ``s_imu`` (Monte-Carlo replays, :func:`identify`) and the held
  parameters' parts ``s_held`` of the two fits add: each IMU's noise and each IMU's own
  held gains are independent of the other's.

The two fits' rows are matched by output channel, segment and measurement time (an IMU whose
samples end a little earlier in a window has one measurement fewer there; a measurement only
one fit holds adds its own white part). Where the two fits do not have the same outputs at
all the correlation is left out and ``var(d) = s_k^2 + s_p^2``, which is larger.
A difference beyond :data:`DISAGREE_SIGMA` sigmas is a warning: a failing IMU, or one with
a calibration of its own that the other lacks.

Two IMUs at different places (ArduPilot ``INS_POS1_*``, ``INS_POS2_*``, ``INS_POS3_*``, m,
body axes) sense the same rotation but specific forces that differ by ``dw/dt x r + w x (w x
r)`` for their offset ``r``. The model does not carry that term (each instance's fit is its
own point mass); its mean over the windows, from the primary's gyro, is what the offset
adds to the accelerometer bias difference: it is reported (``expected_from_positions``) and
subtracted before the difference is judged.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from fprlog.calibrate.checks import check_imu_rate
from fprlog.calibrate.efficient import efficient_estimate
from fprlog.calibrate.identify import Assessment, assess_nuisance, identify
from fprlog.calibrate.options import CalibrationOptions
from fprlog.calibrate.problem import air_data_calibration, build_problem, decimate_imu
from fprlog.calibrate.summary import unit_of
from fprlog.errors import FprlogError
from fprlog.flightlog import FlightLog
from fprlog.imu_noise import measure_imu_noise
from fprlog.model.joint import (JointProblem, RobustFit, estimate_sensitivity, output_errors,
                                robust_fit)
from fprlog.model.uncertainty import MarkovError, sensitivity_covariance
from fprlog.prepare import PreparedFlight, with_imu

__all__ = ["ImuFit", "ImuDifference", "calibrate_imus", "imu_positions", "DISAGREE_SIGMA"]

_logger = logging.getLogger(__name__)

#: a difference between two IMUs beyond this many sigmas is a warning
DISAGREE_SIGMA = 3.0


@dataclass
class ImuDifference:
    """One parameter's difference, instance minus primary (SI units).

    ``sigma``: with the correlation through the common flight; ``sigma_independent``: as if
    the two estimates were independent (``sqrt(s_k^2 + s_p^2)``); ``sigma_output_errors``:
    the part of ``sigma`` the measurement errors leave; ``expected_from_positions``: what
    the IMUs' configured positions add (accelerometer biases; 0 elsewhere); ``z``: the
    difference net of that, in sigmas; ``correlated``: whether ``sigma`` has the correlation.
    """

    name: str
    value: float
    sigma: float
    sigma_independent: float
    sigma_output_errors: float | None
    expected_from_positions: float
    z: float
    correlated: bool


@dataclass
class ImuFit:
    """One further IMU instance fitted against the flight.

    ``problem``, ``x``, ``fit``, ``assessment``: as the primary's in
    :class:`fprlog.calibrate.result.Calibration`; None with ``skipped`` (the reason)
    when the instance could not be fitted. ``differences``: to the primary.
    """

    instance: int
    source: str
    prepared: PreparedFlight | None = None
    problem: JointProblem | None = None
    x: np.ndarray | None = None
    fit: RobustFit | None = None
    assessment: Assessment | None = None
    differences: list[ImuDifference] = field(default_factory=list)
    skipped: str | None = None


def imu_positions(params: dict[str, float], n: int) -> dict[int, np.ndarray]:
    """The configured positions (m, body axes) of IMU instances ``0..n-1`` that the
    log's parameters give (ArduPilot ``INS_POS{k+1}_X|Y|Z``)."""
    out = {}
    for k in range(n):
        names = [f"INS_POS{k + 1}_{a}" for a in "XYZ"]
        if all(nm in params for nm in names):
            out[k] = np.array([float(params[nm]) for nm in names])
    return out


def _lever_accel(prep: PreparedFlight, windows: Sequence[tuple[float, float]],
                 r: np.ndarray) -> np.ndarray:
    """Mean over the windows of ``dw/dt x r + w x (w x r)`` (m/s^2, body axes) from the
    primary's gyro ``w``: the specific force an IMU at offset ``r`` senses beyond the other."""
    parts = []
    for a, b in windows:
        m = (prep.t_imu >= a) & (prep.t_imu <= b)
        if np.count_nonzero(m) < 3:
            continue
        w, t = prep.gyro[m], prep.t_imu[m]
        wdot = np.gradient(w, t, axis=0)
        parts.append(np.cross(wdot, r) + np.cross(w, np.cross(w, r)))
    return np.concatenate(parts).mean(axis=0) if parts else np.zeros(3)


def _fit_instance(k: int, log: FlightLog, prep: PreparedFlight,
                  windows: Sequence[tuple[float, float]], start: dict[str, float],
                  params: Sequence[str], outputs: Sequence[str], method: str, mopts: dict,
                  o: CalibrationOptions, yaw_reset: bool) -> ImuFit:
    out = ImuFit(k, log.imu[k].source or f"imu[{k}]")
    try:
        check_imu_rate(log, k, o.min_imu_rate_hz)
        pk, _ = decimate_imu(with_imu(prep, k), o.max_imu_rate_hz)
        problem = build_problem(pk, windows, params, outputs, o.gps_time_offset,
                                yaw_reset=yaw_reset, earth_rotation=o.earth_rotation)
        x0 = np.array([start.get(n, v) for n, v in zip(problem.param_names,
                                                        problem.x_nominal)])
        x0 = np.clip(x0, *problem.bounds)
        fit = robust_fit(problem, x0, method=method, rng=o.seed, options=mopts,
                         rounds=o.robust_rounds)
        air = air_data_calibration(problem.common)
        held_air = tuple(n for n in air if n == "out.pitot_airspeed.bias")
        lever = tuple(n for n in problem.common if n.startswith("gps_lever_"))
        noise = measure_imu_noise(log, k, options=o.rest_options) if o.rest else None
        problem, x, a = identify(problem, fit.x, fit, tuple(params) + held_air + lever, pk,
                                 method, mopts, o, log.path, imu_noise=noise)
        assess_nuisance(problem, x, a, [n for n in air if n not in held_air])
        x, a = efficient_estimate(problem, x, a, pk, method, mopts, o)
    except FprlogError as exc:
        out.skipped = str(exc.args[0] if exc.args else exc)
        _logger.info("IMU %d not calibrated: %s", k, out.skipped)
        return out
    out.prepared, out.problem, out.x, out.fit, out.assessment = pk, problem, x, fit, a
    return out


def _common_rows(p0: JointProblem, pk: JointProblem) -> tuple[np.ndarray, np.ndarray] | None:
    """Row indices (in ``p0``, in ``pk``) of the measurements both problems hold: the same
    output channel of the same segment at the same time, and the prior rows in order; None
    when the problems do not have the same outputs and priors."""
    if (p0.output_names != pk.output_names
            or np.count_nonzero(p0.prior_rows) != np.count_nonzero(pk.prior_rows)):
        return None
    t0, tk = p0.row_times(), pk.row_times()
    i0, ik = [np.flatnonzero(p0.prior_rows)], [np.flatnonzero(pk.prior_rows)]
    for s0, sk in zip(p0.output_slices, pk.output_slices):
        _, a, b = np.intersect1d(t0[s0], tk[sk], assume_unique=True, return_indices=True)
        i0.append(s0.start + a)
        ik.append(sk.start + b)
    return np.concatenate(i0), np.concatenate(ik)


def _white_var(problem: JointProblem, x: np.ndarray) -> np.ndarray:
    """Per residual row: the mean square normalised residual of its output slice over the
    rows it holds (1 on prior rows), an upper bound of the white measurement noise."""
    r = problem.raw_residuals_batch(np.asarray(x, float)[None, :])[0]
    var = np.where(problem.prior_rows, 1.0, 0.0)
    for s in problem.output_slices:
        v = problem.valid[s]
        if np.any(v):
            var[s] = np.where(v, float(np.mean(r[s][v] ** 2)), 0.0)
    return var


def _differences(primary: tuple[JointProblem, np.ndarray, Assessment], f: ImuFit,
                 params: Sequence[str], markov: list[MarkovError], white: np.ndarray,
                 lever: np.ndarray) -> list[ImuDifference]:
    p0, x0, a0 = primary
    pk, xk, ak = f.problem, f.x, f.assessment
    names = [n for n in params if a0.identifiable.get(n) and ak.identifiable.get(n)
             and n in p0.common and n in pk.common]
    if not names:
        return []
    v0, vk = p0.full_parameters(x0), pk.full_parameters(xk)
    rows = _common_rows(p0, pk)
    out_var = None
    if rows is not None:
        i0, ik = rows
        Sk = estimate_sensitivity(pk, xk, names)
        D = -estimate_sensitivity(p0, x0, names)
        D[i0] += Sk[ik]
        out_var = np.diag(sensitivity_covariance(D, markov, white))
        # measurements only instance k's fit has (one more sample at a window's end)
        alone = np.ones(pk.n_residuals, bool)
        alone[ik] = False
        out_var = out_var + np.sum(Sk[alone] ** 2 * _white_var(pk, xk)[alone][:, None], axis=0)
    diffs = []
    for j, n in enumerate(names):
        s0, sk = a0.sigma[n], ak.sigma[n]
        indep = float(np.hypot(s0["sigma"], sk["sigma"]))
        own = (s0["sigma_imu_noise"] ** 2 + sk["sigma_imu_noise"] ** 2
               + s0["sigma_held"] ** 2 + sk["sigma_held"] ** 2)
        so = None if out_var is None else float(np.sqrt(max(out_var[j], 0.0)))
        sigma = indep if so is None else float(np.sqrt(own + so * so))
        value = float(vk[n] - v0[n])
        expected = float(lever["xyz".index(n[-1])]) if n.startswith("accel_bias_") else 0.0
        z = (value - expected) / sigma if sigma > 0 else float("inf")
        diffs.append(ImuDifference(n, value, sigma, indep, so, expected, float(z),
                                   so is not None))
    return diffs


def calibrate_imus(log: FlightLog, prep: PreparedFlight, windows: Sequence[tuple[float, float]],
                   primary: tuple[JointProblem, np.ndarray, Assessment],
                   params: Sequence[str], outputs: Sequence[str], method: str, mopts: dict,
                   o: CalibrationOptions, *, yaw_reset: bool = False
                   ) -> tuple[list[ImuFit], list[str]]:
    """Fit every IMU instance of ``log`` but the primary (``o.imu``) over ``windows`` and
    compare it with the primary's flight-only estimate ``primary`` (problem, estimate,
    assessment after the identifiability rule). See the module docstring.

    Parameters
    ----------
    log, prep : FlightLog, PreparedFlight
        The log and the primary's prepared flight (faulty GPS already dropped, attitude
        realigned).
    windows : sequence of (t0, t1)
        The primary's segment windows (s).
    primary : (JointProblem, ndarray, Assessment)
    params, outputs, method, mopts, o
        As the primary's fit.
    yaw_reset : bool
        As the primary's problem (:func:`build_problem`).

    Returns
    -------
    (list of ImuFit, list of str)
        One per further instance (in instance order), and the warnings: instances that
        could not be fitted, differences beyond :data:`DISAGREE_SIGMA` sigmas.
    """
    p0, x0, a0 = primary
    start = dict(zip(p0.param_names, np.asarray(x0, float)))
    levels = {lv.name: lv.scale for lv in a0.error_levels}
    markov = [MarkovError(mk.rows, mk.time, mk.sigma * levels.get(mk.name, 1.0), mk.tau, mk.name)
              for mk in output_errors(p0, x0)]
    white = _white_var(p0, x0)
    positions = imu_positions(log.params, len(log.imu))
    fits, warns = [], []
    for k in range(len(log.imu)):
        if k == o.imu:
            continue
        f = _fit_instance(k, log, prep, windows, start, params, outputs, method, mopts, o,
                          yaw_reset)
        if f.skipped:
            warns.append(f"IMU {k} ({f.source}) not calibrated: {f.skipped}")
            fits.append(f)
            continue
        offset = (positions[k] - positions[o.imu] if k in positions and o.imu in positions
                  else np.zeros(3))
        lever = _lever_accel(prep, windows, offset) if np.any(offset) else np.zeros(3)
        f.differences = _differences(primary, f, params, markov, white, lever)
        warns += _disagreements(k, o.imu, f.differences)
        fits.append(f)
    return fits, warns



def _disagreements(k: int, primary: int, diffs: Sequence[ImuDifference]) -> list[str]:
    """One warning for an instance with differences beyond :data:`DISAGREE_SIGMA` sigmas:
    the largest spelled out, the others named with their sigmas."""
    bad = sorted((d for d in diffs if abs(d.z) > DISAGREE_SIGMA), key=lambda d: -abs(d.z))
    if not bad:
        return []
    d = bad[0]
    more = (f"; also beyond {DISAGREE_SIGMA:g} sigma: "
            + ", ".join(f"{e.name} ({abs(e.z):.1f})" for e in bad[1:]) if bad[1:] else "")
    unit = "" if unit_of(d.name) in ("", "1") else " " + unit_of(d.name)
    return [f"IMU {k} {d.name} differs from IMU {primary} by {d.value:.3g}{unit} "
            f"({abs(d.z):.1f} sigma): a failing IMU, or a calibration in effect that is off?"
            + more]
