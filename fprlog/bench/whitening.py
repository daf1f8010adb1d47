"""Prewhitened output error: generalised least squares for input (process) noise.

In the study's scenarios the outputs are exact and the only error is white noise
``w`` on the IMU samples (:mod:`fprlog.bench.scenarios`). The output-error
residuals are then the model's response to integrated input noise: attitude and
velocity errors are random walks (and velocity integrates the attitude error
through gravity), strongly autocorrelated, and plain least squares on them is
far from efficient. Generalised least squares (GLS) weights the residuals by the
inverse of their covariance; here that is done by a linear operator ``W`` on the
residual rows that maps them back to the input noise they came from, so that
``W r`` is (approximately) white and Gauss-Newton on ``0.5 ||W r||^2`` with the
Jacobian ``W J`` is approximately maximum likelihood (Kay 1993, sec. 4.5 and
eq. 3.33; Klein & Morelli 2006 sec. 5.6, "colored residuals"; Maine & Iliff 1986,
NASA RP-1168, ch. 5 on process noise).

The operator (outputs y2: airspeed, alpha, beta, roll, pitch, yaw at every IMU
sample) has three steps:

1. **Errors of the states.** The weighted residuals at sample k give the body
   velocity error ``dv_k = K_k sigma d[V, alpha, beta]_k`` (``K`` the Jacobian of
   ``u = V cos(alpha) cos(beta), v = V sin(beta), w = V sin(alpha) cos(beta)``)
   and the Euler-angle error ``de_k = sigma d[phi, theta, psi]_k``.
2. **Innovations of the linearised kinematics.** With ``dx = (dv, de)`` and input
   errors ``d = (d omega, d f)`` the body-form equations (dissertation eqs.
   3.1-3.4) linearise to ``dx' = A dx + B d``, ``A = [[-[omega x], dg/de], [0,
   d(E omega)/de]]``, ``B = [[[v x], I], [E, 0]]`` (E the Euler-rate matrix, g the
   gravity in body axes). Over each IMU interval the trapezoidal innovation
   ``nu_k = (I - h/2 A_k+1) dx_k+1 - (I + h/2 A_k) dx_k`` equals ``h B d_k`` up to
   O(h^2), so ``d_k = B^-1 nu_k / h``, divided by each axis's noise sigma.
3. **The integrator's own colour.** The model's RK4 step uses each interval's
   end samples and a cubic midpoint, so the effective input noise of interval k
   is the moving average ``(-w_k-1 + 13 w_k + 13 w_k+1 - w_k+2) / 24``, of
   autocovariance ``(340, 143, -26, 1) / 576`` at lags 0-3. A banded Cholesky
   factor ``L`` of that Toeplitz matrix (plus ``ridge`` times its lag-0 value on
   the diagonal: the filter has a zero at the Nyquist frequency, which an exact
   inverse would amplify) whitens it: the rows are ``L^-1 d / sigma``.

The position rows (1 Hz) are given no weight: with attitude and velocity observed
at every sample they are determined by them (``p' = C v``) and add no
information in the linearisation. The state trajectory the operator linearises
about comes from the measured outputs (exact in the study; ``omega`` and ``f`` by
inverse kinematics from their central differences), never from the true
parameters. ``W`` is built once and is the same for every parameter vector, so
``W r(theta)`` is an ordinary least-squares problem for every optimizer.
"""

from __future__ import annotations

import logging

import numpy as np
from scipy.linalg import cholesky_banded, solve_banded

from fprlog.sim.sensors import STUDY_SIGMA_ACC, STUDY_SIGMA_GYRO

__all__ = ["PrewhitenedProblem", "supports", "implied_imu", "REQUIRED_OUTPUTS",
           "MA_AUTOCOVARIANCE"]

_logger = logging.getLogger(__name__)

#: the output channels the operator needs at every IMU sample
REQUIRED_OUTPUTS = ("airspeed", "alpha", "beta", "roll", "pitch", "yaw")
#: autocovariance (lags 0-3, per unit input variance) of the RK4 interval's effective input
MA_AUTOCOVARIANCE = np.array([340.0, 143.0, -26.0, 1.0]) / 576.0
_RIDGE = 0.02


def supports(outputs) -> bool:
    """True when the observed outputs include every channel of :data:`REQUIRED_OUTPUTS`."""
    return set(REQUIRED_OUTPUTS) <= set(outputs)


def _einv_rates(e, e_dot):
    """Body rates from ZYX Euler angles and their rates (inverse of dissertation eq. 3.4)."""
    sf, cf, st, ct = np.sin(e[..., 0]), np.cos(e[..., 0]), np.sin(e[..., 1]), np.cos(e[..., 1])
    return np.stack([e_dot[..., 0] - e_dot[..., 2] * st,
                     e_dot[..., 1] * cf + e_dot[..., 2] * ct * sf,
                     -e_dot[..., 1] * sf + e_dot[..., 2] * ct * cf], -1)


def _gravity_body(e, g: float):
    sf, cf, st, ct = np.sin(e[..., 0]), np.cos(e[..., 0]), np.sin(e[..., 1]), np.cos(e[..., 1])
    return g * np.stack([-st, ct * sf, ct * cf], -1)


def _cross(a, b):
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], -1)


def implied_imu(y: np.ndarray, t: np.ndarray, g: float) -> np.ndarray:
    """Mean IMU signals over each interval implied by a trajectory (inverse kinematics).

    Parameters
    ----------
    y : ndarray (..., N, 6)
        Airspeed (m/s), alpha, beta, roll, pitch, yaw (rad, yaw continuous) at the
        IMU samples; real or complex (complex-step friendly: analytic operations only).
    t : ndarray (N,)
        Sample times (s).
    g : float
        Gravity (m/s^2).

    Returns
    -------
    ndarray (..., N-1, 6)
        Body rates (rad/s) and specific force (m/s^2) of the implicit midpoint rule:
        ``omega = E(e_m)^-1 de/h`` and ``f = dv/h - g_b(e_m) + omega x v_m``
        (body-form equations 3.1-3.4), ``e_m, v_m`` the interval's mean attitude and
        body velocity, ``u = V cos(alpha) cos(beta), v = V sin(beta), w = V sin(alpha)
        cos(beta)``.
    """
    V, al, be = y[..., 0], y[..., 1], y[..., 2]
    vel = np.stack([V * np.cos(al) * np.cos(be), V * np.sin(be), V * np.sin(al) * np.cos(be)],
                   -1)
    e = y[..., 3:6]
    h = np.diff(t)[:, None]
    e_m = 0.5 * (e[..., 1:, :] + e[..., :-1, :])
    v_m = 0.5 * (vel[..., 1:, :] + vel[..., :-1, :])
    omega = _einv_rates(e_m, np.diff(e, axis=-2) / h)
    f = np.diff(vel, axis=-2) / h - _gravity_body(e_m, g) + _cross(omega, v_m)
    return np.concatenate([omega, f], -1)


def _ma_factor(n: int, ridge: float) -> np.ndarray:
    band = np.zeros((4, n))
    for lag in range(4):
        band[lag, : n - lag] = MA_AUTOCOVARIANCE[lag]
    band[0] += ridge * MA_AUTOCOVARIANCE[0]
    return cholesky_banded(band, lower=True)


class PrewhitenedProblem:
    """An output-error problem seen through the whitening transform ``r_w = T(r)``.

    Satisfies :class:`fprlog.optimizers.base.Problem`: residuals, their batch,
    cost, objectives (one RMS per IMU axis of the whitened rows) and the Jacobian
    ``T'(r) J``: the base problem's central-difference Jacobian pushed through the
    transform by a complex step (the transform is analytic, so that step is exact). Simulations are counted by the base problem (``nfev``).

    Parameters
    ----------
    base : OutputErrorProblem
        Body form, one segment, observing :data:`REQUIRED_OUTPUTS` at every IMU sample.
    imu_sigma : ndarray (6,), optional
        Noise sigma per IMU axis (rad/s, m/s^2) that scales the rows; default the
        base's :meth:`~fprlog.model.problem.OutputErrorProblem.imu_noise_sigma`, or
        the study's sigmas where that is below 1e-4 (noise-free data). Only the
        ratios between axes matter to the estimate.
    ridge : float
        Diagonal loading of the moving-average covariance, relative to its lag 0.

    Raises
    ------
    ValueError
        The problem is not in body form, has several segments or lacks an output.
    """

    def __init__(self, base, imu_sigma: np.ndarray | None = None, ridge: float = _RIDGE) -> None:
        if base.form != "body" or len(base.segments) != 1:
            raise ValueError("the prewhitened objective needs a one-segment body-form problem")
        seg = base.segments[0]
        self.base = base
        self._t = seg.t
        self._g = float(seg.gravity)
        n = self._t.size
        slices = dict(zip(base.output_names, base.output_slices))
        missing = [c for c in REQUIRED_OUTPUTS if c not in slices]
        if missing:
            raise ValueError(f"the prewhitened objective needs outputs {', '.join(missing)} "
                             "(y2, test sets 3-5)")
        times = base.row_times()
        for c in REQUIRED_OUTPUTS:
            sl = slices[c]
            if sl.stop - sl.start != n or not np.allclose(times[sl], self._t):
                raise ValueError(f"output {c} must be sampled at every IMU sample")
        self._rows = np.concatenate([np.arange(slices[c].start, slices[c].stop)
                                     for c in REQUIRED_OUTPUTS]).reshape(6, n).T   # (N, 6)
        y = base.measurements()[self._rows]
        y[:, 5] = np.unwrap(y[:, 5])
        self._y = y
        self._sig = base.sigmas()[self._rows]
        self._imu_meas = implied_imu(y, self._t, self._g)
        if imu_sigma is None:
            imu_sigma = base.imu_noise_sigma()
            study = np.array([STUDY_SIGMA_GYRO] * 3 + [STUDY_SIGMA_ACC] * 3)
            imu_sigma = np.where(imu_sigma < 1e-4, study, imu_sigma)
        self.imu_sigma = np.asarray(imu_sigma, float)
        self._L = _ma_factor(n - 1, ridge)
        self._n_int = n - 1
        self.n_params = base.n_params
        self.param_names = list(base.param_names)
        self.bounds = base.bounds
        self.x_nominal = base.x_nominal
        self.output_names = [f"white.{a}" for a in ("gyro_x", "gyro_y", "gyro_z", "accel_x",
                                                    "accel_y", "accel_z")]
        self.n_residuals = 6 * self._n_int
        self.output_slices = [slice(j * self._n_int, (j + 1) * self._n_int) for j in range(6)]
        self.name = f"{getattr(base, 'name', 'problem')}, prewhitened"

    @property
    def nfev(self) -> int:
        return self.base.nfev

    @nfev.setter
    def nfev(self, value: int) -> None:
        self.base.nfev = value

    @property
    def n_objectives(self) -> int:
        return 6

    def whiten(self, R: np.ndarray) -> np.ndarray:
        """The transform of weighted output residuals, row-wise: (B, m) -> (B, 6 (N-1)).

        Real or complex ``R`` (complex: a complex-step perturbation is carried through).
        """
        R = np.atleast_2d(R)
        y = self._y[None] + self._sig[None] * R[:, self._rows]          # (B, N, 6)
        d = (implied_imu(y, self._t, self._g) - self._imu_meas[None]) / self.imu_sigma
        B = d.shape[0]
        d = d.transpose(1, 0, 2).reshape(self._n_int, B * 6)            # time-major columns
        if np.iscomplexobj(d):
            d = (solve_banded((3, 0), self._L, d.real, check_finite=False)
                 + 1j * solve_banded((3, 0), self._L, d.imag, check_finite=False))
        else:
            d = solve_banded((3, 0), self._L, d, check_finite=False)
        return d.reshape(self._n_int, B, 6).transpose(1, 2, 0).reshape(B, 6 * self._n_int)

    def residuals_batch(self, thetas: np.ndarray) -> np.ndarray:
        """Whitened residuals of many vectors, (B, 6 (N-1)); counts B simulations."""
        return self.whiten(self.base.residuals_batch(thetas))

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        """Whitened residuals ``T(r(theta))``; one simulation."""
        return self.whiten(self.base.residuals(theta))[0]

    def cost(self, theta: np.ndarray) -> float:
        """``0.5 ||T(r)||^2``; one simulation."""
        r = self.residuals(theta)
        return 0.5 * float(r @ r)

    def objectives_batch(self, thetas: np.ndarray) -> np.ndarray:
        """RMS of the whitened rows of each IMU axis, (B, 6); counts B simulations."""
        R = self.residuals_batch(thetas)
        return np.sqrt(np.stack([np.mean(R[:, s] ** 2, axis=1) for s in self.output_slices], 1))

    def objectives(self, theta: np.ndarray) -> np.ndarray:
        """RMS of the whitened rows of each IMU axis, (6,); one simulation."""
        return self.objectives_batch(np.asarray(theta, float)[None, :])[0]

    def residuals_and_jacobian(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``T(r)`` and ``T'(r) J`` (complex step through the transform); the base
        Jacobian's 2n + 1 simulations."""
        r, J = self.base.residuals_and_jacobian(theta)
        h = 1e-20
        X = self.whiten(np.vstack([r[None], r[None] + 1j * h * J.T]))
        return X[0].real, (X[1:].imag / h).T

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        """``T'(r) J``, shape (6 (N-1), n); n simulations."""
        return self.residuals_and_jacobian(theta)[1]

    def fisher_information(self, theta: np.ndarray) -> np.ndarray:
        """``J_w^T J_w`` at ``theta``: the information of the whitened (unit-variance) rows."""
        J = self.jacobian(theta)
        return J.T @ J
