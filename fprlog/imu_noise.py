"""The IMU's own noise, measured where the vehicle stands still: Allan deviation, random
walk, bias instability, and the bias's temperature slope.

At rest the gyro and accelerometer read a constant (the Earth rate, gravity) plus their
bias and noise, so the overlapping Allan deviation of each axis (computed by
``allantools.oadev``, Riley, NIST SP 1065, 2008, eq. 11) is the noise's own. It is read
by the rules of IEEE Std 952-1997, annex C (gyros) and IEEE Std 1293-2018 (accelerometers):

* **random walk** (angle random walk ``N``, rad/s/sqrt(Hz), for a gyro; velocity random
  walk, m/s/sqrt(s) = m/s^2/sqrt(Hz), for an accelerometer): white rate noise gives
  ``sigma(tau) = N / sqrt(tau)``, a line of slope -1/2 in log-log, and ``N`` is that
  line's value at ``tau = 1 s``. The line is fitted over the white region (see
  :func:`read_random_walk`); in deg/sqrt(h) a gyro's ``N`` is ``N * 180/pi * 60``.
* **bias instability** ``B`` (rad/s, m/s^2): flicker noise gives a flat floor
  ``sigma = sqrt(2 ln 2 / pi) B = 0.664 B``, so ``B = min sigma(tau) / 0.664``, with
  the ``tau`` of the minimum (:func:`read_bias_instability`).

Limits, stated where a figure is given: a window of ``T`` seconds holds ``T / tau``
independent clusters at ``tau``, so the curve is read only up to ``tau = T / 10``
(:data:`RELIABLE_FRACTION`); a minimum that is not followed by a rise within that range
is no minimum, and ``B`` is then only bounded ("too short"). The random walk needs
``tau = 1 s`` inside the range, a window of at least :data:`MIN_WINDOW_S`.

The same numbers are the error model's IMU noise where the window is long enough
(:func:`error_model_sigma`): white noise of sigma ``N sqrt(f)`` per sample at the
model's rate ``f``.

**Temperature** (:func:`temperature_slopes`): where the logged IMU temperature spans at
least :data:`TEMPERATURE_SPAN_MIN_C` over the rest windows, each axis's reading is
regressed on the temperature in blocks of :data:`TEMPERATURE_BLOCK_S` (one intercept
per window, since the vehicle's attitude, and so the gravity an accelerometer axis
reads, differs between windows), giving the bias's slope in unit/degC with its 1-sigma.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from fprlog.flightlog import FlightLog
from fprlog.rest import RestOptions, find_rest_windows, mean_standard_error

__all__ = ["AllanCurve", "AxisNoise", "TemperatureSlope", "MeasuredImuNoise",
           "allan_curve", "read_random_walk", "read_bias_instability", "measure_imu_noise",
           "temperature_slopes", "error_model_sigma", "IMU_AXES", "FLICKER_FACTOR",
           "MIN_WINDOW_S", "RELIABLE_FRACTION", "TEMPERATURE_SPAN_MIN_C"]

_logger = logging.getLogger(__name__)

#: the six IMU columns, in the error model's order (gyro then accel)
IMU_AXES = ("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z")
#: unit of each axis's reading
AXIS_UNITS = {a: ("rad/s" if a.startswith("gyro") else "m/s^2") for a in IMU_AXES}
#: the flicker floor over the bias instability, sqrt(2 ln 2 / pi) (IEEE Std 952, C.1.5)
FLICKER_FACTOR = math.sqrt(2.0 * math.log(2.0) / math.pi)
#: the Allan deviation is read only where tau <= this fraction of the window
RELIABLE_FRACTION = 0.1
#: the random walk is read at tau = 1 s, reliable in a window of 1 s / RELIABLE_FRACTION
MIN_WINDOW_S = 1.0 / RELIABLE_FRACTION
#: local log-log slope allowed in the white region: -1/2 +- this
WHITE_SLOPE_TOLERANCE = 0.2
#: shortest tau of the white region, in samples: the autopilot's low-pass filter
#: (ArduPilot's INS_GYRO_FILTER, 20 Hz by default) correlates neighbouring samples
WHITE_MIN_SAMPLES = 4
#: least temperature span (degC) over the rest windows for a temperature slope: a 40 s
#: window at the ``mems`` noise (0.003 rad/s per sample at 50 Hz) gives its mean gyro
#: bias to 7e-5 rad/s, so a 5 degC span resolves slopes of 3 sqrt(2) 7e-5 / 5 =
#: 6e-5 rad/s/degC (0.0034 deg/s/degC) at 3 sigma; a narrower span resolves only
#: proportionally larger ones and is more likely a warm-up confused with drift in time
TEMPERATURE_SPAN_MIN_C = 5.0
#: block length (s) of the temperature regression
TEMPERATURE_BLOCK_S = 2.0
#: the flight's white noise over the rest's beyond which the rest level is not the
#: flight's (vibration or motion in the flight's samples): the assumed level is kept
VIBRATION_RATIO_MAX = 2.0


@dataclass(frozen=True)
class AllanCurve:
    """Overlapping Allan deviation at octave-spaced cluster times.

    Attributes
    ----------
    tau_s : ndarray
        Cluster times (s).
    adev : ndarray
        Allan deviation (the axis's unit).
    edf : ndarray
        Equivalent degrees of freedom of each point for white rate noise (Greenhall &
        Riley 2003, through ``allantools.edf_greenhall``): ``adev`` is within about
        ``1 / sqrt(2 edf)`` of its expectation (1-sigma, relative).
    window_s : float
        Length of the data (s).
    """

    tau_s: np.ndarray
    adev: np.ndarray
    edf: np.ndarray
    window_s: float

    @property
    def reliable(self) -> np.ndarray:
        """True where ``tau <= RELIABLE_FRACTION * window_s``."""
        return self.tau_s <= RELIABLE_FRACTION * self.window_s * (1.0 + 1e-9)

    def as_json(self) -> dict[str, Any]:
        """``{"tau_s": [...], "adev": [...], "edf": [...]}``."""
        return {"tau_s": [float(v) for v in self.tau_s], "adev": [float(v) for v in self.adev],
                "edf": [float(v) for v in self.edf]}


@dataclass(frozen=True)
class AxisNoise:
    """What one axis's Allan deviation gives (SI; see the module docstring for the rules).

    Attributes
    ----------
    axis : str
        ``gyro_x`` ... ``accel_z``.
    curve : AllanCurve
    random_walk, random_walk_sigma : float or None
        ``N`` (rad/s/sqrt(Hz) or m/s/sqrt(s)) and its 1-sigma; None when no white region.
    random_walk_tau_s : (float, float) or None
        The tau range the -1/2 line was fitted over.
    random_walk_status : str
        ``"measured"``, or why not.
    bias_instability : float or None
        ``B`` (rad/s or m/s^2): the flat minimum / 0.664; with ``"too short"`` an upper
        bound (the curve still falls at the longest reliable tau).
    bias_instability_tau_s : float or None
        Where the minimum is (s).
    bias_instability_status : str
        ``"measured"``, ``"too short: ..."`` or why not.
    """

    axis: str
    curve: AllanCurve
    random_walk: float | None
    random_walk_sigma: float | None
    random_walk_tau_s: tuple[float, float] | None
    random_walk_status: str
    bias_instability: float | None
    bias_instability_tau_s: float | None
    bias_instability_status: str

    @property
    def unit(self) -> str:
        """The reading's unit (rad/s or m/s^2)."""
        return AXIS_UNITS[self.axis]

    def as_json(self) -> dict[str, Any]:
        """The report's ``imu_noise.axes[axis]`` entry (SI, units named)."""
        gyro = self.axis.startswith("gyro")
        out: dict[str, Any] = {
            "random_walk": self.random_walk, "random_walk_sigma": self.random_walk_sigma,
            "random_walk_unit": "rad/s/sqrt(Hz)" if gyro else "m/s/sqrt(s)",
            "random_walk_tau_s": (list(self.random_walk_tau_s)
                                  if self.random_walk_tau_s is not None else None),
            "random_walk_rule": "the slope -1/2 line read at tau = 1 s (IEEE Std 952 / 1293)",
            "random_walk_status": self.random_walk_status,
            "bias_instability": self.bias_instability,
            "bias_instability_unit": self.unit,
            "bias_instability_tau_s": self.bias_instability_tau_s,
            "bias_instability_rule": "the flat minimum of the Allan deviation / 0.664",
            "bias_instability_status": self.bias_instability_status,
            "allan": self.curve.as_json()}
        if gyro and self.random_walk is not None:
            out["random_walk_deg_per_sqrt_h"] = math.degrees(self.random_walk) * 60.0
        return out


@dataclass(frozen=True)
class TemperatureSlope:
    """The bias's temperature slope of one axis.

    Attributes
    ----------
    axis : str
    slope, sigma : float or None
        unit/degC (rad/s/degC, m/s^2/degC) and its 1-sigma.
    identifiable : bool
    reason : str
        Why not, or a caveat (temperature changing with time).
    """

    axis: str
    slope: float | None
    sigma: float | None
    identifiable: bool
    reason: str

    def as_json(self) -> dict[str, Any]:
        """``{"slope", "sigma", "unit", "identifiable", "reason"}``."""
        return {"slope": self.slope, "sigma": self.sigma, "unit": AXIS_UNITS[self.axis] + "/degC",
                "identifiable": self.identifiable, "reason": self.reason}


@dataclass(frozen=True)
class MeasuredImuNoise:
    """The IMU noise measured in a log's rest windows: the value object the error model,
    the report and the other estimators read.

    Attributes
    ----------
    imu : int
        IMU instance.
    window : (float, float) or None
        The rest window (s on the log's clock) the Allan deviation is computed on: the
        longest one. None when the log has none.
    rate_hz : float
        The IMU's sample rate there.
    axes : dict of str -> AxisNoise
    windows : list of (float, float)
        Every rest window found (the temperature slope uses them all).
    temperature : dict of str -> TemperatureSlope
        Per axis; empty when the log has no IMU temperature.
    temperature_span_c : float or None
        Span of the IMU temperature over the rest windows.
    reason : str
        Why nothing was measured (no rest window, ...), else "".
    """

    imu: int
    window: tuple[float, float] | None
    rate_hz: float
    axes: dict[str, AxisNoise] = field(default_factory=dict)
    windows: list[tuple[float, float]] = field(default_factory=list)
    temperature: dict[str, TemperatureSlope] = field(default_factory=dict)
    temperature_span_c: float | None = None
    reason: str = ""

    @property
    def window_s(self) -> float:
        """Length of the Allan window (s), 0 without one."""
        return 0.0 if self.window is None else self.window[1] - self.window[0]

    def long_enough(self) -> bool:
        """The window reaches tau = 1 s within its reliable range (:data:`MIN_WINDOW_S`)."""
        return self.window_s >= MIN_WINDOW_S

    def random_walk(self) -> np.ndarray:
        """``N`` per axis (:data:`IMU_AXES` order), NaN where not measured."""
        return np.array([np.nan if (a not in self.axes or self.axes[a].random_walk is None)
                         else self.axes[a].random_walk for a in IMU_AXES])

    def as_json(self) -> dict[str, Any]:
        """The report's ``imu_noise`` block (before :func:`error_model_sigma`'s ``used``)."""
        return {"imu": self.imu,
                "window": list(self.window) if self.window is not None else None,
                "window_s": self.window_s, "rate_hz": self.rate_hz,
                "windows": [list(w) for w in self.windows],
                "reliable_tau_max_s": RELIABLE_FRACTION * self.window_s,
                "reason": self.reason,
                "axes": {a: v.as_json() for a, v in self.axes.items()},
                "temperature": {"span_c": self.temperature_span_c,
                                "span_min_c": TEMPERATURE_SPAN_MIN_C,
                                "axes": {a: v.as_json() for a, v in self.temperature.items()},
                                "apply_with": APPLY_WITH}}


#: how an autopilot applies a temperature slope (the report names them)
APPLY_WITH = ("ArduPilot: the IMU temperature calibration (INS_TCAL1_ENABLE = 2 learns it at "
              "the next boot while the board warms up, up to INS_TCAL1_TMAX; INS_TCAL_OPTIONS); "
              "PX4: thermal calibration (SYS_CAL_GYRO / SYS_CAL_ACCEL = 1 and a warm-up of "
              "SYS_CAL_TDEL degC, then TC_G_ENABLE / TC_A_ENABLE = 1)")


# ------------------------------------------------------------------ the curve and its reading
def allan_curve(x: np.ndarray, rate_hz: float) -> AllanCurve:
    """Overlapping Allan deviation of rate samples ``x`` at octave cluster times.

    Parameters
    ----------
    x : ndarray (n,)
        Samples of a rate (rad/s or m/s^2) at a constant rate, no gaps.
    rate_hz : float
        Their rate (Hz).

    Returns
    -------
    AllanCurve
    """
    import allantools

    x = np.asarray(x, float)
    tau, adev, _, _ = allantools.oadev(x - x.mean(), rate=float(rate_hz), data_type="freq",
                                       taus="octave")
    m = np.rint(np.asarray(tau) * rate_hz).astype(int)
    n_phase = x.size + 1
    edf = np.array([allantools.edf_greenhall(alpha=0, d=2, m=int(k), N=n_phase,
                                             overlapping=True) for k in m], float)
    return AllanCurve(np.asarray(tau, float), np.asarray(adev, float), edf, x.size / rate_hz)


def _slopes(c: AllanCurve) -> np.ndarray:
    """Local log-log slope at each point (central where possible)."""
    lt, la = np.log(c.tau_s), np.log(c.adev)
    return np.gradient(la, lt) if lt.size >= 2 else np.zeros(lt.size)


def read_random_walk(c: AllanCurve, rate_hz: float
                     ) -> tuple[float | None, float | None, tuple[float, float] | None, str]:
    """The random walk ``N``: the slope -1/2 line through the white region at tau = 1 s.

    The white region is the run of reliable points from ``WHITE_MIN_SAMPLES`` samples on
    whose local slope is within :data:`WHITE_SLOPE_TOLERANCE` of -1/2, plus twice the
    slope's own spread (neighbours ``1 / sqrt(2 edf)`` uncertain, ``2 ln 2`` apart). On
    it each point gives ``adev * sqrt(tau)``; ``N`` is their mean weighted by ``edf``, in logs. The points
    share the data, so the 1-sigma is the best single point's, ``N / sqrt(2 edf_max)``.

    Returns
    -------
    (N, sigma, (tau_min, tau_max), status)
    """
    ok = c.reliable & (c.tau_s >= WHITE_MIN_SAMPLES / rate_hz) & np.isfinite(c.adev) \
        & (c.adev > 0)
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return None, None, None, f"too short: no reliable tau past {WHITE_MIN_SAMPLES} samples"
    s = _slopes(c)
    # the local slope's own spread: two points ~1/sqrt(2 edf) apart over 2 ln 2
    tol = (WHITE_SLOPE_TOLERANCE
           + 2.0 * math.sqrt(2.0) / np.sqrt(2.0 * c.edf) / (2.0 * math.log(2.0)))
    white = [k for k in idx if abs(s[k] + 0.5) <= tol[k]]
    if not white:
        return None, None, None, "no white region (no slope -1/2 in the reliable range)"
    run = [white[0]]
    for k in white[1:]:
        if k != run[-1] + 1:
            break
        run.append(k)
    k = np.array(run)
    w = c.edf[k]
    n = float(np.exp(np.sum(w * np.log(c.adev[k] * np.sqrt(c.tau_s[k]))) / np.sum(w)))
    sigma = n / math.sqrt(2.0 * float(w.max()))
    status = "measured"
    if c.tau_s[k[-1]] < 1.0 <= RELIABLE_FRACTION * c.window_s:
        status = f"measured (the -1/2 line extended from tau <= {c.tau_s[k[-1]]:.2g} s to 1 s)"
    elif RELIABLE_FRACTION * c.window_s < 1.0:
        status = (f"too short for tau = 1 s (window {c.window_s:.0f} s, reliable to "
                  f"{RELIABLE_FRACTION * c.window_s:.2g} s): the -1/2 line extended")
    return n, sigma, (float(c.tau_s[k[0]]), float(c.tau_s[k[-1]])), status


def read_bias_instability(c: AllanCurve) -> tuple[float | None, float | None, str]:
    """The bias instability ``B = floor / 0.664`` (IEEE Std 952, C.1.5) and its tau.

    The floor is the minimum of the reliable points and every reliable point within the
    estimator's spread of it (``adev <= min x (1 + 2 / sqrt(2 edf))``), averaged with
    ``edf`` weights: the minimum of several noisy points alone is biased low. A minimum
    at the last reliable point (tau = T/10) may go on falling beyond the window: ``B`` is
    then an upper bound, status ``"too short: ..."``.

    Returns
    -------
    (B, tau_s, status)
        ``tau_s`` is the minimum's.
    """
    k = np.flatnonzero(c.reliable & np.isfinite(c.adev) & (c.adev > 0))
    if k.size < 2:
        return None, None, "too short: fewer than 2 reliable points"
    j = int(k[np.argmin(c.adev[k])])
    lo = c.adev[j]
    flat = k[c.adev[k] <= lo * (1.0 + 2.0 / np.sqrt(2.0 * c.edf[k]))]
    value = float(np.sum(c.edf[flat] * c.adev[flat]) / np.sum(c.edf[flat])) / FLICKER_FACTOR
    tmax = RELIABLE_FRACTION * c.window_s
    if j == k[-1]:
        return value, float(c.tau_s[j]), (f"too short: the curve still falls at tau = "
                                          f"{tmax:.2g} s (T/10 of {c.window_s:.0f} s); "
                                          "an upper bound")
    return value, float(c.tau_s[j]), "measured"


def _axis(name: str, x: np.ndarray, rate_hz: float) -> AxisNoise:
    c = allan_curve(x, rate_hz)
    n, ns, tr, st = read_random_walk(c, rate_hz)
    b, bt, bst = read_bias_instability(c)
    return AxisNoise(name, c, n, ns, tr, st, b, bt, bst)


# ------------------------------------------------------------------ from a log
def _gap_free(t: np.ndarray) -> tuple[int, int]:
    """The longest run (start, stop) of samples without a gap beyond 1.5 median steps."""
    dt = np.diff(t)
    if dt.size == 0:
        return 0, t.size
    gaps = np.flatnonzero(dt > 1.5 * float(np.median(dt)))
    edges = np.concatenate([[0], gaps + 1, [t.size]])
    j = int(np.argmax(np.diff(edges)))
    return int(edges[j]), int(edges[j + 1])


def measure_imu_noise(log: FlightLog, imu: int = 0, *,
                      windows: Sequence[tuple[float, float]] | None = None,
                      options: RestOptions | None = None) -> MeasuredImuNoise:
    """Allan deviation of every IMU axis in the longest rest window, and the temperature
    slopes over all of them.

    Parameters
    ----------
    log : FlightLog
    imu : int
        IMU instance.
    windows : sequence of (float, float), optional
        Rest windows (s); default :func:`fprlog.rest.find_rest_windows`.
    options : RestOptions, optional
        For the detection.

    Returns
    -------
    MeasuredImuNoise
        With ``reason`` set and no axes when the log has no rest window.
    """
    spans = list(windows) if windows is not None else find_rest_windows(log, imu, options)
    if not spans or not 0 <= imu < len(log.imu):
        return MeasuredImuNoise(imu, None, 0.0, reason="no rest window")
    s = log.imu[imu]
    t = np.asarray(s.time, float)
    a, b = max(spans, key=lambda w: w[1] - w[0])
    m = np.flatnonzero((t >= a) & (t <= b))
    i0, i1 = _gap_free(t[m])
    m = m[i0:i1]
    if m.size < 16:
        return MeasuredImuNoise(imu, (a, b), 0.0, windows=spans,
                                reason="rest window holds fewer than 16 IMU samples")
    rate = 1.0 / float(np.median(np.diff(t[m])))
    axes = {name: _axis(name, np.asarray(s[name], float)[m], rate) for name in IMU_AXES}
    slopes, span = temperature_slopes(log, imu, spans)
    return MeasuredImuNoise(imu, (float(t[m[0]]), float(t[m[-1]])), rate, axes, spans,
                            slopes, span)


def temperature_slopes(log: FlightLog, imu: int, windows: Sequence[tuple[float, float]]
                       ) -> tuple[dict[str, TemperatureSlope], float | None]:
    """The bias's temperature slope per axis from the rest windows.

    Each window is cut into blocks of :data:`TEMPERATURE_BLOCK_S`; each block gives the
    mean reading and mean temperature. The slope ``k`` is the least-squares fit of
    ``reading = c_w + k T`` with an intercept ``c_w`` per window (the attitude, so
    gravity along an accelerometer axis and the Earth rate along a gyro axis, is constant
    within a window and may differ between windows). Its 1-sigma is the textbook one
    from the blocks' residual scatter, widened by the square root of the residuals'
    integrated autocorrelation time in blocks (:func:`fprlog.rest.mean_standard_error`'s
    estimator) for noise slower than a block.

    Identifiable when the temperature spans :data:`TEMPERATURE_SPAN_MIN_C` within a
    window (between windows the intercepts take it) and the fit keeps at least 3 degrees
    of freedom; the reason adds a caveat when the temperature moved with time (|correlation|
    >= 0.9), so that a drift of the bias in time would give the same slope.

    Returns
    -------
    (dict of axis -> TemperatureSlope, span_c or None)
        Empty and None when the log has no IMU temperature.
    """
    s = log.imu[imu]
    if "temperature" not in s:
        return {}, None
    t = np.asarray(s.time, float)
    temp = np.asarray(s["temperature"], float)
    cols = np.column_stack([np.asarray(s[a], float) for a in IMU_AXES])
    rows, wid, tmid = [], [], []
    for j, (a, b) in enumerate(windows):
        m = np.flatnonzero((t >= a) & (t <= b) & np.isfinite(temp))
        if m.size < 4:
            continue
        ids = np.floor((t[m] - t[m[0]]) / TEMPERATURE_BLOCK_S).astype(int)
        for k in np.unique(ids):
            sel = m[ids == k]
            if sel.size < 2:
                continue
            rows.append(np.concatenate([[temp[sel].mean()], cols[sel].mean(axis=0)]))
            wid.append(j)
            tmid.append(t[sel].mean())
    if not rows:
        return {}, None
    r = np.array(rows)
    wid_a = np.array(wid)
    T = r[:, 0]
    span_all = float(T.max() - T.min())
    within = max(float(np.ptp(T[wid_a == j])) for j in np.unique(wid_a))
    groups = np.unique(wid_a)
    dof = T.size - groups.size - 1
    if within < TEMPERATURE_SPAN_MIN_C or dof < 3:
        why = (f"IMU temperature spans {within:.1f} degC within the rest windows "
               f"({span_all:.1f} degC over all), less than {TEMPERATURE_SPAN_MIN_C:g} degC"
               if within < TEMPERATURE_SPAN_MIN_C else "too few rest blocks")
        return ({a: TemperatureSlope(a, None, None, False, why) for a in IMU_AXES}, span_all)
    # centre per window: the intercepts drop out
    Tc = T.copy()
    Yc = r[:, 1:].copy()
    for j in groups:
        g = wid_a == j
        Tc[g] -= Tc[g].mean()
        Yc[g] -= Yc[g].mean(axis=0)
    stt = float(Tc @ Tc)
    tt = np.array(tmid)
    corr = abs(float(np.corrcoef(Tc, tt - np.array([tt[wid_a == j].mean()
                                                    for j in wid_a]))[0, 1]))
    caveat = ("" if corr < 0.9 else
              f"; the temperature moved with time (correlation {corr:.2f}), so a bias "
              "drift in time would give the same slope")
    out = {}
    for i, a in enumerate(IMU_AXES):
        k = float(Tc @ Yc[:, i]) / stt
        res = Yc[:, i] - k * Tc
        s2 = float(res @ res) / dof
        tau = (mean_standard_error(res) / math.sqrt(max(float(np.var(res)), 1e-300)
                                                   / res.size)) ** 2 if s2 > 0 else 1.0
        sigma = math.sqrt(s2 / stt * max(tau, 1.0))
        out[a] = TemperatureSlope(a, k, sigma, True,
                                  f"from {T.size} blocks of {TEMPERATURE_BLOCK_S:g} s over "
                                  f"{within:.1f} degC" + caveat)
    return out, span_all


# ------------------------------------------------------------------ the error model's noise
def error_model_sigma(measured: MeasuredImuNoise | None, assumed: np.ndarray,
                      rate_hz: float) -> tuple[np.ndarray, list[str]]:
    """The IMU white-noise sigma per sample the error model uses, and where each came from.

    Per axis (:data:`IMU_AXES` order): the measured random walk as ``N sqrt(rate_hz)``
    (white noise of two-sided density ``N^2``, sampled at ``rate_hz``) where the window
    is long enough (:meth:`MeasuredImuNoise.long_enough`) and its random walk was
    measured, unless the flight's own high-frequency level ``assumed`` is more than
    :data:`VIBRATION_RATIO_MAX` times it (vibration or motion the rest does not have:
    the flight's level is kept). Otherwise ``assumed``.

    Parameters
    ----------
    measured : MeasuredImuNoise or None
    assumed : ndarray (6,)
        The flight's white-noise sigma per sample (rad/s, m/s^2),
        :func:`fprlog.noise.white_noise_sigma` of the model's IMU samples.
    rate_hz : float
        The model's IMU rate (after any block averaging).

    Returns
    -------
    (ndarray (6,), list of str)
        The sigmas, and per axis ``"measured: rest 42 s"`` or ``"assumed: ..."``.
    """
    assumed = np.asarray(assumed, float)
    out = assumed.copy()
    src = []
    for i, a in enumerate(IMU_AXES):
        if measured is None or not measured.axes:
            src.append("assumed: flight high-frequency level (no rest window)")
            continue
        if not measured.long_enough():
            src.append(f"assumed: flight high-frequency level (rest window "
                       f"{measured.window_s:.0f} s < {MIN_WINDOW_S:.0f} s)")
            continue
        n = measured.axes[a].random_walk
        if n is None:
            src.append("assumed: flight high-frequency level (rest: "
                       + measured.axes[a].random_walk_status + ")")
            continue
        value = n * math.sqrt(rate_hz)
        ratio = assumed[i] / value if value > 0 else math.inf
        if ratio > VIBRATION_RATIO_MAX:
            src.append(f"assumed: flight high-frequency level ({ratio:.1f} x the rest's: "
                       "vibration or motion in flight)")
            continue
        out[i] = value
        src.append(f"measured: rest {measured.window_s:.0f} s")
    return out, src
