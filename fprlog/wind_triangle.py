"""The plain air-data baseline: the airspeed sensor's pressure scale and the wind from the GPS
velocity alone (the wind triangle), with no IMU.

The true airspeed is the length of the air-relative velocity, ``V_T = |v - w|``, whatever the
attitude, so with the GPS velocity ``v`` (NED, m/s) and a wind ``w`` constant over the
samples the airspeed sensor's reading in true-airspeed units ``y`` (indicated airspeed times
EAS2TAS, :mod:`fprlog.air_density`) obeys, as in the joint fit's pitot channel,

    y = sqrt(s |v - w|^2),      s the pressure scale, IAS^2 / EAS^2,

and ``s, w_n, w_e`` follow by bounded nonlinear least squares
(``scipy.optimize.least_squares``;
the zero offset is held at 0, where the autopilot's start-up zeroing leaves it, and the
vertical wind at 0). This is the GPS calibration of air data by the wind triangle, the one
ArduPilot's in-flight ``ARSPD_AUTOCAL`` and PX4's airspeed selector run as a filter on the
same relation (Jategaonkar 2015, *Flight Vehicle System Identification*, sec. 10.2, for the
kinematic relation): it needs heading changes, since on a straight leg the along-track wind
and the scale trade one for one.

It runs at any IMU rate: a telemetry log whose IMU is too slow for the kinematic model
still gets its airspeed ratio. Its 1-sigma comes from the Gauss-Newton covariance of the
residuals, inflated for their correlation in time by the AR(1) factor
``(1 + rho) / (1 - rho)`` of their lag-one autocorrelation ``rho`` (the effective number of
independent samples, e.g. Bretherton et al. 1999, J. Climate 12, eq. 31): the GPS
velocity's errors and turbulence are correlated over seconds. That sigma is statistical
only: a timing offset between the airspeed and the GPS velocity or an error in the climb
rate biases the estimate beyond it (on the 3-minute simulated plane tlog of
``sample_logs``, 0.03 % against a sigma of 0.014 %).

A log without GPS vertical velocity (MAVLink ``GPS_RAW_INT``) gets the climb rate from the
GPS height's difference over 5 s: from one fix to the next, the height's noise made a climb
rate so noisy that its square biased the pressure scale by -1.2 % on the shared independent
fixed-wing flight (now +0.03 %).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.optimize import least_squares

__all__ = ["WindTriangle", "wind_triangle", "heading_change_deg", "MIN_SAMPLES"]

#: fewer airborne samples than this give no estimate
MIN_SAMPLES = 30
#: airspeed samples below this fraction of the flight's median airspeed (or below 5 m/s)
#: are not airborne forward flight (take-off, landing, a VTOL's hover)
_FLYING_FRACTION = 0.6
_MIN_SPEED_MPS = 5.0
#: the bounds: the joint fit's (:mod:`fprlog.model.parameters`: pressure scale 1 +- 0.4,
#: wind +- 30 m/s); on a straight leg the valley of scale against along-track wind runs off
#: to absurd values without them
_SCALE_HALF = 0.4
_WIND_MAX_MPS = 30.0
#: half-span (s) of the height difference that gives the climb rate when the GPS has none
_CLIMB_HALF_S = 2.5


@dataclass(frozen=True)
class WindTriangle:
    """The wind-triangle estimate.

    Attributes
    ----------
    pressure_scale, pressure_scale_sigma : float
        IAS^2 / EAS^2 of the airspeed sensor (1) and its 1-sigma.
    wind_n, wind_e, wind_n_sigma, wind_e_sigma : float
        Wind (m/s, NED, the direction it blows toward) and 1-sigmas.
    samples : int
        Airspeed samples used.
    heading_change_deg : float
        Total heading (GPS course) change over the samples used (deg): 720 is two full
        turns.
    rmse_mps : float
        Of the airspeed residuals (m/s).
    inflation : float
        The AR(1) factor the covariance was multiplied by (1).
    """

    pressure_scale: float
    pressure_scale_sigma: float
    wind_n: float
    wind_e: float
    wind_n_sigma: float
    wind_e_sigma: float
    samples: int
    heading_change_deg: float
    rmse_mps: float
    inflation: float

    def as_json(self) -> dict[str, float | int | str]:
        """JSON-ready view (SI)."""
        return {"method": "GPS wind triangle, no IMU", **{k: getattr(self, k) for k in (
            "pressure_scale", "pressure_scale_sigma", "wind_n", "wind_e", "wind_n_sigma",
            "wind_e_sigma", "samples", "heading_change_deg", "rmse_mps", "inflation")}}


def heading_change_deg(t: np.ndarray, vel_n: np.ndarray, vel_e: np.ndarray, *,
                       min_speed: float = 3.0, block_s: float = 1.0) -> float:
    """Cumulative |change| of a ground track's course (deg): 720 is two full turns.

    The course is that of the mean ground velocity (m/s, NED) over ``block_s`` blocks (s)
    with a ground speed of at least ``min_speed`` (m/s; on the ground the course is noise);
    a change counts between neighbouring blocks only, so gaps and the ground do not.
    """
    t, vn, ve = (np.asarray(a, float) for a in (t, vel_n, vel_e))
    ok = np.isfinite(t) & np.isfinite(vn) & np.isfinite(ve)
    t, vn, ve = t[ok], vn[ok], ve[ok]
    if t.size < 2:
        return 0.0
    k = np.floor((t - t[0]) / block_s).astype(np.int64)
    blocks, inv = np.unique(k, return_inverse=True)
    mn = np.bincount(inv, vn) / np.bincount(inv)
    me = np.bincount(inv, ve) / np.bincount(inv)
    fast = np.hypot(mn, me) >= min_speed
    d = (np.diff(np.arctan2(me, mn)) + np.pi) % (2 * np.pi) - np.pi
    pair = fast[1:] & fast[:-1] & (np.diff(blocks) == 1)
    return float(np.degrees(np.sum(np.abs(d[pair]))))


def _gps_velocity_at(prep, t: np.ndarray) -> np.ndarray | None:
    """(n, 3) GPS velocity at ``t``; a missing vertical velocity from the GPS height."""
    if prep.vel_ned is None:
        return None
    tg = prep.t_gps
    v = np.empty((t.size, 3))
    for k in range(2):
        ok = np.isfinite(prep.vel_ned[:, k])
        if np.count_nonzero(ok) < 2:
            return None
        v[:, k] = np.interp(t, tg[ok], prep.vel_ned[ok, k])
    ok = np.isfinite(prep.vel_ned[:, 2])
    if np.count_nonzero(ok) >= 2:
        v[:, 2] = np.interp(t, tg[ok], prep.vel_ned[ok, 2])
    else:
        # the height's difference over +-_CLIMB_HALF_S: a sample-to-sample difference of a
        # GPS height with 0.8 m of noise at 5 Hz has 2.8 m/s of noise, whose square adds
        # 1.3 % to |v|^2 at 22 m/s and pulls the pressure scale down as much
        d = prep.pos_ned[:, 2]
        v[:, 2] = (np.interp(t + _CLIMB_HALF_S, tg, d)
                   - np.interp(t - _CLIMB_HALF_S, tg, d)) / (2.0 * _CLIMB_HALF_S)
    return v


def wind_triangle(prep, windows: Sequence[tuple[float, float]] | None = None
                  ) -> WindTriangle | None:
    """Pressure scale and wind from the GPS velocity and the airspeed sensor.

    Parameters
    ----------
    prep : PreparedFlight
        With an airspeed (``airspeed_true``) and a GPS velocity.
    windows : sequence of (t0, t1), optional
        Time windows (s) to use; default the whole flight. Samples of slow flight
        (:data:`_FLYING_FRACTION` of the median airspeed, at least 5 m/s) are left out.

    Returns
    -------
    WindTriangle or None
        None without airspeed or GPS velocity, or with fewer than :data:`MIN_SAMPLES`
        airborne samples.
    """
    y = prep.airspeed_true
    if y is None or prep.t_airspeed is None:
        return None
    t = np.asarray(prep.t_airspeed, dtype=np.float64)
    use = np.isfinite(y) & (t >= prep.t_gps[0]) & (t <= prep.t_gps[-1])
    if windows:
        inside = np.zeros(t.size, bool)
        for a, b in windows:
            inside |= (t >= a) & (t <= b)
        use &= inside
    if np.count_nonzero(use) < MIN_SAMPLES:
        return None
    floor = max(_MIN_SPEED_MPS, _FLYING_FRACTION * float(np.median(y[use & (y > _MIN_SPEED_MPS)]))
                if np.any(use & (y > _MIN_SPEED_MPS)) else _MIN_SPEED_MPS)
    use &= y > floor
    if np.count_nonzero(use) < MIN_SAMPLES:
        return None
    t, y = t[use], np.asarray(y, dtype=np.float64)[use]
    v = _gps_velocity_at(prep, t)
    if v is None:
        return None

    def residuals(p: np.ndarray) -> np.ndarray:
        a = v - np.array([p[1], p[2], 0.0])
        return np.sqrt(np.maximum(p[0] * np.sum(a * a, axis=1), 1e-6)) - y

    p0 = np.array([float(np.median(y ** 2 / np.maximum(np.sum(v * v, axis=1), 1.0))), 0.0, 0.0])
    lo = np.array([1.0 - _SCALE_HALF, -_WIND_MAX_MPS, -_WIND_MAX_MPS])
    hi = np.array([1.0 + _SCALE_HALF, _WIND_MAX_MPS, _WIND_MAX_MPS])
    sol = least_squares(residuals, np.clip(p0, lo + 1e-9, hi - 1e-9), bounds=(lo, hi))
    r, J = sol.fun, sol.jac
    n = r.size
    rho = float(np.clip(np.corrcoef(r[:-1], r[1:])[0, 1], 0.0, 0.99)) if n > 3 else 0.0
    inflation = (1.0 + rho) / (1.0 - rho)
    s2 = float(r @ r) / max(n - 3, 1)
    cov = np.linalg.pinv(J.T @ J) * s2 * inflation
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    return WindTriangle(float(sol.x[0]), float(sd[0]), float(sol.x[1]), float(sol.x[2]),
                        float(sd[1]), float(sd[2]), int(n),
                        heading_change_deg(t, v[:, 0], v[:, 1]),
                        float(np.sqrt(np.mean(r * r))), float(inflation))
