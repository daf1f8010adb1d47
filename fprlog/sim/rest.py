"""Rest periods on the ground before and after a simulated flight, and a linear gyro-bias ramp.

Both engines (:func:`fprlog.sim.flight.simulate_flight`,
:func:`fprlog.sim.jsbsim_engine.simulate_jsbsim_flight`) take ``rest_s=(pre, post)``
(s) and ``gyro_bias_ramp`` (rad/s per s); :func:`extend_flight` adds both to a
finished :class:`~fprlog.sim.flight.SimulatedFlight`.

Timeline of a log with rest periods (log clock, s; ``b`` = ``boot_time_s``,
``G`` = :data:`REST_GAP_S`, ``T`` = the flight's duration)::

    [b, b + pre]                     pre-flight rest
    (b + pre, b + pre + G)           nothing logged (taxi and take-off)
    [b + pre + G, ... + T]           the flight, exactly as without rest
    (..., ... + G)                   nothing logged (landing and taxi)
    [... + G, ... + G + post]        post-flight rest

The transition is a logging gap: no sample of any stream (IMU, GPS, attitude,
airspeed) for ``G`` seconds, as when a logger records only the parts of a day
it is asked to. The vehicle stands on the ground below the flight's first
(last) point: the same north and east, at the home height.

At rest the vehicle is still relative to the Earth, at a fixed ground attitude:
the heading of the flight's first (last) sample, and a seeded pitch and roll
within +-:data:`REST_PITCH_DEG` and +-:data:`REST_ROLL_DEG` (a vehicle on its
gear on an apron). Its true IMU signals are

* gyro: ``C_nb^T Omega`` (the Earth rate at the ground's latitude,
  :func:`fprlog.geodesy.earth_rate_ned`, in body axes; zero on the flat,
  non-rotating Earth of ``earth_rotation=False``);
* accelerometer: ``C_nb^T [0, 0, -g]`` with ``g`` the engine's local gravity
  (the own engine's constant ``gravity``, the WGS-84 normal gravity at the
  ground for JSBSim);

measured through the flight's error model: the same gains, the same bias (the
``bias_drift`` random walk is continued through the gaps, backwards from the
flight's start for the pre-flight rest), white noise of the same sigma. GPS
reads the ground position with zero velocity plus the :class:`GpsNoise` model,
the attitude the ground attitude plus the :class:`AttitudeNoise` model, the
pitot (fixed wings) the wind, through the flight's hidden pitot errors and
:class:`AirspeedNoise` (:mod:`fprlog.sim.airdata`), the vanes (when fitted) the
wind's flow angles through theirs, and the barometer the static pressure and
temperature of the ground site.

Randomness: the rest periods draw from their own ``SeedSequence`` child (the
engines pass child 6 of the own engine, child 8 of JSBSim's), split into one
stream per window, so the flight's draws, and so its samples, are those of the
same seed without rest.

Gyro-bias ramp: ``gyro = ... + ramp * (t - t_flight)``, ``t_flight`` the log-clock
time of the flight's first IMU sample, over the whole log (rest periods
included): the truth's ``parameters`` stay the biases at the flight's start,
as with ``bias_drift``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from fprlog.flightlog import Stream
from fprlog.geodesy import earth_rate_ned, ned2geodetic
from fprlog.rotations import euler2dcm, wrap_pi
from fprlog.atmosphere import density_from_pressure_temperature
from fprlog.sim.aiding import AirspeedNoise, AttitudeNoise, GpsNoise
from fprlog.sim.airdata import AirDataErrors, barometer_columns, measure_airspeed, measure_vanes
from fprlog.sim.sensors import ImuNoise, SensorErrors
from fprlog.sim.trajectory import Trajectory

__all__ = ["REST_GAP_S", "REST_PITCH_DEG", "REST_ROLL_DEG", "GroundSite", "resolve_rest",
           "resolve_ramp", "flight_start_offset", "extend_flight"]

#: length (s) of the logging gap between a rest period and the flight (taxi, take-off, landing)
REST_GAP_S = 30.0
#: half-width (deg) of the seeded ground pitch
REST_PITCH_DEG = 2.0
#: half-width (deg) of the seeded ground roll
REST_ROLL_DEG = 1.5

_AX = "xyz"


@dataclass(frozen=True)
class GroundSite:
    """Where and how a rest period stands.

    Attributes
    ----------
    pos_ned : ndarray (3,)
        m, NED about the flight's reference point.
    lat_deg : float
        Geodetic latitude (deg) for the Earth rate.
    gravity : float
        Local gravity (m/s^2).
    heading : float
        rad, the ground attitude's yaw.
    pressure_pa, temperature_k : float
        Static pressure (Pa) and temperature (K) of the air there (the engine's atmosphere).
    """

    pos_ned: np.ndarray
    lat_deg: float
    gravity: float
    heading: float
    pressure_pa: float
    temperature_k: float


def resolve_rest(rest_s: Sequence[float] | None) -> tuple[float, float]:
    """``(pre, post)`` (s) from ``rest_s``; raises ``ValueError`` unless two finite values >= 0."""
    if rest_s is None:
        return 0.0, 0.0
    vals = tuple(float(v) for v in rest_s)
    if len(vals) != 2 or not all(np.isfinite(v) and v >= 0 for v in vals):
        raise ValueError(f"rest_s must be (pre, post), two values >= 0 s, got {rest_s!r}")
    return vals


def resolve_ramp(ramp) -> np.ndarray:
    """The gyro-bias ramp (3,) rad/s per s (a scalar applies to every axis)."""
    a = np.asarray(0.0 if ramp is None else ramp, dtype=np.float64).reshape(-1)
    if a.shape == (1,):
        a = np.repeat(a, 3)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"gyro_bias_ramp must be 1 or 3 finite values (rad/s per s), got {ramp!r}")
    return a


def flight_start_offset(boot_time_s: float, rest: tuple[float, float]) -> float:
    """Log-clock time (s) of the flight's start: ``boot_time_s``, plus ``pre + REST_GAP_S``
    when there is a pre-flight rest."""
    pre = rest[0]
    return float(boot_time_s) + (pre + REST_GAP_S if pre > 0 else 0.0)


def _times(t0: float, duration: float, rate: float) -> np.ndarray:
    n = int(np.floor(duration * rate + 1e-9)) + 1
    return t0 + np.arange(n) / rate


def _walk(rng: np.random.Generator, time: np.ndarray, t_anchor: float, start: np.ndarray,
          intensity: float) -> np.ndarray:
    """A random walk (n, 3) at ``time`` that has the value ``start`` at ``t_anchor``: forward
    when ``time`` follows ``t_anchor``, backward (a Brownian motion reversed) when it precedes."""
    n = time.shape[0]
    if intensity == 0.0:
        return np.repeat(start[None, :], n, axis=0)
    z = rng.standard_normal((n, 3))
    if time[0] >= t_anchor:
        dt = np.diff(np.r_[t_anchor, time])
        return start + np.cumsum(z * intensity * np.sqrt(dt)[:, None], axis=0)
    dt = np.diff(np.r_[time, t_anchor])[::-1]           # intervals from the anchor backwards
    back = np.cumsum(z * intensity * np.sqrt(dt)[:, None], axis=0)
    return (start + back)[::-1]


@dataclass
class _Window:
    imu_t: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray
    gbias: np.ndarray          # true gyro bias (drift included, ramp not yet) at imu_t
    gps_t: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    h: np.ndarray
    vel: np.ndarray
    att_t: np.ndarray
    euler: np.ndarray
    att_rates: np.ndarray
    glat: float
    glon: float
    gh: float
    as_t: np.ndarray | None
    airspeed: dict[str, np.ndarray] | None
    vanes: dict[str, np.ndarray] | None
    baro_t: np.ndarray
    baro: dict[str, np.ndarray]
    traj: dict[str, Any]
    detail: dict[str, Any]


def _rest_window(rng: np.random.Generator, t0: float, duration: float, site: GroundSite, *,
                 t_anchor: float, gdrift0: np.ndarray, adrift0: np.ndarray,
                 err: SensorErrors, imu_noise: ImuNoise, gps: GpsNoise,
                 attitude_noise: AttitudeNoise, airspeed_noise: AirspeedNoise, aux_noise: float,
                 air_data: AirDataErrors, rates: dict[str, float | None],
                 ref: tuple[float, float, float], wind: np.ndarray, earth_rotation: bool,
                 inertial_traj_gyro: bool, gps_lever: np.ndarray) -> _Window:
    roll = np.radians(REST_ROLL_DEG) * rng.uniform(-1.0, 1.0)
    pitch = np.radians(REST_PITCH_DEG) * rng.uniform(-1.0, 1.0)
    yaw = wrap_pi(float(site.heading))
    euler = np.array([roll, pitch, yaw])
    c_nb = euler2dcm(euler)[0]
    omega = earth_rate_ned(site.lat_deg) if earth_rotation else np.zeros(3)
    gyro_true = c_nb.T @ omega
    accel_true = c_nb.T @ np.array([0.0, 0.0, -float(site.gravity)])

    t = _times(t0, duration, float(rates["imu"]))
    n = t.shape[0]
    gyro = (gyro_true * err.gyro_gain + err.gyro_bias
            + imu_noise.gyro_sigma * rng.standard_normal((n, 3)))
    accel = (accel_true * err.accel_gain + err.accel_bias
             + imu_noise.accel_sigma * rng.standard_normal((n, 3)))
    gdrift = _walk(rng, t, t_anchor, gdrift0, imu_noise.gyro_bias_walk)
    adrift = _walk(rng, t, t_anchor, adrift0, imu_noise.accel_bias_walk)
    gyro, accel = gyro + gdrift, accel + adrift

    pos = np.asarray(site.pos_ned, dtype=np.float64)
    lat0, lon0, h0 = ref
    tg = _times(t0, duration, float(rates["gps"]))
    # the GPS measures its antenna, at gps_lever (m, body axes) from the IMU
    pos_g, vel_g = gps.sample(rng, tg, np.repeat((pos + c_nb @ gps_lever)[None, :], len(tg),
                                                 axis=0),
                              np.zeros((len(tg), 3)), aux_noise)
    lat, lon, h = ned2geodetic(pos_g[:, 0], pos_g[:, 1], pos_g[:, 2], lat0, lon0, h0)
    glat, glon, gh = (float(v) for v in ned2geodetic(pos[0], pos[1], pos[2], lat0, lon0, h0))

    ta = _times(t0, duration, float(rates["attitude"]))
    eul = attitude_noise.sample(rng, ta, np.repeat(euler[None, :], len(ta), axis=0), aux_noise)
    att_rates = (gyro_true
                 + aux_noise * attitude_noise.rate_white * rng.standard_normal((len(ta), 3)))

    v_air_b = c_nb.T @ (-np.asarray(wind, dtype=np.float64))
    tas = float(np.linalg.norm(v_air_b))
    alpha0 = float(np.arctan2(v_air_b[2], v_air_b[0])) if tas > 1e-6 else 0.0
    beta0 = float(np.arcsin(np.clip(v_air_b[1] / tas, -1.0, 1.0))) if tas > 1e-6 else 0.0
    as_t = airspeed = vanes = None
    if rates.get("airspeed"):
        as_t = _times(t0, duration, float(rates["airspeed"]))
        n_as = len(as_t)
        rho = density_from_pressure_temperature(site.pressure_pa, site.temperature_k)
        airspeed = measure_airspeed(air_data.pitot, rng, np.full(n_as, tas), np.full(n_as, rho),
                                    np.full(n_as, site.temperature_k),
                                    aux_noise * airspeed_noise.pressure_sigma)
        if air_data.vanes is not None:
            vanes = measure_vanes(air_data.vanes, rng, np.full(n_as, alpha0),
                                  np.full(n_as, beta0), aux_noise * airspeed_noise.vane_sigma)
    baro_t = _times(t0, duration, float(rates["barometer"]))
    baro = barometer_columns(np.full(len(baro_t), site.pressure_pa),
                             np.full(len(baro_t), site.temperature_k))

    rep = lambda v: np.repeat(np.asarray(v, dtype=np.float64)[None, ...], n, axis=0)  # noqa: E731
    traj = {"time": t, "pos_ned": rep(pos), "vel_ned": np.zeros((n, 3)), "euler": rep(euler),
            "gyro": rep(gyro_true if inertial_traj_gyro else np.zeros(3)),
            "accel": rep(accel_true), "vel_body": np.zeros((n, 3)), "airspeed": np.full(n, tas),
            "alpha": np.full(n, alpha0), "beta": np.full(n, beta0),
            "accel_ned": np.zeros((n, 3)), "dcm": rep(c_nb)}
    detail = {"euler_rad": [float(v) for v in euler],
              "position": {"lat_deg": glat, "lon_deg": glon, "height_m": gh},
              "earth_rate_body_radps": [float(v) for v in gyro_true],
              "specific_force_body_mps2": [float(v) for v in accel_true],
              "gravity_mps2": float(site.gravity),
              "static_pressure_pa": float(site.pressure_pa),
              "temperature_k": float(site.temperature_k),
              "accel_bias_mean": [float(v) for v in np.mean(err.accel_bias + adrift, axis=0)]}
    return _Window(t, gyro, accel, err.gyro_bias + gdrift, tg, lat, lon, h, vel_g, ta, eul,
                   att_rates, glat, glon, gh, as_t, airspeed, vanes, baro_t, baro, traj,
                   detail)


def _cat(parts: list[np.ndarray]) -> np.ndarray:
    return np.concatenate([np.asarray(p) for p in parts], axis=0)


def _stream(old: Stream, time_parts: list[np.ndarray], col_parts: dict[str, list]) -> Stream:
    return Stream(old.kind, _cat(time_parts), {k: _cat(v) for k, v in col_parts.items()},
                  source=old.source, instance=old.instance, notes=dict(old.notes))


def _joined(old: Stream, pre: dict[str, np.ndarray] | None, post: dict[str, np.ndarray] | None,
            t_pre, t_post) -> Stream:
    """``old`` with the rest samples before and after it; columns not given are repeated
    from the flight's first (pre) or last (post) value."""
    times, cols = [], {c: [] for c in old.columns}
    for side, t_side, idx in ((pre, t_pre, 0), (None, None, None), (post, t_post, -1)):
        if idx is None:
            times.append(old.time)
            for c in cols:
                cols[c].append(old[c])
            continue
        if side is None:
            continue
        times.append(t_side)
        for c in cols:
            cols[c].append(side[c] if c in side else np.full(len(t_side), old[c][idx]))
    return _stream(old, times, cols)


def extend_flight(flight, *, rest: tuple[float, float], ramp: np.ndarray,
                  seed_seq: np.random.SeedSequence, sites: tuple[GroundSite, GroundSite],
                  boot_time_s: float, err: SensorErrors, imu_noise: ImuNoise,
                  gdrift_end: np.ndarray, adrift_end: np.ndarray, gps: GpsNoise,
                  attitude_noise: AttitudeNoise, airspeed_noise: AirspeedNoise,
                  aux_noise: float, air_data: AirDataErrors, rates: dict[str, float | None],
                  ref: tuple[float, float, float], wind: np.ndarray, earth_rotation: bool,
                  inertial_traj_gyro: bool, gps_lever: np.ndarray | None = None):
    """Add rest periods and the gyro-bias ramp to a simulated flight (in place; returned).

    Parameters
    ----------
    flight : SimulatedFlight
        The flight, its clock already offset by :func:`flight_start_offset`.
    rest : (float, float)
        Pre- and post-flight rest (s); 0 = none.
    ramp : ndarray (3,)
        Gyro-bias ramp (rad/s per s).
    seed_seq : numpy.random.SeedSequence
        The rest periods' own seed (split into one stream per window).
    sites : (GroundSite, GroundSite)
        Where the pre- and post-flight rests stand.
    boot_time_s : float
        Log-clock time (s) of the log's first sample.
    err, imu_noise : SensorErrors, ImuNoise
        The flight's IMU error model.
    gdrift_end, adrift_end : ndarray (3,)
        The bias random walk at the flight's last IMU sample (rad/s, m/s^2).
    gps, attitude_noise, airspeed_noise, aux_noise
        The flight's aiding-sensor error models.
    air_data : AirDataErrors
        The flight's hidden pitot and vane errors.
    rates : dict
        ``imu``, ``gps``, ``attitude``, ``airspeed`` (None without airspeed), ``barometer``
        in Hz.
    ref : (lat deg, lon deg, h m)
        The NED origin.
    wind : ndarray (3,)
        Steady wind (m/s, NED) for the air data at rest.
    earth_rotation : bool
        The gyro senses the Earth rate.
    inertial_traj_gyro : bool
        The engine's ``trajectory.gyro`` is the inertial rate (JSBSim) rather than the
        Earth-relative one (own engine).
    gps_lever : ndarray (3,), optional
        The GPS antenna's position relative to the IMU (m, body axes; default 0): the
        rests' GPS measures it.

    Returns
    -------
    SimulatedFlight
    """
    pre, post = rest
    log = flight.log
    imu = log.imu[0]
    t_flight0, t_flight1 = float(imu.time[0]), float(imu.time[-1])
    r_pre, r_post = (np.random.default_rng(s) for s in seed_seq.spawn(2))
    common = dict(err=err, imu_noise=imu_noise, gps=gps, attitude_noise=attitude_noise,
                  airspeed_noise=airspeed_noise, aux_noise=aux_noise, air_data=air_data,
                  rates=rates, ref=ref,
                  wind=wind, earth_rotation=earth_rotation, inertial_traj_gyro=inertial_traj_gyro,
                  gps_lever=np.zeros(3) if gps_lever is None else np.asarray(gps_lever, float))
    w_pre = w_post = None
    if pre > 0:
        w_pre = _rest_window(r_pre, float(boot_time_s), pre, sites[0], t_anchor=t_flight0,
                             gdrift0=np.zeros(3), adrift0=np.zeros(3), **common)
    if post > 0:
        t_post0 = max(float(s.time[-1]) for _, s in log.streams() if len(s)) + REST_GAP_S
        w_post = _rest_window(r_post, t_post0, post, sites[1], t_anchor=t_flight1,
                              gdrift0=np.asarray(gdrift_end, dtype=np.float64),
                              adrift0=np.asarray(adrift_end, dtype=np.float64), **common)
    windows = [w for w in (w_pre, w_post) if w is not None]

    def side(w, what):
        return None if w is None else what(w)

    def tside(w, attr):
        return None if w is None else getattr(w, attr)

    imu_cols = lambda w: {**{f"gyro_{a}": w.gyro[:, i] for i, a in enumerate(_AX)},  # noqa: E731
                          **{f"accel_{a}": w.accel[:, i] for i, a in enumerate(_AX)}}
    gps_cols = lambda w: {"lat": w.lat, "lon": w.lon, "height": w.h,  # noqa: E731
                          "vel_n": w.vel[:, 0], "vel_e": w.vel[:, 1], "vel_d": w.vel[:, 2]}
    att_cols = lambda w: {"roll": w.euler[:, 0], "pitch": w.euler[:, 1],  # noqa: E731
                          "yaw": w.euler[:, 2]}
    gp_cols = lambda w: {"lat": np.full(len(w.att_t), w.glat),  # noqa: E731
                         "lon": np.full(len(w.att_t), w.glon),
                         "height": np.full(len(w.att_t), w.gh),
                         **{f"vel_{a}": np.zeros(len(w.att_t)) for a in "ned"}}
    if windows:
        new_imu = _joined(imu, side(w_pre, imu_cols), side(w_post, imu_cols),
                          tside(w_pre, "imu_t"), tside(w_post, "imu_t"))
        log.imu[0] = new_imu
        log.gps[0] = _joined(log.gps[0], side(w_pre, gps_cols), side(w_post, gps_cols),
                             tside(w_pre, "gps_t"), tside(w_post, "gps_t"))
        log.attitude = _joined(log.attitude, side(w_pre, att_cols), side(w_post, att_cols),
                               tside(w_pre, "att_t"), tside(w_post, "att_t"))
        if log.airspeed is not None:
            log.airspeed = _joined(log.airspeed, side(w_pre, lambda w: w.airspeed),
                                   side(w_post, lambda w: w.airspeed),
                                   tside(w_pre, "as_t"), tside(w_post, "as_t"))
        if "flow_angles" in log.extra:
            log.extra["flow_angles"] = _joined(
                log.extra["flow_angles"], side(w_pre, lambda w: w.vanes),
                side(w_post, lambda w: w.vanes), tside(w_pre, "as_t"), tside(w_post, "as_t"))
        log.extra["barometer"] = _joined(log.extra["barometer"], side(w_pre, lambda w: w.baro),
                                         side(w_post, lambda w: w.baro), tside(w_pre, "baro_t"),
                                         tside(w_post, "baro_t"))
        gpos = flight.extras["global_position"]
        flight.extras["global_position"] = _joined(gpos, side(w_pre, gp_cols),
                                                   side(w_post, gp_cols), tside(w_pre, "att_t"),
                                                   tside(w_post, "att_t"))
        flight.extras["att_rates"] = _cat(
            ([w_pre.att_rates] if w_pre else []) + [flight.extras["att_rates"]]
            + ([w_post.att_rates] if w_post else []))
        tr = flight.trajectory
        fields = {}
        for k in ("time", "pos_ned", "vel_ned", "euler", "gyro", "accel", "vel_body", "airspeed",
                  "alpha", "beta", "accel_ned", "dcm"):
            mid = getattr(tr, k)
            if mid is None:
                fields[k] = None
                continue
            fields[k] = _cat(([w_pre.traj[k]] if w_pre else []) + [mid]
                             + ([w_post.traj[k]] if w_post else []))
        flight.trajectory = Trajectory(**fields, wind_ned=tr.wind_ned, gravity=tr.gravity,
                                       ref=tr.ref, profile=tr.profile)
    if np.any(ramp != 0.0):
        imu = log.imu[0]
        dt = imu.time - t_flight0
        for i, a in enumerate(_AX):
            imu.columns[f"gyro_{a}"] = imu[f"gyro_{a}"] + ramp[i] * dt
    first = w_pre.gbias[0] if w_pre is not None else err.gyro_bias
    last = (w_post.gbias[-1] if w_post is not None
            else err.gyro_bias + np.asarray(gdrift_end, dtype=np.float64))
    _add_truth(flight, rest, ramp, windows, t_flight0, t_flight1, first, last)
    return flight


def _add_truth(flight, rest, ramp, windows, t_flight0, t_flight1, first, last) -> None:
    truth = flight.truth
    imu = flight.log.imu[0]
    truth["imu_samples"] = int(len(imu))
    if any(rest):
        truth["rest"] = {
            "pre_s": float(rest[0]), "post_s": float(rest[1]), "gap_s": REST_GAP_S,
            "transition": (f"logging gap: no samples of any stream for {REST_GAP_S:g} s between "
                           "a rest and the flight (taxi, take-off and landing not logged); the "
                           "vehicle stands below the flight's first / last point, at the home "
                           "height, heading as the flight's first / last sample"),
            "log_start_s": float(imu.time[0]), "log_end_s": float(imu.time[-1]),
            "flight_window": [t_flight0, t_flight1],
        }
    truth["rest_windows"] = [[float(w.imu_t[0]), float(w.imu_t[-1])] for w in windows]
    truth["rest_gyro_bias"] = []
    for w in windows:
        bias = w.gbias + ramp[None, :] * (w.imu_t - t_flight0)[:, None]
        truth["rest_gyro_bias"].append({
            "window": [float(w.imu_t[0]), float(w.imu_t[-1])],
            **{f"gyro_bias_{a}": float(np.mean(bias[:, i])) for i, a in enumerate(_AX)},
            "unit": "rad/s",
            "start": [float(v) for v in bias[0]], "end": [float(v) for v in bias[-1]],
            **w.detail})
    if not windows:
        del truth["rest_windows"], truth["rest_gyro_bias"]
    if np.any(ramp != 0.0):
        t0, t1 = float(imu.time[0]), float(imu.time[-1])
        truth["gyro_bias_ramp"] = {
            "rate": [float(v) for v in ramp], "unit": "rad/s per s",
            "t_ref_s": t_flight0,
            "model": "gyro bias = parameters gyro_bias_* + rate * (t - t_ref_s) (+ the "
                     "bias_drift walk when on)",
            "bias_at_log_start": [float(v) for v in first + ramp * (t0 - t_flight0)],
            "bias_at_log_end": [float(v) for v in last + ramp * (t1 - t_flight0)],
        }


def logged_spans(truth: dict[str, Any]) -> list[tuple[float, float, bool]]:
    """``(t_start, t_end, at_rest)`` (s, log clock) of the logged parts of a flight with rest
    periods, in time order; empty for a flight without them (everything is logged)."""
    if not truth.get("rest_windows"):
        return []
    spans = [(float(a), float(b), True) for a, b in truth["rest_windows"]]
    f0, f1 = truth["rest"]["flight_window"]
    spans.append((float(f0), float(f1), False))
    return sorted(spans)


def housekeeping_times(truth: dict[str, Any], times: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    """The periodic housekeeping times (heartbeats, status; s) that fall in a logged part,
    within 1 s before it or inside it, and whether the vehicle is disarmed on the ground
    there (a rest window). Without rest periods: all of ``times``, never at rest."""
    times = np.asarray(times, dtype=np.float64)
    spans = logged_spans(truth)
    if not spans:
        return times, np.zeros(times.shape, dtype=bool)
    keep = np.zeros(times.shape, dtype=bool)
    rest = np.zeros(times.shape, dtype=bool)
    for a, b, at_rest in spans:
        inside = (times > a - 1.0) & (times <= b + 1e-9) & ~keep
        keep |= inside
        rest |= inside & at_rest
    return times[keep], rest[keep]
