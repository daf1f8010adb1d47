"""Rest windows: where the vehicle stands still on the ground, a reference that is no filter's.

Most logs start before take-off and end after landing. While the vehicle stands
still the gyro senses only the Earth's rotation, so for ``measured = gain * true +
bias`` its mean over a rest window is

    bias = mean(gyro) - gain * C_nb omega_ie^n  ~  mean(gyro) - C_nb omega_ie^n,

with ``C_nb`` the logged attitude (NED to body) and ``omega_ie^n`` the Earth rate at the
log's latitude (:func:`fprlog.geodesy.earth_rate_ned`; Titterton & Weston 2004, eq.
3.36). The gain's error times 7.3e-5 rad/s is below 1e-6 rad/s and is neglected. This
reference uses no estimator: only the IMU, the attitude's heading to project the Earth
rate (an error of 10 deg in heading moves it by 1e-5 rad/s) and the GPS latitude.

The accelerometer at rest senses gravity rotated into body axes; the logged attitude's
tilt was itself estimated from the same accelerometer, so its x and y biases cannot be
told from a tilt and are not reported. The norm does not depend on the attitude: for a
near-level vehicle ``g - |mean(accel)|`` is the z accelerometer's *effective* bias at a
specific force of -g, ``bias_z + (gain_z - 1)(-g)`` (what a calibration also reports,
:data:`fprlog.calibrate.EFFECTIVE_NOTE`), against WGS-84 normal gravity
(:func:`fprlog.geodesy.normal_gravity`), with a sigma that includes the local gravity
anomaly and the second-order effect of unknown x / y biases.

Detection (:func:`find_rest_windows`) works on blocks of ``block_s`` seconds: a block is
at rest when every gyro axis varies by less than ``gyro_std_max``, the accelerometer's
norm by less than ``accel_std_max`` and stays within ``accel_norm_tolerance`` of local
gravity, the logged attitude's block mean moves by less than ``attitude_change_max_deg``
(roll, pitch) and ``yaw_change_max_deg`` from the block before, the GPS
(where it has a fix) shows a median speed under ``speed_max`` at a height within
``height_above_ground_max`` of the ground, and the vehicle is disarmed or landed
where the log says so (``extra["vehicle_state"]``). Runs of rest blocks lose ``edge_s`` at
each end (arming and take-off transients) and must keep at least ``min_s``.

The sigma of a window's mean comes from its own, coloured, noise: the variance times the
integrated autocorrelation time (Sokal's automatic window, Sokal 1997, "Monte Carlo
methods in statistical mechanics", sec. 3), over the sample count, with a floor for a
sensor quantised more coarsely than its noise.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from fprlog.flightlog import FlightLog
from fprlog.geodesy import earth_rate_ned, normal_gravity
from fprlog.rotations import euler2dcm

__all__ = ["RestOptions", "RestWindow", "RestReference", "BiasDrift", "find_rest_windows",
           "rest_reference", "mean_standard_error", "GYRO_AXES"]

_logger = logging.getLogger(__name__)

GYRO_AXES = ("gyro_bias_x", "gyro_bias_y", "gyro_bias_z")
#: local gravity's departure from WGS-84 normal gravity (m/s^2, 1-sigma): gravity anomalies
#: are mostly within +-100 mGal (1e-3 m/s^2) away from high mountains
GRAVITY_ANOMALY_SIGMA = 1e-3
#: typical size (m/s^2) of an x or y accelerometer bias left after the autopilot's own
#: calibration, for the second-order term of the norm (:func:`_accel_effective_z`)
ACCEL_XY_BIAS_TYPICAL = 0.1


@dataclass(frozen=True)
class RestOptions:
    """Settings of rest detection (SI units; angles in degrees where the name says so).

    Attributes
    ----------
    min_s : float
        Shortest rest window kept (s), after trimming.
    edge_s : float
        Trimmed from each end of a run of rest blocks (s).
    block_s : float
        Block length of the detection (s); at least four IMU samples.
    gyro_std_max : float
        Largest standard deviation of any gyro axis within a block (rad/s).
    accel_std_max : float
        Largest standard deviation of the accelerometer norm within a block (m/s^2).
    accel_norm_tolerance : float
        Largest |mean accelerometer norm - local gravity| of a block (m/s^2).
    attitude_change_max_deg, yaw_change_max_deg : float
        Largest change of the logged roll or pitch, and of the yaw, between the means of
        consecutive blocks (deg); the yaw's is wider because an estimator's heading
        wanders at rest (a magnetometer-aided one by a degree over tens of seconds).
    speed_max : float
        Largest median GPS ground speed of a block, where the GPS has a fix (m/s).
    height_above_ground_max : float
        Largest median GPS height of a block above the log's ground (its 2nd-percentile
        fix height), m: GPS height wanders by a few metres over minutes, so a rest
        before take-off and one after landing can differ by 5 m.
    max_tilt_deg : float
        The z accelerometer's effective bias is reported only below this tilt (deg).
    """

    min_s: float = 10.0
    edge_s: float = 1.0
    block_s: float = 1.0
    gyro_std_max: float = 0.02
    accel_std_max: float = 0.06
    accel_norm_tolerance: float = 0.6
    attitude_change_max_deg: float = 0.5
    yaw_change_max_deg: float = 2.0
    speed_max: float = 0.5
    height_above_ground_max: float = 10.0
    max_tilt_deg: float = 10.0


@dataclass
class RestWindow:
    """One rest window and what it measures.

    Attributes
    ----------
    t_start, t_end : float
        s on the log's clock.
    kind : str
        ``"before flight"``, ``"after flight"`` or ``"between flights"`` (against the
        span given to :func:`rest_reference`), or ``"rest"`` when none was given.
    samples : int
        IMU samples in the window.
    gyro_bias, gyro_sigma : ndarray (3,)
        rad/s: mean gyro minus the body-axis Earth rate, and its 1-sigma.
    earth_rate_body : ndarray (3,)
        rad/s, what was subtracted (zero when the latitude is unknown; then its size is
        in ``gyro_sigma``).
    accel_bias_z_effective, accel_bias_z_effective_sigma : float or None
        m/s^2: ``g - |mean accel|`` at this tilt (None above ``max_tilt_deg``).
    tilt_deg : float
        Angle between the mean specific force and the body's -z axis.
    temperature_c : float or None
        Mean IMU temperature (deg C) where logged.
    """

    t_start: float
    t_end: float
    kind: str
    samples: int
    gyro_bias: np.ndarray
    gyro_sigma: np.ndarray
    earth_rate_body: np.ndarray
    accel_bias_z_effective: float | None
    accel_bias_z_effective_sigma: float | None
    tilt_deg: float
    temperature_c: float | None = None

    @property
    def duration(self) -> float:
        """s."""
        return self.t_end - self.t_start

    def as_json(self) -> dict[str, Any]:
        """The window as the report's ``references.rest.windows`` entries give it (SI)."""
        return {"t_start": self.t_start, "t_end": self.t_end,
                "duration_s": self.duration, "kind": self.kind, "samples": self.samples,
                "gyro_bias": [float(v) for v in self.gyro_bias],
                "gyro_sigma": [float(v) for v in self.gyro_sigma],
                "earth_rate_body": [float(v) for v in self.earth_rate_body],
                "accel_bias_z_effective": self.accel_bias_z_effective,
                "accel_bias_z_effective_sigma": self.accel_bias_z_effective_sigma,
                "tilt_deg": self.tilt_deg, "temperature_c": self.temperature_c}


@dataclass
class BiasDrift:
    """The gyro bias's change between the first and the last rest window.

    Attributes
    ----------
    rate, sigma : ndarray (3,)
        rad/s per s, and its 1-sigma.
    span_s : float
        Time between the two windows' centres.
    significant : ndarray of bool (3,)
        |change| beyond 3 sigmas.
    """

    rate: np.ndarray
    sigma: np.ndarray
    span_s: float
    significant: np.ndarray

    def as_json(self) -> dict[str, Any]:
        """``{"rate": [...], "sigma": [...], "unit": "rad/s/s", "span_s", "significant"}``."""
        return {"rate": [float(v) for v in self.rate], "sigma": [float(v) for v in self.sigma],
                "unit": "rad/s/s", "span_s": self.span_s,
                "significant": [bool(v) for v in self.significant]}


@dataclass
class RestReference:
    """The rest windows of a log and the gyro bias they give at the flight's time.

    Attributes
    ----------
    windows : list of RestWindow
    parameters : dict
        ``gyro_bias_x|y|z`` -> {value, sigma, unit} (rad/s) at ``t_ref``: the windows'
        inverse-variance mean (its sigma widened by the Birge ratio, the square root of
        the reduced chi-square, when the windows disagree beyond their own sigmas), or,
        when their bias drifted significantly (``drift``), the straight line through the
        first and last window at ``t_ref``.
        Plus ``accel_bias_z_effective`` (m/s^2) where a window gives it.
    t_ref : float or None
        s on the log's clock: the middle of the flight span given, else of the windows.
    drift : BiasDrift or None
        With windows before and after the flight.
    temperature : dict or None
        ``rest_c`` and ``flight_c`` (mean deg C) and ``change_c`` where logged.
    """

    windows: list[RestWindow]
    parameters: dict[str, dict[str, Any]] = field(default_factory=dict)
    t_ref: float | None = None
    drift: BiasDrift | None = None
    temperature: dict[str, float] | None = None

    def as_json(self) -> dict[str, Any]:
        """The report's ``references.rest`` block (before the comparison is added)."""
        return {"windows": [w.as_json() for w in self.windows],
                "parameters": self.parameters, "t_ref": self.t_ref,
                "drift": self.drift.as_json() if self.drift is not None else None,
                "temperature": self.temperature,
                "accel_note": ("x and y accelerometer biases are not reported from rest: the "
                               "logged tilt was estimated from the same accelerometer, so a "
                               "bias and a tilt give the same reading")}


# ------------------------------------------------------------------ statistics
def mean_standard_error(x: np.ndarray, *, c: float = 5.0) -> float:
    """1-sigma of the mean of a coloured series: ``sqrt(var * tau_int / n)``.

    ``tau_int = 1 + 2 sum_{k=1}^{M} rho_k`` with the autocorrelation ``rho`` (FFT) and
    Sokal's automatic window, the smallest ``M >= c tau_int(M)`` (Sokal 1997, sec. 3;
    as in emcee's ``integrated_time``). ``tau_int`` is at least 1. When the series takes
    few distinct values (a quantised sensor quieter than its step), the quantisation
    step over sqrt(12) bounds the error of the mean from below; a constant series (the
    step unknown) has an infinite one.
    """
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    n = x.size
    if n < 2:
        return math.inf
    d = x - x.mean()
    var = float(d @ d) / n
    floor = 0.0
    values = np.unique(x)
    if values.size == 1:
        return math.inf         # quieter than its quantisation step: the step is unknown
    if values.size < 8:
        steps = np.diff(values)
        floor = float(steps.min()) / math.sqrt(12.0) if steps.size else 0.0
    if var <= 0.0:
        return floor
    m = 1 << int(np.ceil(np.log2(2 * n)))
    f = np.fft.rfft(d, m)
    acf = np.fft.irfft(f * np.conj(f), m)[:n] / (var * n)
    taus = 2.0 * np.cumsum(acf) - 1.0
    window = np.flatnonzero(np.arange(n) >= c * taus)
    tau = float(taus[window[0]]) if window.size else float(taus[-1])
    tau = max(tau, 1.0)
    return max(math.sqrt(var * tau / n), floor)


# ------------------------------------------------------------------ detection
def _vehicle_state_mask(log: FlightLog, t: np.ndarray) -> np.ndarray:
    """True where the log does not say the vehicle is armed and airborne."""
    st = log.extra.get("vehicle_state")
    if st is None or len(st) == 0:
        return np.ones(t.shape, bool)
    idx = np.searchsorted(st.time, t, side="right") - 1
    ok = np.ones(t.shape, bool)
    have = idx >= 0
    if "armed" in st:
        armed = np.asarray(st["armed"], float)[np.clip(idx, 0, None)]
        landed = (np.asarray(st["landed"], float)[np.clip(idx, 0, None)] if "landed" in st
                  else np.full(t.shape, np.nan))
        flying = (armed == 1.0) & ~(landed == 1.0)
        ok[have] = ~flying[have]
    return ok


def _block_ids(t: np.ndarray, block_s: float) -> np.ndarray:
    return np.floor((t - t[0]) / block_s).astype(np.int64)


def _attitude_steady(log: FlightLog, edges: np.ndarray, limits_rad: np.ndarray) -> np.ndarray:
    """Blocks whose mean roll, pitch and yaw differ from the previous block's by at most
    ``limits_rad`` (block means, so that an estimate's white noise does not count)."""
    att = log.attitude
    nb = edges.size - 1
    out = np.ones(nb, bool)
    if att is None or len(att) < 2:
        return out
    e = np.column_stack([np.unwrap(np.asarray(att[c], float)) for c in ("roll", "pitch", "yaw")])
    ids = np.searchsorted(edges, att.time, side="right") - 1
    ok = (ids >= 0) & (ids < nb) & np.all(np.isfinite(e), axis=1)
    ids, e = ids[ok], e[ok]
    count = np.bincount(ids, minlength=nb)
    mean = np.column_stack([np.bincount(ids, e[:, i], nb) for i in range(3)]) \
        / np.maximum(count, 1)[:, None]
    have = count > 0
    step = np.zeros((nb, 3))
    step[1:] = np.abs(np.diff(mean, axis=0))
    bad = np.any(step > limits_rad, axis=1)
    bad[1:] &= have[1:] & have[:-1]
    bad[0] = False
    out[bad] = False
    out[np.flatnonzero(bad) - 1] = False
    return out


def _gps_on_ground(log: FlightLog, edges: np.ndarray, speed_max: float,
                   height_max: float) -> np.ndarray:
    """Blocks whose GPS fixes (where there are) show a median ground speed under
    ``speed_max`` and a median height within ``height_max`` of the ground, the log's
    2nd-percentile fix height: a multirotor hovering still is as quiet as one on the
    ground, but not as low. Medians, so that one noisy fix does not cut a window."""
    out = np.ones(edges.size - 1, bool)
    if not log.gps:
        return out
    g = log.gps[0]
    if "vel_n" not in g or "vel_e" not in g:
        return out
    speed = np.hypot(np.asarray(g["vel_n"], float), np.asarray(g["vel_e"], float))
    fix = np.asarray(g["fix_type"], float) >= 3 if "fix_type" in g else np.ones(speed.shape, bool)
    height = np.asarray(g["height"], float) if "height" in g else np.full(speed.shape, np.nan)
    ok_h = fix & np.isfinite(height)
    ground = float(np.percentile(height[ok_h], 2)) if ok_h.any() else np.nan
    for j in range(edges.size - 1):
        a, b = np.searchsorted(g.time, [edges[j], edges[j + 1]])
        sel = fix[a:b] & np.isfinite(speed[a:b])
        if sel.any():
            out[j] = bool(np.median(speed[a:b][sel]) <= speed_max)
        h = height[a:b][ok_h[a:b]]
        if h.size and np.isfinite(ground):
            out[j] &= bool(np.median(h) - ground <= height_max)
    return out


def _latitude(log: FlightLog) -> tuple[float | None, float]:
    """Median latitude (deg) and ellipsoid-ish height (m) of the 3D fixes, or (None, 0)."""
    for g in log.gps:
        if "lat" not in g:
            continue
        lat = np.asarray(g["lat"], float)
        h = np.asarray(g["height"], float) if "height" in g else np.zeros(lat.shape)
        ok = np.isfinite(lat) & (np.abs(lat) > 1e-6)
        if "fix_type" in g:
            ok &= np.asarray(g["fix_type"], float) >= 3
        if ok.any():
            return float(np.median(lat[ok])), float(np.nanmedian(h[ok]))
    return None, 0.0


def find_rest_windows(log: FlightLog, imu: int = 0,
                      options: RestOptions | None = None) -> list[tuple[float, float]]:
    """The rest windows of ``log`` (s on its clock, trimmed, at least ``min_s`` long).

    See the module docstring for the tests a block must pass.
    """
    o = options or RestOptions()
    if not 0 <= imu < len(log.imu) or len(log.imu[imu]) < 3:
        return []
    s = log.imu[imu]
    t = np.asarray(s.time, float)
    gyro = s.stack(("gyro_x", "gyro_y", "gyro_z"))
    accel = s.stack(("accel_x", "accel_y", "accel_z"))
    lat, h = _latitude(log)
    g_local = float(normal_gravity(lat if lat is not None else 45.0, h))
    norm = np.linalg.norm(accel, axis=1)
    block_s = max(o.block_s, 4.0 / max(s.median_rate_hz, 1e-3))
    ids = _block_ids(t, block_s)
    nb = int(ids[-1]) + 1
    edges = t[0] + block_s * np.arange(nb + 1)
    count = np.bincount(ids, minlength=nb)
    enough = count >= 3

    def block_std(v: np.ndarray) -> np.ndarray:
        s1 = np.bincount(ids, v, nb)
        s2 = np.bincount(ids, v * v, nb)
        c = np.maximum(count, 1)
        return np.sqrt(np.clip(s2 / c - (s1 / c) ** 2, 0.0, None))

    gstd = np.max([block_std(gyro[:, i]) for i in range(3)], axis=0)
    nmean = np.bincount(ids, norm, nb) / np.maximum(count, 1)
    still = (enough & (gstd <= o.gyro_std_max) & (block_std(norm) <= o.accel_std_max)
             & (np.abs(nmean - g_local) <= o.accel_norm_tolerance))
    still &= _attitude_steady(log, edges, np.radians([o.attitude_change_max_deg] * 2
                                                     + [o.yaw_change_max_deg]))
    still &= _gps_on_ground(log, edges, o.speed_max, o.height_above_ground_max)
    state_ok = _vehicle_state_mask(log, t)
    still &= np.bincount(ids, state_ok.astype(float), nb) >= count
    windows = []
    j = 0
    while j < nb:
        if not still[j]:
            j += 1
            continue
        k = j
        while k + 1 < nb and still[k + 1]:
            k += 1
        a, b = edges[j] + o.edge_s, edges[k + 1] - o.edge_s
        a, b = max(a, t[0]), min(b, t[-1])
        if b - a >= o.min_s:
            windows.append((float(a), float(b)))
        j = k + 1
    return windows


# ------------------------------------------------------------------ the reference
def _kind(a: float, b: float, flight: tuple[float, float] | None) -> str:
    if flight is None:
        return "rest"
    if b <= flight[0]:
        return "before flight"
    if a >= flight[1]:
        return "after flight"
    return "between flights"


def _accel_effective_z(accel: np.ndarray, g_local: float, tilt_deg: float,
                       o: RestOptions) -> tuple[float | None, float | None]:
    """``g - |mean accel|`` and its sigma: noise, gravity anomaly, unknown x / y biases.

    The norm's error from x / y biases ``b`` of size :data:`ACCEL_XY_BIAS_TYPICAL`
    against a horizontal specific force ``f_h`` is ``(2 f_h b + b^2) / (2 g)``.
    """
    if tilt_deg > o.max_tilt_deg:
        return None, None
    norm = np.linalg.norm(accel, axis=1)
    value = g_local - float(np.linalg.norm(accel.mean(axis=0)))
    f_h = float(np.hypot(*accel.mean(axis=0)[:2]))
    b = ACCEL_XY_BIAS_TYPICAL
    xy = (2.0 * f_h * b + b * b) / (2.0 * g_local)
    sigma = math.sqrt(mean_standard_error(norm) ** 2 + GRAVITY_ANOMALY_SIGMA ** 2 + xy ** 2)
    return value, sigma


def _window(log: FlightLog, imu: int, a: float, b: float, lat: float | None, h: float,
            flight: tuple[float, float] | None, o: RestOptions) -> RestWindow | None:
    s = log.imu[imu]
    m = (s.time >= a) & (s.time <= b)
    if np.count_nonzero(m) < 5:
        return None
    gyro = s.stack(("gyro_x", "gyro_y", "gyro_z"))[m]
    accel = s.stack(("accel_x", "accel_y", "accel_z"))[m]
    att = log.attitude
    if att is not None and len(att):
        ma = (att.time >= a) & (att.time <= b)
        if not ma.any():
            ma[np.argmin(np.abs(att.time - 0.5 * (a + b)))] = True
        yaw = np.asarray(att["yaw"], float)[ma]
        rpy = (float(np.nanmean(np.asarray(att["roll"], float)[ma])),
               float(np.nanmean(np.asarray(att["pitch"], float)[ma])),
               float(np.arctan2(np.nanmean(np.sin(yaw)), np.nanmean(np.cos(yaw)))))
    else:
        f = accel.mean(axis=0)
        rpy = (math.atan2(-f[1], -f[2]), math.atan2(f[0], math.hypot(f[1], f[2])), 0.0)
    sigma = np.array([mean_standard_error(gyro[:, i]) for i in range(3)])
    if lat is not None:
        w_body = euler2dcm(np.array(rpy))[0].T @ earth_rate_ned(lat)     # NED to body
    else:
        w_body = np.zeros(3)
        sigma = np.sqrt(sigma ** 2 + (7.292115e-5 / math.sqrt(3.0)) ** 2)
    f = accel.mean(axis=0)
    tilt = math.degrees(math.acos(min(1.0, max(-1.0, -f[2] / max(np.linalg.norm(f), 1e-9)))))
    g_local = float(normal_gravity(lat if lat is not None else 45.0, h))
    eff, eff_sigma = _accel_effective_z(accel, g_local, tilt, o)
    temp = None
    if "temperature" in s:
        tv = np.asarray(s["temperature"], float)[m]
        tv = tv[np.isfinite(tv)]
        temp = float(tv.mean()) if tv.size else None
    return RestWindow(a, b, _kind(a, b, flight), int(np.count_nonzero(m)),
                      gyro.mean(axis=0) - w_body, sigma, w_body, eff, eff_sigma, tilt, temp)


def _drift(first: RestWindow, last: RestWindow) -> BiasDrift:
    span = 0.5 * (last.t_start + last.t_end) - 0.5 * (first.t_start + first.t_end)
    rate = (last.gyro_bias - first.gyro_bias) / span
    sigma = np.hypot(first.gyro_sigma, last.gyro_sigma) / span
    return BiasDrift(rate, sigma, float(span), np.abs(rate) > 3.0 * sigma)


def rest_reference(log: FlightLog, imu: int = 0, *,
                   flight: tuple[float, float] | None = None,
                   windows: Sequence[tuple[float, float]] | None = None,
                   options: RestOptions | None = None) -> RestReference | None:
    """The rest reference of ``log``: its windows, and the gyro bias at the flight's time.

    Parameters
    ----------
    log : FlightLog
    imu : int
        IMU instance.
    flight : (float, float), optional
        The span (s) the calibration used; windows are labelled against it and the
        bias is given at its middle.
    windows : sequence of (float, float), optional
        Rest windows to use (default :func:`find_rest_windows`).
    options : RestOptions, optional

    Returns
    -------
    RestReference or None
        None when the log has no rest window.
    """
    o = options or RestOptions()
    spans = list(windows) if windows is not None else find_rest_windows(log, imu, o)
    lat, h = _latitude(log)
    found = [w for w in (_window(log, imu, a, b, lat, h, flight, o) for a, b in spans)
             if w is not None]
    if not found:
        return None
    t_ref = (0.5 * (flight[0] + flight[1]) if flight is not None
             else float(np.mean([0.5 * (w.t_start + w.t_end) for w in found])))
    drift = _drift(found[0], found[-1]) if len(found) >= 2 and (
        flight is None or (found[0].t_end <= flight[0] and found[-1].t_start >= flight[1])) \
        else None
    bias, sigma = _bias_at(found, drift, t_ref)
    params: dict[str, dict[str, Any]] = {
        n: {"value": float(v), "sigma": float(s), "unit": "rad/s"}
        for n, v, s in zip(GYRO_AXES, bias, sigma)}
    eff = [(w.accel_bias_z_effective, w.accel_bias_z_effective_sigma) for w in found
           if w.accel_bias_z_effective is not None]
    if eff:
        v, s = np.array(eff, float).T
        wts = 1.0 / s ** 2
        params["accel_bias_z_effective"] = {"value": float((v * wts).sum() / wts.sum()),
                                            "sigma": float(1.0 / math.sqrt(wts.sum())),
                                            "unit": "m/s^2", "at_specific_force": -1.0}
    return RestReference(found, params, t_ref, drift,
                         _temperature(log, imu, found, flight))


def _bias_at(found: list[RestWindow], drift: BiasDrift | None,
             t_ref: float) -> tuple[np.ndarray, np.ndarray]:
    """Inverse-variance mean of the windows, or the drift line at ``t_ref`` when it drifted."""
    if drift is not None and drift.significant.any():
        first = found[0]
        t0 = 0.5 * (first.t_start + first.t_end)
        frac = (t_ref - t0) / drift.span_s
        value = first.gyro_bias + drift.rate * (t_ref - t0)
        sigma = np.hypot((1.0 - frac) * first.gyro_sigma, frac * found[-1].gyro_sigma)
        return value, sigma
    b = np.array([w.gyro_bias for w in found])
    wts = 1.0 / np.maximum(np.array([w.gyro_sigma for w in found]), 1e-12) ** 2
    mean = (b * wts).sum(axis=0) / wts.sum(axis=0)
    sigma = 1.0 / np.sqrt(wts.sum(axis=0))
    if len(found) >= 2:
        # windows that disagree beyond their sigmas: widen by the Birge ratio (PDG practice)
        birge = np.sqrt(((b - mean) ** 2 * wts).sum(axis=0) / (len(found) - 1))
        sigma = sigma * np.maximum(birge, 1.0)
    return mean, sigma


def _temperature(log: FlightLog, imu: int, found: list[RestWindow],
                 flight: tuple[float, float] | None) -> dict[str, float] | None:
    temps = [w.temperature_c for w in found if w.temperature_c is not None]
    s = log.imu[imu]
    if not temps or flight is None or "temperature" not in s:
        return None
    m = (s.time >= flight[0]) & (s.time <= flight[1])
    tv = np.asarray(s["temperature"], float)[m]
    tv = tv[np.isfinite(tv)]
    if not tv.size:
        return None
    rest_c = float(np.mean(temps))
    return {"rest_c": rest_c, "flight_c": float(tv.mean()), "change_c": float(tv.mean()) - rest_c}
