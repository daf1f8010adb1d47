"""The UKF's process model: state layout, IMU pre-integration, strapdown mechanisation.

State vector (all SI; NED navigation frame, body FRD, ZYX Euler angles):

=========  ==================================================================
slice      content
=========  ==================================================================
0:3        roll, pitch, yaw (rad), wrapped to [-pi, pi)
3:6        NED velocity v_n, v_e, v_d (m/s)
6:9        NED position n, e, d (m)
9:...      the estimated sensor parameters, in the order asked for
           (``gyro_bias_x`` ... rad/s, ``accel_bias_x`` ... m/s^2,
           ``gyro_gain_x`` ... and ``accel_gain_x`` ... dimensionless)
then 3     error of the logged attitude (roll, pitch, yaw, rad), when used
then 3     slow wander of the GPS position (north, east, down, m), when used
last 2     wind north, wind east (m/s), only when airspeed is used
=========  ==================================================================

Sensor parameters and wind are random walks; the attitude-estimate error and
the GPS wander are first-order Gauss-Markov processes (correlation times
``att_tau``, ``gps_tau``), as an autopilot EKF's attitude error and GPS
multipath / ionospheric drift behave (Brown and Hwang, *Introduction to Random
Signals and Applied Kalman Filtering*, 4th ed., sec. 2.9). Parameters not
estimated keep their nominal values (bias 0, gain 1), as in the output-error
problem.

Euler angles in the state are singular at pitch = +-90 deg (the ZYX
decomposition loses yaw and roll separately); fprlog logs a warning when the
filtered pitch comes within 5 deg of it. Fixed-wing and multirotor flight
outside aerobatics stays far from it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fprlog.rotations import dcm2euler, euler2dcm, rotvec2dcm

__all__ = [
    "SENSOR_PARAMS",
    "PARAM_UNITS",
    "StateLayout",
    "Step",
    "preintegrate",
    "wrap_angle",
    "strapdown_fx",
]

SENSOR_PARAMS = tuple(f"{s}_{k}_{a}" for s in ("gyro", "accel") for k in ("bias", "gain")
                      for a in "xyz")
PARAM_UNITS = {name: ("rad/s" if name.startswith("gyro_bias") else
                      "m/s^2" if name.startswith("accel_bias") else "1")
               for name in SENSOR_PARAMS}


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi) (rad)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


@dataclass(frozen=True)
class StateLayout:
    """Where each quantity sits in the UKF state vector.

    Parameters
    ----------
    params : tuple of str
        Estimated sensor parameters (names from :data:`SENSOR_PARAMS`).
    att_error : bool
        Whether three Gauss-Markov states for the logged attitude's error follow.
    gps_error : bool
        Whether three Gauss-Markov states for the GPS position wander follow.
    wind : bool
        Whether two horizontal wind states (m/s) come last.
    att_tau, gps_tau : float
        Correlation times of the Gauss-Markov states (s).
    """

    params: tuple[str, ...]
    att_error: bool = False
    gps_error: bool = False
    wind: bool = False
    att_tau: float = 30.0
    gps_tau: float = 100.0

    def __post_init__(self) -> None:
        unknown = [p for p in self.params if p not in SENSOR_PARAMS]
        if unknown:
            raise ValueError(f"unknown sensor parameter(s) {unknown}; known: {SENSOR_PARAMS}")
        if len(set(self.params)) != len(self.params):
            raise ValueError(f"repeated parameter names in {self.params}")

    ATT = slice(0, 3)
    VEL = slice(3, 6)
    POS = slice(6, 9)
    N_NAV = 9

    def _block(self, name: str) -> slice:
        start = self.N_NAV + len(self.params)
        for block, size, present in (("att_error", 3, self.att_error),
                                     ("gps_error", 3, self.gps_error), ("wind", 2, self.wind)):
            n = size if present else 0
            if block == name:
                return slice(start, start + n)
            start += n
        raise KeyError(name)

    @property
    def n(self) -> int:
        """State dimension."""
        return self._block("wind").stop

    @property
    def param_slice(self) -> slice:
        return slice(self.N_NAV, self.N_NAV + len(self.params))

    @property
    def att_error_slice(self) -> slice:
        return self._block("att_error")

    @property
    def gps_error_slice(self) -> slice:
        return self._block("gps_error")

    @property
    def wind_slice(self) -> slice:
        return self._block("wind")

    def index(self, name: str) -> int:
        """State index of a sensor parameter."""
        return self.N_NAV + self.params.index(name)

    def nominal(self, name: str) -> float:
        """Nominal value of a sensor parameter: 1 for gains, 0 for biases."""
        return 1.0 if "_gain_" in name else 0.0

    def sensor_terms(self, X: np.ndarray) -> tuple[np.ndarray, ...]:
        """Gyro bias, gyro gain, accel bias, accel gain per row of ``X``, each (N, 3)."""
        N = X.shape[0]
        out = {k: np.full((N, 3), 1.0 if "gain" in k else 0.0)
               for k in ("gyro_bias", "gyro_gain", "accel_bias", "accel_gain")}
        for j, name in enumerate(self.params):
            kind, axis = name.rsplit("_", 1)
            out[kind][:, "xyz".index(axis)] = X[:, self.N_NAV + j]
        return out["gyro_bias"], out["gyro_gain"], out["accel_bias"], out["accel_gain"]

    def markov_decay(self, T: float) -> list[tuple[slice, float]]:
        """(slice, exp(-T / tau)) of each Gauss-Markov block over a step of T seconds."""
        out = []
        if self.att_error:
            out.append((self.att_error_slice, float(np.exp(-T / self.att_tau))))
        if self.gps_error:
            out.append((self.gps_error_slice, float(np.exp(-T / self.gps_tau))))
        return out

    def residual(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """State difference ``a - b`` with the Euler angles wrapped; broadcasts over rows."""
        d = np.subtract(a, b)
        d[..., self.ATT] = wrap_angle(d[..., self.ATT])
        return d

    def add(self, x: np.ndarray, dx: np.ndarray) -> np.ndarray:
        """State ``x + dx`` with the Euler angles wrapped."""
        y = np.add(x, dx)
        y[..., self.ATT] = wrap_angle(y[..., self.ATT])
        return y

    def mean(self, sigmas: np.ndarray, Wm: np.ndarray) -> np.ndarray:
        """Weighted mean of sigma points, angles averaged as wrapped offsets from point 0.

        With negative central weights (Merwe's scaled points) the offset form is
        safer than a sin/cos circular mean; the spread of the points is far below pi.
        """
        ref = sigmas[0]
        x = ref + Wm @ self.residual(sigmas, ref[np.newaxis, :])
        x[self.ATT] = wrap_angle(x[self.ATT])
        return x


@dataclass
class Step:
    """One filter step: the IMU pre-integrated over (t0, t1].

    Attributes
    ----------
    t0, t1 : float
        Step start and end (s).
    dtheta : ndarray (3,)
        Integral of the measured body rates (rad).
    dvel : ndarray (3,)
        Integral of the measured specific force (m/s).
    gravity : float
        Local gravity (m/s^2), positive down.
    dtheta_smooth, dvel_smooth : ndarray (3,) or None
        The same increments of a smoothed copy of the IMU signals, used as the
        regressor of the gain terms (see :func:`strapdown_fx`); None: the raw ones.
    earth_rate : ndarray (3,)
        The Earth's rotation in the NED frame (rad/s); zeros: a non-rotating Earth.
    reset : ndarray (9,) or None
        When set, the step starts a new segment: the navigation states are
        replaced by these values (attitude, velocity, position); the sensor
        parameters, Gauss-Markov errors and wind carry over.
    """

    t0: float
    t1: float
    dtheta: np.ndarray
    dvel: np.ndarray
    gravity: float
    reset: np.ndarray | None = None
    dtheta_smooth: np.ndarray | None = None
    dvel_smooth: np.ndarray | None = None
    earth_rate: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def dt(self) -> float:
        return self.t1 - self.t0


def preintegrate(t: np.ndarray, gyro: np.ndarray, accel: np.ndarray,
                 bounds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Trapezoidal integrals of gyro and accelerometer between consecutive bounds.

    The measured signals are taken as piecewise linear between samples and
    integrated exactly (the trapezoidal rule, with the partial intervals at the
    step bounds integrated under the same linear interpolation). No coning or
    sculling correction: the filter step is short.

    Parameters
    ----------
    t : ndarray (n,)
        IMU sample times (s), increasing.
    gyro, accel : ndarray (n, 3)
        Measured body rates (rad/s) and specific force (m/s^2).
    bounds : ndarray (m+1,)
        Step bounds (s), within ``[t[0], t[-1]]``.

    Returns
    -------
    dtheta, dvel : ndarray (m, 3)
        Angle (rad) and velocity (m/s) increments per step.
    """
    t = np.asarray(t, dtype=float)
    bounds = np.asarray(bounds, dtype=float)
    i = np.clip(np.searchsorted(t, bounds, side="right") - 1, 0, t.size - 2)
    h = (bounds - t[i])[:, None]
    w = h / (t[i + 1] - t[i])[:, None]

    def cumulative(y: np.ndarray) -> np.ndarray:
        cum = np.vstack([np.zeros(3), np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t)[:, None],
                                                axis=0)])
        yb = y[i] + w * (y[i + 1] - y[i])
        return cum[i] + 0.5 * h * (y[i] + yb)

    return (np.diff(cumulative(np.asarray(gyro, float)), axis=0),
            np.diff(cumulative(np.asarray(accel, float)), axis=0))


def strapdown_fx(layout: StateLayout):
    """The process model ``fx(sigmas, step)`` for :class:`~fprlog.ukf.engine.BatchUKF`.

    For each sigma point, the measured increments are corrected with the point's
    own sensor parameters, inverting measured = gain * true + bias:
    ``dtheta = (dtheta_m - b_g T) - (1 - 1/k_g) (dtheta_s - b_g T)`` and likewise
    for ``dv``, where ``dtheta_s`` is the increment of a smoothed copy of the
    signal (``dtheta_s = dtheta_m`` gives exactly ``(dtheta_m - b_g T) / k_g``).
    Using the smoothed signal as the gain's regressor keeps the white sensor
    noise out of it: otherwise the filter would correlate the noise it
    integrates with its own innovations and bias the gains away from 1, the
    errors-in-variables effect (Söderström, "Errors-in-variables methods in
    system identification", Automatica 43, 2007). The result is
    integrated in the Earth-fixed tangent NED frame with local gravity:
    ``C(t1) = C(t0) Exp(dtheta - C(t0)^T Omega T)``,
    ``v(t1) = v(t0) + C(t0) Exp(dtheta / 2) dv + g T - 2 Omega x v(t0) T``,
    ``p(t1) = p(t0) + T (v(t0) + v(t1)) / 2``, where C is the body-to-NED
    rotation, ``g = (0, 0, g)`` and ``Omega`` the step's Earth rate (zero: the
    source study's flat, non-rotating model, eqs. 3.1-3.8, in the navigation frame;
    the Earth-rate terms to first order in the step, 1e-9 rad at 10 Hz). Gauss-Markov states decay
    by ``exp(-T / tau)``; parameters and wind are held.

    Parameters
    ----------
    layout : StateLayout

    Returns
    -------
    callable
        ``fx(X (N, n) or (n,), step: Step) -> same shape``.
    """

    def fx(X: np.ndarray, step: Step) -> np.ndarray:
        single = X.ndim == 1
        X = np.atleast_2d(X)
        out = X.copy()
        T = step.dt
        if step.reset is not None:
            out[:, :layout.N_NAV] = step.reset
        else:
            bg, kg, ba, ka = layout.sensor_terms(X)
            ds = step.dtheta if step.dtheta_smooth is None else step.dtheta_smooth
            vs = step.dvel if step.dvel_smooth is None else step.dvel_smooth
            dth = (step.dtheta - bg * T) - (1.0 - 1.0 / kg) * (ds - bg * T)
            dv = (step.dvel - ba * T) - (1.0 - 1.0 / ka) * (vs - ba * T)
            C0 = euler2dcm(X[:, layout.ATT])
            omega = step.earth_rate
            dth = dth - np.einsum("nji,j->ni", C0, omega) * T
            C1 = C0 @ rotvec2dcm(dth)
            Cm = C0 @ rotvec2dcm(0.5 * dth)
            v0 = X[:, layout.VEL]
            v1 = v0 + np.einsum("nij,nj->ni", Cm, dv) - 2.0 * T * np.cross(omega, v0)
            v1[:, 2] += step.gravity * T
            out[:, layout.ATT] = dcm2euler(C1)
            out[:, layout.VEL] = v1
            out[:, layout.POS] = X[:, layout.POS] + 0.5 * T * (v0 + v1)
        for block, phi in layout.markov_decay(T):
            out[:, block] = phi * X[:, block]
        return out[0] if single else out

    return fx
