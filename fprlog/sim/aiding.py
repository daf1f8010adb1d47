"""Error models of the aiding sensors: GPS, the autopilot's attitude estimate, airspeed.

* GPS (u-blox M8/M9 class, 3D fix): per-fix white noise plus a slow
  first-order Gauss-Markov wander of position (the ionospheric / multipath
  drift that makes GPS positions walk by a metre or two over minutes), white
  velocity noise, and an optional latency (each fix reports the state
  ``latency`` seconds before its time stamp).
* Attitude (an EKF output): a Gauss-Markov error (the estimator's slowly
  varying misalignment, larger in yaw) plus a little white noise.
* Air data: the noise levels of the pitot's differential pressure and of the vanes'
  angle of attack and sideslip (:class:`AirspeedNoise`); the sensors themselves, with
  their hidden scale, offset and bias errors, are :mod:`fprlog.sim.airdata`.

A first-order Gauss-Markov sequence with standard deviation sigma and time
constant tau, sampled at times t_k, is x_0 ~ N(0, sigma^2) and
x_{k+1} = phi_k x_k + sigma sqrt(1 - phi_k^2) w_k, phi_k = exp(-(t_{k+1} - t_k) / tau),
w_k ~ N(0, 1) (Brown & Hwang, *Introduction to Random Signals and Applied
Kalman Filtering*, 4th ed., sec. 2.9): stationary with the stated sigma.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from fprlog.rotations import wrap_pi

__all__ = ["GpsNoise", "AttitudeNoise", "AirspeedNoise", "gauss_markov"]


def gauss_markov(rng: np.random.Generator, time: np.ndarray, sigma: np.ndarray | float,
                 tau: float, dims: int = 3) -> np.ndarray:
    """Stationary first-order Gauss-Markov samples (n, dims) at ``time`` (s).

    Parameters
    ----------
    rng : numpy.random.Generator
    time : ndarray (n,)
        Increasing sample times (s).
    sigma : float or ndarray (dims,)
        Stationary standard deviation per dimension (units of the output).
    tau : float
        Correlation time (s), > 0.
    dims : int
    """
    time = np.asarray(time, dtype=np.float64)
    sigma = np.broadcast_to(np.asarray(sigma, dtype=np.float64), (dims,))
    n = time.shape[0]
    w = rng.standard_normal((n, dims))
    out = np.empty((n, dims))
    if n == 0:
        return out
    phi = np.exp(-np.diff(time) / tau)
    drive = np.sqrt(1.0 - phi**2)
    out[0] = w[0]
    for k in range(1, n):
        out[k] = phi[k - 1] * out[k - 1] + drive[k - 1] * w[k]
    return out * sigma


@dataclass
class GpsNoise:
    """GPS error model (m, m/s, s); every sigma is multiplied by ``scale`` when applied.

    Attributes
    ----------
    pos_white_h, pos_white_v : float
        White position noise per fix, horizontal (each of N, E) and vertical (m).
    wander_h, wander_v : float
        Gauss-Markov position wander, stationary sigma (m).
    wander_tau : float
        Wander correlation time (s).
    vel_white_h, vel_white_v : float
        White velocity noise (m/s).
    latency : float
        Each fix reports the state this long before its time stamp (s).
    """

    pos_white_h: float = 0.3
    pos_white_v: float = 0.5
    wander_h: float = 1.0
    wander_v: float = 1.5
    wander_tau: float = 120.0
    vel_white_h: float = 0.08
    vel_white_v: float = 0.12
    latency: float = 0.0

    def sample(self, rng: np.random.Generator, time: np.ndarray, pos: np.ndarray,
               vel: np.ndarray, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """Noisy NED position (n,3) m and velocity (n,3) m/s from the true ones at ``time``."""
        n = time.shape[0]
        wh = np.array([self.pos_white_h, self.pos_white_h, self.pos_white_v])
        gm = np.array([self.wander_h, self.wander_h, self.wander_v])
        vw = np.array([self.vel_white_h, self.vel_white_h, self.vel_white_v])
        p = pos + scale * (wh * rng.standard_normal((n, 3))
                           + gauss_markov(rng, time, gm, self.wander_tau))
        v = vel + scale * vw * rng.standard_normal((n, 3))
        return p, v

    def accuracy(self, scale: float = 1.0) -> tuple[float, float, float]:
        """(h_acc m, v_acc m, s_acc m/s) a receiver would report for this model."""
        h = scale * float(np.hypot(self.pos_white_h, self.wander_h))
        v = scale * float(np.hypot(self.pos_white_v, self.wander_v))
        return max(h, 0.01), max(v, 0.01), max(scale * self.vel_white_h, 0.01)

    def as_dict(self) -> dict[str, float]:
        """JSON-ready view (m, m/s, s)."""
        return asdict(self)


@dataclass
class AttitudeNoise:
    """Attitude-estimate error (rad, s); multiplied by ``scale`` when applied.

    Attributes
    ----------
    gm_roll_pitch, gm_yaw : float
        Gauss-Markov error sigma (rad) of roll and pitch, and of yaw.
    tau : float
        Its correlation time (s).
    white : float
        White noise (rad) on every angle.
    rate_white : float
        White noise (rad/s) on the estimator's bias-corrected body rates.
    """

    gm_roll_pitch: float = float(np.radians(0.2))
    gm_yaw: float = float(np.radians(1.0))
    tau: float = 30.0
    white: float = float(np.radians(0.02))
    rate_white: float = 0.002

    def sample(self, rng: np.random.Generator, time: np.ndarray, euler: np.ndarray,
               scale: float = 1.0) -> np.ndarray:
        """Noisy Euler angles (n, 3) rad (yaw wrapped to [-pi, pi))."""
        n = time.shape[0]
        gm = np.array([self.gm_roll_pitch, self.gm_roll_pitch, self.gm_yaw])
        e = euler + scale * (gauss_markov(rng, time, gm, self.tau)
                             + self.white * rng.standard_normal((n, 3)))
        e[:, 2] = wrap_pi(e[:, 2])
        return e

    def as_dict(self) -> dict[str, float]:
        """JSON-ready view (rad, rad/s, s)."""
        return asdict(self)


@dataclass
class AirspeedNoise:
    """White noise of the air-data sensors, times ``scale`` (``aux_noise``) when applied.

    Attributes
    ----------
    pressure_sigma : float
        White noise on the pitot's differential pressure (Pa): 3 Pa is 0.06 m/s of
        indicated airspeed at 50 m/s, 0.3 m/s at 10 m/s (``d IAS = ARSPD_RATIO dp / (2 IAS)``).
    vane_sigma : float
        White noise on the vanes' angle of attack and sideslip (rad).
    """

    pressure_sigma: float = 3.0
    vane_sigma: float = float(np.radians(0.2))

    def __post_init__(self) -> None:
        if not (self.pressure_sigma >= 0 and self.vane_sigma >= 0):
            raise ValueError(f"air-data noise sigmas must be >= 0, got {self.pressure_sigma} Pa "
                             f"and {self.vane_sigma} rad")

    def as_dict(self) -> dict[str, float]:
        """JSON-ready view (Pa, rad)."""
        return asdict(self)
