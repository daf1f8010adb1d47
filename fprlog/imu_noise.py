"""The IMU's own noise, measured where the vehicle stands still: Allan deviation, random
walk, bias instability, and the bias's temperature slope.

At rest the gyro and accelerometer read a constant (the Earth rate, gravity) plus their
bias and noise, so the overlapping Allan deviation of each axis (computed by
``allantools.oadev``, Riley, NIST SP 1065, 2008, eq. 11) is the noise's own. It is read
by the rules of IEEE Std 952-1997, annex C (gyros) and IEEE Std 1293-2018 (accelerometers):

* **random walk** (angle random walk ``N``, rad/s/sqrt(Hz), for a gyro; velocity random
  walk, m/s/sqrt(s) = m/s^2/sqrt(Hz), for an accelerometer): white rate noise gives
  ``sigma(tau) = N / sqrt(tau)``, a line of slope -1/2 in log-log, and ``N`` is that
  line's value at ``tau = 1 s``; in deg/sqrt(h) a gyro's ``N`` is ``N * 180/pi * 60``.
* **bias instability** ``B`` (rad/s, m/s^2): flicker noise gives a flat floor
  ``sigma = sqrt(2 ln 2 / pi) B = 0.664 B``, so ``B = floor / 0.664``, with the ``tau``
  of the curve's minimum.

The line and the floor are the terms of one least-squares fit of the Allan variance,
``N^2 / tau + (0.664 B)^2 + K^2 tau / 3`` (:func:`fit_allan_variance`; ``K`` the rate
random walk, slope +1/2): read off the raw curve, the line near its bottom and the
minimum itself each carry some of the other terms (the minimum by 41 % where the white
noise equals the floor there).

Limits, stated where a figure is given: a window of ``T`` seconds holds ``T / tau``
independent clusters at ``tau``, so the curve is read only up to ``tau = T / 10``
(:data:`RELIABLE_FRACTION`); a minimum at that end may not be one, and ``B`` is then
only bounded ("too short"). The random walk is read at ``tau = 1 s`` inside the range
in a window of at least :data:`MIN_WINDOW_S`.

The same numbers are the error model's IMU noise where the window is long enough
(:func:`error_model_sigma`): white noise of sigma ``N sqrt(f)`` per sample at the
model's rate ``f``.

**Temperature** (:func:`temperature_slopes`): where the logged IMU temperature spans at
least :data:`TEMPERATURE_SPAN_MIN_C` within the rest windows, each axis's reading is
regressed on the temperature in blocks of :data:`TEMPERATURE_BLOCK_S` (one intercept
per window, since the vehicle's attitude, and so the gravity an accelerometer axis
reads, differs between windows), giving the bias's slope in unit/degC with its 1-sigma;
the Allan deviation is then that of the reading with the slope's share removed.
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
           "allan_curve", "fit_allan_variance", "read_random_walk", "read_bias_instability",
           "measure_imu_noise",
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
    rate_random_walk : float
        ``K`` (rad/s/sqrt(s), m/s^2/sqrt(s)) of the fit (:func:`fit_allan_variance`), the
        slope +1/2 term; 0 where the window shows none.
    bias_instability_sigma : float or None
        1-sigma of a measured ``B``.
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
    rate_random_walk: float = 0.0
    bias_instability_sigma: float | None = None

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
            "random_walk_rule": ("the slope -1/2 line read at tau = 1 s, fitted with the "
                                 "floor and the rate random walk (IEEE Std 952 / 1293)"),
            "random_walk_status": self.random_walk_status,
            "bias_instability": self.bias_instability,
            "bias_instability_sigma": self.bias_instability_sigma,
            "bias_instability_unit": self.unit,
            "bias_instability_tau_s": self.bias_instability_tau_s,
            "bias_instability_rule": ("the flat floor of the Allan deviation / 0.664 (the "
                                      "fitted flicker term; the minimum's bound if none)"),
            "rate_random_walk": self.rate_random_walk,
            "rate_random_walk_unit": self.unit + "/sqrt(s)",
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


def fit_allan_variance(c: AllanCurve, rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """The Allan variance's terms by non-negative least squares over the reliable points
    past the autopilot's filter (``tau >= WHITE_MIN_SAMPLES`` samples):

        sigma^2(tau) = N^2 / tau + (0.664 B)^2 + K^2 tau / 3,

    white rate noise ``N``, flicker ``B`` and rate random walk ``K`` (IEEE Std 952-1997,
    annex C, table C.2; the terms are independent, so their variances add). Each point is
    weighted by its relative uncertainty ``sqrt(2 / edf)``.

    Returns
    -------
    (ndarray (3,), ndarray of int)
        ``(N, B, K)`` (unit/sqrt(Hz), unit, unit/s/sqrt(s)), and the indices of the
        points fitted (empty: none).
    """
    from scipy.optimize import nnls

    k = np.flatnonzero(c.reliable & (c.tau_s >= WHITE_MIN_SAMPLES / rate_hz)
                       & np.isfinite(c.adev) & (c.adev > 0))
    if k.size == 0:
        return np.zeros(3), k
    tau, y = c.tau_s[k], c.adev[k] ** 2
    w = 1.0 / (y * np.sqrt(2.0 / c.edf[k]))
    basis = np.column_stack([1.0 / tau, np.full(tau.size, FLICKER_FACTOR ** 2), tau / 3.0])
    coef, _ = nnls(basis * w[:, None], y * w)
    return np.sqrt(coef), k


def read_random_walk(c: AllanCurve, rate_hz: float
                     ) -> tuple[float | None, float | None, tuple[float, float] | None, str]:
    """The random walk ``N``: the slope -1/2 line at tau = 1 s, its level fitted with the
    floor and the rate random walk (:func:`fit_allan_variance`) so that neither lifts it.

    The white term must carry more than half the Allan variance at the shortest tau fitted
    (else: "no white region"). The fitted points share the data, so the 1-sigma is that
    of the best single point where the white term dominates, ``N / sqrt(2 edf_max)``.

    Returns
    -------
    (N, sigma, (tau_min, tau_max) fitted, status)
    """
    (n, b, kk), k = fit_allan_variance(c, rate_hz)
    if k.size == 0:
        return None, None, None, f"too short: no reliable tau past {WHITE_MIN_SAMPLES} samples"
    tau = c.tau_s[k]
    white = n * n / tau
    share = white / (white + (FLICKER_FACTOR * b) ** 2 + kk * kk * tau / 3.0)
    if n <= 0.0 or share[0] <= 0.5:
        return None, None, None, "no white region (no slope -1/2 in the reliable range)"
    sigma = n / math.sqrt(2.0 * float(c.edf[k][share > 0.5].max()))
    status = "measured"
    if RELIABLE_FRACTION * c.window_s < 1.0:
        status = (f"measured, the -1/2 line extended to tau = 1 s (window {c.window_s:.0f} s, "
                  f"reliable to {RELIABLE_FRACTION * c.window_s:.2g} s)")
    return n, sigma, (float(tau[0]), float(tau[-1])), status


def read_bias_instability(c: AllanCurve, rate_hz: float | None = None
                          ) -> tuple[float | None, float | None, str]:
    """The bias instability ``B``: the flat floor over 0.664 (IEEE Std 952, C.1.5), and
    the tau of the curve's minimum.

    With ``rate_hz``, the floor is the fitted flicker term (:func:`fit_allan_variance`):
    the minimum itself holds some white noise and rate random walk, and reading it alone
    overstates ``B`` (by 41 % where the white term equals the floor there). It is
    measured when the fitted floor carries more of the variance than the white term at
    two reliable points at least (the last at tau <= T/10); otherwise the curve may still
    fall beyond the window and ``B`` is the minimum's bound, status ``"too short: ..."``.
    Its 1-sigma is the best of those points', ``B / sqrt(2 edf)`` with the equivalent
    degrees of freedom of flicker noise (``allantools.edf_greenhall``, alpha = -1). The bound: the
    minimum of the reliable points and every point within the estimator's spread of it
    (``adev <= min x (1 + 2 / sqrt(2 edf))``), averaged with ``edf`` weights, over 0.664.
    Without ``rate_hz`` the bound is read alone, "too short" when the minimum is the
    last reliable point.

    Returns
    -------
    (B, tau_s, status, sigma)
        ``sigma`` None unless measured from the fit.
    """
    k = np.flatnonzero(c.reliable & np.isfinite(c.adev) & (c.adev > 0))
    if k.size < 2:
        return None, None, "too short: fewer than 2 reliable points", None
    j = int(k[np.argmin(c.adev[k])])
    lo = c.adev[j]
    flat = k[c.adev[k] <= lo * (1.0 + 2.0 / np.sqrt(2.0 * c.edf[k]))]
    bound = float(np.sum(c.edf[flat] * c.adev[flat]) / np.sum(c.edf[flat])) / FLICKER_FACTOR
    tmax = RELIABLE_FRACTION * c.window_s
    short = (bound, float(c.tau_s[j]), f"too short: the curve still falls at tau = "
             f"{tmax:.2g} s (T/10 of {c.window_s:.0f} s); an upper bound", None)
    if rate_hz is None:
        return short if j == k[-1] else (bound, float(c.tau_s[j]), "measured", None)
    (n, b, _), fitted = fit_allan_variance(c, rate_hz)
    if b <= 0.0 or fitted.size == 0:
        return short if j == k[-1] else (bound, float(c.tau_s[j]),
                                         "measured: no flat floor fitted; the minimum's bound",
                                         None)
    floor = fitted[n * n / c.tau_s[fitted] < (FLICKER_FACTOR * b) ** 2]
    if floor.size < 2:
        return short
    import allantools

    n_phase = int(round(c.window_s * rate_hz)) + 1
    edf = max(allantools.edf_greenhall(alpha=-1, d=2, m=int(round(c.tau_s[i] * rate_hz)),
                                       N=n_phase, overlapping=True) for i in floor)
    return b, float(c.tau_s[j]), "measured", b / math.sqrt(2.0 * edf)


def _axis(name: str, x: np.ndarray, rate_hz: float) -> AxisNoise:
    c = allan_curve(x, rate_hz)
    n, ns, tr, st = read_random_walk(c, rate_hz)
    b, bt, bst, bs = read_bias_instability(c, rate_hz)
    k = float(fit_allan_variance(c, rate_hz)[0][2])
    return AxisNoise(name, c, n, ns, tr, st, b, bt, bst, k, bs)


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
    slopes, span = temperature_slopes(log, imu, spans)
    temp = np.asarray(s["temperature"], float)[m] if slopes else None
    axes = {}
    for name in IMU_AXES:
        x = np.asarray(s[name], float)[m]
        k = slopes.get(name)
        if k is not None and k.identifiable and np.all(np.isfinite(temp)):
            x = x - k.slope * (temp - temp.mean())
        axes[name] = _axis(name, x, rate)
    if slopes:
        slopes, span = temperature_slopes(log, imu, spans, noise=axes)
    return MeasuredImuNoise(imu, (float(t[m[0]]), float(t[m[-1]])), rate, axes, spans,
                            slopes, span)


def temperature_slopes(log: FlightLog, imu: int, windows: Sequence[tuple[float, float]], *,
                       noise: dict[str, AxisNoise] | None = None
                       ) -> tuple[dict[str, TemperatureSlope], float | None]:
    """The bias's temperature slope per axis from the rest windows.

    Each window is cut into blocks of :data:`TEMPERATURE_BLOCK_S`; each block gives the
    mean reading and mean temperature. The slope ``k`` is the least-squares fit of
    ``reading = c_w + k T`` with an intercept ``c_w`` per window (the attitude, so
    gravity along an accelerometer axis and the Earth rate along a gyro axis, is constant
    within a window and may differ between windows). Its 1-sigma is the textbook one
    from the blocks' residual scatter, widened by the square root of the residuals'
    integrated autocorrelation time in blocks (:func:`fprlog.rest.mean_standard_error`'s
    estimator) for noise slower than a block. A bias that wanders (flicker, rate random
    walk) over the window's own length is slower than a series that short can show, so
    with ``noise`` (the axes' Allan terms) the 1-sigma is at least the slope that wander
    alone gives: per window the two halves' mean readings differ by
    ``sqrt(2 sigma_A^2(T_w / 2))`` (the Allan variance's definition) against their mean
    temperatures' difference ``dT_w``, so ``sigma_k^-2 >= sum_w dT_w^2 / (2 sigma_A^2)``,
    ``sigma_A^2(tau) = N^2 / tau + (0.664 B)^2 + K^2 tau / 3``.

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
    halves = []                                   # (dT_w, T_w / 2) per window
    for j in groups:
        g = np.flatnonzero(wid_a == j)
        if g.size >= 2:
            h = g.size // 2
            halves.append((float(T[g[h:]].mean() - T[g[:h]].mean()),
                           0.5 * (tt[g[-1]] - tt[g[0]] + TEMPERATURE_BLOCK_S)))
    out = {}
    for i, a in enumerate(IMU_AXES):
        k = float(Tc @ Yc[:, i]) / stt
        res = Yc[:, i] - k * Tc
        s2 = float(res @ res) / dof
        tau = (mean_standard_error(res) / math.sqrt(max(float(np.var(res)), 1e-300)
                                                   / res.size)) ** 2 if s2 > 0 else 1.0
        sigma = math.sqrt(s2 / stt * max(tau, 1.0))
        v = (noise or {}).get(a)
        if v is not None:
            terms = (v.random_walk or 0.0, v.bias_instability or 0.0, v.rate_random_walk)
            info = sum(dt * dt / (2.0 * (terms[0] ** 2 / th + (FLICKER_FACTOR * terms[1]) ** 2
                                         + terms[2] ** 2 * th / 3.0))
                       for dt, th in halves if th > 0) if any(terms) else 0.0
            if info > 0:
                sigma = max(sigma, 1.0 / math.sqrt(info))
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
