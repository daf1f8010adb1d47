"""The one identifiability rule, and the uncertainty it is decided on.

:func:`identify` screens the free sensor parameters (:func:`screen`), computes their
1-sigma (:func:`uncertainty`), holds the ones the flight cannot determine at nominal and
refits, until the free set settles; the one exception is the *effective bias*
(:func:`_effective_biases`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from fprlog.calibrate.options import CalibrationOptions
from fprlog.errors import InsufficientDataError
from fprlog.model.joint import JointProblem, RobustFit, robust_fit
from fprlog.model.parameters import GPS_LEVER_PARAMS
from fprlog.model.problem import IMU_REPLAYS
from fprlog.imu_noise import MeasuredImuNoise, error_model_sigma
from fprlog.model.uncertainty import ErrorModel, identifiability
from fprlog.noise import white_noise_sigma
from fprlog.prepare import PreparedFlight

__all__ = ["identify", "screen", "uncertainty", "imu_noise_sigma", "assess_nuisance",
           "nuisance_entry", "Assessment",
           "REL_SIGMA_MAX",
           "EFFECTIVE_NOTE"]

#: rounds of screening and refitting :func:`identify` takes at most (one of them for the GPS
#: lever arm's axes, decided before the sensor parameters)
_ROUNDS = 5
#: a sensor parameter is identifiable when its 1-sigma is at most this fraction of its range
REL_SIGMA_MAX = 0.1
#: the parts of a reported 1-sigma (:func:`uncertainty`), as the reasons name them
_SIGMA_PARTS = {"sigma_output_noise": "the output errors", "sigma_imu_noise": "the IMU noise",
                "sigma_held": "the held parameters' ranges"}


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
    from fprlog.model.joint import common_system

    names = [n for n in problem.common if n in set(params)]
    J, r, slices, local = common_system(problem, x, keep=names)
    scale = problem.scale[[problem.param_names.index(n) for n in names]]
    ident = identifiability(J, r, names, scale, slices, rel_sigma_max=rel_sigma_max,
                            local=local)
    return ({n: bool(v) for n, v in zip(names, ident.identifiable)}, dict(ident.reasons),
            ident.condition_number)


def uncertainty(problem: JointProblem, x: np.ndarray, imu_sigma: tuple[np.ndarray, np.ndarray],
                *, held: Sequence[str] = (), held_sigma: dict[str, float] | None = None,
                replays: int = IMU_REPLAYS, seed: int = 0,
                errors: ErrorModel | None = None
                ) -> tuple[dict[str, dict[str, float]], list, np.ndarray]:
    """1-sigma of every free common parameter: output errors, IMU noise and held parameters.

    :func:`fprlog.model.joint.joint_covariance` with the error model of
    :meth:`fprlog.model.joint.JointProblem.error_model` (see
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

    ``errors``: the problem's error model (:meth:`fprlog.model.joint.JointProblem.error_model`,
    which can reuse the replays of an earlier round); default: new replays.

    Returns
    -------
    (dict, list of MarkovLevel, ndarray)
        name -> {"sigma", "sigma_output_noise", "sigma_imu_noise", "sigma_held",
        "sigma_held_same_axis"} (SI); the last is the part of ``sigma_held`` due to held
        parameters of the parameter's own sensor axis (a z gain for a z bias). Then the
        level found for each slow output error. Then the covariance of the common
        parameters (``problem.common`` order: output errors and IMU noise, plus the held
        parameters' variance on the diagonal).
    """
    from fprlog.model.joint import joint_covariance

    names = list(problem.common)
    cov = joint_covariance(problem, x, names, imu_sigma=np.concatenate(imu_sigma),
                           replays=replays, seed=seed,
                           errors=True if errors is None else errors)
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


def assess_nuisance(problem: JointProblem, x: np.ndarray, assessment: "Assessment",
                    names: Sequence[str], *, rel_sigma_max: float = REL_SIGMA_MAX) -> None:
    """Identifiability of parameters that stay free whatever the answer (the air-data
    sensor's gains and biases), into ``assessment.identifiable`` and ``.reasons``.

    The rule is the sensor parameters' (:func:`screen`, then the 1-sigma of
    :func:`uncertainty` at most ``rel_sigma_max`` x the range), but nothing is held: an
    airspeed sensor's pressure scale held at 1 while the sensor reads 8 % high would put
    that error into the wind, the trajectory and the IMU estimates (on a 130 s simulated
    plane flight, 19 m of east position misfit), whereas left free it only widens its own
    sigma.
    """
    names = [n for n in names if n in problem.common]
    if not names:
        return
    good, why, _ = screen(problem, x, names, rel_sigma_max=rel_sigma_max)
    scale = dict(zip(problem.param_names, problem.scale))
    for n in names:
        s = assessment.sigma.get(n, {}).get("sigma")
        if good.get(n) and s is not None and s > rel_sigma_max * scale[n]:
            good[n] = False
            why[n] = (f"1-sigma is {s / scale[n]:.2g} x its range (limit {rel_sigma_max:g}): "
                      f"estimated, not determined by this flight")
        elif not good.get(n):
            why[n] = why.get(n, "not identifiable") + ": estimated, not determined by this flight"
        assessment.identifiable[n] = bool(good.get(n))
        if not good.get(n):
            assessment.reasons[n] = why[n]


def nuisance_entry(name: str, value: float, sigma: float, problem: JointProblem,
                   unit: str) -> dict[str, Any]:
    """A free nuisance parameter's report entry: identifiable by the sensor parameters' rule
    (its 1-sigma at most :data:`REL_SIGMA_MAX` x its range), else no sigma and the reason.
    It is estimated either way (never held); its uncertainty is in the sensor parameters'
    sigmas. ``unit``: the parameter's SI unit (the GPS time offset is shown in ms)."""
    entry: dict[str, Any] = {"value": value, "sigma": sigma, "unit": unit, "identifiable": True}
    scale = dict(zip(problem.param_names, problem.scale)).get(name)
    if scale and not sigma <= REL_SIGMA_MAX * float(scale):
        f, u = (1000.0, "ms") if name == "gps_time_offset" else (1.0, unit)
        entry.update(sigma=None, identifiable=False, reason=(
            f"1-sigma {sigma * f:.3g} {u} is {sigma / float(scale):.2g} x its range "
            f"(+-{float(scale) * f:.3g} {u}; limit {REL_SIGMA_MAX:g}): estimated, not "
            f"determined by this flight"))
    return entry


def _consider_parts(problem: JointProblem, x: np.ndarray, names: list[str],
                    held: list[str], held_sigma: dict[str, float]) -> np.ndarray:
    """Variance of each of ``names`` (rows) due to each held parameter (columns): prior
    sigma range / sqrt(3), or ``held_sigma``."""
    if not held:
        return np.zeros((len(names), 0))
    from fprlog.model.joint import common_system

    wide = problem.with_common(list(problem.common) + held, {})
    xw = np.concatenate([x[:problem.n_common], wide.x_nominal[problem.n_common:
                                                              problem.n_common + len(held)],
                         x[problem.n_common:]])
    # the consider sensitivity of the common parameters, locals eliminated (Schur)
    J, _, _, _ = common_system(wide, xw)
    h = np.array([n in set(held) for n in wide.common])
    Jf, Jh = J[:, ~h], J[:, h]
    norms = np.linalg.norm(Jf, axis=0)
    norms[norms == 0] = 1.0
    Jn = Jf / norms
    K = -(np.linalg.pinv(Jn.T @ Jn, rcond=1e-12, hermitian=True) @ (Jn.T @ Jh)) / norms[:, None]
    free_names = [n for n in wide.common if n not in set(held)]
    rows = [free_names.index(n) for n in names]
    held_names = [n for n in wide.common if n in set(held)]
    scale = dict(zip(wide.param_names, wide.scale))
    prior = np.array([held_sigma.get(n, scale[n] / np.sqrt(3.0)) for n in held_names]) ** 2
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
    covariance : ndarray (n_common, n_common) or None
        Of the final problem's common parameters (:func:`uncertainty`).
    sources : dict of str -> str
        What determined each sensor parameter whose estimate is not the flight's alone:
        ``"flight and rest windows"`` or ``"rest windows"`` (:func:`_use_rest`).
    crlb : dict of str -> float
        Cramer-Rao bound of each free common parameter under the full error model
        (:mod:`fprlog.calibrate.efficient`); empty until it is computed.
    estimator : str
        ``"output-error"`` or ``"gls"`` (:data:`fprlog.model.whitening.ESTIMATORS`).
    imu_sigma : ndarray (6,) or None
        The IMU white-noise sigma per sample the error model used (gyro rad/s, accel
        m/s^2; :func:`imu_noise_sigma`), ``imu_sigma_source`` where each came from and
        ``imu_sigma_flight`` the flight's own high-frequency level.
    """

    identifiable: dict[str, bool]
    reasons: dict[str, str]
    sigma: dict[str, dict[str, float]]
    condition_number: float
    error_levels: list = field(default_factory=list)
    effective: list[str] = field(default_factory=list)
    covariance: np.ndarray | None = None
    sources: dict[str, str] = field(default_factory=dict)
    crlb: dict[str, float] = field(default_factory=dict)
    estimator: str = "output-error"
    imu_sigma: np.ndarray | None = None
    imu_sigma_source: list[str] = field(default_factory=list)
    imu_sigma_flight: np.ndarray | None = None


def imu_noise_sigma(prep: PreparedFlight, measured: MeasuredImuNoise | None = None
                    ) -> tuple[tuple[np.ndarray, np.ndarray], list[str], np.ndarray]:
    """The IMU noise of the error model: the flight's white-noise level
    (:func:`fprlog.noise.white_noise_sigma`, second differences of the model's IMU samples),
    replaced per axis by the rest windows' measured random walk where they are long
    enough (:func:`fprlog.imu_noise.error_model_sigma`). Returns ((gyro, accel), source
    per axis, the flight's level (6,))."""
    assumed = np.concatenate([white_noise_sigma(prep.gyro), white_noise_sigma(prep.accel)])
    rate_hz = 1.0 / float(np.median(np.diff(prep.t_imu)))
    sigma, source = error_model_sigma(measured, assumed, rate_hz)
    return (sigma[:3], sigma[3:]), source, assumed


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


def identify(problem: JointProblem, x: np.ndarray, fit: RobustFit, params: Sequence[str],
              prep: PreparedFlight, method: str, mopts: dict, o: CalibrationOptions,
              path: str, *, imu_noise: MeasuredImuNoise | None = None
              ) -> tuple[JointProblem, np.ndarray, Assessment]:
    """Screen, hold the non-identifiable at nominal, refit, until the free set is stable.

    Parameters
    ----------
    problem, x, fit : JointProblem, ndarray, RobustFit
        The fitted joint problem; ``fit`` gathers the refits' results and counts.
    params : sequence of str
        The sensor parameters asked for.
    prep : PreparedFlight
        For the IMU's white-noise level and mean specific force.
    method, mopts : str, dict
        The optimizer and its options, for the refits.
    o : CalibrationOptions
        For the seed.
    path : str
        The log, named in the error.
    imu_noise : MeasuredImuNoise, optional
        The rest windows' measured IMU noise (:func:`imu_noise_sigma`).

    Returns
    -------
    (JointProblem, ndarray, Assessment)
        The problem with the held parameters fixed, its estimate, and the assessment.

    Raises
    ------
    InsufficientDataError
        No parameter asked for is identifiable, or the set does not settle in 5 rounds.
    """
    imu_sigma, imu_source, imu_flight = imu_noise_sigma(prep, imu_noise)
    scale = dict(zip(problem.param_names, problem.scale))
    nominal = dict(zip(problem.param_names, problem.x_nominal))
    ok = {n: True for n in params}
    reasons: dict[str, str] = {}
    effective: set[str] = set()
    mean_force = {f"accel_bias_{a}": float(np.mean(prep.accel[:, i])) for i, a in enumerate("xyz")}
    rounds_left = _ROUNDS
    for _ in range(_ROUNDS):
        errors = problem.error_model(x, imu_sigma=np.concatenate(imu_sigma), seed=o.seed,
                                     reuse=True)
        good, why, cond = screen(problem, x, params)
        sig, levels, cov = uncertainty(problem, x, imu_sigma, seed=o.seed,
                                       held=[n for n in params if not ok[n]
                                             and n not in effective], errors=errors)
        for n in good:
            if good[n] and _held_for_sigma(sig[n]) > REL_SIGMA_MAX * scale[n]:
                good[n] = False
                shares = {k: sig[n][k] for k in _SIGMA_PARTS}
                shares["sigma_held"] = sig[n]["sigma_held_same_axis"]
                part = max(shares, key=shares.get)
                why[n] = (f"1-sigma (mostly {_SIGMA_PARTS[part]}) is "
                          f"{_held_for_sigma(sig[n]) / scale[n]:.2g} x its range "
                          f"(limit {REL_SIGMA_MAX:g})")
        held = {n: nominal[n] for n, v in good.items() if not v and n not in effective}
        lever = {n: v for n, v in held.items() if n in GPS_LEVER_PARAMS}
        if lever and len(lever) < len(held) and rounds_left > 1:
            # the GPS lever arm's undetermined axes first: free, they widen the sensor
            # parameters' sigmas (the down axis the z accelerometer's gain), which are then
            # decided again without them
            held = lever
        rounds_left -= 1
        for n in held:
            ok[n], reasons[n] = False, why.get(n, "not identifiable")
        for n in _effective_biases(held, ok, mean_force, prep.gravity):
            del held[n]
            effective.add(n)
            reasons[n] += EFFECTIVE_NOTE
        if not held:
            return problem, x, Assessment(ok, reasons, sig, cond, levels, sorted(effective),
                                          cov, imu_sigma=np.concatenate(imu_sigma),
                                          imu_sigma_source=imu_source,
                                          imu_sigma_flight=imu_flight)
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
    raise InsufficientDataError(f"the identifiable parameter set did not settle in {_ROUNDS} "
                                "rounds", path)
