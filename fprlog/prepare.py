"""From a FlightLog to the model's input: clean time stamps, GPS -> NED, resampling.

The source study's helper ``pretmedicoes`` removed "repeated (t(i) == t(i+1)) or
inconsistent (t(i) > t(i+1)) measurements" before anything else (dissertation
ch. 5, Auxiliares); :func:`clean_timestamps` (from :mod:`fprlog.timestamps`,
re-exported here) does the same, counting what it drops. :func:`gps_to_ned` turns
GPS fixes into North-East-Down positions about a reference point via ECEF (the
study's ``pgps2ned``), and :func:`prepare` puts it all into a :class:`PreparedFlight`,
the common input of the kinematic model, the UKF and segment detection.

Units: s, m, m/s, rad, rad/s, m/s^2; latitude and longitude in degrees.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from fprlog.air_density import AirDensity, airspeed_density
from fprlog.errors import InsufficientDataError, MissingStreamError
from fprlog.flightlog import FlightLog, Repairs, Stream
from fprlog.geodesy import geodetic2ned, normal_gravity
# the time-stamp cleaning lives in the bottom layer (the readers use it too); re-exported here
from fprlog.timestamps import (GAP_FACTOR, MAX_OUTLIER_RUN, _repairs_copy,  # noqa: F401
                               _with, clean_timestamps, data_gaps, find_gaps,
                               gap_threshold, time_outliers)

__all__ = [
    "PreparedFlight",
    "with_imu",
    "clean_timestamps",
    "time_outliers",
    "data_gaps",
    "find_gaps",
    "gap_threshold",
    "drop_invalid",
    "interpolate",
    "select_3d_fix",
    "gps_to_ned",
    "prepare",
]

_logger = logging.getLogger(__name__)

#: MAVLink GPS_FIX_TYPE_3D_FIX: the lowest fix type whose position is used
FIX_3D = 3
def drop_invalid(stream: Stream, columns: tuple[str, ...] | list[str]) -> Stream:
    """Drop the samples where any of ``columns`` is NaN or inf (counted as invalid_values)."""
    good = np.all(np.isfinite(stream.stack(columns)), axis=1) if len(stream) else np.ones(0, bool)
    repairs = _repairs_copy(stream)
    repairs.invalid_values += int(np.count_nonzero(~good))
    return _with(stream, good, repairs)


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Wrap to [-pi, pi) (rad)."""
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def interpolate(stream: Stream, times: np.ndarray, columns: tuple[str, ...] | list[str],
                angles: tuple[str, ...] | list[str] = (), max_gap_s: float | None = None
                ) -> np.ndarray:
    """Linear interpolation of ``columns`` of a (slower) stream onto ``times``.

    Angle columns (e.g. ``yaw``) are unwrapped before interpolating and wrapped
    back to [-pi, pi) after, so a yaw crossing +-180 deg is not swept through 0.

    Parameters
    ----------
    stream : Stream
        Source stream with strictly increasing time (see :func:`clean_timestamps`).
    times : ndarray, shape (m,)
        Target times (s), e.g. the IMU clock.
    columns : sequence of str
        Columns to interpolate.
    angles : sequence of str
        The subset of ``columns`` that are angles (rad).
    max_gap_s : float, optional
        Target times inside a gap of the source longer than this (s) get NaN.

    Returns
    -------
    ndarray, shape (m, len(columns))
        Interpolated values; NaN outside the stream's time span (no extrapolation).
    """
    times = np.asarray(times, dtype=np.float64)
    out = np.full((times.size, len(columns)), np.nan)
    if len(stream) == 0:
        return out
    for j, name in enumerate(columns):
        y = np.asarray(stream[name], dtype=np.float64)
        if name in angles:
            y = np.unwrap(y)
        out[:, j] = np.interp(times, stream.time, y, left=np.nan, right=np.nan)
        if name in angles:
            out[:, j] = _wrap(out[:, j])
    if max_gap_s is not None and len(stream) > 1:
        i = np.clip(np.searchsorted(stream.time, times, side="right"), 1, len(stream) - 1)
        inside = (np.diff(stream.time)[i - 1] > max_gap_s) & (times != stream.time[i - 1])
        out[inside] = np.nan
    return out


def select_3d_fix(gps: Stream) -> Stream:
    """The GPS samples with a 3D fix (``fix_type >= 3``) and finite lat, lon, height.

    Dropped samples are counted in ``repairs.invalid_values`` with a note. A
    stream without a ``fix_type`` column (e.g. a CSV export) is taken as all 3D.
    """
    pos = gps.stack(("lat", "lon", "height")) if len(gps) else np.zeros((0, 3))
    good = np.all(np.isfinite(pos), axis=1)
    if "fix_type" in gps:
        good &= np.asarray(gps["fix_type"], dtype=np.float64) >= FIX_3D
    repairs = _repairs_copy(gps)
    dropped = int(np.count_nonzero(~good))
    if dropped:
        repairs.invalid_values += dropped
        repairs.notes.append(f"{dropped} GPS samples without a 3D fix dropped")
    return _with(gps, good, repairs)


def gps_to_ned(gps: Stream, ref: tuple[float, float, float] | None = None
               ) -> tuple[np.ndarray, tuple[float, float, float]]:
    """GPS positions -> North-East-Down (m) about a reference point, via ECEF.

    Parameters
    ----------
    gps : Stream
        A ``gps`` stream (lat, lon deg; height m).
    ref : (float, float, float), optional
        Reference (lat deg, lon deg, height m); by default the first 3D fix.

    Returns
    -------
    ned : ndarray, shape (k, 3)
        North, east, down (m) of the rows of ``select_3d_fix(gps)``.
    ref : (float, float, float)
        The reference used.

    Raises
    ------
    MissingStreamError
        When the stream has no sample with a 3D fix.
    """
    fixed = select_3d_fix(gps)
    if len(fixed) == 0:
        raise MissingStreamError(_no_fix_message(gps))
    lat, lon, h = fixed["lat"], fixed["lon"], fixed["height"]
    if ref is None:
        ref = (float(lat[0]), float(lon[0]), float(h[0]))
    n, e, d = geodetic2ned(lat, lon, h, *ref)
    return np.column_stack([n, e, d]), ref


def _no_fix_message(gps: Stream) -> str:
    if len(gps) == 0:
        return f"GPS stream {gps.source or 'gps'} is empty: no 3D fix to build positions from"
    best = np.nanmax(np.asarray(gps["fix_type"], dtype=np.float64)) if "fix_type" in gps else 0
    return (f"no GPS sample with a 3D fix (fix_type >= {FIX_3D}) in {gps.source or 'gps'}: "
            f"{len(gps)} samples, best fix_type {best:g}")


@dataclass
class PreparedFlight:
    """A flight ready for the kinematic model: cleaned IMU, GPS in NED, outputs on their clocks.

    Every time vector is strictly increasing seconds on the log's time base;
    NED positions are about ``ref`` (lat deg, lon deg, height m), which also gives
    ``gravity`` (WGS-84 normal gravity, m/s^2). ``repairs`` holds what cleaning
    did per stream label (``imu[0]``, ``gps[0]``, ``attitude``, ``airspeed``).
    ``airspeed`` is as logged (m/s); ``airspeed_kind`` says whether it is ``"indicated"``
    (an airspeed sensor's equivalent airspeed, then ``airspeed_density`` holds the air
    density and EAS2TAS at its samples, :mod:`fprlog.air_density`) or ``"true"``;
    ``airspeed_true`` is it in true-airspeed units. ``t_vane``, ``vane`` (k, 2): the
    angle-of-attack and sideslip vanes (rad, NaN where one is missing), None without.
    """

    t_imu: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray
    t_gps: np.ndarray
    pos_ned: np.ndarray
    vel_ned: np.ndarray | None
    gps_h_acc: np.ndarray | None
    gps_v_acc: np.ndarray | None
    gps_s_acc: np.ndarray | None
    t_att: np.ndarray | None
    euler: np.ndarray | None
    t_airspeed: np.ndarray | None
    airspeed: np.ndarray | None
    ref: tuple[float, float, float]
    gravity: float
    imu_instance: int
    log: FlightLog
    repairs: dict[str, Repairs] = field(default_factory=dict)
    airspeed_kind: str | None = None
    airspeed_density: AirDensity | None = None
    t_vane: np.ndarray | None = None
    vane: np.ndarray | None = None

    @property
    def airspeed_true(self) -> np.ndarray | None:
        """The airspeed sensor's reading in true-airspeed units (m/s): the logged value
        times EAS2TAS when it is indicated (:mod:`fprlog.air_density`), else as logged."""
        if self.airspeed is None or self.airspeed_density is None:
            return self.airspeed
        return self.airspeed * self.airspeed_density.eas2tas

    @property
    def duration(self) -> float:
        """IMU time span (s)."""
        return float(self.t_imu[-1] - self.t_imu[0]) if self.t_imu.size > 1 else 0.0

    def window(self, t0: float, t1: float) -> "PreparedFlight":
        """The samples with ``t0 <= t <= t1`` (s) of every series; same ref and gravity.

        Raises
        ------
        InsufficientDataError
            When fewer than two IMU samples fall in the window.
        """
        mi = _in(self.t_imu, t0, t1)
        if np.count_nonzero(mi) < 2:
            raise InsufficientDataError(
                f"window [{t0:.3f}, {t1:.3f}] s holds {np.count_nonzero(mi)} IMU samples; "
                f"the IMU covers [{self.t_imu[0]:.3f}, {self.t_imu[-1]:.3f}] s", self.log.path)
        mg = _in(self.t_gps, t0, t1)
        ma = None if self.t_att is None else _in(self.t_att, t0, t1)
        ms = None if self.t_airspeed is None else _in(self.t_airspeed, t0, t1)
        mv = None if self.t_vane is None else _in(self.t_vane, t0, t1)
        dens = None if self.airspeed_density is None or ms is None else AirDensity(
            self.airspeed_density.density_kgpm3[ms], self.airspeed_density.eas2tas[ms],
            self.airspeed_density.source)
        return PreparedFlight(
            self.t_imu[mi], self.gyro[mi], self.accel[mi], self.t_gps[mg], self.pos_ned[mg],
            _take(self.vel_ned, mg), _take(self.gps_h_acc, mg), _take(self.gps_v_acc, mg),
            _take(self.gps_s_acc, mg), _take(self.t_att, ma), _take(self.euler, ma),
            _take(self.t_airspeed, ms), _take(self.airspeed, ms), self.ref, self.gravity,
            self.imu_instance, self.log, self.repairs, self.airspeed_kind, dens,
            _take(self.t_vane, mv), _take(self.vane, mv))


def _in(t: np.ndarray, t0: float, t1: float) -> np.ndarray:
    return (t >= t0) & (t <= t1)


def _take(a: np.ndarray | None, mask: np.ndarray | None) -> np.ndarray | None:
    return None if a is None or mask is None else a[mask]


def _optional(stream: Stream, name: str) -> np.ndarray | None:
    """A float column, or None when absent or entirely NaN."""
    if name not in stream:
        return None
    col = np.asarray(stream[name], dtype=np.float64)
    return col if np.any(np.isfinite(col)) else None


def _gps_velocity(gps: Stream) -> np.ndarray | None:
    """(k, 3) NED velocity (m/s), or None when the log has no horizontal GPS velocity.

    A missing or all-NaN vel_d (e.g. MAVLink GPS_RAW_INT) stays NaN.
    """
    vn, ve = _optional(gps, "vel_n"), _optional(gps, "vel_e")
    if vn is None or ve is None:
        return None
    vd = _optional(gps, "vel_d")
    return np.column_stack([vn, ve, np.full(vn.shape, np.nan) if vd is None else vd])


def _imu(log: FlightLog, index: int) -> Stream:
    if not log.imu:
        raise MissingStreamError("no IMU stream (gyro and accelerometer) in the log", log.path)
    if not 0 <= index < len(log.imu):
        raise MissingStreamError(
            f"IMU instance {index} not in the log (it has {len(log.imu)}: 0..{len(log.imu) - 1})",
            log.path)
    imu = drop_invalid(clean_timestamps(log.imu[index]), ("gyro_x", "gyro_y", "gyro_z",
                                                          "accel_x", "accel_y", "accel_z"))
    if len(imu) < 2:
        raise MissingStreamError(f"IMU stream {imu.source or index} has fewer than 2 valid "
                                 "samples", log.path)
    return imu


def _gps(log: FlightLog, index: int) -> Stream:
    if not log.gps:
        raise MissingStreamError("no GPS stream in the log: positions are needed", log.path)
    if not 0 <= index < len(log.gps):
        raise MissingStreamError(
            f"GPS instance {index} not in the log (it has {len(log.gps)}: 0..{len(log.gps) - 1})",
            log.path)
    gps = select_3d_fix(clean_timestamps(log.gps[index]))
    if len(gps) == 0:
        raise MissingStreamError(_no_fix_message(log.gps[index]), log.path)
    return gps


def _output(stream: Stream | None, columns: tuple[str, ...]) -> Stream | None:
    if stream is None or len(stream) == 0:
        return None
    out = drop_invalid(clean_timestamps(stream), columns)
    return out if len(out) else None


def prepare(log: FlightLog, *, imu: int = 0, gps: int = 0,
            ref: tuple[float, float, float] | None = None) -> PreparedFlight:
    """Clean a log's streams and put GPS in NED: the input of the model, UKF and segments.

    Parameters
    ----------
    log : FlightLog
        As read by a reader.
    imu, gps : int
        Which IMU instance and which GPS receiver to use (0-based).
    ref : (lat deg, lon deg, height m), optional
        NED reference; by default the first 3D fix.

    Returns
    -------
    PreparedFlight

    Raises
    ------
    MissingStreamError
        No IMU, no GPS, or no GPS sample with a 3D fix (the message says which).
    """
    imu_s = _imu(log, imu)
    gps_s = _gps(log, gps)
    pos_ned, ref = gps_to_ned(gps_s, ref)
    att = _output(log.attitude, ("roll", "pitch", "yaw"))
    asp = _output(log.airspeed, ("airspeed",))
    kind = None if asp is None else (
        "indicated" if str(asp.notes.get("airspeed_kind", "")).startswith("indicated")
        else "true")
    density = None
    if kind == "indicated":
        density = airspeed_density(log, asp.time, gps_s.time,
                                   np.asarray(gps_s["height"], dtype=np.float64))
    vane = _vanes(log)
    repairs = {f"imu[{imu}]": imu_s.repairs, f"gps[{gps}]": gps_s.repairs}
    if att is not None:
        repairs["attitude"] = att.repairs
    if asp is not None:
        repairs["airspeed"] = asp.repairs
    _logger.debug("prepared %s: %d IMU samples, %d GPS fixes, ref %.7f %.7f %.2f",
                  log.path, len(imu_s), len(gps_s), *ref)
    return PreparedFlight(
        t_imu=imu_s.time,
        gyro=imu_s.stack(("gyro_x", "gyro_y", "gyro_z")),
        accel=imu_s.stack(("accel_x", "accel_y", "accel_z")),
        t_gps=gps_s.time,
        pos_ned=pos_ned,
        vel_ned=_gps_velocity(gps_s),
        gps_h_acc=_optional(gps_s, "h_acc"),
        gps_v_acc=_optional(gps_s, "v_acc"),
        gps_s_acc=_optional(gps_s, "s_acc"),
        t_att=None if att is None else att.time,
        euler=None if att is None else att.stack(("roll", "pitch", "yaw")),
        t_airspeed=None if asp is None else asp.time,
        airspeed=None if asp is None else asp.stack(("airspeed",))[:, 0],
        ref=ref,
        gravity=float(normal_gravity(ref[0], ref[2])),
        imu_instance=imu,
        log=log,
        repairs=repairs,
        airspeed_kind=kind,
        airspeed_density=density,
        t_vane=None if vane is None else vane.time,
        vane=None if vane is None else vane.stack(("alpha", "beta")),
    )


def with_imu(prep: PreparedFlight, index: int) -> PreparedFlight:
    """The same prepared flight (GPS, attitude, airspeed, vanes, reference and the repairs
    already made to them) with IMU instance ``index`` of its log instead: the input of a
    further IMU's fit against the same flight (:mod:`fprlog.calibrate.imus`).

    Raises
    ------
    MissingStreamError
        The log has no such instance, or it has fewer than 2 valid samples.
    """
    import dataclasses

    imu_s = _imu(prep.log, index)
    return dataclasses.replace(
        prep, t_imu=imu_s.time, gyro=imu_s.stack(("gyro_x", "gyro_y", "gyro_z")),
        accel=imu_s.stack(("accel_x", "accel_y", "accel_z")), imu_instance=index,
        repairs={**{k: v for k, v in prep.repairs.items() if not k.startswith("imu[")},
                 f"imu[{index}]": imu_s.repairs})


def _vanes(log: FlightLog) -> Stream | None:
    """The angle-of-attack and sideslip vanes (rad), samples where neither is finite dropped;
    None without vanes. A missing vane is an all-NaN column."""
    s = log.extra.get("flow_angles")
    if s is None or len(s) == 0:
        return None
    for c in ("alpha", "beta"):
        if c not in s:
            s = Stream(s.kind, s.time, {**s.columns, c: np.full(len(s), np.nan)},
                       source=s.source, instance=s.instance, notes=dict(s.notes))
    s = clean_timestamps(s)
    keep = np.isfinite(s["alpha"]) | np.isfinite(s["beta"])
    return s.select(keep) if np.any(keep) else None
