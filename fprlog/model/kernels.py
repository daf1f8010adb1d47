"""Numba kernel: the kinematic model integrated on the IMU clock, outputs and residuals.

One kernel, :func:`sweep`, compiled once for one signature (float64 arrays) and kept in
fprlog's on-disk cache (:mod:`fprlog.jit`): it simulates B parameter sets one after
the other and writes their weighted residuals. Derivatives are central differences
of it (:meth:`fprlog.model.problem.OutputErrorProblem.residuals_and_jacobian`); the
kernel is compiled without fast-math flags, so that its results do not depend on how
LLVM vectorised a loop for the arrays' memory alignment, and a difference quotient is
the same in every process. It releases the GIL, so segments run in parallel threads.

State (10 values): velocity (body ``u v w`` for the study's form, NED for the
navigation form), attitude as a unit quaternion ``qw qx qy qz`` (body -> NED,
the ZYX Euler equations of dissertation eq. 3.4 without their singularity) and
NED position. Equations (dissertation eqs. 3.1-3.5, Stevens & Lewis 2003
sec. 1.7):

    body form:  dv_b/dt = f + C^T [0 0 g] - omega x v_b,   dp/dt = C v_b,
                dq/dt   = 0.5 q (x) [0, omega]
    nav form:   dv_n/dt = C f + [0 0 g] - 2 Omega x v_n,    dp/dt = v_n,
                dq/dt   = 0.5 q (x) [0, omega - C^T Omega]

The navigation form is written in an Earth-fixed local-level (tangent-plane NED)
frame at the flight's reference point: ``Omega`` is the Earth's rotation rate in
that frame, ``7.292115e-5 [cos(lat), 0, -sin(lat)]`` rad/s, which a strapdown gyro
senses on top of the rotation relative to the Earth, and ``2 Omega x v_n`` the
Coriolis acceleration (Titterton & Weston, *Strapdown Inertial Navigation
Technology*, 2nd ed., 2004, sec. 3.4.2); the centrifugal part is inside the normal
gravity ``g``. ``Omega = 0`` gives the study's flat, non-rotating Earth.

with ``omega`` and ``f`` the corrected gyro and accelerometer signals
``true = (measured - bias) / gain`` (eq. 3.6). Integration: classical RK4 per
IMU interval using the samples at both ends and a cubic-interpolated midpoint
(4th order overall); the quaternion is renormalised after each step. Outputs at
measurement times come from the cubic Hermite interpolant of the state between
the two neighbouring IMU samples, built from the states and their derivatives at
both ends (4th order, no rounding to the nearest sample).

GPS outputs are those of the antenna, at ``r`` (m, body axes) from the IMU
(Groves, *Principles of GNSS, Inertial, and Multisensor Integrated Navigation
Systems*, 2nd ed., 2013, sec. 14.1.5 and eqs. 14.19-14.20; the lever arm):

    p_ant = p + C r,    v_ant = v_n + C (omega_eb x r)

with ``omega_eb`` the corrected body rate relative to the Earth-fixed frame at the
measurement time (quadratic through the corrected gyro at the interval's ends and
midpoint); ground speed and course are those of ``v_ant``, and a body-velocity channel
in the GPS group is ``v_b + omega_eb x r``. Other groups see the IMU's point.

Two passes per trajectory: the integration stores the state (and the body rate) at
every measurement time; a second pass turns those states into outputs one channel at a time, in
straight loops over the samples that LLVM vectorises (the attitude and air-data
angles use a branch-free atan2, :func:`_atan2_real`). Compiled with numpy's error
model, so that a division is not guarded by a zero test (which stops vectorisation).
"""

from __future__ import annotations

import subprocess

import numpy as np
from numba import njit as _numba_njit, types as _t

from fprlog.jit import is_cached, njit as _cached_njit, wait_until

__all__ = ["sweep", "SIGNATURE", "compile_sweep", "sweep_is_cached", "midpoint_weights"]

_PI = np.pi
_TWO_PI = 2.0 * np.pi


def midpoint_weights(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lagrange weights giving each IMU interval's midpoint value from 4 neighbours.

    Parameters
    ----------
    t : ndarray (N,)
        IMU sample times (s), strictly increasing, ``N >= 4``.

    Returns
    -------
    idx : ndarray (N-1, 4) of int
        Sample indices used for interval ``i`` (``i-1 .. i+2``, shifted inwards at the ends).
    wts : ndarray (N-1, 4)
        Cubic Lagrange weights at ``(t[i] + t[i+1]) / 2``; for uniform sampling
        ``(-1, 9, 9, -1) / 16``.
    """
    n = t.size
    start = np.clip(np.arange(n - 1) - 1, 0, n - 4)
    idx = start[:, None] + np.arange(4)[None, :]
    tm = 0.5 * (t[:-1] + t[1:])
    nodes = t[idx]
    wts = np.ones((n - 1, 4))
    for a in range(4):
        for b in range(4):
            if a != b:
                wts[:, a] *= (tm - nodes[:, b]) / (nodes[:, a] - nodes[:, b])
    return idx, wts


_P = (-8.750608600031904122785e-1, -1.615753718733365076637e1, -7.500855792314704667340e1,
      -1.228866684490136173410e2, -6.485021904942025371773e1)
_Q = (2.485846490142306297962e1, 1.650270098316988542046e2, 4.328810604912902668951e2,
      4.853903996359136964868e2, 1.945506571482613964425e2)
_MOREBITS = 6.123233995736765886130e-17


@_numba_njit
def _atan2_real(y, x):
    """Branch-free atan2 of floats (vectorisable): octant reduction and the
    Cephes ``atan`` rational approximation (Moshier 1989), error below 2 ulp."""
    ax = abs(x)
    ay = abs(y)
    mx = max(ax, ay)
    mn = min(ax, ay)
    big = (mn > 0.66 * mx) * 1.0
    num = mn - big * mx
    den = mx + big * mn
    den = den + (den == 0.0) * 1.0
    z = num / den
    z2 = z * z
    p = (((_P[0] * z2 + _P[1]) * z2 + _P[2]) * z2 + _P[3]) * z2 + _P[4]
    q = ((((z2 + _Q[0]) * z2 + _Q[1]) * z2 + _Q[2]) * z2 + _Q[3]) * z2 + _Q[4]
    r = z + z * (z2 * p / q) + big * (0.25 * _PI + 0.5 * _MOREBITS)
    swap = (ay > ax) * 1.0
    r = swap * (0.5 * _PI + _MOREBITS) + (1.0 - 2.0 * swap) * r
    neg_x = (x < 0.0) * 1.0
    r = neg_x * _PI + (1.0 - 2.0 * neg_x) * r
    return (1.0 - 2.0 * (y < 0.0)) * r


@_numba_njit
def _deriv(nav, x, wx, wy, wz, fx, fy, fz, g, on, oe, od):
    """State derivative (see module docstring); ``x`` is the 10-tuple state, ``on oe od``
    the Earth rate in the navigation frame (rad/s; zeros for a flat, non-rotating Earth)."""
    vx, vy, vz, qw, qx, qy, qz = x[0], x[1], x[2], x[3], x[4], x[5], x[6]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = _rot_raw(qw, qx, qy, qz)
    if nav:
        # body rate relative to the Earth-fixed frame: omega_ib - C^T omega_ie
        wx = wx - (r00 * on + r10 * oe + r20 * od)
        wy = wy - (r01 * on + r11 * oe + r21 * od)
        wz = wz - (r02 * on + r12 * oe + r22 * od)
    dqw = 0.5 * (-qx * wx - qy * wy - qz * wz)
    dqx = 0.5 * (qw * wx + qy * wz - qz * wy)
    dqy = 0.5 * (qw * wy + qz * wx - qx * wz)
    dqz = 0.5 * (qw * wz + qx * wy - qy * wx)
    if nav:
        # specific force plus gravity, less the Coriolis acceleration 2 omega_ie x v
        dvx = r00 * fx + r01 * fy + r02 * fz - 2.0 * (oe * vz - od * vy)
        dvy = r10 * fx + r11 * fy + r12 * fz - 2.0 * (od * vx - on * vz)
        dvz = r20 * fx + r21 * fy + r22 * fz + g - 2.0 * (on * vy - oe * vx)
        dpx = vx
        dpy = vy
        dpz = vz
    else:
        dvx = fx + g * r20 - (wy * vz - wz * vy)
        dvy = fy + g * r21 - (wz * vx - wx * vz)
        dvz = fz + g * r22 - (wx * vy - wy * vx)
        dpx = r00 * vx + r01 * vy + r02 * vz
        dpy = r10 * vx + r11 * vy + r12 * vz
        dpz = r20 * vx + r21 * vy + r22 * vz
    return (dvx, dvy, dvz, dqw, dqx, dqy, dqz, dpx, dpy, dpz)


@_numba_njit
def _axpy(x, a, k):
    return (x[0] + a * k[0], x[1] + a * k[1], x[2] + a * k[2], x[3] + a * k[3],
            x[4] + a * k[4], x[5] + a * k[5], x[6] + a * k[6], x[7] + a * k[7],
            x[8] + a * k[8], x[9] + a * k[9])


@_numba_njit
def _rk4_combine(x, h6, k1, k2, k3, k4):
    y = (x[0] + h6 * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0]),
         x[1] + h6 * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1]),
         x[2] + h6 * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2]),
         x[3] + h6 * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3]),
         x[4] + h6 * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4]),
         x[5] + h6 * (k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5]),
         x[6] + h6 * (k1[6] + 2.0 * (k2[6] + k3[6]) + k4[6]),
         x[7] + h6 * (k1[7] + 2.0 * (k2[7] + k3[7]) + k4[7]),
         x[8] + h6 * (k1[8] + 2.0 * (k2[8] + k3[8]) + k4[8]),
         x[9] + h6 * (k1[9] + 2.0 * (k2[9] + k3[9]) + k4[9]))
    # one Newton step for 1/sqrt(n2) about 1: |q|^2 = 1 + O(h^5), so the neglected
    # term O((n2 - 1)^2) is below rounding; it avoids a division and a square root
    inv = 0.5 * (3.0 - (y[3] * y[3] + y[4] * y[4] + y[5] * y[5] + y[6] * y[6]))
    return (y[0], y[1], y[2], y[3] * inv, y[4] * inv, y[5] * inv, y[6] * inv, y[7], y[8], y[9])


@_numba_njit
def _hermite(x0, f0, x1, f1, s, h):
    """Cubic Hermite interpolant at fraction ``s`` of an interval of length ``h``."""
    s2 = s * s
    s3 = s2 * s
    a0 = 2.0 * s3 - 3.0 * s2 + 1.0
    b0 = (s3 - 2.0 * s2 + s) * h
    a1 = -2.0 * s3 + 3.0 * s2
    b1 = (s3 - s2) * h
    return (a0 * x0[0] + b0 * f0[0] + a1 * x1[0] + b1 * f1[0],
            a0 * x0[1] + b0 * f0[1] + a1 * x1[1] + b1 * f1[1],
            a0 * x0[2] + b0 * f0[2] + a1 * x1[2] + b1 * f1[2],
            a0 * x0[3] + b0 * f0[3] + a1 * x1[3] + b1 * f1[3],
            a0 * x0[4] + b0 * f0[4] + a1 * x1[4] + b1 * f1[4],
            a0 * x0[5] + b0 * f0[5] + a1 * x1[5] + b1 * f1[5],
            a0 * x0[6] + b0 * f0[6] + a1 * x1[6] + b1 * f1[6],
            a0 * x0[7] + b0 * f0[7] + a1 * x1[7] + b1 * f1[7],
            a0 * x0[8] + b0 * f0[8] + a1 * x1[8] + b1 * f1[8],
            a0 * x0[9] + b0 * f0[9] + a1 * x1[9] + b1 * f1[9])


@_numba_njit
def _store(S, k, x, w):
    """Column ``k`` of the state table ``S`` (13, E) from the state tuple ``x`` and the
    body rate ``w`` (3-tuple, rad/s)."""
    S[0, k], S[1, k], S[2, k], S[3, k], S[4, k] = x[0], x[1], x[2], x[3], x[4]
    S[5, k], S[6, k], S[7, k], S[8, k], S[9, k] = x[5], x[6], x[7], x[8], x[9]
    S[10, k], S[11, k], S[12, k] = w[0], w[1], w[2]


@_numba_njit
def _rate_at(nav, u0, um_, u1, s, x, on, oe, od):
    """Corrected body rate relative to the Earth-fixed frame (rad/s) at fraction ``s`` of
    an IMU interval: the quadratic through the corrected gyro at its start ``u0``,
    midpoint ``um_`` and end ``u1``, less ``C^T omega_ie`` (navigation form) at the
    interpolated state ``x``."""
    a0 = (2.0 * s - 1.0) * (s - 1.0)
    am = 4.0 * s * (1.0 - s)
    a1 = s * (2.0 * s - 1.0)
    wx = a0 * u0[0] + am * um_[0] + a1 * u1[0]
    wy = a0 * u0[1] + am * um_[1] + a1 * u1[1]
    wz = a0 * u0[2] + am * um_[2] + a1 * u1[2]
    if nav:
        c = _rotation(x[3], x[4], x[5], x[6])
        wx = wx - (c[0] * on + c[3] * oe + c[6] * od)
        wy = wy - (c[1] * on + c[4] * oe + c[7] * od)
        wz = wz - (c[2] * on + c[5] * oe + c[8] * od)
    return (wx, wy, wz)


@_numba_njit
def _rotation(qw, qx, qy, qz):
    """Body -> NED rotation (row-major 9-tuple) of the quaternion after one Newton
    normalisation step (``|q|^2 - 1 = O(h^4)`` after RK4, so the step is exact to rounding)."""
    inv = 0.5 * (3.0 - (qw * qw + qx * qx + qy * qy + qz * qz))
    return _rot_raw(qw * inv, qx * inv, qy * inv, qz * inv)


@_numba_njit
def _rot_raw(qw, qx, qy, qz):
    """Body -> NED rotation (row-major 9-tuple) of a unit quaternion."""
    return (1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (qx * qy - qw * qz), 2.0 * (qx * qz + qw * qy),
            2.0 * (qx * qy + qw * qz), 1.0 - 2.0 * (qx * qx + qz * qz), 2.0 * (qy * qz - qw * qx),
            2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy))


@_numba_njit
def _velocities(nav, v0, v1, v2, c):
    """NED and body velocity ``(vn, ve, vd, vu, vv, vw)`` from the velocity state and ``c``."""
    if nav:
        return (v0, v1, v2, c[0] * v0 + c[3] * v1 + c[6] * v2, c[1] * v0 + c[4] * v1 + c[7] * v2,
                c[2] * v0 + c[5] * v1 + c[8] * v2)
    return (c[0] * v0 + c[1] * v1 + c[2] * v2, c[3] * v0 + c[4] * v1 + c[5] * v2,
            c[6] * v0 + c[7] * v1 + c[8] * v2, v0, v1, v2)


@_numba_njit
def _antenna_velocities(nav, v0, v1, v2, c, w0, w1, w2, lx, ly, lz):
    """:func:`_velocities` of the point at ``l`` (m, body axes) from the IMU: body
    velocity plus ``omega x l`` for the body rate ``w`` (rad/s), NED velocity plus
    ``C (omega x l)``."""
    v = _velocities(nav, v0, v1, v2, c)
    bx = w1 * lz - w2 * ly
    by = w2 * lx - w0 * lz
    bz = w0 * ly - w1 * lx
    return (v[0] + c[0] * bx + c[1] * by + c[2] * bz, v[1] + c[3] * bx + c[4] * by + c[5] * bz,
            v[2] + c[6] * bx + c[7] * by + c[8] * bz, v[3] + bx, v[4] + by, v[5] + bz)


@_numba_njit
def _air(nav, v0, v1, v2, qw, qx, qy, qz, wn, we, wd):
    """Air-relative body velocity ``(u, v, w)`` for NED wind ``wn we wd`` (m/s)."""
    c = _rotation(qw, qx, qy, qz)
    v = _velocities(nav, v0, v1, v2, c)
    an, ae, ad = v[0] - wn, v[1] - we, v[2] - wd
    return (c[0] * an + c[3] * ae + c[6] * ad, c[1] * an + c[4] * ae + c[7] * ad,
            c[2] * an + c[5] * ae + c[8] * ad)


@_numba_njit
def _channel_values(code, nav, S, k0, n, r, wn, we, wd, lx, ly, lz):
    """Model values of output channel ``code`` (see :mod:`fprlog.model.channels`) at the
    stored states ``S[:, k0:k0+n]`` into ``r[:n]``; one straight loop per channel. The
    position and velocity channels are those of the point at ``lx ly lz`` (m, body axes)
    from the IMU (the GPS antenna; zeros for the IMU's own point)."""
    s0, s1, s2 = S[0, k0:k0 + n], S[1, k0:k0 + n], S[2, k0:k0 + n]
    qw, qx, qy, qz = S[3, k0:k0 + n], S[4, k0:k0 + n], S[5, k0:k0 + n], S[6, k0:k0 + n]
    w0, w1, w2 = S[10, k0:k0 + n], S[11, k0:k0 + n], S[12, k0:k0 + n]
    if code <= 2:
        p = S[7 + code, k0:k0 + n]
        for j in range(n):
            c = _rotation(qw[j], qx[j], qy[j], qz[j])
            r[j] = p[j] + (c[3 * code] * lx + c[3 * code + 1] * ly + c[3 * code + 2] * lz)
    elif code == 9:
        for j in range(n):
            c = _rotation(qw[j], qx[j], qy[j], qz[j])
            r[j] = _atan2_real(c[7], c[8])
    elif code == 10:
        for j in range(n):
            c = _rotation(qw[j], qx[j], qy[j], qz[j])
            r[j] = _atan2_real(-c[6], np.sqrt(c[0] * c[0] + c[3] * c[3]))
    elif code == 11:
        for j in range(n):
            c = _rotation(qw[j], qx[j], qy[j], qz[j])
            r[j] = _atan2_real(c[3], c[0])
    elif code == 17:
        for j in range(n):
            a = _air(nav, s0[j], s1[j], s2[j], qw[j], qx[j], qy[j], qz[j], wn, we, wd)
            r[j] = a[0] * a[0] + a[1] * a[1] + a[2] * a[2]
    elif code <= 5 or code >= 14:
        m = code - 3 if code <= 5 else code - 11
        for j in range(n):
            c = _rotation(qw[j], qx[j], qy[j], qz[j])
            r[j] = _antenna_velocities(nav, s0[j], s1[j], s2[j], c, w0[j], w1[j], w2[j],
                                       lx, ly, lz)[m]
    elif code == 12:
        for j in range(n):
            v = _antenna_velocities(nav, s0[j], s1[j], s2[j],
                                    _rotation(qw[j], qx[j], qy[j], qz[j]), w0[j], w1[j], w2[j],
                                    lx, ly, lz)
            r[j] = np.sqrt(v[0] * v[0] + v[1] * v[1])
    elif code == 13:
        for j in range(n):
            v = _antenna_velocities(nav, s0[j], s1[j], s2[j],
                                    _rotation(qw[j], qx[j], qy[j], qz[j]), w0[j], w1[j], w2[j],
                                    lx, ly, lz)
            r[j] = _atan2_real(v[1], v[0])
    elif code == 6:
        for j in range(n):
            a = _air(nav, s0[j], s1[j], s2[j], qw[j], qx[j], qy[j], qz[j], wn, we, wd)
            r[j] = np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    elif code == 7:
        for j in range(n):
            a = _air(nav, s0[j], s1[j], s2[j], qw[j], qx[j], qy[j], qz[j], wn, we, wd)
            r[j] = _atan2_real(a[2], a[0])
    else:
        for j in range(n):
            a = _air(nav, s0[j], s1[j], s2[j], qw[j], qx[j], qy[j], qz[j], wn, we, wd)
            r[j] = _atan2_real(a[1], np.sqrt(a[0] * a[0] + a[2] * a[2]))


#: smallest squared airspeed (m^2/s^2) the pitot channel takes the root of
_PITOT_FLOOR = 1e-6


@_numba_njit
def _finish_channel(code, r, n, ymeas, wts, k, d):
    """Weighted residuals ``r[:n]`` from model values ``r`` (dissertation eq. 5.4 output
    gain ``k`` and bias ``d``); angles wrapped to [-pi, pi). The pitot channel (code 17)
    holds ``V_T^2`` and is linear in pressure: ``sqrt(k V_T^2 + d)``, its argument floored
    at :data:`_PITOT_FLOOR`."""
    if code == 17:
        for j in range(n):
            q = k * r[j] + d
            if q < _PITOT_FLOOR:
                q = _PITOT_FLOOR
            r[j] = wts[j] * (np.sqrt(q) - ymeas[j])
        return
    wrap = 1.0 if (code == 9 or code == 11 or code == 13) else 0.0
    for j in range(n):
        e = k * r[j] + d - ymeas[j]
        e = e - wrap * _TWO_PI * np.floor((e + _PI) / _TWO_PI)
        r[j] = wts[j] * e


@_numba_njit
def _corrected(um, row, ig, cg):
    return (um[row, 0] * ig[0] + cg[0], um[row, 1] * ig[1] + cg[1], um[row, 2] * ig[2] + cg[2],
            um[row, 3] * ig[3] + cg[3], um[row, 4] * ig[4] + cg[4], um[row, 5] * ig[5] + cg[5])


def _sweep(t, um, umid, earth, nav, imu, x0, wind, lever, dt, grp_start, grp_gps, ev_t,
           grp_chan_start, chan_code, chan_row0, outk, outd, ymeas, wts, R):
    """Simulate ``B`` parameter sets over one segment and write weighted residuals.

    Parameters
    ----------
    t : (N,) float64
        IMU times (s).
    um : (N, 6) float64
        Measured gyro (rad/s) and accelerometer (m/s^2) samples.
    umid : (N-1, 6) float64
        Measured signals at the interval midpoints (cubic interpolation).
    earth : (4,) float64
        Gravity (m/s^2, down) and the Earth rate in the navigation frame
        ``omega_ie`` north, east, down (rad/s; zeros: flat, non-rotating Earth). Used
        by the navigation form only; the body form is the study's flat-earth model.
    nav : bool
        Navigation form (NED velocity state) instead of the body form.
    imu : (B, 12) float64
        gyro bias xyz, gyro gain xyz, accel bias xyz, accel gain xyz.
    x0 : (B, 10) float64
        Initial states.
    wind : (B, 3) float64
        Constant NED wind (m/s) for the air-data outputs.
    lever : (B, 3) float64
        GPS antenna position relative to the IMU (m, body axes) for the GPS groups'
        position and velocity outputs.
    dt : (B,) float64
        Time offset (s) subtracted from the times of the GPS groups.
    grp_start : (G+1,) int64
        Event ranges of each measurement group in ``ev_t``.
    grp_gps : (G,) bool
        Whether the group is a GPS one: its times shifted by ``dt``, its outputs those
        of the antenna at ``lever``.
    ev_t : (E,) float64
        Measurement times, sorted within each group.
    grp_chan_start : (G+1,) int64
        Channel ranges of each group.
    chan_code, chan_row0 : (C,) int64
        Channel code and first residual row of each channel.
    outk, outd : (B, C) float64
        Output gain and bias per channel (dissertation eq. 5.4).
    ymeas, wts : (M,) float64
        Measured output and weight (1 / sigma) per residual row.
    R : (B, M) float64
        Output: ``R[b, row] = wts * (outk * y_model + outd - ymeas)``, angle
        channels wrapped to [-pi, pi).
    """
    for b in range(imu.shape[0]):
        _trajectory(nav, b, t, um, umid, earth, imu, x0, wind, lever, dt, grp_start, grp_gps,
                    ev_t, grp_chan_start, chan_code, chan_row0, outk, outd, ymeas, wts, R)


@_numba_njit
def _trajectory(nav, b, t, um, umid, earth, imu, x0, wind, lever, dt, grp_start, grp_gps,
                ev_t, grp_chan_start, chan_code, chan_row0, outk, outd, ymeas, wts, R):
    """One parameter set ``b`` of :func:`_sweep`."""
    n = t.size
    n_groups = grp_start.size - 1
    g, on, oe, od = earth[0], earth[1], earth[2], earth[3]
    if True:
        ig = (1.0 / imu[b, 3], 1.0 / imu[b, 4], 1.0 / imu[b, 5],
              1.0 / imu[b, 9], 1.0 / imu[b, 10], 1.0 / imu[b, 11])
        cg = (-imu[b, 0] * ig[0], -imu[b, 1] * ig[1], -imu[b, 2] * ig[2],
              -imu[b, 6] * ig[3], -imu[b, 7] * ig[4], -imu[b, 8] * ig[5])
        wn, we, wd = wind[b, 0], wind[b, 1], wind[b, 2]
        x = (x0[b, 0], x0[b, 1], x0[b, 2], x0[b, 3], x0[b, 4], x0[b, 5], x0[b, 6],
             x0[b, 7], x0[b, 8], x0[b, 9])
        u = _corrected(um, 0, ig, cg)
        f = _deriv(nav, x, u[0], u[1], u[2], u[3], u[4], u[5], g, on, oe, od)
        ptr = grp_start[:-1].copy()
        S = np.empty((13, ev_t.size), dtype=R.dtype)
        for i in range(n - 1):
            h = t[i + 1] - t[i]
            u0 = u
            um_ = _corrected(umid, i, ig, cg)
            k2 = _deriv(nav, _axpy(x, 0.5 * h, f), um_[0], um_[1], um_[2], um_[3], um_[4],
                        um_[5], g, on, oe, od)
            k3 = _deriv(nav, _axpy(x, 0.5 * h, k2), um_[0], um_[1], um_[2], um_[3], um_[4],
                        um_[5], g, on, oe, od)
            u = _corrected(um, i + 1, ig, cg)
            k4 = _deriv(nav, _axpy(x, h, k3), u[0], u[1], u[2], u[3], u[4], u[5], g, on, oe, od)
            xn = _rk4_combine(x, h / 6.0, f, k2, k3, k4)
            fn = _deriv(nav, xn, u[0], u[1], u[2], u[3], u[4], u[5], g, on, oe, od)
            last = i == n - 2
            for grp in range(n_groups):
                shift = dt[b] if grp_gps[grp] else 0.0 * dt[b]
                while ptr[grp] < grp_start[grp + 1]:
                    te = ev_t[ptr[grp]] - shift
                    if te > t[i + 1] and not last:
                        break
                    s = (te - t[i]) * (1.0 / h)
                    if te == t[i + 1]:
                        xs = xn
                        s = 1.0
                    else:
                        xs = _hermite(x, f, xn, fn, s, h)
                    _store(S, ptr[grp], xs, _rate_at(nav, u0, um_, u, s, xs, on, oe, od))
                    ptr[grp] += 1
            x = xn
            f = fn
        for grp in range(n_groups):
            k0 = grp_start[grp]
            n_ev = grp_start[grp + 1] - k0
            on_gps = 1.0 if grp_gps[grp] else 0.0
            lx, ly, lz = on_gps * lever[b, 0], on_gps * lever[b, 1], on_gps * lever[b, 2]
            for c in range(grp_chan_start[grp], grp_chan_start[grp + 1]):
                r0 = chan_row0[c]
                rc = R[b, r0:r0 + n_ev]
                _channel_values(chan_code[c], nav, S, k0, n_ev, rc, wn, we, wd, lx, ly, lz)
                _finish_channel(chan_code[c], rc, n_ev, ymeas[r0:r0 + n_ev], wts[r0:r0 + n_ev],
                                outk[b, c], outd[b, c])


#: the kernel; numba's own njit compiles the helpers above into it
sweep = _cached_njit(nogil=True, error_model="numpy")(_sweep)

_F1, _F2 = _t.float64[::1], _t.float64[:, ::1]
_I1 = _t.int64[::1]
#: the one signature :func:`sweep` is compiled for: C-contiguous float64 arrays, int64
#: index arrays, a boolean form flag and a boolean array of the GPS groups
SIGNATURE = (_F1, _F2, _F2, _F1, _t.boolean, _F2, _F2, _F2, _F2, _F1, _I1, _t.boolean[::1], _F1,
             _I1, _I1, _I1, _F2, _F2, _F1, _F1, _F2)


def sweep_is_cached() -> bool:
    """Whether :func:`sweep` is compiled already or its compiled copy is in the on-disk
    cache (:mod:`fprlog.jit`), i.e. whether :func:`compile_sweep` will be quick."""
    return bool(sweep.signatures) or is_cached(sweep)


def compile_sweep(elsewhere: list[subprocess.Popen] | None = None) -> None:
    """Compile :func:`sweep` for :data:`SIGNATURE`, or load it from the on-disk cache
    (seconds the first time, about 0.1 s after); with ``elsewhere`` (children compiling
    it: :func:`fprlog.jit.compile_elsewhere`), wait until it is in the cache first."""
    wait_until(elsewhere, sweep_is_cached)
    if not sweep.signatures:
        sweep.compile(SIGNATURE)
