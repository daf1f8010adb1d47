"""True rigid-body motion: the :class:`Trajectory` container and the :class:`Profile` base.

A profile gives, at any time t (s), the inertial velocity v_ned(t), its exact
derivative a_ned(t), and the body attitude as a product of elementary
rotations R_nb = R_1(a_1) R_2(a_2) ... R_k(a_k) with known angle rates. From
these the IMU signals follow without any differencing:

* body rates (rad/s): with R = R_1 ... R_k and R_i = rot(e_i, a_i),
  [omega]x = R^T dR/dt gives omega = sum_i a_i' (R_{i+1} ... R_k)^T e_i;
  for ZYX Euler angles this is the usual p = phi' - psi' sin(theta),
  q = theta' cos(phi) + psi' cos(theta) sin(phi),
  r = psi' cos(theta) cos(phi) - theta' sin(phi);
* specific force (m/s^2, body FRD): f = R_nb^T (a_ned - g_ned), g_ned = [0, 0, g];
* position (m, NED about ``ref``): 8-point Gauss-Legendre quadrature of v_ned on
  intervals no longer than 0.25 s that never straddle a transition boundary,
  so it is exact to rounding (~1e-9 m over minutes).

The model is flat-earth with constant gravity, as the source study's
(dissertation eqs. 3.1-3.8): with zero wind the body velocity [u, v, w] =
R_nb^T v_ned, the rates [p, q, r] and the specific force [ax, ay, az]
satisfy du/dt = ax - (q w - r v) - g sin(theta) and the other five equations
exactly. Geodetic GPS positions are obtained from the NED positions by the
exact WGS-84 NED -> geodetic transform (:mod:`fprlog.geodesy`) about ``ref``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

from dataclasses import dataclass, field

import numpy as np

from fprlog.rotations import dcm2euler, elementary_dcm, wrap_pi

__all__ = ["Trajectory", "Profile", "euler_from_dcm", "STUDY_GRAVITY"]

#: g'0 of the source study (m/s^2, at 45 deg latitude), used by the m1-m3 profiles
STUDY_GRAVITY = 9.8079

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)
_QUAD_STEP = 0.25


@dataclass
class Trajectory:
    """Samples of the true motion at times ``time``.

    Attributes
    ----------
    time : ndarray (n,)
        s.
    pos_ned : ndarray (n, 3)
        m, about ``ref``.
    vel_ned : ndarray (n, 3)
        m/s, inertial (w.r.t. earth).
    euler : ndarray (n, 3)
        rad: roll, pitch, yaw (ZYX, NED -> body); yaw wrapped to [-pi, pi).
    gyro : ndarray (n, 3)
        rad/s: true body rates p, q, r.
    accel : ndarray (n, 3)
        m/s^2: true specific force in body FRD, R_nb^T (a_ned - g_ned).
    vel_body : ndarray (n, 3)
        m/s: u, v, w, body-axis velocity w.r.t. earth.
    airspeed : ndarray (n,)
        m/s: true airspeed |vel_ned - wind_ned|.
    alpha, beta : ndarray (n,)
        rad: air-relative angle of attack atan(w_a / u_a) and sideslip
        asin(v_a / V) (0 where the airspeed is below 1e-6 m/s).
    wind_ned : ndarray (3,)
        m/s: constant wind.
    gravity : float
        m/s^2: the constant (flat-earth) gravity used.
    ref : tuple
        (lat deg, lon deg, h m above the WGS-84 ellipsoid) of the NED origin.
    profile : str
        Profile name.
    accel_ned : ndarray (n, 3)
        m/s^2: inertial acceleration dv_ned/dt (kept for checks).
    dcm : ndarray (n, 3, 3)
        R_nb (body -> NED) at each sample.
    """

    time: np.ndarray
    pos_ned: np.ndarray
    vel_ned: np.ndarray
    euler: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray
    vel_body: np.ndarray
    airspeed: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    wind_ned: np.ndarray
    gravity: float
    ref: tuple[float, float, float]
    profile: str
    accel_ned: np.ndarray = field(default=None, repr=False)  # type: ignore[assignment]
    dcm: np.ndarray = field(default=None, repr=False)  # type: ignore[assignment]

    def __len__(self) -> int:
        return int(self.time.shape[0])

    def shifted(self, dt: float) -> "Trajectory":
        """The same samples with ``time + dt`` (s), e.g. onto an autopilot boot clock."""
        out = Trajectory(**{k: getattr(self, k) for k in self.__dataclass_fields__})
        out.time = self.time + dt
        return out


def euler_from_dcm(R: np.ndarray) -> np.ndarray:
    """ZYX Euler angles (n, 3) rad from R_nb (n, 3, 3): :func:`fprlog.rotations.dcm2euler`
    with the yaw wrapped to [-pi, pi) (:func:`fprlog.rotations.wrap_pi`)."""
    euler = dcm2euler(R)
    euler[:, 2] = wrap_pi(euler[:, 2])
    return euler


def _attitude(factors: list[tuple[int, np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """R_nb and body rates from elementary rotation factors (axis, angle, angle rate).

    omega_b = sum_i rate_i (R_{i+1} ... R_k)^T e_i (see the module docstring).
    """
    n = factors[0][1].shape[0]
    tail = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()   # R_{i+1} ... R_k
    omega = np.zeros((n, 3))
    for axis, angle, rate in reversed(factors):
        omega += rate[:, None] * tail[:, axis, :]          # (tail^T e_axis) = row `axis` of tail
        tail = elementary_dcm(axis, angle) @ tail
    return tail, omega


class Profile(ABC):
    """An analytic, smooth (C3) flight: evaluate the true motion at any time.

    Subclasses implement :meth:`velocity_ned` and :meth:`_motion` and list their
    transition times in :meth:`breakpoints`.

    Attributes
    ----------
    name : str
    duration_s : float
        Nominal length of the flight (s); evaluation outside [0, duration] is allowed.
    wind_ned : ndarray (3,)
        Constant wind (m/s).
    gravity : float
        Flat-earth gravity (m/s^2).
    ref : tuple
        (lat deg, lon deg, h m) of the NED origin, where the flight starts.
    vehicle : str
        ``fixed_wing`` or ``quadrotor``.
    default_imu_rate : float
        IMU rate (Hz) that suits the profile (the study's ~1100 samples for m1-m3).
    home_height : float
        Height (m, as ``ref``) of the ground / home point, for above-home altitudes.
    """

    name: str = ""
    duration_s: float = 0.0
    vehicle: str = "fixed_wing"
    default_imu_rate: float = 50.0

    def __init__(self, *, wind_ned=(0.0, 0.0, 0.0), gravity: float = STUDY_GRAVITY,
                 ref: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        self.wind_ned = np.asarray(wind_ned, dtype=np.float64).reshape(3)
        self.gravity = float(gravity)
        self.ref = tuple(float(v) for v in ref)
        self.home_height = self.ref[2]

    # -- to implement ---------------------------------------------------------------
    @abstractmethod
    def velocity_ned(self, t: np.ndarray) -> np.ndarray:
        """Inertial velocity (n, 3) m/s at times ``t`` (s)."""
        ...

    @abstractmethod
    def _motion(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, list]:
        """(v_ned (n,3) m/s, a_ned (n,3) m/s^2, rotation factors [(axis, angle, rate)])."""
        ...

    def breakpoints(self) -> list[float]:
        """Times (s) where the profile's piecewise definition changes piece."""
        return []

    # -- shared ---------------------------------------------------------------------
    def position_ned(self, t: np.ndarray) -> np.ndarray:
        """Position (n, 3) m about ``ref`` at times ``t`` (s); position at t = 0 is 0.

        Integrates :meth:`velocity_ned` with 8-point Gauss-Legendre quadrature on
        a grid holding every requested time, every breakpoint and a node at
        least every 0.25 s, then accumulates.
        """
        t = np.asarray(t, dtype=np.float64)
        lo, hi = min(0.0, float(t.min())), max(0.0, float(t.max()))
        n_fill = int(np.ceil((hi - lo) / _QUAD_STEP)) + 1
        bps = [b for b in self.breakpoints() if lo < b < hi]
        grid = np.unique(np.concatenate([t, [0.0], bps, np.linspace(lo, hi, n_fill)]))
        a, b = grid[:-1], grid[1:]
        half = 0.5 * (b - a)
        nodes = (0.5 * (a + b))[:, None] + half[:, None] * _GL_X[None, :]
        v = self.velocity_ned(nodes.ravel()).reshape(nodes.shape + (3,))
        seg = np.einsum("k,ikj->ij", _GL_W, v) * half[:, None]
        cum = np.vstack([np.zeros((1, 3)), np.cumsum(seg, axis=0)])
        cum -= cum[np.searchsorted(grid, 0.0)]
        return cum[np.searchsorted(grid, t)]

    def imu(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Exact true gyro (n,3) rad/s and specific force (n,3) m/s^2 at ``t`` (s)."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        _, acc, factors = self._motion(t)
        R, omega = _attitude(factors)
        g = np.array([0.0, 0.0, self.gravity])
        return omega, np.einsum("nji,nj->ni", R, acc - g)

    def evaluate(self, t: np.ndarray) -> "Trajectory":
        """The true motion at times ``t`` (s) as a :class:`Trajectory`."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        vel, acc, factors = self._motion(t)
        R, omega = _attitude(factors)
        g = np.array([0.0, 0.0, self.gravity])
        f_body = np.einsum("nji,nj->ni", R, acc - g)
        vel_body = np.einsum("nji,nj->ni", R, vel)
        air_b = np.einsum("nji,nj->ni", R, vel - self.wind_ned)
        airspeed = np.linalg.norm(air_b, axis=1)
        alpha = np.arctan2(air_b[:, 2], air_b[:, 0])
        safe = np.where(airspeed > 1e-6, airspeed, 1.0)
        beta = np.where(airspeed > 1e-6, np.arcsin(np.clip(air_b[:, 1] / safe, -1, 1)), 0.0)
        return Trajectory(time=t, pos_ned=self.position_ned(t), vel_ned=vel,
                          euler=euler_from_dcm(R), gyro=omega, accel=f_body,
                          vel_body=vel_body, airspeed=airspeed, alpha=alpha, beta=beta,
                          wind_ned=self.wind_ned.copy(), gravity=self.gravity, ref=self.ref,
                          profile=self.name, accel_ned=acc, dcm=R)

    def sample_times(self, rate_hz: float | None = None) -> np.ndarray:
        """Uniform times 0, 1/rate, ... <= duration (s); rate defaults to ``default_imu_rate``."""
        rate = self.default_imu_rate if rate_hz is None else float(rate_hz)
        n = int(np.floor(self.duration_s * rate + 1e-9)) + 1
        return np.arange(n) / rate
