"""Excitation score per sensor parameter: how much one segment can tell about each.

A linearised information proxy, computed from the measured signals alone
(no model fit). Around the measured trajectory, small sensor-parameter errors
``d theta`` and initial-state errors drive the classic strapdown error equations
(flat earth, no earth rate; Titterton & Weston, *Strapdown Inertial Navigation
Technology*, 2nd ed. 2004, sec. 12.3; Savage 2000, ch. 12):

    dphi/dt = C d omega                              attitude error (NED rotation vector, rad)
    ddv/dt  = dphi x f_n + C d f                     velocity error (m/s), f_n = C f
    ddp/dt  = dv                                     position error (m)

with ``C`` the body -> NED attitude, ``d omega = -(d b_g + d k_g * omega)`` and
``d f = -(d b_a + d k_a * f)`` the first-order effect of a gain or bias error in
``measured = gain * true + bias``. ``omega`` and ``f`` stand for the true
signals: ``f`` is the accelerometer low-passed at 5 Hz; ``omega`` is
differentiated from the attitude estimate where there is one, since a gain
multiplies the true rate and not the gyro noise, whose integral would
otherwise pose as excitation (see
:func:`fprlog.segments.kinematics.true_rate_proxy`). The system is
nilpotent, so the sensitivities to the 12 sensor parameters and the nuisance
initial attitude, velocity, position (and a constant wind when airspeed is an
output) are cumulative integrals, vectorised over time.

The sensitivities of the chosen outputs (GPS position and velocity, attitude,
airspeed) at their own sample times give the Fisher information
``F = sum S^T R^-1 S``; each output is treated as white with the standard
deviations of :class:`OutputNoise`, counted at most once per
``decorrelation_s`` (GPS and EKF attitude errors are correlated over about a
second). Optionally the output variances grow with the open-loop integration
of IMU white noise (``imu_noise``): attitude ``s_g^2 dt tau``, velocity
``s_a^2 dt tau + g^2 s_g^2 dt tau^3 / 3``, position ``s_a^2 dt tau^3 / 3 +
g^2 s_g^2 dt tau^5 / 20`` (horizontal; tau is the time since the segment start).

With the parameters scaled by their prior ranges (``D = diag(prior sigma)``)
the posterior covariance in those units is ``P = (D F D + I)^-1`` (Bayesian,
every other parameter of the estimated set and every nuisance state free),
and the score is

    score_i = 1 - sqrt(P_ii)       (0 .. 1)

the fraction of the prior uncertainty that the segment removes: 0 means the
segment says nothing beyond the prior (e.g. a roll-rate gain in wings-level
flight), 0.5 halves it, and a score near 1 pins the parameter far below its
range. ``sigma`` is the expected 1-sigma in SI units, ``sqrt(P_ii)`` times the
prior. Correlation matters: in level flight the z-accelerometer gain acts as
a bias (``f_z ~ -g`` is constant), so neither scores well until ``f_z`` varies.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fprlog.segments.kinematics import attitude_on_imu, lowpass, true_rate_proxy

__all__ = ["PARAM_NAMES", "PRIOR_SIGMA", "OutputNoise", "Excitation", "sensitivities",
           "excitation", "available_outputs", "OUTPUT_NAMES"]

_AXES = ("x", "y", "z")
#: the 12 sensor parameters, in report order
PARAM_NAMES = tuple(f"{f}_{a}" for f in ("gyro_bias", "gyro_gain", "accel_bias", "accel_gain")
                    for a in _AXES)
#: prior 1-sigma per parameter family (SI): the consumer-MEMS error ranges of the simulator
PRIOR_SIGMA = {"gyro_bias": float(np.radians(1.0)), "gyro_gain": 0.02,
               "accel_bias": 0.3, "accel_gain": 0.02}
#: outputs the score knows
OUTPUT_NAMES = ("position", "velocity", "attitude", "airspeed")

# column layout of the sensitivity arrays
_P = 12
_ATT0, _VEL0, _POS0, _WIND = slice(12, 15), slice(15, 18), slice(18, 21), slice(21, 24)
_NCOL = 24
#: broad priors of the nuisance columns (rad, m/s, m, m/s): effectively free
_NUISANCE_SIGMA = np.r_[np.full(3, 0.5), np.full(3, 10.0), np.full(3, 100.0), np.full(3, 20.0)]
_PROXY_CUTOFF_HZ = 5.0
_MAX_RATE_HZ = 100.0


@dataclass(frozen=True)
class OutputNoise:
    """Per-sample standard deviations of the outputs (SI).

    Attributes
    ----------
    position_h, position_v : float
        GPS position, horizontal and vertical (m); replaced by the log's median
        h_acc / v_acc when given.
    velocity : float
        GPS velocity (m/s), replaced by the median s_acc when given.
    attitude : (float, float, float)
        Attitude estimate about north, east, down (rad): tilt and heading.
    airspeed : float
        m/s.
    decorrelation_s : float
        Output errors are counted as independent at most once per this time (s).
    """

    position_h: float = 1.0
    position_v: float = 1.5
    velocity: float = 0.2
    attitude: tuple[float, float, float] = (float(np.radians(0.5)), float(np.radians(0.5)),
                                            float(np.radians(2.0)))
    airspeed: float = 1.0
    decorrelation_s: float = 1.0


@dataclass
class Excitation:
    """Excitation of one segment.

    Attributes
    ----------
    score : dict of str -> float
        0..1 per estimated parameter (see the module docstring).
    sigma : dict of str -> float
        Expected 1-sigma of each estimated parameter (SI units).
    correlation : ndarray (p, p)
        Posterior correlation of the estimated parameters, in ``params`` order.
    params : tuple of str
    outputs : tuple of str
    """

    score: dict[str, float]
    sigma: dict[str, float]
    correlation: np.ndarray
    params: tuple[str, ...]
    outputs: tuple[str, ...]
    notes: list[str] = field(default_factory=list)


def _prior(name: str, prior: dict[str, float] | None) -> float:
    if prior and name in prior:
        return float(prior[name])
    fam = name[:-2]
    if prior and fam in prior:
        return float(prior[fam])
    return PRIOR_SIGMA[fam]


def _decimate(t: np.ndarray, *arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    """Block means down to at most ``_MAX_RATE_HZ`` (integrals are preserved)."""
    rate = 1.0 / float(np.median(np.diff(t)))
    k = int(rate // _MAX_RATE_HZ)
    if k <= 1:
        return (t, *arrays)
    n = (t.size // k) * k
    return tuple(a[:n].reshape(n // k, k, *a.shape[1:]).mean(axis=1) for a in (t, *arrays))


def sensitivities(t: np.ndarray, gyro: np.ndarray, accel: np.ndarray, dcm: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Error-state sensitivities to the 24 columns (12 sensor parameters, then nuisance).

    Parameters
    ----------
    t : ndarray (n,)
        s.
    gyro, accel : ndarray (n, 3)
        Proxies of the true body rates (rad/s) and specific force (m/s^2).
    dcm : ndarray (n, 3, 3)
        Body -> NED attitude.

    Returns
    -------
    s_att, s_vel, s_pos : ndarray (n, 3, 24)
        d(attitude error rad, velocity m/s, position m)/d(column), NED components.
        Columns: gyro_bias xyz, gyro_gain xyz, accel_bias xyz, accel_gain xyz,
        initial attitude, velocity, position, wind.
    """
    from scipy.integrate import cumulative_trapezoid  # here: scipy.integrate costs 0.3 s

    n = t.size
    f_n = np.einsum("nij,nj->ni", dcm, accel)
    b_att = np.zeros((n, 3, _NCOL))
    b_att[:, :, 0:3] = -dcm
    b_att[:, :, 3:6] = -dcm * gyro[:, None, :]
    s_att = cumulative_trapezoid(b_att, t, axis=0, initial=0.0)
    s_att[:, :, _ATT0] += np.eye(3)
    b_vel = np.cross(s_att, f_n[:, None, :], axisa=1, axisb=2, axisc=1)
    b_vel[:, :, 6:9] -= dcm
    b_vel[:, :, 9:12] -= dcm * accel[:, None, :]
    s_vel = cumulative_trapezoid(b_vel, t, axis=0, initial=0.0)
    s_vel[:, :, _VEL0] += np.eye(3)
    s_pos = cumulative_trapezoid(s_vel, t, axis=0, initial=0.0)
    s_pos[:, :, _POS0] += np.eye(3)
    return s_att, s_vel, s_pos


def _at(t: np.ndarray, s: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Linear interpolation of ``s`` (n, ...) along time onto ``times``."""
    i = np.clip(np.searchsorted(t, times, side="right") - 1, 0, t.size - 2)
    w = np.clip((times - t[i]) / (t[i + 1] - t[i]), 0.0, 1.0)
    shape = (-1,) + (1,) * (s.ndim - 1)
    return s[i] * (1.0 - w).reshape(shape) + s[i + 1] * w.reshape(shape)


def _weight(times: np.ndarray, noise: OutputNoise) -> float:
    """Share of one independent sample each output sample counts for."""
    if times.size < 2:
        return 1.0
    return float(min(1.0, np.median(np.diff(times)) / noise.decorrelation_s))


def _median_or(x: np.ndarray | None, default: float) -> float:
    if x is None:
        return default
    x = np.asarray(x, float)
    x = x[np.isfinite(x) & (x > 0)]
    return float(np.median(x)) if x.size else default


def available_outputs(flight) -> tuple[str, ...]:
    """The outputs a (windowed) PreparedFlight has: position always, then the optional ones."""
    out = ["position"]
    if flight.vel_ned is not None:
        out.append("velocity")
    if flight.euler is not None and flight.t_att is not None:
        out.append("attitude")
    if flight.airspeed is not None and flight.t_airspeed is not None and flight.vel_ned is not None:
        out.append("airspeed")
    return tuple(out)


def _process_var(tau: np.ndarray, dt: float, imu_noise, g: float) -> dict[str, np.ndarray]:
    """Output variance added by integrating IMU white noise for ``tau`` seconds."""
    z = np.zeros_like(tau)
    if imu_noise is None:
        return {"att": z, "vel_h": z, "vel_v": z, "pos_h": z, "pos_v": z}
    sg2, sa2 = float(imu_noise[0]) ** 2 * dt, float(imu_noise[1]) ** 2 * dt
    return {"att": sg2 * tau,
            "vel_h": sa2 * tau + g * g * sg2 * tau**3 / 3.0, "vel_v": sa2 * tau,
            "pos_h": sa2 * tau**3 / 3.0 + g * g * sg2 * tau**5 / 20.0, "pos_v": sa2 * tau**3 / 3.0}


def _rows(flight, outputs, t, s_att, s_vel, s_pos, noise, imu_noise, dt, g):
    """Yield (sensitivity rows (k, m, 24), variances (k, m), sample weight) per output."""
    t0, t1 = t[0], t[-1]

    def inside(times):
        return (times >= t0) & (times <= t1)

    if "position" in outputs or "velocity" in outputs:
        m = inside(flight.t_gps)
        tg = flight.t_gps[m]
        tau = tg - t0
        pv = _process_var(tau, dt, imu_noise, g)
        w = _weight(tg, noise)
        if "position" in outputs and tg.size:
            sh = _median_or(flight.gps_h_acc[m] if flight.gps_h_acc is not None else None,
                            noise.position_h)
            sv = _median_or(flight.gps_v_acc[m] if flight.gps_v_acc is not None else None,
                            noise.position_v)
            var = np.column_stack([sh**2 + pv["pos_h"], sh**2 + pv["pos_h"], sv**2 + pv["pos_v"]])
            yield _at(t, s_pos, tg), var, w
        if "velocity" in outputs and flight.vel_ned is not None and tg.size:
            ss = _median_or(flight.gps_s_acc[m] if flight.gps_s_acc is not None else None,
                            noise.velocity)
            var = np.column_stack([ss**2 + pv["vel_h"], ss**2 + pv["vel_h"], ss**2 + pv["vel_v"]])
            var[~np.isfinite(flight.vel_ned[m])] = np.inf
            yield _at(t, s_vel, tg), var, w
    if "attitude" in outputs and flight.t_att is not None:
        ta = flight.t_att[inside(flight.t_att)]
        if ta.size:
            pv = _process_var(ta - t0, dt, imu_noise, g)
            var = np.asarray(noise.attitude, float)[None, :] ** 2 + pv["att"][:, None]
            yield _at(t, s_att, ta), var, _weight(ta, noise)
    if "airspeed" in outputs and flight.t_airspeed is not None and flight.vel_ned is not None:
        ts = flight.t_airspeed[inside(flight.t_airspeed)]
        if ts.size and flight.t_gps.size >= 2:
            v = np.column_stack([np.interp(ts, flight.t_gps, np.nan_to_num(flight.vel_ned[:, j]))
                                 for j in range(3)])
            speed = np.linalg.norm(v, axis=1)
            ok = speed > 3.0
            u = v[ok] / speed[ok, None]
            s = _at(t, s_vel, ts[ok]).copy()
            s[:, :, _WIND] -= np.eye(3)
            rows = np.einsum("ki,kic->kc", u, s)[:, None, :]
            pv = _process_var(ts[ok] - t0, dt, imu_noise, g)
            var = (noise.airspeed**2 + pv["vel_h"])[:, None]
            yield rows, var, _weight(ts, noise)


def excitation(flight, *, params: tuple[str, ...] | list[str] = PARAM_NAMES,
               outputs: tuple[str, ...] | list[str] | str = "auto",
               noise: OutputNoise | None = None, prior: dict[str, float] | None = None,
               imu_noise: tuple[float, float] | None = None) -> Excitation:
    """Score how well one segment determines each sensor parameter (0..1).

    Parameters
    ----------
    flight : PreparedFlight
        The segment, e.g. ``prepared.window(t0, t1)`` (uses t_imu, gyro, accel,
        t_gps, pos_ned, vel_ned, gps_*_acc, t_att, euler, t_airspeed, airspeed).
    params : sequence of str
        The parameters estimated together (others are taken as known).
    outputs : "auto" or sequence of str
        Observed outputs among :data:`OUTPUT_NAMES`; ``"auto"`` takes all the
        flight has (:func:`available_outputs`).
    noise : OutputNoise, optional
    prior : dict, optional
        Prior 1-sigma by parameter name or family (``"gyro_gain"``); defaults
        :data:`PRIOR_SIGMA`.
    imu_noise : (float, float), optional
        Per-sample white-noise std of the gyro (rad/s) and accelerometer (m/s^2),
        to discount late output samples (see the module docstring).

    Returns
    -------
    Excitation
    """
    noise = noise or OutputNoise()
    params = tuple(params)
    unknown = [p for p in params if p not in PARAM_NAMES]
    if unknown:
        raise ValueError(f"unknown parameter names {unknown}; expected some of {PARAM_NAMES}")
    outs = available_outputs(flight) if outputs == "auto" else tuple(outputs)
    if set(outs) - set(OUTPUT_NAMES):
        raise ValueError(f"unknown outputs {sorted(set(outs) - set(OUTPUT_NAMES))}; "
                         f"expected some of {OUTPUT_NAMES}")
    t = np.asarray(flight.t_imu, float)
    dcm, eu = attitude_on_imu(t, flight.gyro, flight.accel, flight.t_att, flight.euler)
    has_att = flight.euler is not None and flight.t_att is not None and len(flight.t_att) >= 2
    gyro = true_rate_proxy(t, flight.gyro, eu if has_att else None)
    accel = lowpass(t, flight.accel, _PROXY_CUTOFF_HZ)
    dt = float(np.median(np.diff(t)))
    td, gyro, accel, dcm = _decimate(t, gyro, accel, dcm)
    s_att, s_vel, s_pos = sensitivities(td, gyro, accel, dcm)
    g = float(getattr(flight, "gravity", 9.80665))
    fisher = np.zeros((_NCOL, _NCOL))
    for rows, var, w in _rows(flight, outs, td, s_att, s_vel, s_pos, noise, imu_noise, dt, g):
        fisher += w * np.einsum("kic,ki,kid->cd", rows, 1.0 / var, rows)
    idx = [PARAM_NAMES.index(p) for p in params] + list(range(_P, _NCOL))
    scale = np.r_[[_prior(p, prior) for p in params], _NUISANCE_SIGMA]
    info = fisher[np.ix_(idx, idx)] * np.outer(scale, scale) + np.eye(len(idx))
    cov = np.linalg.inv(info)
    cov = 0.5 * (cov + cov.T)
    rel = np.sqrt(np.clip(np.diag(cov)[: len(params)], 0.0, 1.0))
    sub = cov[: len(params), : len(params)]
    corr = sub / np.outer(np.sqrt(np.diag(sub)), np.sqrt(np.diag(sub)))
    return Excitation(score={p: float(1.0 - r) for p, r in zip(params, rel)},
                      sigma={p: float(r * s) for p, r, s in zip(params, rel, scale)},
                      correlation=corr, params=params, outputs=outs)
