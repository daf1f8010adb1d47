"""Parameter covariance and identifiability for output-error estimates.

Output-error residuals of a flight are rarely white: model error, GPS wander and
the integrated IMU noise make them coloured, and the textbook covariance
``(J^T W J)^-1`` then understates the error several-fold. Flight-test practice
(Morelli & Klein, "Accuracy of aircraft dynamic model parameter estimates from
flight test data", J. Guidance, Control, and Dynamics 20(1), 1997; Klein &
Morelli, *Aircraft System Identification*, AIAA 2006, sec. 6.6 eq. 6.55) uses the
sandwich form with the residual autocorrelation instead:

    Cov = A^-1 [ sum_g sum_i sum_j S_gi R_g(i - j) S_gj^T ] A^-1,   A = J^T J

where ``S_gi`` is row ``i`` of output channel ``g``'s weighted sensitivities and
``R_g`` that channel's residual autocorrelation. The full double sum with the
sample autocorrelation nearly vanishes at a least-squares optimum (residuals are
orthogonal to the sensitivities) and a truncated one underestimates long
correlations, so each channel is first prewhitened with an AR(1) model and the
short remaining correlation handled with Bartlett-tapered lags (Newey & West,
Econometrica 55(3), 1987; Andrews & Monahan, Econometrica 60(4), 1992). Residual
variances get the degrees-of-freedom factor ``N_eff / (N_eff - n)`` on the
effective sample count. The white-noise version (``R_g(k) = 0`` for ``k != 0``)
is returned beside it so users can see the difference.

Residuals and Jacobian rows are assumed grouped in ``output_slices``: each slice
holds one output channel of one segment, in time order at a uniform rate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import fftconvolve, lfilter

__all__ = [
    "Covariance",
    "Identifiability",
    "parameter_covariance",
    "identifiability",
    "correlation_length",
    "ar1_coefficient",
]


@dataclass
class Covariance:
    """Parameter covariance of an estimate (units: the parameters' own, squared).

    Attributes
    ----------
    cov : ndarray (n, n)
        Reported covariance: coloured-residual corrected when requested, else white.
    cov_white : ndarray (n, n)
        Plain white-noise covariance ``A^-1 (sum_g s_g^2 J_g^T J_g) A^-1``.
    fisher : ndarray (n, n)
        Fisher information ``sum_g J_g^T J_g / s_g^2`` (white-noise model).
    sigma, sigma_white : ndarray (n,)
        Square roots of the diagonals.
    correlation : ndarray (n, n)
        Correlation matrix of ``cov``.
    lags : list of int
        Autocorrelation lags used per output slice (0 for the white version).
    residual_var : ndarray (n_slices,)
        Residual variance per slice.
    """

    cov: np.ndarray
    cov_white: np.ndarray
    fisher: np.ndarray
    sigma: np.ndarray
    sigma_white: np.ndarray
    correlation: np.ndarray
    lags: list[int]
    residual_var: np.ndarray


@dataclass
class Identifiability:
    """Which parameters a flight determines.

    Attributes
    ----------
    identifiable : ndarray of bool (n,)
        True where the parameter is determined by the data.
    relative_sigma : ndarray (n,)
        1-sigma (of the full covariance, all parameters free) divided by the
        parameter's scale (its instrument range by default).
    max_correlation : ndarray (n,)
        Largest absolute correlation with another parameter.
    correlated_with : list of str
        Name of that other parameter.
    condition_number : float
        Condition number of the scaled Fisher information of the identifiable set.
    reasons : dict of str -> str
        Why each non-identifiable parameter was rejected.
    """

    identifiable: np.ndarray
    relative_sigma: np.ndarray
    max_correlation: np.ndarray
    correlated_with: list[str]
    condition_number: float
    reasons: dict[str, str]


def _slices(m: int, output_slices: list[slice] | None) -> list[slice]:
    return list(output_slices) if output_slices else [slice(0, m)]


def correlation_length(v: np.ndarray, *, threshold: float = 0.05, max_frac: float = 0.25) -> int:
    """Lag (samples) at which the residual autocorrelation first falls below ``threshold``.

    Parameters
    ----------
    v : ndarray (N,)
        Residuals of one channel, in time order.
    threshold : float
        Normalised autocorrelation level taken as "uncorrelated".
    max_frac : float
        Upper bound as a fraction of ``N`` (long lags are estimated poorly).

    Returns
    -------
    int
        The truncation lag ``L >= 0``.
    """
    n = v.size
    if n < 4:
        return 0
    v = v - v.mean()
    acf = fftconvolve(v, v[::-1], mode="full")[n - 1:]
    if acf[0] <= 0:
        return 0
    rho = acf / acf[0]
    below = np.flatnonzero(rho < threshold)
    lag = int(below[0]) if below.size else n
    return int(min(lag, max(1, int(max_frac * n))))


def ar1_coefficient(v: np.ndarray) -> float:
    """Lag-one autoregression coefficient of ``v``, with Kendall's small-sample bias correction.

    ``phi = sum v_t v_(t-1) / sum v_(t-1)^2 + (1 + 3 phi) / N`` (Kendall 1954), clipped to
    [0, 0.999]: negative values are rare for output-error residuals and would only
    shrink the sigmas.
    """
    n = v.size
    if n < 4:
        return 0.0
    den = float(v[:-1] @ v[:-1])
    phi = float(v[1:] @ v[:-1]) / den if den > 0 else 0.0
    phi += (1.0 + 3.0 * phi) / n
    return float(np.clip(phi, 0.0, 0.999))


def _hac_middle(Jg: np.ndarray, v: np.ndarray, lag: int | None,
                threshold: float) -> tuple[np.ndarray, float, int]:
    """``sum_i sum_j S_i R(i-j) S_j^T`` for one channel, AR(1)-prewhitened HAC.

    The residuals are modelled as ``v = A e`` with ``A = (I - phi L)^-1`` (an AR(1)
    filter, ``L`` the lag operator), so ``J^T Cov(v) J = G^T Cov(e) G`` with
    ``G = A^T J`` (the anti-causal AR(1) filter applied to the sensitivities); the
    remaining short correlation of ``e`` is handled by Bartlett-tapered lags
    (prewhitened HAC: Andrews & Monahan, Econometrica 60(4), 1992).

    Returns the matrix, the integrated autocorrelation time ``tau`` (samples;
    ``N / tau`` is the channel's effective number of samples) and the lag used.
    """
    n = v.size
    phi = ar1_coefficient(v)
    e = v.copy()
    e[1:] = v[1:] - phi * v[:-1]
    e[0] = v[0] * np.sqrt(max(1.0 - phi * phi, 1e-6))
    G = lfilter([1.0], [1.0, -phi], Jg[::-1], axis=0)[::-1]
    L = correlation_length(e, threshold=threshold) if lag is None else int(min(lag, n - 1))
    r0 = float(e @ e) / n
    if L == 0 or r0 <= 0:
        mid, rho_sum = r0 * (G.T @ G), 1.0
    else:
        full = fftconvolve(e, e[::-1], mode="full")[n - 1: n + L] / n
        h_half = full * (1.0 - np.arange(L + 1) / (L + 1.0))
        kernel = np.concatenate([h_half[:0:-1], h_half])
        mid = G.T @ fftconvolve(G, kernel[:, None], mode="same", axes=0)
        rho_sum = max(float(kernel.sum()) / r0, 1.0)
    tau = rho_sum * (1.0 + phi) / (1.0 - phi)
    return 0.5 * (mid + mid.T), tau, L


def parameter_covariance(J: np.ndarray, r: np.ndarray, output_slices: list[slice] | None = None,
                         *, colored: bool = True, lag: int | None = None,
                         threshold: float = 0.05) -> Covariance:
    """Covariance of an output-error estimate from its Jacobian and residuals.

    Parameters
    ----------
    J : ndarray (m, n)
        Jacobian of the weighted residuals at the estimate.
    r : ndarray (m,)
        Weighted residuals at the estimate.
    output_slices : list of slice, optional
        Row groups, one per output channel and segment, each in time order.
    colored : bool
        Apply the coloured-residual (Morelli-Klein / Newey-West) correction.
    lag : int, optional
        Fixed Bartlett truncation lag (samples) for the prewhitened residuals of
        every slice; by default each slice's :func:`correlation_length`.
    threshold : float
        Autocorrelation level passed to :func:`correlation_length`.

    Returns
    -------
    Covariance
    """
    J = np.asarray(J, float)
    r = np.asarray(r, float)
    m, n = J.shape
    groups = _slices(m, output_slices)
    A = J.T @ J
    Ainv = np.linalg.pinv(A, rcond=1e-15, hermitian=True)
    mid_white = np.zeros((n, n))
    mid_col = np.zeros((n, n))
    fisher = np.zeros((n, n))
    lags, variances = [], []
    n_eff = 0.0
    for s in groups:
        Jg, v = J[s], r[s]
        if v.size == 0:
            continue
        var = max(float(v @ v) / v.size, np.finfo(float).tiny)
        variances.append(var)
        mid_white += var * (Jg.T @ Jg)
        fisher += (Jg.T @ Jg) / var
        L, tau = 0, 1.0
        if colored:
            mid, tau, L = _hac_middle(Jg, v, lag, threshold)
            mid_col += mid
        n_eff += v.size / tau
        lags.append(L)
    # residual variances estimated after fitting n parameters: the usual N / (N - n)
    # degrees-of-freedom factor, on the effective sample count when residuals are coloured
    dof = n_eff / max(n_eff - n, 1.0) if n_eff > n else float(n)
    cov_white = (Ainv @ mid_white @ Ainv) * (m / max(m - n, 1))
    cov = (Ainv @ mid_col @ Ainv) * dof if colored else cov_white
    cov = 0.5 * (cov + cov.T)
    sigma = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    sigma_white = np.sqrt(np.clip(np.diag(cov_white), 0.0, None))
    with np.errstate(divide="ignore", invalid="ignore"):
        corr = cov / np.outer(sigma, sigma)
    corr = np.nan_to_num(corr)
    np.fill_diagonal(corr, 1.0)
    return Covariance(cov, cov_white, fisher, sigma, sigma_white, corr, lags, np.array(variances))


def identifiability(J: np.ndarray, r: np.ndarray, names: list[str], scale: np.ndarray,
                    output_slices: list[slice] | None = None, *, rel_sigma_max: float = 0.25,
                    corr_max: float = 0.999, colored: bool = True) -> Identifiability:
    """Decide which parameters the data determine, removing the worst one at a time.

    A parameter is not identifiable when its 1-sigma (with the others that remain
    free) exceeds ``rel_sigma_max`` times its scale, or when it is correlated beyond
    ``corr_max`` with another one (it then goes if it is the less informed of the
    pair). Removal is greedy: the worst offender is fixed, the covariance of the
    rest recomputed, until every remaining parameter passes. This is the
    collinearity screening of Klein & Morelli (2006, sec. 5.4 and 6.6) on the
    coloured-residual covariance.

    Parameters
    ----------
    J : ndarray (m, n)
        Jacobian of the weighted residuals.
    r : ndarray (m,)
        Weighted residuals (their level and colour set the sigmas).
    names : list of str
        Parameter names.
    scale : ndarray (n,)
        The size of a meaningful change of each parameter (its instrument range).
    output_slices : list of slice, optional
        As in :func:`parameter_covariance`.
    rel_sigma_max : float
        Largest acceptable sigma / scale.
    corr_max : float
        Largest acceptable absolute correlation.
    colored : bool
        Use the coloured-residual covariance.

    Returns
    -------
    Identifiability
    """
    J = np.asarray(J, float)
    scale = np.asarray(scale, float)
    n = J.shape[1]
    free = np.ones(n, bool)
    reasons: dict[str, str] = {}
    first = parameter_covariance(J, r, output_slices, colored=colored)
    rel0 = first.sigma / scale
    corr0 = np.abs(first.correlation - np.eye(n))
    while free.any():
        idx = np.flatnonzero(free)
        cov = parameter_covariance(J[:, idx], r, output_slices, colored=colored)
        rel = cov.sigma / scale[idx]
        col_norm = np.linalg.norm(J[:, idx] * scale[idx], axis=0)
        corr = np.abs(cov.correlation - np.eye(idx.size))
        worst = int(np.argmax(rel))
        if not np.isfinite(rel).all() or col_norm.min() == 0.0:
            worst = int(np.argmin(np.where(np.isfinite(rel), col_norm, -1.0)))
            reasons[names[idx[worst]]] = "no sensitivity: the outputs do not depend on it"
        elif rel[worst] > rel_sigma_max:
            reasons[names[idx[worst]]] = (f"1-sigma is {rel[worst]:.2g} x its range "
                                          f"(limit {rel_sigma_max:g})")
        elif idx.size > 1 and corr.max() > corr_max:
            a, b = np.unravel_index(int(np.argmax(corr)), corr.shape)
            worst = a if col_norm[a] < col_norm[b] else b
            other = b if worst == a else a
            reasons[names[idx[worst]]] = (f"correlated {corr[a, b]:.4f} with "
                                          f"{names[idx[other]]}")
        else:
            break
        free[idx[worst]] = False
    idx = np.flatnonzero(free)
    cond = float("inf")
    if idx.size:
        Js = J[:, idx] * scale[idx]
        sv = np.linalg.svd(Js, compute_uv=False)
        cond = float((sv[0] / sv[-1]) ** 2) if sv[-1] > 0 else float("inf")
    partner = [names[int(np.argmax(corr0[i]))] if n > 1 else "" for i in range(n)]
    return Identifiability(free, rel0, corr0.max(axis=1) if n > 1 else np.zeros(n), partner,
                           cond, reasons)
