"""Noise levels for the UKF, taken from the data.

* White-noise level of a sampled signal from its high-frequency content:
  :func:`fprlog.noise.white_noise_sigma` with second differences (order 2),
  which remove any signal that is locally linear in time.
* Process noise of one filter step from the IMU white noise (angle and velocity
  random walk): a white sample sequence of standard deviation sigma at
  interval dt_s, integrated over T, has variance sigma^2 dt_s T.
"""

from __future__ import annotations

import numpy as np

from fprlog.noise import robust_sigma, white_noise_sigma
from fprlog.rotations import euler2dcm

from .strapdown import StateLayout

__all__ = ["gps_white_sigma", "euler_rate_matrix", "markov_noise",
           "step_process_noise"]


def gps_white_sigma(t: np.ndarray, pos: np.ndarray, vel: np.ndarray | None) -> np.ndarray:
    """Per-fix white noise of GPS positions (m, per NED axis), separated from the slow wander.

    With GPS velocity, the motion is removed by the trapezoidal integral of the
    velocity: ``d_k = p[k+1] - p[k] - (v[k] + v[k+1]) dt / 2`` has variance
    ``2 sigma_p^2`` (plus a small velocity-noise term) and almost none of the
    slow wander; without velocity the second difference of the positions is used.
    Robust scale as in :func:`fprlog.noise.white_noise_sigma`.

    Parameters
    ----------
    t : ndarray (k,)
        Fix times (s).
    pos : ndarray (k, 3)
        NED positions (m).
    vel : ndarray (k, 3) or None
        NED velocities (m/s); NaN columns fall back to the second difference.

    Returns
    -------
    ndarray (3,)
        Sigma per axis (m); NaN with fewer than 5 fixes.
    """
    pos = np.asarray(pos, float)
    if pos.shape[0] < 5:
        return np.full(3, np.nan)
    out = white_noise_sigma(pos)
    if vel is not None:
        vel = np.asarray(vel, float)
        dt = np.diff(np.asarray(t, float))[:, None]
        d = np.diff(pos, axis=0) - 0.5 * (vel[1:] + vel[:-1]) * dt
        for i in range(3):
            di = d[np.isfinite(d[:, i]), i]
            if di.size >= 5:
                out[i] = robust_sigma(di) / np.sqrt(2.0)
    return out


def markov_noise(layout: StateLayout, Q: np.ndarray, T: float, att_error_sigma: np.ndarray,
                 gps_error_sigma: np.ndarray) -> None:
    """Fill the Gauss-Markov blocks of Q (in place) for a step of T seconds.

    A first-order Gauss-Markov state of stationary sigma s decays by
    phi = exp(-T / tau) and is driven by noise of variance s^2 (1 - phi^2).
    """
    sigmas = {}
    if layout.att_error:
        sigmas[layout.att_error_slice.start] = np.asarray(att_error_sigma, float)
    if layout.gps_error:
        sigmas[layout.gps_error_slice.start] = np.asarray(gps_error_sigma, float)
    for block, phi in layout.markov_decay(T):
        Q[block, block] = np.diag(sigmas[block.start] ** 2 * (1.0 - phi ** 2))


def euler_rate_matrix(euler: np.ndarray) -> np.ndarray:
    """Matrix E with d(roll, pitch, yaw)/dt = E @ body rate (ZYX angles, rad).

    Source study eq. 3.4-3.5. Singular at pitch = +-90 deg.
    """
    phi, theta = euler[0], euler[1]
    sp, cp, tt, ct = np.sin(phi), np.cos(phi), np.tan(theta), np.cos(theta)
    return np.array([[1.0, sp * tt, cp * tt],
                     [0.0, cp, -sp],
                     [0.0, sp / ct, cp / ct]])


def step_process_noise(layout: StateLayout, x: np.ndarray, T: float, *,
                       gyro_psd: np.ndarray, accel_psd: np.ndarray,
                       att_psd_floor: float, vel_psd_floor: float,
                       param_psd: np.ndarray, wind_psd: float,
                       att_error_sigma: np.ndarray | None = None,
                       gps_error_sigma: np.ndarray | None = None) -> np.ndarray:
    """Process noise covariance Q of one filter step of length T (s).

    Parameters
    ----------
    layout : StateLayout
    x : ndarray (n,)
        State at the step start (its attitude rotates the body-frame noise).
    T : float
        Step length (s).
    gyro_psd, accel_psd : ndarray (3,)
        White-noise power per body axis, sigma^2 * dt_sample
        ((rad/s)^2 s and (m/s^2)^2 s).
    att_psd_floor, vel_psd_floor : float
        Floors added to every axis for unmodelled effects (rad^2/s, (m/s)^2/s).
    param_psd : ndarray (n_params,)
        Random-walk power of each sensor parameter (unit^2 / s).
    wind_psd : float
        Random-walk power of each wind component ((m/s)^2 / s).
    att_error_sigma, gps_error_sigma : ndarray (3,), optional
        Stationary sigmas of the Gauss-Markov attitude-error (rad) and GPS
        wander (m) states, when the layout has them.

    Returns
    -------
    ndarray (n, n)
    """
    Q = np.zeros((layout.n, layout.n))
    E = euler_rate_matrix(x[layout.ATT])
    Q[layout.ATT, layout.ATT] = E @ np.diag(gyro_psd * T) @ E.T + np.eye(3) * att_psd_floor * T
    C = euler2dcm(x[layout.ATT])[0]
    qv = C @ np.diag(accel_psd) @ C.T + np.eye(3) * vel_psd_floor
    Q[layout.VEL, layout.VEL] = qv * T
    Q[layout.POS, layout.POS] = qv * T ** 3 / 3.0
    Q[layout.POS, layout.VEL] = Q[layout.VEL, layout.POS] = qv * T ** 2 / 2.0
    ps = layout.param_slice
    Q[ps, ps] = np.diag(np.asarray(param_psd, float) * T)
    if layout.wind:
        ws = layout.wind_slice
        Q[ws, ws] = np.eye(2) * wind_psd * T
    markov_noise(layout, Q, T, att_error_sigma, gps_error_sigma)
    return Q
