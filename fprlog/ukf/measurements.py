"""The UKF's measurements: what the log offers, each at its own time with its own noise.

=============  ===========================  =====================================
kind           model h(x)                   noise (1 sigma)
=============  ===========================  =====================================
``gps_pos``    NED position + GPS wander    white part: estimated from the fixes
               state (m)                    (:func:`~fprlog.ukf.noise.gps_white_sigma`),
                                            scaled per fix by the receiver's
                                            h_acc / v_acc; wander state: the rest
                                            of h_acc / v_acc (or ``gps_pos_sigma``)
``gps_vel``    NED velocity (m/s); down     the receiver's s_acc per fix, times
               dropped when not logged      ``gps_vel_vertical_factor`` for down;
                                            without s_acc ``gps_vel_sigma`` if
                                            given, else the velocities' own
                                            high-frequency noise per axis
                                            (floored)
``attitude``   roll, pitch, yaw + error     white part: the logged angles'
               state (rad), residuals       high-frequency noise, floored at
               wrapped                      ``attitude_sigma_floor`` (or
                                            ``attitude_sigma``); error state:
                                            ``attitude_error_sigma``
``airspeed``   ``|v_ned - wind|`` (m/s),    ``airspeed_sigma`` if given; else the
               wind (north, east) a state   signal's high-frequency noise,
                                            floored at ``airspeed_sigma_floor``
=============  ===========================  =====================================

Without the Gauss-Markov states (options ``gps_wander`` / ``attitude_error``
off) the whole accuracy goes into the white measurement noise. GPS antenna
lever arm and GPS latency are not modelled (the output-error problem handles
latency through its time-offset parameter).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from fprlog.noise import white_noise_sigma

from .noise import gps_white_sigma
from .strapdown import StateLayout, wrap_angle

__all__ = ["MEASUREMENT_KINDS", "Measurement", "MeasurementModel", "build_measurements"]

MEASUREMENT_KINDS = ("gps_pos", "gps_vel", "attitude", "airspeed")


@dataclass
class Measurement:
    """One measurement vector of one kind at one time.

    Attributes
    ----------
    t : float
        Time (s).
    kind : str
        One of :data:`MEASUREMENT_KINDS`.
    z : ndarray (m,)
        Measured values (SI).
    R : ndarray (m, m)
        Noise covariance.
    comp : tuple of int
        Which components of the kind's full vector are present (e.g. (0, 1) for
        a GPS velocity without the down component).
    """

    t: float
    kind: str
    z: np.ndarray
    R: np.ndarray
    comp: tuple[int, ...]


class MeasurementModel:
    """Measurement functions and residuals for one state layout.

    ``hx(kind, comp)`` returns ``h(x)`` working on one state (n,) or on rows (N, n).
    """

    def __init__(self, layout: StateLayout) -> None:
        self.layout = layout

    def hx(self, kind: str, comp: tuple[int, ...]) -> Callable[[np.ndarray], np.ndarray]:
        L = self.layout
        idx = list(comp)
        if kind == "gps_pos":
            if L.gps_error:
                ge = L.gps_error_slice
                return lambda x: (x[..., L.POS] + x[..., ge])[..., idx]
            return lambda x: x[..., L.POS][..., idx]
        if kind == "gps_vel":
            return lambda x: x[..., L.VEL][..., idx]
        if kind == "attitude":
            if L.att_error:
                ae = L.att_error_slice
                return lambda x: wrap_angle(x[..., L.ATT] + x[..., ae])[..., idx]
            return lambda x: x[..., L.ATT][..., idx]
        if kind == "airspeed":
            if not L.wind:
                raise ValueError("airspeed needs the wind states (StateLayout(wind=True))")
            ws = L.wind_slice

            i_n, i_e, i_d = L.VEL.start, L.VEL.start + 1, L.VEL.start + 2
            w_n, w_e = ws.start, ws.start + 1

            def h_airspeed(x: np.ndarray) -> np.ndarray:
                vn = x[..., i_n] - x[..., w_n]
                ve = x[..., i_e] - x[..., w_e]
                return np.sqrt(vn * vn + ve * ve + x[..., i_d] ** 2)[..., None]
            return h_airspeed
        raise ValueError(f"unknown measurement kind {kind!r}")

    @staticmethod
    def residual(kind: str) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
        """``a - b`` for this kind (angles wrapped); broadcasts over rows."""
        if kind == "attitude":
            return lambda a, b: wrap_angle(np.subtract(a, b))
        return np.subtract

    @staticmethod
    def mean(kind: str) -> Callable[[np.ndarray, np.ndarray], np.ndarray] | None:
        """Weighted mean of measurement sigma points (angles as offsets from point 0)."""
        if kind != "attitude":
            return None

        def angle_mean(sigmas: np.ndarray, Wm: np.ndarray) -> np.ndarray:
            ref = sigmas[0]
            return wrap_angle(ref + Wm @ wrap_angle(sigmas - ref[np.newaxis, :]))
        return angle_mean


def _accuracy(values: np.ndarray | None, n: int, fallback: float, floor: float) -> np.ndarray:
    """Per-fix accuracy (m or m/s): the receiver's where finite and > 0, else the fallback."""
    if values is None:
        return np.full(n, max(fallback, floor))
    v = np.asarray(values, dtype=float)
    return np.maximum(np.where(np.isfinite(v) & (v > 0), v, fallback), floor)


def _add(out: list, kind: str, t: np.ndarray, Z: np.ndarray, sig: np.ndarray) -> None:
    for k in range(t.size):
        good = np.flatnonzero(np.isfinite(Z[k]))
        if good.size:
            out.append(Measurement(float(t[k]), kind, Z[k, good].copy(),
                                   np.diag(sig[k, good] ** 2), tuple(int(i) for i in good)))


def _gps_pos(prepared, m: np.ndarray, o, out: list) -> dict:
    tg = np.asarray(prepared.t_gps, float)
    pos = np.asarray(prepared.pos_ned, float)
    n = tg.size
    h = _accuracy(prepared.gps_h_acc, n, o.gps_pos_sigma[0], o.gps_sigma_floor[0])
    v = _accuracy(prepared.gps_v_acc, n, o.gps_pos_sigma[1], o.gps_sigma_floor[0])
    acc = np.column_stack([h, h, v])
    src = "receiver h_acc/v_acc" if prepared.gps_h_acc is not None else "option gps_pos_sigma"
    info = {"accuracy_m": [float(a) for a in np.median(acc[m], axis=0)], "source": src}
    if not o.gps_wander:
        _add(out, "gps_pos", tg[m], pos[m], acc[m])
        return info
    vel = None if prepared.vel_ned is None else np.asarray(prepared.vel_ned, float)[m]
    white = gps_white_sigma(tg[m], pos[m], vel)
    med = np.median(acc[m], axis=0)
    white = np.clip(np.nan_to_num(white, nan=med), o.gps_sigma_floor[0], med)
    wander = np.sqrt(np.maximum(med ** 2 - white ** 2, o.gps_sigma_floor[0] ** 2))
    _add(out, "gps_pos", tg[m], pos[m], white * acc[m] / med)
    info.update(white_m=[float(w) for w in white], wander_m=[float(w) for w in wander],
                white_source="fix-to-fix scatter about the integrated GPS velocity")
    return info


def _gps_vel_sigma(prepared, m: np.ndarray, o) -> tuple[np.ndarray, str]:
    """Per-fix GPS velocity sigma (k, 3) (m/s) and where it came from.

    The receiver's s_acc where logged; else ``gps_vel_sigma`` when given; else the
    velocities' own white noise per axis (second differences,
    :func:`~fprlog.noise.white_noise_sigma`), floored: a fixed fallback of 0.3 m/s was
    3-4 times the 0.08 m/s of the JSBSim flights' receivers, which made the filter's
    velocity innovations 12 times too small in mean square (issue 33).
    """
    tg = np.asarray(prepared.t_gps, float)
    k = int(np.count_nonzero(m))
    floor = o.gps_sigma_floor[1]
    if prepared.gps_s_acc is not None or o.gps_vel_sigma is not None:
        fallback = o.gps_vel_sigma if o.gps_vel_sigma is not None else GPS_VEL_SIGMA_FALLBACK
        s = _accuracy(prepared.gps_s_acc, tg.size, fallback, floor)[m]
        src = "receiver s_acc" if prepared.gps_s_acc is not None else "option gps_vel_sigma"
        return np.column_stack([s, s, s * o.gps_vel_vertical_factor]), src
    est = white_noise_sigma(np.asarray(prepared.vel_ned, float)[m])
    white = np.maximum(np.nan_to_num(est, nan=GPS_VEL_SIGMA_FALLBACK), floor)
    return (np.tile(white, (k, 1)),
            "high-frequency content of the GPS velocities (floored)")


#: GPS velocity sigma (m/s) when neither the receiver nor the data can give one
GPS_VEL_SIGMA_FALLBACK = 0.3


def _attitude(prepared, t0: float, t1: float, o, out: list) -> dict | None:
    ta = np.asarray(prepared.t_att, float)
    m = (ta >= t0) & (ta <= t1)
    if not np.any(m):
        return None
    E = np.asarray(prepared.euler, float)[m]
    if o.attitude_sigma is None:
        est = white_noise_sigma(np.unwrap(E, axis=0))
        white = np.maximum(np.nan_to_num(est, nan=o.attitude_sigma_floor), o.attitude_sigma_floor)
        src = "high-frequency content of the logged angles (floored)"
    else:
        white = np.full(3, float(o.attitude_sigma))
        src = "option attitude_sigma"
    err = np.asarray(o.attitude_error_sigma, float)
    sig = white if o.attitude_error else np.hypot(white, err)
    _add(out, "attitude", ta[m], E, np.tile(sig, (E.shape[0], 1)))
    return {"white_rad": [float(s) for s in white], "source": src,
            "error_rad": [float(s) for s in err], "error_source": "option attitude_error_sigma",
            "error_as": "Gauss-Markov state" if o.attitude_error else "white noise"}


def _airspeed(prepared, t0: float, t1: float, o, out: list) -> dict | None:
    ts = np.asarray(prepared.t_airspeed, float)
    m = (ts >= t0) & (ts <= t1)
    if not np.any(m):
        return None
    a = np.asarray(prepared.airspeed, float)[m]
    if o.airspeed_sigma is None:
        est = float(white_noise_sigma(a))
        sa = max(est if np.isfinite(est) else 0.0, o.airspeed_sigma_floor)
        src = "high-frequency content of the logged airspeed (floored)"
    else:
        sa, src = float(o.airspeed_sigma), "option airspeed_sigma"
    _add(out, "airspeed", ts[m], a[:, None], np.full((a.size, 1), sa))
    return {"sigma_mps": sa, "source": src}


def build_measurements(prepared, use: tuple[str, ...], options,
                       t_range: tuple[float, float]) -> tuple[list[Measurement], dict[str, dict]]:
    """All measurements of the kinds in ``use`` inside ``t_range``, in time order.

    Parameters
    ----------
    prepared : PreparedFlight
        The flight (``t_gps``, ``pos_ned``, ``vel_ned``, ``gps_*_acc``, ``t_att``,
        ``euler``, ``t_airspeed``, ``airspeed``).
    use : tuple of str
        Kinds wanted; kinds the log lacks are skipped.
    options : UkfOptions
        Noise settings (see the module docstring).
    t_range : (float, float)
        Time span (s).

    Returns
    -------
    measurements : list of Measurement
        Sorted by time.
    noise : dict
        Per kind, the sigmas used and where they came from (for the report).
    """
    o = options
    t0, t1 = t_range
    out: list[Measurement] = []
    noise: dict[str, dict] = {}
    tg = np.asarray(prepared.t_gps, float)
    mg = (tg >= t0) & (tg <= t1)
    if "gps_pos" in use and np.count_nonzero(mg) >= 2:
        noise["gps_pos"] = _gps_pos(prepared, mg, o, out)
    if "gps_vel" in use and prepared.vel_ned is not None and np.any(mg):
        sig, src = _gps_vel_sigma(prepared, mg, o)
        _add(out, "gps_vel", tg[mg], np.asarray(prepared.vel_ned, float)[mg], sig)
        noise["gps_vel"] = {"sigma_mps": [float(x) for x in np.median(sig, axis=0)],
                            "source": src}
    if "attitude" in use and prepared.euler is not None:
        info = _attitude(prepared, t0, t1, o, out)
        if info:
            noise["attitude"] = info
    # a pitot's indicated airspeed carries a pressure scale the filter has no state for (a
    # few per cent off on an uncalibrated airframe): it would pull the wind and the IMU
    # states, so the baseline runs on GPS and attitude (the joint fit estimates the scale)
    if ("airspeed" in use and prepared.airspeed is not None
            and getattr(prepared, "airspeed_kind", None) != "indicated"):
        info = _airspeed(prepared, t0, t1, o, out)
        if info:
            noise["airspeed"] = info
    out.sort(key=lambda m: m.t)
    return out, noise
