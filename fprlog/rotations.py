"""Attitude representations and the conversions between them, vectorised over rows.

Frame convention (the only one in fprlog)
-----------------------------------------
Navigation frame NED (north, east, down), body frame FRD (forward, right, down).

* **Euler angles** ``[roll, pitch, yaw]`` (rad), the aerospace ZYX sequence: from
  NED, turn by yaw about z, then by pitch about the new y, then by roll about the
  new x to reach the body axes. Shape (N, 3).
* **DCM** ``C`` (N, 3, 3) is body-to-NED: ``v_ned = C @ v_body`` and
  ``C = Rz(yaw) Ry(pitch) Rx(roll)``, each ``R`` an elementary rotation (its
  transpose is the study's ``B_phi B_theta B_psi``, dissertation eq. 2.23).
* **Quaternion** ``[w, x, y, z]`` (N, 4), scalar first, Hamilton product, the
  same body-to-NED rotation: ``C(q)`` is the usual Hamilton rotation matrix.
  This is what PX4's ``vehicle_attitude.q`` and MAVLink's
  ``ATTITUDE_QUATERNION.q1..q4`` hold (their "rotation from NED to body frame"
  describes the turn of the axes, which is the same matrix acting on vectors
  from body to NED).
* **Rotation vector** ``phi`` (N, 3) rad: axis times angle, ``exp([phi]x)``.

Functions are named ``source2target``; every input is taken as rows (a single
(3,) or (4,) row is promoted to one row) and outputs keep the row dimension.
Angles out of :func:`dcm2euler` and :func:`quat2euler` are atan2 / asin values:
roll and yaw in [-pi, pi], pitch in [-pi/2, pi/2]; :func:`wrap_pi` maps angles
into [-pi, pi).
"""

from __future__ import annotations

import numpy as np

__all__ = ["elementary_dcm", "euler2dcm", "dcm2euler", "euler2quat", "quat2euler", "quat2dcm",
           "rotvec2dcm", "wrap_pi"]


def wrap_pi(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped into [-pi, pi).

    Parameters
    ----------
    angle : array_like
        Angles (rad), any shape.

    Returns
    -------
    ndarray
        ``(angle + pi) mod 2 pi - pi`` (rad), float64, same shape.
    """
    return (np.asarray(angle, dtype=np.float64) + np.pi) % (2.0 * np.pi) - np.pi


def elementary_dcm(axis: int, angle: np.ndarray) -> np.ndarray:
    """Elementary rotations about body ``axis`` (0 = x, 1 = y, 2 = z) by ``angle`` (N,) rad.

    Returns
    -------
    ndarray, shape (N, 3, 3)
        The matrices taking vectors from the rotated frame to the original one.
    """
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros((angle.shape[0], 3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R[:, axis, axis] = 1.0
    R[:, i, i] = c
    R[:, j, j] = c
    R[:, i, j] = -s
    R[:, j, i] = s
    return R


def euler2dcm(euler: np.ndarray) -> np.ndarray:
    """Body-to-NED DCMs from ZYX Euler angles.

    Parameters
    ----------
    euler : array_like, shape (N, 3) or (3,)
        ``[roll, pitch, yaw]`` (rad).

    Returns
    -------
    ndarray, shape (N, 3, 3)
        ``C = Rz(yaw) Ry(pitch) Rx(roll)`` (dimensionless), the product of the
        three elementary rotations.
    """
    e = np.atleast_2d(np.asarray(euler, dtype=np.float64))
    return elementary_dcm(2, e[:, 2]) @ elementary_dcm(1, e[:, 1]) @ elementary_dcm(0, e[:, 0])


def dcm2euler(C: np.ndarray) -> np.ndarray:
    """ZYX Euler angles of body-to-NED DCMs.

    Parameters
    ----------
    C : array_like, shape (N, 3, 3) or (3, 3)
        Body-to-NED rotation matrices (dimensionless).

    Returns
    -------
    ndarray, shape (N, 3)
        ``roll = atan2(C32, C33)``, ``pitch = -asin(C31)`` (C31 clipped to [-1, 1]),
        ``yaw = atan2(C21, C11)`` (rad); roll and yaw in [-pi, pi].
    """
    C = np.asarray(C, dtype=np.float64)
    if C.ndim == 2:
        C = C[None]
    roll = np.arctan2(C[:, 2, 1], C[:, 2, 2])
    pitch = -np.arcsin(np.clip(C[:, 2, 0], -1.0, 1.0))
    yaw = np.arctan2(C[:, 1, 0], C[:, 0, 0])
    return np.column_stack([roll, pitch, yaw])


def euler2quat(euler: np.ndarray) -> np.ndarray:
    """Body-to-NED quaternions of ZYX Euler angles.

    Works on real and complex angles alike (the complex-step Jacobian of the
    model sends complex initial attitudes through it): the dtype is kept.

    Parameters
    ----------
    euler : array_like, shape (N, 3) or (3,)
        ``[roll, pitch, yaw]`` (rad).

    Returns
    -------
    ndarray, shape (N, 4)
        Unit quaternions ``[w, x, y, z]`` (dimensionless), the half-angle product
        ``qz(yaw) qy(pitch) qx(roll)``; the sign is whatever that product gives
        (w may be negative).
    """
    e = np.atleast_2d(np.asarray(euler))
    roll, pitch, yaw = e[:, 0], e[:, 1], e[:, 2]
    cr, sr = np.cos(0.5 * roll), np.sin(0.5 * roll)
    cp, sp = np.cos(0.5 * pitch), np.sin(0.5 * pitch)
    cy, sy = np.cos(0.5 * yaw), np.sin(0.5 * yaw)
    return np.column_stack([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])


def _unit_quat(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Components w, x, y, z (N,) of the rows of ``q`` divided by their norm; NaN for zero rows."""
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    with np.errstate(invalid="ignore", divide="ignore"):
        w, x, y, z = (q / np.linalg.norm(q, axis=1, keepdims=True)).T
    return w, x, y, z


def quat2euler(q: np.ndarray) -> np.ndarray:
    """ZYX Euler angles of body-to-NED quaternions.

    Parameters
    ----------
    q : array_like, shape (N, 4) or (4,)
        Quaternions ``[w, x, y, z]`` (any norm; normalised here, a zero row gives NaN).

    Returns
    -------
    ndarray, shape (N, 3)
        ``roll = atan2(2(wx + yz), 1 - 2(x^2 + y^2))``, ``pitch = asin(2(wy - xz))``
        (argument clipped to [-1, 1]), ``yaw = atan2(2(wz + xy), 1 - 2(y^2 + z^2))``
        (rad; Diebel 2006, "Representing attitude", eq. 290, 3-2-1 sequence).
    """
    w, x, y, z = _unit_quat(q)
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - x * z), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.column_stack([roll, pitch, yaw])


def quat2dcm(q: np.ndarray) -> np.ndarray:
    """Body-to-NED DCMs of quaternions.

    Parameters
    ----------
    q : array_like, shape (N, 4) or (4,)
        Quaternions ``[w, x, y, z]`` (any norm; normalised here, a zero row gives NaN).

    Returns
    -------
    ndarray, shape (N, 3, 3)
        The Hamilton rotation matrix of each unit quaternion (dimensionless).
    """
    w, x, y, z = _unit_quat(q)
    C = np.empty((w.shape[0], 3, 3))
    C[:, 0, 0] = 1.0 - 2.0 * (y * y + z * z)
    C[:, 0, 1] = 2.0 * (x * y - w * z)
    C[:, 0, 2] = 2.0 * (x * z + w * y)
    C[:, 1, 0] = 2.0 * (x * y + w * z)
    C[:, 1, 1] = 1.0 - 2.0 * (x * x + z * z)
    C[:, 1, 2] = 2.0 * (y * z - w * x)
    C[:, 2, 0] = 2.0 * (x * z - w * y)
    C[:, 2, 1] = 2.0 * (y * z + w * x)
    C[:, 2, 2] = 1.0 - 2.0 * (x * x + y * y)
    return C


def rotvec2dcm(phi: np.ndarray) -> np.ndarray:
    """DCMs of rotation vectors: Rodrigues' formula, its series below 1e-4 rad.

    ``I + a [phi]x + b [phi]x^2`` with ``a = sin|phi| / |phi|`` and
    ``b = (1 - cos|phi|) / |phi|^2``.

    Parameters
    ----------
    phi : array_like, shape (N, 3) or (3,)
        Rotation vectors (rad).

    Returns
    -------
    ndarray, shape (N, 3, 3)
        ``exp([phi]x)`` (dimensionless).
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
