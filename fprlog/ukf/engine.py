"""filterpy's Unscented Kalman Filter with the sigma-point loops vectorised.

:class:`BatchUKF` subclasses :class:`filterpy.kalman.UnscentedKalmanFilter` and
keeps its predict / update equations (Julier's scaled unscented transform in
the formulation of Wan and van der Merwe, 2000). What changes is only how the
per-sigma-point work is done:

* ``compute_process_sigmas`` calls ``fx`` once with all sigma points as rows of
  a (2n+1, n) array instead of once per point, and ``update`` calls ``hx`` once
  likewise (same equations as filterpy's ``update``);
* :class:`FastMerwePoints` builds filterpy's Merwe scaled sigma points without
  the per-column Python loop;
* :func:`batch_unscented_transform` (passed as filterpy's ``UT`` hook) and
  ``cross_variance`` evaluate the residual functions on all rows at once, so the
  residual functions must broadcast over leading dimensions;
* ``rts_smoother`` is filterpy's unscented Rauch-Tung-Striebel smoother
  (Särkkä, "Unscented Rauch-Tung-Striebel smoother", IEEE TAC 53(3), 2008) with
  the same steps, plus two things filterpy 1.4/2.0 lack: it uses the per-step
  process noise ``Qs`` it is given (filterpy's loop uses ``self.Q`` for every
  step) and it adds smoothed corrections with ``state_add`` so wrapped states
  stay wrapped.

With ``fx`` and the residual functions written for 2-D input, the results equal
filterpy's own loops to rounding (see ``tests/ukf/test_ukf_engine.py``).
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter
from scipy.linalg import cholesky, LinAlgError

__all__ = ["BatchUKF", "FastMerwePoints", "batch_unscented_transform", "robust_cholesky",
           "merwe_points"]


def robust_cholesky(a: np.ndarray) -> np.ndarray:
    """Upper Cholesky factor of a symmetric matrix, repairing small indefiniteness.

    filterpy needs an upper-triangular square root (``U.T @ U = a``). Rounding in
    long runs can make a covariance slightly indefinite; then the eigenvalues are
    clipped to a tiny positive floor before factorising.

    Parameters
    ----------
    a : ndarray, shape (n, n)
        Scaled covariance ``(n + lambda) P``.

    Returns
    -------
    ndarray, shape (n, n)
        Upper-triangular factor.
    """
    a = 0.5 * (a + a.T)
    try:
        return cholesky(a)
    except LinAlgError:
        w, v = np.linalg.eigh(a)
        floor = max(np.max(np.abs(w)), 1e-300) * 1e-14
        w = np.maximum(w, floor)
        return cholesky((v * w) @ v.T)


class FastMerwePoints(MerweScaledSigmaPoints):
    """filterpy's Merwe scaled sigma points, built without the per-column loop.

    Same points and weights as :class:`filterpy.kalman.MerweScaledSigmaPoints`
    (van der Merwe, 2004): ``x``, ``x + U[k]``, ``x - U[k]`` with
    ``U = sqrt((n + lambda) P)`` upper triangular; plain addition only (the
    ``subtract`` hook is not supported).
    """

    def sigma_points(self, x: np.ndarray, P: np.ndarray) -> np.ndarray:
        x = np.atleast_1d(np.asarray(x, dtype=float))
        if x.size != self.n:
            raise ValueError(f"expected size(x) {self.n}, but size is {x.size}")
        lambda_ = self.alpha ** 2 * (self.n + self.kappa) - self.n
        U = self.sqrt((lambda_ + self.n) * np.atleast_2d(P))
        return np.vstack([x[np.newaxis, :], x + U, x - U])


def merwe_points(n: int, alpha: float = 0.1, beta: float = 2.0,
                 kappa: float = 0.0) -> FastMerwePoints:
    """Merwe scaled sigma points with :func:`robust_cholesky` as square root."""
    return FastMerwePoints(n, alpha=alpha, beta=beta, kappa=kappa, sqrt_method=robust_cholesky)


def batch_unscented_transform(sigmas: np.ndarray, Wm: np.ndarray, Wc: np.ndarray,
                              noise_cov: np.ndarray | None = None,
                              mean_fn: Callable | None = None,
                              residual_fn: Callable | None = None) -> tuple[np.ndarray, np.ndarray]:
    """filterpy's ``unscented_transform`` with ``residual_fn`` applied to all rows at once.

    Parameters
    ----------
    sigmas : ndarray, shape (2n+1, m)
        Transformed sigma points.
    Wm, Wc : ndarray, shape (2n+1,)
        Mean and covariance weights.
    noise_cov : ndarray, shape (m, m), optional
        Added to the covariance.
    mean_fn : callable ``(sigmas, Wm) -> x``, optional
        Mean of the points (default: weighted sum).
    residual_fn : callable ``(a, b) -> a - b``, optional
        Must broadcast: it is called with ``(sigmas, x[None, :])``.

    Returns
    -------
    x : ndarray, shape (m,)
    P : ndarray, shape (m, m)
    """
    x = np.dot(Wm, sigmas) if mean_fn is None else mean_fn(sigmas, Wm)
    if residual_fn is None or residual_fn is np.subtract:
        y = sigmas - x[np.newaxis, :]
    else:
        y = residual_fn(sigmas, x[np.newaxis, :])
    P = (y.T * Wc) @ y
    if noise_cov is not None:
        P = P + noise_cov
    return x, P


class BatchUKF(UnscentedKalmanFilter):
    """filterpy's UKF whose ``fx`` takes all sigma points at once.

    Parameters are those of :class:`filterpy.kalman.UnscentedKalmanFilter`;
    ``fx(sigmas, dt, **fx_args)`` receives an array of shape (2n+1, n) and
    returns the propagated points with the same shape. ``dt`` is passed to
    ``fx`` untouched, so it may be any object describing the step (the
    strapdown model passes the pre-integrated IMU increments this way).
    ``hx(sigmas, **hx_args)`` likewise maps (2n+1, n) to (2n+1, m), and
    ``residual_x`` / ``residual_z`` must broadcast over rows.
    """

    def predict(self, dt: Any = None, UT: Callable | None = None, fx: Callable | None = None,
                **fx_args: Any) -> None:
        """filterpy's predict, with :func:`batch_unscented_transform` as default UT."""
        super().predict(dt=dt, UT=UT or batch_unscented_transform, fx=fx, **fx_args)
        self.P = 0.5 * (self.P + self.P.T)
        self.P_prior = self.P.copy()

    def update(self, z: np.ndarray | None, R: np.ndarray | None = None,
               UT: Callable | None = None, hx: Callable | None = None, **hx_args: Any) -> None:
        """filterpy's update, step for step, with ``hx`` called once on all sigma points.

        ``hx(sigmas (2n+1, n), **hx_args)`` must return (2n+1, m). The
        equations are those of :meth:`filterpy.kalman.UnscentedKalmanFilter.update`:
        ``zp, S = UT(h(sigmas))``, ``K = Pxz S^-1``, ``x = x + K (z - zp)``,
        ``P = P - K S K'``.
        """
        if z is None:
            super().update(None)
            return
        hx = self.hx if hx is None else hx
        UT = UT or batch_unscented_transform
        if R is None:
            R = self.R
        elif np.isscalar(R):
            R = np.eye(self._dim_z) * R
        self.sigmas_h = np.atleast_2d(hx(self.sigmas_f, **hx_args))
        zp, self.S = UT(self.sigmas_h, self.Wm, self.Wc, R, self.z_mean, self.residual_z)
        self.SI = self.inv(self.S)
        Pxz = self.cross_variance(self.x, zp, self.sigmas_f, self.sigmas_h)
        self.K = Pxz @ self.SI
        self.y = self.residual_z(z, zp)
        self.x = self.state_add(self.x, self.K @ self.y)
        P = self.P - self.K @ self.S @ self.K.T
        self.P = 0.5 * (P + P.T)
        self.z = np.array(z, copy=True)
        self.x_post = self.x.copy()
        self.P_post = self.P.copy()
        self._log_likelihood = None
        self._likelihood = None
        self._mahalanobis = None

    def compute_process_sigmas(self, dt: Any, fx: Callable | None = None, **fx_args: Any) -> None:
        """Propagate all sigma points through ``fx`` in one call."""
        fx = self.fx if fx is None else fx
        sigmas = self.points_fn.sigma_points(self.x, self.P)
        self.sigmas_f = np.asarray(fx(sigmas, dt, **fx_args), dtype=float)

    def cross_variance(self, x: np.ndarray, z: np.ndarray, sigmas_f: np.ndarray,
                       sigmas_h: np.ndarray) -> np.ndarray:
        """Cross covariance of state and measurement, all sigma points at once."""
        dx = self.residual_x(sigmas_f, x[np.newaxis, :])
        dz = self.residual_z(sigmas_h, np.atleast_1d(z)[np.newaxis, :])
        return (dx.T * self.Wc) @ dz

    def innovation(self, z: np.ndarray, R: np.ndarray, hx: Callable,
                   **hx_args: Any) -> tuple[np.ndarray, np.ndarray]:
        """Innovation ``z - h(x)`` and its covariance S for the current prior, without updating.

        Uses the same sigma points and transform as :meth:`update`, so a
        measurement can be gated on its normalised innovation before it is applied.
        """
        sigmas_h = np.atleast_2d(hx(self.sigmas_f, **hx_args))
        zp, S = batch_unscented_transform(sigmas_h, self.Wm, self.Wc, R, self.z_mean,
                                          self.residual_z)
        return self.residual_z(np.asarray(z, float), zp), S

    def rts_smoother(self, Xs: np.ndarray, Ps: np.ndarray, Qs: Sequence[np.ndarray] | None = None,
                     dts: Sequence[Any] | Any = None,
                     UT: Callable | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Unscented RTS smoother (filterpy's algorithm, using ``Qs`` per step).

        Parameters
        ----------
        Xs : ndarray, shape (N, n)
            Filtered (posterior) means; step k's transition to k+1 is ``dts[k]``.
        Ps : ndarray, shape (N, n, n)
            Filtered covariances.
        Qs : sequence of ndarray (n, n), optional
            Process noise of the transition k -> k+1 (default ``self.Q`` for all).
        dts : sequence or scalar, optional
            What ``fx`` receives as ``dt`` for the transition k -> k+1.
        UT : callable, optional
            Unscented transform (default :func:`batch_unscented_transform`).

        Returns
        -------
        xs : ndarray, shape (N, n)
            Smoothed means.
        ps : ndarray, shape (N, n, n)
            Smoothed covariances.
        Ks : ndarray, shape (N, n, n)
            Smoother gains.
        """
        if len(Xs) != len(Ps):
            raise ValueError("Xs and Ps must have the same length")
        n, dim_x = Xs.shape
        if dts is None:
            dts = [self._dt] * n
        elif np.isscalar(dts):
            dts = [dts] * n
        if Qs is None:
            Qs = [self.Q] * n
        UT = UT or batch_unscented_transform
        Ks = np.zeros((n, dim_x, dim_x))
        xs, ps = Xs.copy(), Ps.copy()
        for k in reversed(range(n - 1)):
            sigmas = self.points_fn.sigma_points(xs[k], ps[k])
            sigmas_f = np.asarray(self.fx(sigmas, dts[k]), dtype=float)
            xb, Pb = UT(sigmas_f, self.Wm, self.Wc, Qs[k], self.x_mean, self.residual_x)
            dz = self.residual_x(sigmas, Xs[k][np.newaxis, :])
            dy = self.residual_x(sigmas_f, xb[np.newaxis, :])
            Pxb = (dz.T * self.Wc) @ dy
            K = np.linalg.solve(Pb.T, Pxb.T).T
            xs[k] = self.state_add(xs[k], K @ self.residual_x(xs[k + 1], xb))
            pk = ps[k] + K @ (ps[k + 1] - Pb) @ K.T
            ps[k] = 0.5 * (pk + pk.T)
            Ks[k] = K
        return xs, ps, Ks
