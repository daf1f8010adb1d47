"""The references beside the estimate: the rest windows (and their update of it) and the
UKF baseline. The onboard EKF's summary is :func:`fprlog.onboard.onboard_summary`."""

from __future__ import annotations

import logging
from typing import Any, Callable, Sequence

import numpy as np

from fprlog.calibrate.efficient import efficient_estimate, gls_refit
from fprlog.calibrate.identify import REL_SIGMA_MAX, Assessment, imu_noise_sigma, uncertainty
from fprlog.calibrate.options import CalibrationOptions
from fprlog.model.joint import JointProblem, RobustFit, robust_fit
from fprlog.model.parameters import RANGE_PRESETS
from fprlog.prepare import PreparedFlight
from fprlog.rest import RestReference
from fprlog.rest_fusion import RestFusion, fuse_rest, stability_sigma

__all__ = ["use_rest", "run_ukf_baseline"]

_logger = logging.getLogger(__name__)


def use_rest(problem: JointProblem, x: np.ndarray, a: Assessment, rest: RestReference,
              flight: tuple[float, float], fit: RobustFit, prep: PreparedFlight, method: str,
              mopts: dict, o: CalibrationOptions
              ) -> tuple[JointProblem, np.ndarray, Assessment, RestFusion]:
    """The rest windows in the estimate (:mod:`fprlog.rest_fusion`).

    A gyro bias the flight alone could not identify is held at the rest windows' value
    instead of nominal, with their 1-sigma (and the ground-to-flight stability), and the
    fit is repeated; the free gyro biases, and everything correlated with them, are then
    updated with the windows' readings. Both refits are by the selected estimator
    (``o.estimator``): an output-error robust fit, then for GLS the GLS minimum from it
    (:func:`fprlog.calibrate.efficient.gls_refit`), whose sigmas (with the rest-held biases
    in the consider part at their windows' 1-sigma) replace the output-error ones.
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
        imu_sigma = ((a.imu_sigma[:3], a.imu_sigma[3:]) if a.imu_sigma is not None
                     else imu_noise_sigma(prep)[0])
        # the held ones: not identifiable and not free (an air-data nuisance such as the
        # pitot's pressure scale may be undetermined yet free)
        held = [n for n, ok in a.identifiable.items()
                if not ok and n not in a.effective and n not in problem.common]
        errors = problem.error_model(x, imu_sigma=np.concatenate(imu_sigma), seed=o.seed,
                                     reuse=True)
        sig, levels, cov = uncertainty(problem, x, imu_sigma, seed=o.seed, held=held,
                                       held_sigma=held_sigma, errors=errors)
        for n, s in held_sigma.items():
            sig[n] = {"sigma": s, "sigma_output_noise": 0.0, "sigma_imu_noise": 0.0,
                      "sigma_held": 0.0, "sigma_held_same_axis": 0.0, "sigma_rest": s}
            a.identifiable[n] = True
            a.sources[n] = "rest windows"
            a.reasons[n] = ("from the rest windows alone; the flight could not give it: "
                            + a.reasons.get(n, ""))
        a.sigma, a.error_levels, a.covariance = sig, levels, cov
        if o.estimator == "gls":
            x, a = efficient_estimate(problem, x, a, prep, method, mopts, o,
                                      held_sigma=held_sigma)
    nc = problem.n_common
    fusion = fuse_rest(problem.common, x[:nc], a.covariance, rest, flight=flight,
                       stability=stab, drift=o.bias_drift,
                       bias_scale=RANGE_PRESETS[problem.ranges].half_width("gyro_bias_x"),
                       rel_sigma_max=REL_SIGMA_MAX)
    sd = np.sqrt(np.clip(np.diag(fusion.cov), 0.0, None))
    for n, s_new in zip(problem.common, sd):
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
    fixed = {n: float(fusion.x[problem.common.index(n)]) for n in fusion.used}
    keep = [i for i, n in enumerate(problem.param_names) if n not in fixed]
    held_problem = problem.with_common([c for c in problem.common if c not in fixed], fixed)
    refit = robust_fit(held_problem, x[keep], method=method, rng=o.seed, options=mopts,
                       rounds=0)
    fit.results += refit.results
    fit.nfev += refit.nfev
    x_held = gls_refit(held_problem, refit.x, a, prep, method, mopts, o)
    keep_c = [i for i, n in enumerate(problem.common) if n not in fixed]
    a.covariance = fusion.cov[np.ix_(keep_c, keep_c)]
    return held_problem, x_held, a, fusion


def run_ukf_baseline(prep: PreparedFlight, used: list, params: Sequence[str], max_s: float,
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
