"""The coloured-noise bound of every free parameter, and the efficient (GLS) estimate.

After :func:`fprlog.calibrate.identify.identify` has settled the free set, the error
model of the output-error estimate becomes the residuals' covariance
(:func:`fprlog.model.whitening.noise_model`). Its Cramer-Rao bound is reported for
either estimator (``crlb`` beside ``sigma``); with ``--estimator gls`` the estimate is
refitted by generalised least squares (:class:`fprlog.model.whitening.GLSProblem`,
the same optimizer) and its sigmas are the GLS step's under the error model
(:func:`fprlog.model.whitening.gls_covariance`) plus the held parameters' share, their
consider sensitivity taken through the same whitening (:func:`gls_consider`).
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

__all__ = ["efficient_estimate", "gls_consider", "gls_refit", "CRLB_MAX_BYTES"]

_logger = logging.getLogger(__name__)

#: the bound beside an output-error estimate is skipped when its dense whitened Jacobian
#: (used rows x every parameter, 8 bytes each) would pass this: it grows with the square
#: of the flight's length, and its Gram matrix with the cube (a 60-minute 100 Hz tlog:
#: 2.7 GB, 108 s instead of 39 s; benchmarks/results/bench_scaling_tlog_crlb.md)
CRLB_MAX_BYTES = 512 * 2 ** 20


def gls_consider(problem: JointProblem, x: np.ndarray, whitener, held: list[str],
                 held_sigma: dict[str, float] | None = None) -> np.ndarray:
    """Variance of each common parameter (rows) due to each held parameter (columns) for
    the GLS estimate: ``K = -(J_w^T J_w)^-1 J_w^T J_w,h`` (the whitened consider
    sensitivity, Maine & Iliff 1986 sec. 5.3) times the held parameter's prior variance
    (its range / sqrt(3), as :mod:`fprlog.calibrate.identify` takes it, or its 1-sigma
    in ``held_sigma``, SI, for one held at a measured value such as a rest window's)."""
    if not held:
        return np.zeros((problem.n_common, 0))
    nc = problem.n_common
    wide = problem.with_common(list(problem.common) + list(held), {})
    at = np.array([problem.fixed.get(n, v) for n, v in zip(held, wide.x_nominal[nc:nc + len(held)])],
                  float)
    xw = np.concatenate([x[:nc], at, x[nc:]])
    _, J = wide.raw_residuals_and_blocks(xw)
    use, _ = wide.used_rows()
    Jw = whitener.apply(J.scale_rows(wide.row_weight).take_rows(use).toarray(), overwrite=True)
    h = np.zeros(wide.n_params, bool)
    h[nc:nc + len(held)] = True
    Jf, Jh = Jw[:, ~h], Jw[:, h]
    norms = np.linalg.norm(Jf, axis=0)
    norms[norms == 0] = 1.0
    Jn = Jf / norms
    K = -(np.linalg.pinv(Jn.T @ Jn, rcond=1e-12, hermitian=True) @ (Jn.T @ Jh)) / norms[:, None]
    prior = wide.scale[nc:nc + len(held)] ** 2 / 3.0
    for k, n in enumerate(held):
        if held_sigma and n in held_sigma:
            prior[k] = held_sigma[n] ** 2
    return K[:nc] ** 2 * prior[None, :]


def _noise_model(problem: JointProblem, x: np.ndarray, a: Assessment, prep: PreparedFlight,
                 o: CalibrationOptions):
    """The whitener at ``x`` (:func:`fprlog.model.whitening.noise_model`) under the IMU
    noise the assessment used: the error model's replays reused, the INS error state driven
    by the same per-axis sigma. Returns the whitener and the error model."""
    imu_sigma = (np.asarray(a.imu_sigma, float) if getattr(a, "imu_sigma", None) is not None
                 else np.concatenate([white_noise_sigma(prep.gyro), white_noise_sigma(prep.accel)]))
    errors = problem.error_model(x, imu_sigma=imu_sigma, seed=o.seed, reuse=True)
    return noise_model(problem, x, errors, imu_sigma=imu_sigma, seed=o.seed), errors


def _gls_minimize(gls: GLSProblem, x: np.ndarray, method: str, mopts: dict,
                  o: CalibrationOptions) -> np.ndarray:
    """The GLS minimum from ``x`` (``x`` itself if the optimizer does not lower the cost)."""
    from fprlog.optimizers import minimize

    res = minimize(gls, x, method=method, rng=o.seed, options=mopts)
    if gls.cost(res.x) < gls.cost(x):
        return np.asarray(res.x, float)
    _logger.warning("GLS fit did not lower its cost (%s): output-error estimate kept",
                    res.message)
    return x


def gls_refit(problem: JointProblem, x: np.ndarray, a: Assessment, prep: PreparedFlight,
              method: str, mopts: dict, o: CalibrationOptions) -> np.ndarray:
    """``problem`` refitted by the selected estimator's cost from ``x`` (an output-error fit).

    For ``o.estimator == "gls"`` the GLS minimum under the error model at ``x``
    (:func:`fprlog.model.whitening.noise_model`); for output error ``x`` unchanged. Used
    where a step after the estimate refits with some parameters held (the rest windows'
    update, :func:`fprlog.calibrate.references.use_rest`), so that the estimate stays the
    selected estimator's.
    """
    if o.estimator != "gls":
        return x
    whitener, _ = _noise_model(problem, x, a, prep, o)
    return _gls_minimize(GLSProblem(problem, whitener), x, method, mopts, o)


def efficient_estimate(problem: JointProblem, x: np.ndarray, a: Assessment,
                       prep: PreparedFlight, method: str, mopts: dict,
                       o: CalibrationOptions, held_sigma: dict[str, float] | None = None
                       ) -> tuple[np.ndarray, Assessment]:
    """The bound into ``a.crlb``; with ``o.estimator == "gls"`` the GLS estimate and sigmas.

    Parameters
    ----------
    held_sigma : dict, optional
        Parameters held at a measured value (not nominal), name -> 1-sigma (SI): they
        enter the consider part with it (:func:`gls_consider`).

    Returns
    -------
    (ndarray, Assessment)
        The estimate (the GLS one, or ``x`` unchanged) and the assessment updated in
        place (``crlb``, ``estimator``; for GLS ``sigma`` and ``covariance``).
    """
    a.estimator = o.estimator
    size = int(problem.used_rows()[0].sum()) * problem.n_params * 8
    if o.estimator != "gls" and size > CRLB_MAX_BYTES:
        _logger.warning("Cramer-Rao bound not computed: its whitened Jacobian would take "
                        "%.1f GB (limit %.1f GB; --estimator gls computes it)", size / 2 ** 30,
                        CRLB_MAX_BYTES / 2 ** 30)
        return x, a
    try:
        whitener, errors = _noise_model(problem, x, a, prep, o)
    except (ValueError, np.linalg.LinAlgError) as exc:
        if o.estimator == "gls":
            raise
        # the bound is a figure beside the output-error estimate, not needed for it
        _logger.warning("Cramer-Rao bound not computed: %s", exc)
        return x, a
    gls = GLSProblem(problem, whitener)
    if o.estimator == "gls":
        x = _gls_minimize(gls, x, method, mopts, o)
    _, Jw = gls.residuals_and_jacobian(x)
    nc = problem.n_common
    bound = crlb(Jw, np.arange(nc))
    a.crlb = {n: float(b) for n, b in zip(problem.common, bound)}
    if o.estimator != "gls":
        return x, a
    parts = gls_covariance(Jw, whitener, errors, seed=o.seed)
    c_out = np.diag(parts["output"])[:nc]
    c_imu = np.diag(parts["process"])[:nc]
    full = (parts["output"] + parts["process"])[:nc, :nc]
    held = [n for n, ok in a.identifiable.items()
            if not ok and n not in a.effective and n not in problem.common]
    held += [n for n in (held_sigma or {}) if n not in held and n not in problem.common]
    c_held = gls_consider(problem, x, whitener, held, held_sigma).sum(axis=1)
    for i, n in enumerate(problem.common):
        s = a.sigma.get(n)
        if s is None:
            continue
        full[i, i] += c_held[i]
        a.sigma[n] = {**s, "sigma": float(np.sqrt(c_out[i] + c_imu[i] + c_held[i])),
                      "sigma_output_noise": float(np.sqrt(max(c_out[i], 0.0))),
                      "sigma_imu_noise": float(np.sqrt(max(c_imu[i], 0.0))),
                      "sigma_held": float(np.sqrt(max(c_held[i], 0.0)))}
    a.covariance = full
    return x, a
