"""Cramér-Rao lower bound of the study's scenarios, and the I4,% it implies.

In the study's scenarios the outputs are exact and the only error is white noise
of sigma_j per sample on IMU axis j (gyro 0.07 rad/s, accelerometer 0.12 m/s^2,
times the noise multiple; :mod:`fprlog.bench.scenarios`). Every IMU parameter
enters through the sensor model ``m_j(t_k) = k_j s_j(t_k) + Delta_j + w_jk``
(eq. 3.6), so the data's information about theta is at most that of the IMU
samples when the true motion ``s_j`` is known: for the parameters of axis j,
with regressors ``s_j(t_k)`` (gain) and ``1`` (bias) evaluated at the truth,

    F_j = X_j^T X_j / sigma_j^2,

block diagonal over the axes (Kay 1993, eq. 3.33 for the linear Gaussian model;
Klein & Morelli 2006 sec. 6.3). Its inverse is the Cramér-Rao bound of the
*known-trajectory* problem. When the outputs determine the motion (outputs y2:
velocity and attitude at every IMU sample, sets 3-5) it is the bound of the
flight problem itself up to the first and last samples; with y1 (sets 1-2,
no attitude) the outputs carry less information, the true bound is larger and
this one is a lower bound of it: no unbiased estimator can do better. At noise 0
the bound is 0.

The I4,% the bound implies is the root-mean-square normalised distance
``sqrt(trace(D C D)) * 100`` with ``D = diag(1 / (2 range))``, i.e. the expected
I4,% of an efficient unbiased estimator.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from fprlog.sim.sensors import STUDY_SIGMA_ACC, STUDY_SIGMA_GYRO

__all__ = ["ScenarioBound", "imu_fisher_information", "crlb_covariance", "crlb_i4_pct",
           "study_bound"]

_NAME = re.compile(r"^(gyro|accel)_(gain|bias)_([xyz])$")


def _axis_and_kind(name: str) -> tuple[int, str]:
    m = _NAME.match(name)
    if m is None:
        raise ValueError(f"the IMU bound covers gyro/accel gains and biases only, not {name!r}")
    return (0 if m.group(1) == "gyro" else 3) + "xyz".index(m.group(3)), m.group(2)


def imu_fisher_information(param_names, gyro_true: np.ndarray, accel_true: np.ndarray,
                           sigma: np.ndarray) -> np.ndarray:
    """Fisher information of IMU gains and biases from white-noise IMU samples.

    Parameters
    ----------
    param_names : sequence of str
        ``gyro|accel_gain|bias_x|y|z`` in the problem's order.
    gyro_true, accel_true : ndarray (N, 3)
        True body rates (rad/s) and specific force (m/s^2) at the samples.
    sigma : ndarray (6,)
        Noise sigma per sample: gyro x y z (rad/s), accelerometer x y z (m/s^2).

    Returns
    -------
    ndarray (n, n)
        ``F = X^T Sigma^-1 X`` in the parameters' units (Kay 1993, eq. 3.33).
    """
    s = np.hstack([np.asarray(gyro_true, float), np.asarray(accel_true, float)])
    sigma = np.asarray(sigma, float)
    cols = []
    for name in param_names:
        axis, kind = _axis_and_kind(name)
        cols.append((axis, s[:, axis] if kind == "gain" else np.ones(s.shape[0])))
    n = len(cols)
    F = np.zeros((n, n))
    for a, (ax_a, xa) in enumerate(cols):
        for b, (ax_b, xb) in enumerate(cols):
            if ax_a == ax_b:
                F[a, b] = float(xa @ xb) / sigma[ax_a] ** 2
    return F


def crlb_covariance(information: np.ndarray) -> np.ndarray:
    """Inverse of the Fisher information (pseudo-inverse where it is singular)."""
    return np.linalg.pinv(np.asarray(information, float), hermitian=True)


def crlb_i4_pct(covariance: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """RMS I4,% of an efficient estimator: ``100 sqrt(trace(D C D))``, D = 1 / width."""
    d = 1.0 / (np.asarray(upper, float) - np.asarray(lower, float))
    return float(100.0 * np.sqrt(np.sum(np.diag(covariance) * d * d)))


@dataclass(frozen=True)
class ScenarioBound:
    """The bound of one scenario.

    Attributes
    ----------
    test_set : int
    noise : float
        Multiple of the study's IMU noise.
    param_names : tuple of str
    sigma : ndarray (n,)
        Bound standard deviation of each parameter (its unit).
    i4_pct : float
        RMS I4,% an efficient unbiased estimator would reach.
    """

    test_set: int
    noise: float
    param_names: tuple[str, ...]
    sigma: np.ndarray
    i4_pct: float


def study_bound(test_set: int, noise: float) -> ScenarioBound:
    """The bound of the study's test set at a noise multiple (no simulation needed).

    The true IMU signals are those of the noise-free scenario
    (:func:`fprlog.bench.scenarios.study_problem` at noise 0).
    """
    from fprlog.bench.scenarios import study_problem

    problem, _ = study_problem(test_set, 0.0)
    lo, hi = problem.bounds
    names = tuple(problem.param_names)
    if noise == 0:
        return ScenarioBound(test_set, 0.0, names, np.zeros(len(names)), 0.0)
    segs = problem.segments
    gyro = np.vstack([sg.gyro for sg in segs])
    accel = np.vstack([sg.accel for sg in segs])
    sigma = float(noise) * np.array([STUDY_SIGMA_GYRO] * 3 + [STUDY_SIGMA_ACC] * 3)
    cov = crlb_covariance(imu_fisher_information(names, gyro, accel, sigma))
    return ScenarioBound(test_set, float(noise), names, np.sqrt(np.diag(cov)),
                         crlb_i4_pct(cov, lo, hi))
