"""The coloured-noise bound of every free parameter, and the efficient (GLS) estimate.

After :func:`fprlog.calibrate.identify.identify` has settled the free set, the error
model of the output-error estimate becomes the residuals' covariance
(:func:`fprlog.model.whitening.noise_model`). Its Cramer-Rao bound is reported for
either estimator (``crlb`` beside ``sigma``); with ``--estimator gls`` the estimate is
refitted by generalised least squares (:class:`fprlog.model.whitening.GLSProblem`,
the same optimizer) and its sigmas are the GLS step's under the error model
(:func:`fprlog.model.whitening.gls_covariance`), the held parameters' share kept from
the output-error assessment.
"""

from __future__ import annotations

import logging

import numpy as np

from fprlog.calibrate.identify import Assessment
from fprlog.calibrate.options import CalibrationOptions
from fprlog.model.joint import JointProblem
from fprlog.model.whitening import GLSProblem, crlb, gls_covariance, noise_model
from fprlog.noise import white_noise_sigma
from fprlog.prepare import PreparedFlight

__all__ = ["efficient_estimate"]

_logger = logging.getLogger(__name__)


def efficient_estimate(problem: JointProblem, x: np.ndarray, a: Assessment,
                       prep: PreparedFlight, method: str, mopts: dict,
                       o: CalibrationOptions) -> tuple[np.ndarray, Assessment]:
    """The bound into ``a.crlb``; with ``o.estimator == "gls"`` the GLS estimate and sigmas.

    Returns
    -------
    (ndarray, Assessment)
        The estimate (the GLS one, or ``x`` unchanged) and the assessment updated in
        place (``crlb``, ``estimator``; for GLS ``sigma`` and ``covariance``).
    """
    from fprlog.optimizers import minimize

    imu_sigma = np.concatenate([white_noise_sigma(prep.gyro), white_noise_sigma(prep.accel)])
    errors = problem.error_model(x, imu_sigma=imu_sigma, seed=o.seed, reuse=True)
    whitener = noise_model(problem, x, errors, seed=o.seed)
    gls = GLSProblem(problem, whitener)
    if o.estimator == "gls":
        res = minimize(gls, x, method=method, rng=o.seed, options=mopts)
        if gls.cost(res.x) < gls.cost(x):
            x = np.asarray(res.x, float)
        else:
            _logger.warning("GLS fit did not lower its cost (%s): output-error estimate kept",
                            res.message)
    _, Jw = gls.residuals_and_jacobian(x)
    nc = problem.n_common
    bound = crlb(Jw, np.arange(nc))
    a.crlb = {n: float(b) for n, b in zip(problem.common, bound)}
    a.estimator = o.estimator
    if o.estimator != "gls":
        return x, a
    parts = gls_covariance(Jw, whitener, errors, seed=o.seed)
    c_out = np.diag(parts["output"])[:nc]
    c_imu = np.diag(parts["process"])[:nc]
    full = (parts["output"] + parts["process"])[:nc, :nc]
    for i, n in enumerate(problem.common):
        s = a.sigma.get(n)
        if s is None:
            continue
        held = float(s.get("sigma_held", 0.0))
        full[i, i] += held * held
        a.sigma[n] = {**s, "sigma": float(np.sqrt(c_out[i] + c_imu[i] + held * held)),
                      "sigma_output_noise": float(np.sqrt(max(c_out[i], 0.0))),
                      "sigma_imu_noise": float(np.sqrt(max(c_imu[i], 0.0)))}
    a.covariance = full
    return x, a
