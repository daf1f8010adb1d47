"""``run_ukf``: the UKF + RTS smoother baseline on a prepared flight.

The flight's segments are run as one filter pass: the navigation states are
re-initialised from the measurements at the start of each segment while the
sensor parameters (and wind) carry over with their covariance, so every
segment informs one common set of parameters, as in the output-error problem.
The filter steps at ``rate_hz`` (plus one step boundary at each measurement
time, so every measurement is applied at its own time stamp); the IMU samples
between boundaries are pre-integrated (:func:`~fprlog.ukf.strapdown.preintegrate`).

The baseline estimate of each parameter and its sigma are the RTS-smoothed
mean and standard deviation at the middle step of the run: a constant bias is
a random walk with small power, so the smoothed value there uses all the data.
A parameter whose smoothed sigma stays above ``identifiable_ratio`` times its
prior sigma is reported as not identifiable, with its nominal value.
"""

from __future__ import annotations

import logging
import time
from functools import lru_cache
from dataclasses import asdict, dataclass, field, fields
from typing import Any, Callable, Iterable, Mapping

import numpy as np
from scipy.signal import savgol_filter
from scipy.stats import chi2

from fprlog.errors import InsufficientDataError, MissingStreamError
from fprlog.geodesy import earth_rate_ned
from fprlog.noise import white_noise_sigma

from .consistency import NisRecorder, NisStats
from .engine import BatchUKF, merwe_points
from .measurements import MEASUREMENT_KINDS, Measurement, MeasurementModel, build_measurements
from .noise import markov_noise, step_process_noise
from .strapdown import PARAM_UNITS, SENSOR_PARAMS, StateLayout, Step, preintegrate, strapdown_fx, wrap_angle

__all__ = ["DEFAULT_PARAMS", "UkfOptions", "UkfResult", "run_ukf"]

_logger = logging.getLogger(__name__)

#: all twelve: gains left out would bias the biases (an accelerometer gain error
#: looks like a bias wherever the specific force is steady, e.g. -g on z)
DEFAULT_PARAMS = SENSOR_PARAMS
_MIN_SEGMENT_S = 2.0


@dataclass
class UkfOptions:
    """Settings of :func:`run_ukf` (SI units; None means "from the data").

    Attributes
    ----------
    rate_hz : float
        Filter step rate (Hz); the IMU is pre-integrated between steps.
    measurements : tuple of str
        Kinds to use when the log has them (``gps_pos``, ``gps_vel``, ``attitude``,
        ``airspeed``).
    alpha, beta, kappa : float
        Merwe scaled sigma-point parameters.
    gyro_noise, accel_noise : float or None
        White-noise sigma per IMU sample (rad/s, m/s^2); None: estimated per axis
        from the samples' high-frequency content (:func:`~fprlog.noise.white_noise_sigma`).
    att_psd_floor, vel_psd_floor : float
        Process-noise floors for unmodelled effects (rad^2/s, (m/s)^2/s).
    gyro_bias_walk, accel_bias_walk, gain_walk : float
        Random-walk sigma of the parameters (unit/sqrt(s)).
    gyro_bias_sigma0, accel_bias_sigma0, gain_sigma0 : float
        Prior sigma of the parameters about their nominal values.
    wind_walk, wind_sigma0 : float
        Wind random walk (m/s/sqrt(s)) and prior sigma (m/s), airspeed only.
    gps_pos_sigma : (float, float)
        Horizontal, vertical GPS sigma (m) when the receiver gives no accuracy.
    gps_vel_sigma : float or None
        GPS velocity sigma (m/s) when the receiver gives no accuracy; None: the
        velocities' own white noise per axis (:mod:`fprlog.ukf.measurements`).
    gps_sigma_floor : (float, float)
        Least GPS position (m) and velocity (m/s) sigma used.
    gps_vel_vertical_factor : float
        Down-velocity sigma / s_acc (receivers' vertical velocity is noisier).
    gps_wander, gps_wander_tau : bool, float
        Model the slow GPS position wander as Gauss-Markov states with this
        correlation time (s); their sigma is the part of h_acc / v_acc the
        fix-to-fix scatter does not explain.
    attitude_sigma, airspeed_sigma : float or None
        Fixed white measurement sigmas (rad, m/s); None: from the data, floored.
    attitude_sigma_floor, airspeed_sigma_floor : float
        Floors (rad, m/s).
    attitude_error, attitude_error_sigma, attitude_error_tau : bool, (3,) rad, s
        Model the logged attitude's slowly varying error (an EKF output's
        misalignment) as Gauss-Markov states of these sigmas (roll, pitch, yaw)
        and correlation time; typical of ArduPilot EKF3 / PX4 EKF2 in flight.
    gate_probability : float
        Innovations with chi-square tail probability below this are rejected as
        outliers (0 disables gating).
    max_consecutive_rejections : int
        After this many rejections in a row of one kind, the next is accepted
        (so a filter that has drifted can recover).
    identifiable_ratio : float
        Parameters with posterior sigma / prior sigma above this are flagged.
    gain_regressor_window_s : float
        Length (s) of the cubic Savitzky-Golay smoother whose IMU increments multiply
        the gain terms (0: the raw increments); see
        :func:`~fprlog.ukf.strapdown.strapdown_fx`.
    earth_rotation : bool
        Integrate on the rotating Earth (Earth rate and Coriolis at the flight's
        latitude), as the output-error model does; False: flat, non-rotating.
    """

    rate_hz: float = 10.0
    measurements: tuple[str, ...] = MEASUREMENT_KINDS
    alpha: float = 0.1
    beta: float = 2.0
    kappa: float = 0.0
    gyro_noise: float | None = None
    accel_noise: float | None = None
    att_psd_floor: float = 1e-8
    vel_psd_floor: float = 1e-4
    gyro_bias_walk: float = 1e-5
    accel_bias_walk: float = 1e-4
    gain_walk: float = 1e-5
    gyro_bias_sigma0: float = 0.02
    accel_bias_sigma0: float = 0.5
    gain_sigma0: float = 0.03
    wind_walk: float = 0.05
    wind_sigma0: float = 8.0
    gps_pos_sigma: tuple[float, float] = (2.0, 3.0)
    gps_vel_sigma: float | None = None
    gps_sigma_floor: tuple[float, float] = (0.1, 0.02)
    gps_vel_vertical_factor: float = 1.5
    gps_wander: bool = True
    gps_wander_tau: float = 100.0
    attitude_sigma: float | None = None
    attitude_sigma_floor: float = float(np.deg2rad(0.01))
    attitude_error: bool = True
    attitude_error_sigma: tuple[float, float, float] = tuple(float(v) for v in np.deg2rad(
        [0.2, 0.2, 1.0]))
    attitude_error_tau: float = 30.0
    airspeed_sigma: float | None = None
    airspeed_sigma_floor: float = 0.3
    gate_probability: float = 1e-6
    max_consecutive_rejections: int = 25
    identifiable_ratio: float = 0.5
    gain_regressor_window_s: float = 4.0
    earth_rotation: bool = True

    @classmethod
    def from_mapping(cls, options: "UkfOptions | Mapping[str, Any] | None") -> "UkfOptions":
        """Options from a mapping (unknown keys raise ValueError naming them)."""
        if options is None:
            return cls()
        if isinstance(options, cls):
            return options
        known = {f.name for f in fields(cls)}
        bad = sorted(set(options) - known)
        if bad:
            raise ValueError(f"unknown UKF option(s) {bad}; known: {sorted(known)}")
        return cls(**dict(options))

    def param_sigma0(self, name: str) -> float:
        if "_gain_" in name:
            return self.gain_sigma0
        return self.gyro_bias_sigma0 if name.startswith("gyro") else self.accel_bias_sigma0

    def param_walk(self, name: str) -> float:
        if "_gain_" in name:
            return self.gain_walk
        return self.gyro_bias_walk if name.startswith("gyro") else self.accel_bias_walk


@dataclass
class UkfResult:
    """What the UKF baseline gives.

    Attributes
    ----------
    parameters : dict
        name -> {value, sigma, unit, identifiable}: the JSON report's ``ukf``
        parameter shape (smoothed value and sigma at the middle step).
    nis : dict of str -> NisStats
        Consistency per measurement kind.
    times : ndarray (N,)
        Filter step times (s).
    param_names : tuple of str
        Columns of the histories.
    bias_history, bias_sigma_history : ndarray (N, k)
        Smoothed parameter estimates and sigmas at each step.
    filtered_history : ndarray (N, k)
        Forward-filter parameter estimates (before smoothing).
    states, state_sigma : ndarray (N, 9)
        Smoothed roll, pitch, yaw (rad), NED velocity (m/s), NED position (m) and sigmas.
    wind : ndarray (N, 2) or None
        Smoothed wind north, east (m/s) when airspeed was used.
    segments : list of (float, float)
        Segments actually run (s).
    noise : dict
        The noise levels used and where each came from.
    warnings : list of str
    elapsed_s : float
        Wall time of filter + smoother (s).
    """

    parameters: dict[str, dict[str, Any]]
    nis: dict[str, NisStats]
    times: np.ndarray
    param_names: tuple[str, ...]
    bias_history: np.ndarray
    bias_sigma_history: np.ndarray
    filtered_history: np.ndarray
    states: np.ndarray
    state_sigma: np.ndarray
    wind: np.ndarray | None
    segments: list[tuple[float, float]]
    noise: dict[str, Any]
    options: UkfOptions
    warnings: list[str] = field(default_factory=list)
    elapsed_s: float = 0.0

    def as_json(self) -> dict[str, Any]:
        """JSON-ready summary: parameters, consistency, noise, segments, settings."""
        opts = {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self.options).items()}
        return {
            "parameters": self.parameters,
            "consistency": {k: v.as_dict() for k, v in self.nis.items()},
            "noise": self.noise,
            "segments": [[float(a), float(b)] for a, b in self.segments],
            "steps": int(self.times.size),
            "options": opts,
            "warnings": list(self.warnings),
            "elapsed_s": self.elapsed_s,
        }


def _clip_segments(prepared, segments: Iterable[tuple[float, float]] | None,
                   warnings: list[str]) -> list[tuple[float, float]]:
    lo = max(float(prepared.t_imu[0]), float(prepared.t_gps[0]))
    hi = min(float(prepared.t_imu[-1]), float(prepared.t_gps[-1]))
    segs = [(lo, hi)] if segments is None else [(max(a, lo), min(b, hi)) for a, b in segments]
    segs = sorted(segs)
    kept = [(a, b) for a, b in segs if b - a >= _MIN_SEGMENT_S]
    if len(kept) < len(segs):
        warnings.append(f"UKF: {len(segs) - len(kept)} segment(s) shorter than "
                        f"{_MIN_SEGMENT_S:g} s inside the IMU and GPS span skipped")
    for (a0, b0), (a1, _) in zip(kept, kept[1:]):
        if a1 < b0:
            raise ValueError(f"UKF segments overlap: ({a0}, {b0}) and ({a1}, ...)")
    if not kept:
        raise InsufficientDataError(
            f"no segment of at least {_MIN_SEGMENT_S:g} s with both IMU and GPS data for the UKF "
            f"(IMU and GPS overlap on [{lo:.2f}, {hi:.2f}] s)", prepared.log.path)
    return kept


def _step_bounds(t0: float, t1: float, rate_hz: float, meas_t: np.ndarray) -> np.ndarray:
    """Grid at ``rate_hz`` plus measurement times; grid points near a measurement dropped."""
    h = 1.0 / rate_hz
    grid = np.append(np.arange(t0, t1, h), t1)
    mt = np.unique(meas_t[(meas_t > t0) & (meas_t <= t1)])
    if mt.size:
        j = np.clip(np.searchsorted(mt, grid), 1, mt.size) - 1
        near = np.minimum(np.abs(grid - mt[j]),
                          np.abs(grid - mt[np.minimum(j + 1, mt.size - 1)])) < 0.25 * h
        near[0] = False
        grid = grid[~near]
    return np.unique(np.concatenate([grid, mt]))


def _interp_rows(t: np.ndarray, y: np.ndarray, tq: float) -> np.ndarray:
    return np.array([np.interp(tq, t, y[:, i]) for i in range(y.shape[1])])


def _initial_nav(prepared, t0: float, opts: UkfOptions, noise: dict) -> tuple[np.ndarray, np.ndarray]:
    """Navigation state at t0 from the measurements, and its covariance (9, 9)."""
    tg = np.asarray(prepared.t_gps, float)
    pos = _interp_rows(tg, np.asarray(prepared.pos_ned, float), t0)
    k = int(np.clip(np.searchsorted(tg, t0), 1, tg.size - 1))
    span = slice(max(k - 2, 0), min(k + 2, tg.size))
    pfit = np.polyfit(tg[span] - t0, np.asarray(prepared.pos_ned, float)[span], 1)
    vel = pfit[0]
    vel_sigma = 1.0
    if prepared.vel_ned is not None:
        vg = np.asarray(prepared.vel_ned, float)
        good = np.all(np.isfinite(vg[:, :2]), axis=1)
        if np.count_nonzero(good) >= 2:
            vel[:2] = _interp_rows(tg[good], vg[good, :2], t0)
            vel_sigma = 0.5
            gd = np.isfinite(vg[:, 2])
            if np.count_nonzero(gd) >= 2:
                vel[2] = np.interp(t0, tg[gd], vg[gd, 2])
    if prepared.euler is not None and "attitude" in opts.measurements:
        ta = np.asarray(prepared.t_att, float)
        att = wrap_angle(_interp_rows(ta, np.unwrap(np.asarray(prepared.euler, float), axis=0), t0))
        att_sigma = np.maximum(2.0 * np.asarray(opts.attitude_error_sigma), np.deg2rad(1.0))
    else:
        ti = np.asarray(prepared.t_imu, float)
        m = (ti >= t0) & (ti <= t0 + 1.0)
        f = np.mean(np.asarray(prepared.accel, float)[m], axis=0)
        yaw = np.arctan2(vel[1], vel[0]) if np.hypot(vel[0], vel[1]) > 3.0 else 0.0
        att = np.array([np.arctan2(-f[1], -f[2]), np.arctan2(f[0], np.hypot(f[1], f[2])), yaw])
        att_sigma = np.deg2rad([5.0, 5.0, 30.0 if np.hypot(vel[0], vel[1]) > 3.0 else 90.0])
    gp = noise.get("gps_pos", {})
    ps = np.asarray(gp.get("white_m", gp.get("accuracy_m", [opts.gps_pos_sigma[0]] * 2
                                                   + [opts.gps_pos_sigma[1]])), float)
    x = np.concatenate([att, vel, pos])
    P = np.diag(np.concatenate([att_sigma, np.full(3, vel_sigma), ps]) ** 2)
    return x, P


def _imu_psd(prepared, opts: UkfOptions) -> tuple[np.ndarray, np.ndarray, dict]:
    dt_s = float(np.median(np.diff(prepared.t_imu)))
    if opts.gyro_noise is None:
        sg, src_g = white_noise_sigma(prepared.gyro), "high-frequency content of the gyro samples"
    else:
        sg, src_g = np.full(3, float(opts.gyro_noise)), "option gyro_noise"
    if opts.accel_noise is None:
        sa, src_a = white_noise_sigma(prepared.accel), "high-frequency content of the accel samples"
    else:
        sa, src_a = np.full(3, float(opts.accel_noise)), "option accel_noise"
    info = {"gyro": {"sigma_radps": [float(s) for s in sg], "source": src_g},
            "accel": {"sigma_mps2": [float(s) for s in sa], "source": src_a},
            "imu_interval_s": dt_s}
    return sg ** 2 * dt_s, sa ** 2 * dt_s, info


@lru_cache(maxsize=64)
def _gate(probability: float, dof: int) -> float:
    """NIS above which an innovation of ``dof`` components is an outlier."""
    return float(chi2.isf(probability, dof)) if probability > 0 else np.inf


def _smoothed_imu(prepared, opts: UkfOptions) -> tuple[np.ndarray, np.ndarray] | None:
    """Gyro and accel through a cubic Savitzky-Golay smoother of ``gain_regressor_window_s``.

    A local cubic fit keeps manoeuvre shapes (ramps, curvature) while it
    averages the white noise away (Savitzky and Golay, Anal. Chem. 36, 1964).
    """
    dt = float(np.median(np.diff(prepared.t_imu)))
    n = int(round(opts.gain_regressor_window_s / dt)) // 2 * 2 + 1
    if n < 5 or n > len(prepared.t_imu):
        return None
    return (savgol_filter(prepared.gyro, n, 3, axis=0, mode="interp"),
            savgol_filter(prepared.accel, n, 3, axis=0, mode="interp"))


class _Run:
    """One filter + smoother pass (internal: holds the per-run state)."""

    def __init__(self, prepared, layout: StateLayout, opts: UkfOptions) -> None:
        self.p, self.L, self.o = prepared, layout, opts
        self.model = MeasurementModel(layout)
        self.points = merwe_points(layout.n, opts.alpha, opts.beta, opts.kappa)
        self.kf = BatchUKF(dim_x=layout.n, dim_z=3, dt=1.0 / opts.rate_hz, hx=None,
                           fx=strapdown_fx(layout), points=self.points,
                           x_mean_fn=layout.mean, residual_x=layout.residual,
                           state_add=layout.add)
        self.param_psd = np.array([opts.param_walk(n) ** 2 for n in layout.params])
        self.att_error_sigma = np.asarray(opts.attitude_error_sigma, float)
        self.gps_error_sigma = np.zeros(3)
        self.nis = NisRecorder()
        self._rejects: dict[str, int] = {}
        self.X: list[np.ndarray] = []
        self.P: list[np.ndarray] = []
        self.T: list[float] = []
        self.steps: list[Step] = []
        self.Qs: list[np.ndarray] = []

    def prior(self, nav: np.ndarray, Pnav: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        L, o = self.L, self.o
        x = np.zeros(L.n)
        P = np.zeros((L.n, L.n))
        x[:L.N_NAV], P[:L.N_NAV, :L.N_NAV] = nav, Pnav
        for name in L.params:
            i = L.index(name)
            x[i] = L.nominal(name)
            P[i, i] = o.param_sigma0(name) ** 2
        if L.wind:
            P[L.wind_slice, L.wind_slice] = np.eye(2) * o.wind_sigma0 ** 2
        if L.att_error:
            P[L.att_error_slice, L.att_error_slice] = np.diag(self.att_error_sigma ** 2)
        if L.gps_error:
            P[L.gps_error_slice, L.gps_error_slice] = np.diag(self.gps_error_sigma ** 2)
        return x, P

    def reset_q(self, Pnav: np.ndarray, gap: float) -> np.ndarray:
        L = self.L
        Q = np.zeros((L.n, L.n))
        Q[:L.N_NAV, :L.N_NAV] = Pnav
        ps = L.param_slice
        Q[ps, ps] = np.diag(self.param_psd * gap)
        if L.wind:
            Q[L.wind_slice, L.wind_slice] = np.eye(2) * self.o.wind_walk ** 2 * gap
        markov_noise(L, Q, gap, self.att_error_sigma, self.gps_error_sigma)
        return Q

    def predict(self, step: Step, Q: np.ndarray) -> None:
        self.kf.Q = Q
        self.kf.predict(dt=step)
        self.steps.append(step)
        self.Qs.append(Q)

    def apply(self, m: Measurement) -> None:
        kf, o = self.kf, self.o
        hx = self.model.hx(m.kind, m.comp)
        kf.residual_z = self.model.residual(m.kind)
        kf.z_mean = self.model.mean(m.kind)
        y, S = kf.innovation(m.z, m.R, hx)
        nis = float(y @ np.linalg.solve(S, y))
        if nis > _gate(o.gate_probability, y.size):
            n = self._rejects.get(m.kind, 0)
            if n < o.max_consecutive_rejections:
                self._rejects[m.kind] = n + 1
                self.nis.reject(m.kind)
                return
        self._rejects[m.kind] = 0
        self.nis.add(m.kind, m.t, y, S)
        kf.update(m.z, R=m.R, hx=hx)
        kf.sigmas_f = kf.points_fn.sigma_points(kf.x, kf.P)

    def store(self, t: float) -> None:
        self.X.append(self.kf.x.copy())
        self.P.append(self.kf.P.copy())
        self.T.append(t)


def _check_inputs(prepared, params: tuple[str, ...]) -> None:
    if prepared.t_gps is None or len(prepared.t_gps) < 2:
        raise MissingStreamError("the UKF needs GPS positions (at least two fixes)",
                                 prepared.log.path)
    if len(prepared.t_imu) < 10:
        raise InsufficientDataError(f"{len(prepared.t_imu)} IMU samples: too few for the UKF",
                                    prepared.log.path)
    if not params:
        raise ValueError("run_ukf: no parameters to estimate")


def run_ukf(prepared, *, segments: Iterable[tuple[float, float]] | None = None,
            params: Iterable[str] = DEFAULT_PARAMS,
            options: UkfOptions | Mapping[str, Any] | None = None,
            progress: Callable[[float], Any] | None = None) -> UkfResult:
    """Estimate the IMU parameters with filterpy's UKF and RTS smoother.

    Parameters
    ----------
    prepared : PreparedFlight
        From :func:`fprlog.prepare.prepare`.
    segments : list of (t0, t1), optional
        Time windows (s) to use, as for the output-error estimator; default the
        whole span where IMU and GPS overlap.
    params : iterable of str
        Sensor parameters to estimate (``gyro_bias_x`` ... ``accel_gain_z``);
        the others stay at their nominal values.
    options : UkfOptions or mapping, optional
        See :class:`UkfOptions`.
    progress : callable, optional
        Called now and then with the fraction (0..1) of the segments' time filtered.

    Returns
    -------
    UkfResult

    Raises
    ------
    MissingStreamError
        No GPS positions.
    InsufficientDataError
        No segment of at least 2 s with IMU and GPS data.
    ValueError
        Unknown parameter names or options.
    """
    started = time.perf_counter()
    opts = UkfOptions.from_mapping(options)
    params = tuple(params)
    _check_inputs(prepared, params)
    use = tuple(k for k in opts.measurements if k in MEASUREMENT_KINDS)
    warnings: list[str] = []
    segs = _clip_segments(prepared, segments, warnings)
    omega = earth_rate_ned(prepared.ref[0]) if opts.earth_rotation else np.zeros(3)
    meas, noise = build_measurements(prepared, use, opts, t_range=(segs[0][0], segs[-1][1]))
    layout = StateLayout(params, att_error=opts.attitude_error and "attitude" in noise,
                         gps_error=opts.gps_wander and "wander_m" in noise.get("gps_pos", {}),
                         wind="airspeed" in noise, att_tau=opts.attitude_error_tau,
                         gps_tau=opts.gps_wander_tau)
    gyro_psd, accel_psd, imu_info = _imu_psd(prepared, opts)
    noise["imu"] = imu_info
    run = _Run(prepared, layout, opts)
    if layout.gps_error:
        run.gps_error_sigma = np.asarray(noise["gps_pos"]["wander_m"], float)
    meas_t = np.array([m.t for m in meas])
    smooth = _smoothed_imu(prepared, opts) if any("_gain_" in n for n in params) else None
    qargs = dict(gyro_psd=gyro_psd, accel_psd=accel_psd, att_psd_floor=opts.att_psd_floor,
                 vel_psd_floor=opts.vel_psd_floor, param_psd=run.param_psd,
                 wind_psd=opts.wind_walk ** 2, att_error_sigma=run.att_error_sigma,
                 gps_error_sigma=run.gps_error_sigma)
    span, done = max(sum(b - a for a, b in segs), 1e-9), 0.0
    for si, (t0, t1) in enumerate(segs):
        if si:
            done += segs[si - 1][1] - segs[si - 1][0]
        nav, Pnav = _initial_nav(prepared, t0, opts, noise)
        if si == 0:
            run.kf.x, run.kf.P = run.prior(nav, Pnav)
        else:
            step = Step(run.T[-1], t0, np.zeros(3), np.zeros(3), prepared.gravity, reset=nav)
            run.predict(step, run.reset_q(Pnav, t0 - run.T[-1]))
        run.store(t0)
        bounds = _step_bounds(t0, t1, opts.rate_hz, meas_t)
        dth, dv = preintegrate(prepared.t_imu, prepared.gyro, prepared.accel, bounds)
        dth_s, dv_s = (None, None) if smooth is None else preintegrate(
            prepared.t_imu, smooth[0], smooth[1], bounds)
        lo = int(np.searchsorted(meas_t, t0, side="right"))
        for k in range(bounds.size - 1):
            if progress is not None and k % 50 == 0:
                progress((done + bounds[k] - t0) / span)
            step = Step(bounds[k], bounds[k + 1], dth[k], dv[k], prepared.gravity,
                        dtheta_smooth=None if dth_s is None else dth_s[k],
                        dvel_smooth=None if dv_s is None else dv_s[k], earth_rate=omega)
            run.predict(step, step_process_noise(layout, run.kf.x, step.dt, **qargs))
            hi = int(np.searchsorted(meas_t, bounds[k + 1], side="right"))
            for m in meas[lo:hi]:
                run.apply(m)
            lo = hi
            run.store(bounds[k + 1])
    Xs, Ps = np.array(run.X), np.array(run.P)
    xs, ps, _ = run.kf.rts_smoother(Xs, Ps, Qs=run.Qs, dts=run.steps)
    result = _result(run, Xs, xs, ps, segs, noise, warnings)
    result.elapsed_s = time.perf_counter() - started
    _logger.info("UKF: %d steps over %d segment(s) in %.2f s", len(run.T), len(segs),
                 result.elapsed_s)
    return result


def _result(run: _Run, Xs: np.ndarray, xs: np.ndarray, ps: np.ndarray,
            segs: list[tuple[float, float]], noise: dict, warnings: list[str]) -> UkfResult:
    L, o = run.L, run.o
    pidx = [L.index(n) for n in L.params]
    sig = np.sqrt(np.maximum(np.einsum("kii->ki", ps), 0.0))
    mid = xs.shape[0] // 2
    parameters = {}
    for j, name in enumerate(L.params):
        i = pidx[j]
        s = float(sig[mid, i])
        ident = s < o.identifiable_ratio * o.param_sigma0(name)
        parameters[name] = {"value": float(xs[mid, i]) if ident else L.nominal(name),
                            "sigma": s, "unit": PARAM_UNITS[name], "identifiable": bool(ident)}
        if not ident:
            warnings.append(f"UKF: {name} not identifiable from this flight "
                            f"(sigma {s:.3g} vs prior {o.param_sigma0(name):.3g} {PARAM_UNITS[name]})")
    if np.any(np.abs(xs[:, 1]) > np.deg2rad(85.0)):
        warnings.append("UKF: pitch within 5 deg of +-90 deg, where the Euler-angle state is "
                        "singular; results near those times are unreliable")
    nis = run.nis.stats()
    for kind, st in nis.items():
        if st.n and not st.consistent:
            warnings.append(f"UKF: {kind} innovations not consistent with their noise "
                            f"(mean square {st.mean_square:.2f}, expected 0.5..2)")
    for w in warnings:
        _logger.info(w)
    return UkfResult(
        parameters=parameters, nis=nis, times=np.array(run.T), param_names=L.params,
        bias_history=xs[:, pidx], bias_sigma_history=sig[:, pidx], filtered_history=Xs[:, pidx],
        states=xs[:, :L.N_NAV], state_sigma=sig[:, :L.N_NAV],
        wind=xs[:, L.wind_slice] if L.wind else None, segments=segs, noise=noise, options=o,
        warnings=warnings)
