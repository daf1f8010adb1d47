"""Vectorised rotation matrices for the UKF's process model (NED, body FRD, ZYX Euler).

Closed forms, written out for speed on (N, 3) batches of sigma points (scipy's
``Rotation`` gives the same numbers, see ``tests/ukf/test_ukf_strapdown.py``,
but costs more per call than the whole filter step on small batches).
"""

from __future__ import annotations

import numpy as np

__all__ = ["dcm_from_euler", "euler_from_dcm", "dcm_from_rotvec"]


def dcm_from_euler(euler: np.ndarray) -> np.ndarray:
    """Body-to-NED rotation C = Rz(yaw) Ry(pitch) Rx(roll) from (N, 3) [roll, pitch, yaw] rad.

    Source study eq. 2.23 (its B_phi B_theta B_psi is C transposed).
    """
    e = np.atleast_2d(euler)
    cr, cp, cy = np.cos(e[:, 0]), np.cos(e[:, 1]), np.cos(e[:, 2])
    sr, sp, sy = np.sin(e[:, 0]), np.sin(e[:, 1]), np.sin(e[:, 2])
    C = np.empty((e.shape[0], 3, 3))
    C[:, 0, 0] = cp * cy
    C[:, 0, 1] = sr * sp * cy - cr * sy
    C[:, 0, 2] = cr * sp * cy + sr * sy
    C[:, 1, 0] = cp * sy
    C[:, 1, 1] = sr * sp * sy + cr * cy
    C[:, 1, 2] = cr * sp * sy - sr * cy
    C[:, 2, 0] = -sp
    C[:, 2, 1] = sr * cp
    C[:, 2, 2] = cr * cp
    return C


def euler_from_dcm(C: np.ndarray) -> np.ndarray:
    """(N, 3) [roll, pitch, yaw] rad from body-to-NED rotations (N, 3, 3); angles in [-pi, pi]."""
    roll = np.arctan2(C[:, 2, 1], C[:, 2, 2])
    pitch = -np.arcsin(np.clip(C[:, 2, 0], -1.0, 1.0))
    yaw = np.arctan2(C[:, 1, 0], C[:, 0, 0])
    return np.column_stack([roll, pitch, yaw])


def dcm_from_rotvec(phi: np.ndarray) -> np.ndarray:
    """Exp of rotation vectors (N, 3) rad: Rodrigues' formula, series below 1e-4 rad.

    ``I + a [phi]x + b [phi]x^2`` with ``a = sin|phi| / |phi|``,
    ``b = (1 - cos|phi|) / |phi|^2``.
    """
    phi = np.atleast_2d(phi)
    th2 = np.einsum("ij,ij->i", phi, phi)
    th = np.sqrt(th2)
    small = th < 1e-4
    safe = np.where(small, 1.0, th)
    a = np.where(small, 1.0 - th2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - th2 / 24.0, (1.0 - np.cos(safe)) / (safe * safe))
    x, y, z = phi[:, 0], phi[:, 1], phi[:, 2]
    K = np.zeros((phi.shape[0], 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -z, y, -x
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = z, -y, x
    return np.eye(3) + a[:, None, None] * K + b[:, None, None] * (K @ K)
