"""Fitting an OutputErrorProblem with identifiability screening and honest sigmas.

:func:`fit_identifiable` is the procedure the ``calibrate`` command calls:

1. fit every free parameter (bounded Gauss-Newton / trust region with the exact
   Jacobian, :func:`least_squares_fit`, or any optimizer passed in);
2. re-estimate each output's noise level from the residuals
   (:meth:`OutputErrorProblem.reweight`) and refit: the relaxation of
   output-error practice between the noise covariance and the parameters
   (Maine & Iliff, NASA RP-1168, 1986, sec. 5.4);
3. screen identifiability on the honest covariance
   (:func:`fprlog.model.uncertainty.identifiability` with the problem's
   :meth:`~OutputErrorProblem.error_model`: IMU process noise, slow attitude and
   GPS errors); parameters the data cannot determine are held at their nominal
   values and the fit is repeated without them, until the free set is stable;
4. report the covariance (error model plus the white noise left in the
   residuals, or Morelli & Klein's residual-colour correction with
   ``errors=False``; the white-noise version beside it) of the identifiable
   parameters.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.optimize import least_squares

from fprlog.model.problem import OutputErrorProblem, _compress_slices
from fprlog.model.uncertainty import Covariance, Identifiability, identifiability
from fprlog.threads import single_blas_thread

__all__ = ["FitResult", "least_squares_fit", "gauss_newton", "fit_identifiable"]

log = logging.getLogger(__name__)

Minimizer = Callable[[OutputErrorProblem, np.ndarray], np.ndarray]


@dataclass
class FitResult:
    """An estimate with its uncertainty and identifiability.

    Attributes
    ----------
    values : dict of str -> float
        Every originally free parameter: its estimate, or its nominal value when
        not identifiable.
    sigma, sigma_white : dict of str -> float
        1-sigma (honest: error model or coloured-residual corrected; and
        white-noise) of the identifiable parameters; NaN for the others.
    identifiable : dict of str -> bool
    reasons : dict of str -> str
        Why each non-identifiable parameter was fixed.
    covariance : Covariance
        Of the final free set (in ``problem.param_names`` order).
    screening : Identifiability
        The screening on the first full fit.
    problem : OutputErrorProblem
        The final problem (free set = identifiable parameters), reweighted.
    x : ndarray
        Final estimate of ``problem.param_names``.
    cost : float
        Final cost (0.5 * sum of squared weighted residuals).
    nfev : int
        Model simulations used in total.
    rounds : int
        Fits performed.
    """

    values: dict[str, float]
    sigma: dict[str, float]
    sigma_white: dict[str, float]
    identifiable: dict[str, bool]
    reasons: dict[str, str]
    covariance: Covariance
    screening: Identifiability
    problem: OutputErrorProblem
    x: np.ndarray
    cost: float
    nfev: int
    rounds: int
    history: list[dict] = field(default_factory=list)


def least_squares_fit(problem: OutputErrorProblem, x0: np.ndarray, *, max_nfev: int = 50,
                      xtol: float = 1e-12, ftol: float = 1e-12) -> np.ndarray:
    """Bounded nonlinear least squares with the problem's exact Jacobian.

    ``scipy.optimize.least_squares`` (trust-region reflective, Branch, Coleman &
    Li 1999) with ``x_scale`` the parameters' instrument ranges.

    Parameters
    ----------
    problem : OutputErrorProblem
    x0 : ndarray (n,)
        Start (clipped into the bounds).
    max_nfev : int
        Iteration budget (residual evaluations).

    Returns
    -------
    ndarray (n,)
    """
    lo, hi = problem.bounds
    x0 = np.clip(np.asarray(x0, float), lo, hi)
    if problem.n_params == 0:
        return x0
    with single_blas_thread():
        res = least_squares(problem.residuals, x0, jac=problem.jacobian, bounds=(lo, hi),
                            x_scale=problem.scale, method="trf", max_nfev=max_nfev, xtol=xtol,
                            ftol=ftol, gtol=1e-12)
    return res.x


def gauss_newton(problem: OutputErrorProblem, x0: np.ndarray, *, iterations: int = 10,
                 tol: float = 1e-13) -> np.ndarray:
    """Plain Gauss-Newton with the exact Jacobian, steps by least squares (SVD), no bounds.

    Parameters
    ----------
    problem : OutputErrorProblem
    x0 : ndarray (n,)
    iterations : int
        At most this many steps.
    tol : float
        Stop when the step is below ``tol`` times the parameter scales.

    Returns
    -------
    ndarray (n,)
    """
    x = np.asarray(x0, float).copy()
    for _ in range(iterations):
        r, J = problem.residuals_and_jacobian(x)
        step = np.linalg.lstsq(J * problem.scale, -r, rcond=None)[0] * problem.scale
        x = x + step
        if np.all(np.abs(step) <= tol * problem.scale):
            break
    return x


def fit_identifiable(problem: OutputErrorProblem, x0: np.ndarray | None = None, *,
                     minimize: Minimizer | None = None, reweight: bool = True,
                     colored: bool = True, rel_sigma_max: float = 0.25, corr_max: float = 0.999,
                     max_rounds: int = 4, errors: bool | dict = True) -> FitResult:
    """Fit, hold non-identifiable parameters at nominal, refit; report honest sigmas.

    Parameters
    ----------
    problem : OutputErrorProblem
        Its free parameters are the candidates. It is not modified (a copy is
        reweighted).
    x0 : ndarray, optional
        Start; default the nominal values.
    minimize : callable, optional
        ``(problem, x0) -> x``; default :func:`least_squares_fit`.
    reweight : bool
        Re-estimate the output noise levels from the first fit's residuals and refit.
    colored : bool
        Coloured-residual covariance (else white).
    rel_sigma_max, corr_max : float
        Identifiability thresholds (:func:`fprlog.model.uncertainty.identifiability`).
    max_rounds : int
        Screen-and-refit rounds at most.
    errors : bool or dict
        Use the problem's :meth:`~OutputErrorProblem.error_model` (a dict gives its
        keyword arguments) for screening and sigmas; False: residual colour only.

    Returns
    -------
    FitResult
    """
    # numba's parallel kernel and a multi-threaded BLAS busy-wait against each other
    # on few cores (a 5x slowdown measured on 2 cores): the small BLAS calls here
    # gain nothing from threads
    with single_blas_thread():
        return _fit_identifiable(problem, x0, minimize or least_squares_fit, reweight, colored,
                                 rel_sigma_max, corr_max, max_rounds, errors)


def _fit_identifiable(problem, x0, minimize, reweight, colored, rel_sigma_max, corr_max,
                      max_rounds, errors) -> FitResult:
    model_kw = errors if isinstance(errors, dict) else {}
    use_model = colored and errors is not False
    names0 = list(problem.param_names)
    nominal0 = dict(zip(names0, problem.x_nominal))
    x = problem.x_nominal.copy() if x0 is None else np.asarray(x0, float).copy()
    prob = problem.with_free(names0)
    prob._wts = problem._wts.copy()
    nfev, rounds = 0, 0
    history = []
    x = minimize(prob, x)
    rounds += 1
    if reweight:
        prob.reweight(x)
        x = minimize(prob, x)
        rounds += 1
    nfev += prob.nfev
    reasons: dict[str, str] = {}
    screening = None
    # the replays' residual response does not depend on which parameters are free:
    # one model serves every screening round
    model = prob.error_model(x, **model_kw) if use_model else None
    rounds_screened = rounds
    for _ in range(max_rounds):
        r, J = prob.residuals_and_jacobian(x)
        v = prob.valid
        ident = identifiability(J[v], r[v], prob.param_names, prob.scale,
                                _compress_slices(prob.output_slices, v),
                                rel_sigma_max=rel_sigma_max, corr_max=corr_max, colored=colored,
                                errors=model)
        screening = screening or ident
        history.append({"free": list(prob.param_names), "reasons": dict(ident.reasons)})
        if ident.identifiable.all():
            break
        reasons.update(ident.reasons)
        keep = [n for n, ok in zip(prob.param_names, ident.identifiable) if ok]
        log.info("not identifiable, held at nominal: %s", ", ".join(sorted(ident.reasons)))
        current = dict(zip(prob.param_names, x))
        wts = prob._wts
        nfev += prob.nfev
        prob = prob.with_free(keep, {n: nominal0[n] for n in prob.param_names if n not in keep})
        prob._wts = wts
        x = minimize(prob, np.array([current[n] for n in keep]))
        rounds += 1
    if use_model and rounds > rounds_screened:
        model = prob.error_model(x, **model_kw)   # at the final estimate
    nfev += prob.nfev
    cov = prob.covariance(x, colored=colored, errors=model if use_model else False)
    est = dict(zip(prob.param_names, x))
    sig = dict(zip(prob.param_names, cov.sigma))
    sigw = dict(zip(prob.param_names, cov.sigma_white))
    values = {n: float(est.get(n, nominal0[n])) for n in names0}
    return FitResult(values=values,
                     sigma={n: float(sig.get(n, np.nan)) for n in names0},
                     sigma_white={n: float(sigw.get(n, np.nan)) for n in names0},
                     identifiable={n: n in est for n in names0}, reasons=reasons,
                     covariance=cov, screening=screening, problem=prob, x=x,
                     cost=prob.cost(x), nfev=nfev + 1, rounds=rounds, history=history)
