"""Small kinematic helpers shared by the excitation score and the maneuver classifier.

Attitude on the IMU clock comes from the log's attitude estimate when there is
one (ZYX Euler angles, yaw unwrapped before interpolating); otherwise it is
integrated from the gyro, starting level-from-the-accelerometer with heading 0
(a constant heading offset does not change any excitation measure: GPS noise
is the same in every horizontal direction).
"""

from __future__ import annotations

import numpy as np

from fprlog.rotations import dcm2euler, euler2dcm

__all__ = ["lowpass", "attitude_on_imu", "rates_from_euler", "true_rate_proxy"]


def lowpass(t: np.ndarray, x: np.ndarray, cutoff_hz: float) -> np.ndarray:
    """Zero-phase 2nd-order Butterworth low-pass of ``x`` (rows = samples at times ``t`` s).

    Returns ``x`` unchanged when the cut-off is at or above 0.45 x the sample rate
    or the series is too short to filter.
    """
    x = np.asarray(x, dtype=np.float64)
    if x.shape[0] < 16:
        return x.copy()
    fs = 1.0 / float(np.median(np.diff(t)))
    if cutoff_hz >= 0.45 * fs:
        return x.copy()
    from scipy.signal import butter, sosfiltfilt  # here: importing scipy.signal costs 0.5 s

    sos = butter(2, cutoff_hz, fs=fs, output="sos")
    return sosfiltfilt(sos, x, axis=0, padlen=min(3 * 7, x.shape[0] - 1))


def _integrate(t: np.ndarray, gyro: np.ndarray, accel: np.ndarray) -> np.ndarray:
    """Body -> NED attitude (n, 3, 3) integrated from the gyro, levelled by the first second."""
    from scipy.spatial.transform import Rotation

    n0 = max(int(np.searchsorted(t, t[0] + 1.0)), 1)
    f = np.mean(accel[:n0], axis=0)
    roll = np.arctan2(-f[1], -f[2])
    pitch = np.arctan2(f[0], np.hypot(f[1], f[2]))
    dt = np.diff(t)
    steps = Rotation.from_rotvec(0.5 * (gyro[1:] + gyro[:-1]) * dt[:, None])
    out = np.empty((t.size, 3, 3))
    r = Rotation.from_euler("ZYX", [0.0, pitch, roll])
    out[0] = r.as_matrix()
    for k, s in enumerate(steps):
        r = r * s
        out[k + 1] = r.as_matrix()
    return out


def attitude_on_imu(t_imu: np.ndarray, gyro: np.ndarray, accel: np.ndarray,
                    t_att: np.ndarray | None = None, euler: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Attitude at the IMU times: (dcm (n, 3, 3) body -> NED, euler (n, 3) rad).

    Uses the attitude stream when it covers the IMU times (nearest values held
    at the ends), else integrates the gyro (see the module docstring).
    """
    t_imu = np.asarray(t_imu, dtype=np.float64)
    if t_att is not None and euler is not None and len(t_att) >= 2:
        e = np.asarray(euler, dtype=np.float64)
        cols = [np.unwrap(e[:, j]) if j == 2 else e[:, j] for j in range(3)]
        eu = np.column_stack([np.interp(t_imu, t_att, c) for c in cols])
        return euler2dcm(eu), eu
    dcm = _integrate(t_imu, np.asarray(gyro, float), np.asarray(accel, float))
    eu = dcm2euler(dcm)
    eu[:, 2] = np.unwrap(eu[:, 2])
    return dcm, eu


def rates_from_euler(t: np.ndarray, euler: np.ndarray) -> np.ndarray:
    """Body rates p, q, r (rad/s) from ZYX Euler angles (n, 3) rad, yaw unwrapped.

    The inverse of the Euler kinematics (dissertation eqs. 3.4-3.6):
    p = phi' - psi' sin(theta), q = theta' cos(phi) + psi' cos(theta) sin(phi),
    r = psi' cos(theta) cos(phi) - theta' sin(phi).
    """
    e = np.asarray(euler, dtype=np.float64)
    d = np.gradient(e, np.asarray(t, dtype=np.float64), axis=0)
    phi, theta = e[:, 0], e[:, 1]
    sp, cp, st, ct = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta)
    return np.column_stack([d[:, 0] - d[:, 2] * st,
                            d[:, 1] * cp + d[:, 2] * ct * sp,
                            d[:, 2] * ct * cp - d[:, 1] * sp])


def true_rate_proxy(t: np.ndarray, gyro: np.ndarray, euler: np.ndarray | None,
                    cutoff_hz: float = 2.0) -> np.ndarray:
    """A proxy of the true body rates (rad/s) free of gyro noise, where possible.

    A gain error multiplies the true rate, not the gyro's noise, and the
    integral of white noise grows like a random walk: a proxy built from the
    gyro itself would credit pure noise with exciting the gains. With an
    attitude estimate the rates are differentiated from its low-passed Euler
    angles (``euler`` on the IMU clock, yaw unwrapped); without one the gyro is
    low-passed at ``cutoff_hz / 2``.
    """
    if euler is None:
        return lowpass(t, gyro, 0.5 * cutoff_hz)
    return rates_from_euler(t, lowpass(t, euler, cutoff_hz))
