"""White-noise level of sampled signals from their high-frequency content (bottom layer).

The k-th difference of a signal removes any motion that is locally a polynomial
of degree k - 1; of white noise of variance sigma^2 it has variance
``binom(2k, k) sigma^2`` (6 for k = 2, 20 for k = 3). The scale of the
differences is taken robustly, ``1.4826 x`` the median absolute deviation (the
standard deviation for Gaussian samples), so manoeuvre onsets and outliers do
not inflate it: von Neumann's difference estimator in its robust form,

    sigma = 1.4826 MAD(d_k) / sqrt(binom(2k, k)).

The kinematic model (:mod:`fprlog.model`) estimates its output and IMU noise
with k = 3 (quadratic motion removed), the UKF (:mod:`fprlog.ukf`) and the
calibration its IMU noise with k = 2. Units: those of the signal.
"""

from __future__ import annotations

from math import comb
import numpy as np

__all__ = ["MAD_TO_SIGMA", "robust_sigma", "difference", "white_noise_sigma"]

#: standard deviation over median absolute deviation for Gaussian samples
MAD_TO_SIGMA = 1.4826


def robust_sigma(x: np.ndarray) -> np.ndarray:
    """Robust standard deviation of each column: ``1.4826 x`` the median absolute deviation.

    Parameters
    ----------
    x : ndarray, shape (n,) or (n, m)
        Samples (any unit; no NaN: filter them first).

    Returns
    -------
    ndarray, shape () or (m,)
        Sigma per column, in the unit of ``x``.
    """
    return MAD_TO_SIGMA * np.median(np.abs(x - np.median(x, axis=0)), axis=0)


def difference(x: np.ndarray, order: int) -> np.ndarray:
    """The ``order``-th difference along the rows.

    Order 2 is the three-point stencil ``x[k+1] - 2 x[k] + x[k-1]``; other orders
    repeat first differences (:func:`numpy.diff`). The two round differently in
    the last bit, and each is what its estimator has always used.

    Parameters
    ----------
    x : ndarray, shape (n,) or (n, m)
        Samples in time order (any unit).
    order : int
        k >= 1.

    Returns
    -------
    ndarray, shape (n - k,) or (n - k, m)
        Same unit as ``x``.
    """
    if order == 2:
        return x[2:] - 2.0 * x[1:-1] + x[:-2]
    return np.diff(x, n=order, axis=0)


def white_noise_sigma(*pieces: np.ndarray, order: int = 2) -> np.ndarray:
    """Standard deviation of the white noise on each column of a sampled signal.

    Parameters
    ----------
    *pieces : ndarray, shape (n_i,) or (n_i, m)
        The signal, at a roughly constant rate (any unit), in one or more pieces
        (e.g. segments): differences are taken within each piece and pooled.
    order : int
        k, the order of the differences (2 removes locally linear motion, 3
        locally quadratic motion).

    Returns
    -------
    ndarray, shape () or (m,)
        Noise standard deviation per column (same unit as the signal); NaN when
        the pieces hold fewer than ``order + 3`` samples in all.
    """
    xs = [np.asarray(p, dtype=float) for p in pieces]
    if sum(x.shape[0] for x in xs) < order + 3:
        return np.full(xs[0].shape[1:], np.nan)
    d = np.concatenate([difference(x, order) for x in xs])
    return robust_sigma(d) / np.sqrt(float(comb(2 * order, order)))
