"""Airborne detection: when was the vehicle flying?

Evidence is evaluated on a uniform grid (``grid_hz``) over the GPS record:

* **air**: height above the ground level more than ``h_air`` (m), or moving: GPS
  ground speed above ``v_move`` (``v_move_fixed_wing`` for aeroplanes, which taxi)
  or vertical speed above ``vz_move``;
* **ground**: disarmed (when the log has an armed state), or at rest (ground
  speed below ``v_rest`` and vertical speed below ``vz_rest``, smoothed) and
  either within ``h_ground`` of the ground level, or with the motors stopped
  (throttle below ``throttle_idle`` where logged, else IMU vibration below both
  ``quiet_ratio`` times its median while clearly moving and ``quiet_floor``
  times its 2nd percentile over the log), or a fixed-wing aircraft (which
  cannot be at rest in the air); air evidence wins over ground evidence except
  for a disarmed state;
* otherwise **unknown**: the previous state is kept (hysteresis).

The ground level is the median GPS height of the at-rest, motors-stopped phases
(interpolated in time between them, so take-off and landing sites may differ);
without such a phase the height criterion is not used, and a hovering
multirotor whose IMU vibrates as much as in flight stays airborne. A state
changes only after ``confirm_air_s`` / ``confirm_ground_s`` of consistent
evidence, and the change is dated to the first sample of that evidence; each
take-off is then moved back to lift-off, while the vehicle was not at rest
(for aeroplanes, which roll before lifting off: while more than ``h_lift`` above
the ground level), rather than the moment it was clearly up. Airborne intervals
separated by less than ``min_ground_s`` are merged, and those shorter than
``min_airborne_s`` dropped.

Vibration is the RMS over 1 s of the accelerometer's second difference divided
by sqrt(6), which equals the white-noise standard deviation for smooth motion
(m/s^2).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

__all__ = ["AirborneConfig", "AirborneDetection", "detect_airborne", "vibration_level",
           "is_fixed_wing"]

_logger = logging.getLogger(__name__)

AIR, UNKNOWN, GROUND = 1, 0, -1


@dataclass(frozen=True)
class AirborneConfig:
    """Thresholds of :func:`detect_airborne` (SI units: m, m/s, s, Hz)."""

    v_move: float = 3.0
    v_move_fixed_wing: float = 10.0
    vz_move: float = 1.0
    v_rest: float = 0.5
    vz_rest: float = 0.3
    h_air: float = 3.0
    h_ground: float = 1.5
    h_lift: float = 0.5
    quiet_ratio: float = 0.35
    quiet_floor: float = 4.0
    throttle_idle: float = 0.08
    confirm_air_s: float = 1.0
    confirm_ground_s: float = 3.0
    min_airborne_s: float = 5.0
    min_ground_s: float = 5.0
    grid_hz: float = 10.0
    gps_gap_s: float = 2.5
    smooth_s: float = 1.0


@dataclass
class AirborneDetection:
    """Result of :func:`detect_airborne`.

    Attributes
    ----------
    intervals : list of (float, float)
        Airborne (t_start, t_end) in s, in time order.
    time : ndarray (m,)
        The evaluation grid (s).
    airborne : ndarray of bool (m,)
        The final state on the grid.
    evidence : ndarray of int (m,)
        +1 air, -1 ground, 0 unknown, per grid point.
    ground_level : float or None
        Median height (m, up, in the NED frame's vertical: ``-pos_d``) of the
        ground phases; None when the log has none.
    cues : list of str
        Which cues were available (``gps``, ``vibration``, ``armed``, ``throttle``).
    """

    intervals: list[tuple[float, float]]
    time: np.ndarray
    airborne: np.ndarray
    evidence: np.ndarray
    ground_level: float | None
    cues: list[str] = field(default_factory=list)

    @property
    def total_s(self) -> float:
        """Airborne time (s)."""
        return float(sum(b - a for a, b in self.intervals))


def is_fixed_wing(vehicle: str | None) -> bool:
    """True for a vehicle class or type that cannot hover (``fixed_wing``)."""
    return vehicle is not None and str(vehicle).lower().replace("-", "_") in (
        "fixed_wing", "plane", "glider")


def vibration_level(t_imu: np.ndarray, accel: np.ndarray, window_s: float = 1.0) -> np.ndarray:
    """High-frequency accelerometer level (m/s^2) at each IMU sample.

    RMS over ``window_s`` of ``||Delta^2 a|| / sqrt(6)`` (the second difference
    of white noise of std s has variance 6 s^2 per axis), averaged over the axes.
    """
    a = np.asarray(accel, dtype=np.float64)
    n = a.shape[0]
    if n < 3:
        return np.zeros(n)
    d2 = np.zeros_like(a)
    d2[1:-1] = a[2:] - 2.0 * a[1:-1] + a[:-2]
    d2[0], d2[-1] = d2[1], d2[-2]
    power = np.sum(d2 * d2, axis=1) / (6.0 * 3.0)
    dt = np.median(np.diff(t_imu)) if n > 1 else 1.0
    w = max(int(round(window_s / dt)), 1) if dt > 0 else 1
    return np.sqrt(_moving_mean(power, w))


def _grid(t_gps: np.ndarray, cfg: AirborneConfig) -> tuple[np.ndarray, np.ndarray]:
    """Uniform grid over the GPS record and a mask of grid points not inside a GPS gap."""
    step = 1.0 / cfg.grid_hz
    grid = np.arange(t_gps[0], t_gps[-1] + 0.5 * step, step)
    i = np.clip(np.searchsorted(t_gps, grid, side="right"), 1, len(t_gps) - 1)
    valid = (t_gps[i] - t_gps[i - 1]) <= cfg.gps_gap_s
    return grid, valid


def _smooth(x: np.ndarray, seconds: float, cfg: AirborneConfig) -> np.ndarray:
    w = max(int(round(seconds * cfg.grid_hz)), 1)
    return _moving_mean(x, w)


def _moving_mean(x: np.ndarray, w: int) -> np.ndarray:
    """scipy.ndimage's ``uniform_filter1d(x, w, mode="nearest")``, imported where it is used."""
    from scipy.ndimage import uniform_filter1d

    return uniform_filter1d(x, w, mode="nearest")


def _step_interp(t_src: np.ndarray, values: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Value of the latest source sample at or before each grid time (first value before)."""
    i = np.clip(np.searchsorted(t_src, grid, side="right") - 1, 0, len(t_src) - 1)
    return np.asarray(values, dtype=np.float64)[i]


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) index pairs of the true runs of ``mask`` (stop exclusive)."""
    m = np.concatenate(([False], np.asarray(mask, bool), [False]))
    d = np.flatnonzero(np.diff(m.astype(np.int8)))
    return list(zip(d[::2].tolist(), d[1::2].tolist()))


def _ground_level(grid: np.ndarray, height: np.ndarray, ground_mask: np.ndarray
                  ) -> tuple[np.ndarray | None, float | None]:
    """Ground height at each grid time from the phases in ``ground_mask`` (or None)."""
    runs = _runs(ground_mask)
    if not runs:
        return None, None
    mids = np.array([0.5 * (grid[a] + grid[b - 1]) for a, b in runs])
    levels = np.array([np.median(height[a:b]) for a, b in runs])
    overall = float(np.median(height[ground_mask]))
    return np.interp(grid, mids, levels), overall


def _state_machine(evidence: np.ndarray, cfg: AirborneConfig) -> np.ndarray:
    """Hysteresis over the evidence: switch after ``confirm_*_s`` of opposite evidence."""
    decided = evidence[evidence != UNKNOWN]
    state = int(decided[0]) if decided.size else GROUND
    need = {AIR: cfg.confirm_air_s * cfg.grid_hz, GROUND: cfg.confirm_ground_s * cfg.grid_hz}
    out = np.empty(evidence.size, dtype=np.int8)
    run_start, count = -1, 0
    for i, e in enumerate(evidence):
        if e == state:
            run_start, count = -1, 0
        elif e != UNKNOWN:
            if run_start < 0:
                run_start = i
            count += 1
            if count >= need[int(e)]:
                out[run_start:i] = e
                state, run_start, count = int(e), -1, 0
        out[i] = state
    return out


def _merge(intervals: list[tuple[float, float]], cfg: AirborneConfig) -> list[tuple[float, float]]:
    merged: list[list[float]] = []
    for a, b in intervals:
        if merged and a - merged[-1][1] < cfg.min_ground_s:
            merged[-1][1] = b
        else:
            merged.append([a, b])
    return [(a, b) for a, b in merged if b - a >= cfg.min_airborne_s]


def detect_airborne(t_gps: np.ndarray, pos_ned: np.ndarray, vel_ned: np.ndarray | None = None,
                    *, t_imu: np.ndarray | None = None, accel: np.ndarray | None = None,
                    armed: tuple[np.ndarray, np.ndarray] | None = None,
                    throttle: tuple[np.ndarray, np.ndarray] | None = None,
                    vehicle: str | None = None,
                    config: AirborneConfig | None = None) -> AirborneDetection:
    """Find the airborne intervals of a flight from GPS, IMU vibration and arming.

    Parameters
    ----------
    t_gps : ndarray (k,)
        GPS fix times (s), increasing, 3D fixes only.
    pos_ned : ndarray (k, 3)
        NED positions (m).
    vel_ned : ndarray (k, 3), optional
        GPS NED velocity (m/s); a NaN vel_d is replaced by the height's derivative.
        Without it the velocity is differentiated from the positions.
    t_imu, accel : ndarray (n,), (n, 3), optional
        IMU times (s) and specific force (m/s^2) for the vibration cue.
    armed : (ndarray, ndarray), optional
        Times (s) and armed flags (nonzero = armed), held until the next sample.
    throttle : (ndarray, ndarray), optional
        Times (s) and throttle (0..1).
    vehicle : str, optional
        ``meta["vehicle_class"]`` or ``vehicle_type``; ``fixed_wing`` changes the
        rules (no hovering, taxiing allowed), anything else may hover.
    config : AirborneConfig, optional

    Returns
    -------
    AirborneDetection
    """
    cfg = config or AirborneConfig()
    t_gps = np.asarray(t_gps, dtype=np.float64)
    pos = np.asarray(pos_ned, dtype=np.float64)
    if t_gps.size < 2:
        return AirborneDetection([], t_gps.copy(), np.zeros(t_gps.size, bool),
                                 np.zeros(t_gps.size, np.int8), None, [])
    grid, valid = _grid(t_gps, cfg)
    height = np.interp(grid, t_gps, -pos[:, 2])
    hspeed, vz = _speeds(grid, t_gps, pos, vel_ned, height, cfg)
    cues = ["gps"]
    fixed = is_fixed_wing(vehicle)
    v_move = cfg.v_move_fixed_wing if fixed else cfg.v_move
    moving = (hspeed > v_move) | (np.abs(vz) > cfg.vz_move)
    rest = (_smooth(hspeed, 2 * cfg.smooth_s, cfg) < cfg.v_rest) & \
        (np.abs(_smooth(vz, 2 * cfg.smooth_s, cfg)) < cfg.vz_rest)
    stopped = _motors_stopped(grid, moving & valid, t_imu, accel, throttle, cfg, cues)
    disarmed = np.zeros(grid.size, bool)
    if armed is not None and len(armed[0]):
        disarmed = _step_interp(np.asarray(armed[0], float), np.asarray(armed[1]) == 0, grid) > 0.5
        cues.append("armed")
    on_ground_phase = (rest & (stopped | fixed)) | disarmed
    level, overall = _ground_level(grid, height, on_ground_phase & valid)
    evidence = np.full(grid.size, UNKNOWN, dtype=np.int8)
    above = None if level is None else height - level
    air = moving if above is None else moving | (above > cfg.h_air)
    near = np.zeros(grid.size, bool) if above is None else above < cfg.h_ground
    evidence[rest & (stopped | near | fixed)] = GROUND
    evidence[air] = AIR
    evidence[disarmed] = GROUND
    evidence[~valid] = UNKNOWN
    state = _state_machine(evidence, cfg)
    airborne = state == AIR
    intervals = []
    for a, b in _runs(airborne):
        a = _lift_off(a, rest, above, cfg.h_lift, fixed)
        intervals.append((float(grid[a]), float(grid[b - 1])))
    intervals = _merge(intervals, cfg)
    mask = np.zeros(grid.size, bool)
    for a, b in intervals:
        mask |= (grid >= a) & (grid <= b)
    _logger.debug("airborne: %d intervals, %.1f s; cues %s; ground level %s", len(intervals),
                  sum(b - a for a, b in intervals), cues, overall)
    return AirborneDetection(intervals, grid, mask, evidence, overall, cues)


def _speeds(grid, t_gps, pos, vel_ned, height, cfg) -> tuple[np.ndarray, np.ndarray]:
    """Ground speed and climb rate (m/s) on the grid, smoothed over ``smooth_s``."""
    climb = np.gradient(_smooth(height, cfg.smooth_s, cfg), grid) if grid.size > 1 else np.zeros(1)
    if vel_ned is not None:
        vel = np.asarray(vel_ned, dtype=np.float64)
        vn = np.interp(grid, t_gps, np.nan_to_num(vel[:, 0]))
        ve = np.interp(grid, t_gps, np.nan_to_num(vel[:, 1]))
        if np.all(np.isfinite(vel[:, 2])):
            climb = -np.interp(grid, t_gps, vel[:, 2])
    else:
        vn = np.gradient(_smooth(np.interp(grid, t_gps, pos[:, 0]), cfg.smooth_s, cfg), grid)
        ve = np.gradient(_smooth(np.interp(grid, t_gps, pos[:, 1]), cfg.smooth_s, cfg), grid)
    hspeed = _smooth(np.hypot(vn, ve), cfg.smooth_s, cfg)
    return hspeed, _smooth(climb, cfg.smooth_s, cfg)


def _motors_stopped(grid, flying, t_imu, accel, throttle, cfg, cues) -> np.ndarray:
    """Where the motors are evidently stopped: low throttle, else vibration far below flight's."""
    if throttle is not None and len(throttle[0]):
        cues.append("throttle")
        return _step_interp(np.asarray(throttle[0], float), throttle[1], grid) < cfg.throttle_idle
    if t_imu is None or accel is None or len(t_imu) < 3 or not flying.any():
        return np.zeros(grid.size, bool)
    vib = vibration_level(np.asarray(t_imu, float), accel)
    vib_grid = np.interp(grid, t_imu, vib)
    limit = min(cfg.quiet_ratio * float(np.median(vib_grid[flying])),
                cfg.quiet_floor * float(np.percentile(vib, 2.0)))
    cues.append("vibration")
    return vib_grid < limit


def _lift_off(start: int, rest: np.ndarray, above: np.ndarray | None, h_lift: float,
              fixed: bool) -> int:
    """Walk a take-off back to lift-off, while the vehicle was not at rest.

    A fixed-wing aircraft's take-off roll is not rest either: it walks back only
    while more than ``h_lift`` (m) above the ground level, and not at all
    without one.
    """
    i = start
    while i > 0 and not rest[i - 1]:
        if fixed and (above is None or above[i - 1] <= h_lift):
            break
        i -= 1
    return i
