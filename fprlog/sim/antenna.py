"""The GPS antenna's hidden offset from the IMU: where the simulated GPS measures.

A receiver measures the motion of its antenna, at ``r`` (m, body forward-right-down
axes) from the IMU (the vehicle's reference point, where the engines' trajectories
are):

    p_ant = p + C_bn r,    v_ant = v + C_bn (omega_eb x r)

with ``omega_eb`` the body rate relative to the Earth-fixed frame (Groves, *Principles
of GNSS, Inertial, and Multisensor Integrated Navigation Systems*, 2nd ed., 2013,
sec. 14.1.5). The autopilot is told the offset through its parameters (ArduPilot
``GPS_POS1_X|Y|Z``, PX4 ``EKF2_GPS_POS_X|Y|Z``, m, body axes, relative to the body
origin; the IMU's own ``INS_POS1_*`` / ``EKF2_IMU_POS_*`` stay 0 here, the IMU being
that origin), or not: a simulated log declares it or leaves it out.
"""

from __future__ import annotations

import numpy as np

from fprlog.rotations import euler2dcm

__all__ = ["resolve_lever", "antenna_motion", "lever_params", "lever_truth"]


def resolve_lever(lever) -> np.ndarray:
    """The lever arm (3,) m from ``None`` (no offset) or three numbers; ValueError else."""
    if lever is None:
        return np.zeros(3)
    a = np.asarray(lever, dtype=np.float64).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"the GPS lever arm needs three finite numbers (m), got {lever!r}")
    return a


def antenna_motion(pos_ned: np.ndarray, vel_ned: np.ndarray, euler: np.ndarray,
                   rate_body: np.ndarray, lever: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position (n, 3) m and velocity (n, 3) m/s of the antenna at ``lever`` (m, body).

    Parameters
    ----------
    pos_ned, vel_ned : ndarray (n, 3)
        The IMU's NED position (m) and velocity (m/s).
    euler : ndarray (n, 3)
        Roll, pitch, yaw (rad).
    rate_body : ndarray (n, 3)
        Body rate relative to the Earth-fixed frame (rad/s).
    lever : ndarray (3,)
        Antenna relative to the IMU (m, body axes).

    Returns
    -------
    (ndarray, ndarray)
        ``p + C r`` and ``v + C (omega x r)``; the inputs themselves when ``lever`` is 0.
    """
    lever = np.asarray(lever, dtype=np.float64)
    if not np.any(lever):
        return pos_ned, vel_ned
    c_bn = euler2dcm(euler)
    return (pos_ned + np.einsum("nij,j->ni", c_bn, lever),
            vel_ned + np.einsum("nij,nj->ni", c_bn, np.cross(rate_body, lever)))


def lever_params(lever: np.ndarray, declared: bool) -> dict[str, float]:
    """ArduPilot's antenna-position parameters for the log: ``GPS_POS1_X|Y|Z`` (m) when the
    offset is ``declared`` and not zero, else none (the autopilot's default 0)."""
    if not declared or not np.any(lever):
        return {}
    return {f"GPS_POS1_{a}": float(v) for a, v in zip("XYZ", lever)}


def lever_truth(lever: np.ndarray, declared: bool) -> dict[str, object]:
    """The truth file's entries (none for no offset, so that default flights keep their
    truth): ``gps_lever_m`` (body x y z, m, as the shared flights' truth files name it) and
    whether the log's parameters declare it."""
    if not np.any(lever):
        return {}
    return {"gps_lever_m": [float(v) for v in lever], "gps_lever_declared": bool(declared)}
