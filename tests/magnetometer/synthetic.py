"""A seeded synthetic compass flight for the magnetometer tests: attitude, throttle and the
raw field ``A C_bn m_n + b + c thr + noise`` (mGauss), with a slow attitude error that the
fit's attitude does not know."""

from __future__ import annotations

import numpy as np

from fprlog.magnetometer.fit import field_body, pack

M_NED = np.array([165.87, -70.53, -147.65])
A_TRUE = np.array([[1.0187, 0.0245, -0.0173], [0.0245, 0.9403, -0.0075],
                   [-0.0173, -0.0075, 1.0429]])
B_TRUE = np.array([-218.8, -80.4, 224.4])
C_TRUE = np.array([-36.9, -22.5, -38.5])
THETA_TRUE = pack(A_TRUE, B_TRUE, C_TRUE)


def gauss_markov(t, sigma, tau, rng):
    """One draw of a first-order Gauss-Markov process per column of ``sigma``."""
    a = np.exp(-np.diff(t, prepend=t[0]) / tau)
    x = np.zeros((t.size, len(sigma)))
    w = rng.standard_normal((t.size, len(sigma)))
    x[0] = w[0]
    for i in range(1, t.size):
        x[i] = a[i] * x[i - 1] + np.sqrt(1 - a[i] ** 2) * w[i]
    return x * np.asarray(sigma)


def flight(seed: int = 1, *, duration: float = 300.0, rate: float = 25.0, tilt: bool = True,
           throttle_varies: bool = True, attitude_error_deg=(0.05, 0.05, 0.3),
           noise: float = 1.5, segment_s: float = 30.0):
    """(t, y, euler_known, throttle, segment, euler_true)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration, 1.0 / rate)
    yaw = np.cumsum(np.where((t // 40) % 2 == 0, 0.25, -0.18)) / rate
    roll = np.radians(30.0) * np.sin(2 * np.pi * t / 47.0) if tilt else np.zeros_like(t)
    pitch = np.radians(10.0) * np.sin(2 * np.pi * t / 31.0) if tilt else np.zeros_like(t)
    eul = np.column_stack([roll, pitch, yaw])
    thr = (np.clip(0.55 + 0.25 * np.sin(2 * np.pi * t / 53.0), 0, 1) if throttle_varies
           else np.full(t.size, 0.6))
    h = field_body(eul, M_NED)
    y = h @ A_TRUE.T + B_TRUE + np.outer(thr, C_TRUE) + noise * rng.standard_normal((t.size, 3))
    segment = (t // segment_s).astype(int)
    err = np.zeros_like(eul)
    for s in np.unique(segment):
        w = segment == s
        err[w] = gauss_markov(t[w], np.radians(attitude_error_deg), 30.0, rng)
    return t, y, eul + err, thr, segment, eul
