"""A whole synthetic flight: true trajectory, corrupted sensors, a FlightLog and its truth.

:func:`simulate_flight` samples a profile at the IMU, GPS, attitude and airspeed
rates, corrupts each signal with the models of :mod:`fprlog.sim.sensors` and
:mod:`fprlog.sim.aiding`, and returns the :class:`~fprlog.flightlog.FlightLog`
a reader would return for it (SI units, boot-clock seconds) together with the
truth. Randomness: one ``numpy.random.SeedSequence(seed)`` spawns independent
streams for the profile details, sensor errors, IMU noise, GPS, attitude and
air-data noise, so changing one noise level leaves the others' draws unchanged; a
seventh child draws the rest periods (``rest_s``, :mod:`fprlog.sim.rest`), child 9
the hidden air-data errors (pitot scale and offset, vane biases and scales,
:func:`fprlog.sim.airdata.resolve_air_data`) and children 10 and 11 the compass's hidden
errors and noise (:mod:`fprlog.sim.compass`, only when one is fitted).

Air data (:mod:`fprlog.sim.airdata`): the air density, static pressure and
temperature are the ISA's (:mod:`fprlog.atmosphere`) at the aircraft's ellipsoid
height (the one its GPS reports; MSL taken as the ellipsoid); a fixed wing's pitot
logs the indicated
airspeed with hidden scale and offset errors, every vehicle a barometer.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fprlog import __version__
from fprlog.atmosphere import density_from_pressure_temperature, isa_pressure_temperature
from fprlog.flightlog import FlightLog, Stream
from fprlog.geodesy import earth_rate_ned, ned2geodetic
from fprlog.rotations import euler2dcm
from fprlog.sim.aiding import AirspeedNoise, AttitudeNoise, GpsNoise
from fprlog.sim.antenna import antenna_motion, lever_params, lever_truth, resolve_lever
from fprlog.sim.compass import (CompassErrors, attach_compass, own_engine_throttle,
                                resolve_compass)
from fprlog.sim.airdata import (AirDataErrors, PitotErrors, VaneErrors, air_data_truth,
                                ardupilot_airspeed_params, attach_air_data, resolve_air_data)
from fprlog.sim.profiles import make_profile
from fprlog.sim.rest import (GroundSite, extend_flight, flight_start_offset, resolve_ramp,
                             resolve_rest)
from fprlog.sim.sensors import PARAM_UNITS, ImuNoise, SensorErrors, corrupt_imu
from fprlog.sim.trajectory import Trajectory

__all__ = ["SimulatedFlight", "simulate_flight", "sensor_log", "add_imus", "WALL_EPOCH",
           "TRUTH_SCHEMA", "firmware_for", "DENSITY_MODEL"]

#: Unix time (s) of the autopilot's boot in every simulated log: 2024-01-01T00:00:00Z
WALL_EPOCH = 1704067200.0
#: schema tag of the truth JSON
TRUTH_SCHEMA = "fprlog.sim_truth/2"
#: the own engine's air density, static pressure and temperature (truth ``air_data``)
DENSITY_MODEL = "ISA (fprlog.atmosphere)"

_FIRMWARE = {"fixed_wing": "ArduPlane V4.5.7 (00000000)",
             "quadrotor": "ArduCopter V4.5.7 (00000000)"}


def firmware_for(vehicle: str) -> str:
    """The firmware string the simulated autopilot announces for ``vehicle``."""
    return _FIRMWARE[vehicle]


@dataclass
class SimulatedFlight:
    """A simulated flight.

    Attributes
    ----------
    log : FlightLog
        What a reader returns for the flight, in memory (before any file
        quantisation): streams ``imu``, ``gps``, ``attitude``,
        ``extra["barometer"]`` (pressure Pa, temperature degC), for fixed wings
        ``airspeed`` (indicated airspeed m/s, diff_pressure Pa, temperature degC;
        ``notes["airspeed_kind"] = "indicated"``) and, with vanes,
        ``extra["flow_angles"]`` (alpha, beta in rad), params, meta.
    truth : dict
        The truth file content (see ``docs/simulator.md``).
    trajectory : Trajectory
        The true motion at the IMU times (``time`` on the log's boot clock).
    errors : SensorErrors
        The sensor errors applied (initial values when there is bias drift).
    air_data : AirDataErrors
        The hidden pitot (and vane) errors applied.
    extras : dict
        Other true series writers use: ``att_rates`` (n_att, 3) rad/s, the
        estimator's bias-corrected body rates, and ``global_position`` (a
        Stream: lat, lon, height, vel_n, vel_e, vel_d, the EKF-like position
        estimate at the attitude rate).
    """

    log: FlightLog
    truth: dict[str, Any]
    trajectory: Trajectory
    errors: SensorErrors
    air_data: AirDataErrors = field(default_factory=lambda: AirDataErrors(PitotErrors(), None))
    extras: dict[str, Any] = field(default_factory=dict)


def _resolve_errors(errors, rng: np.random.Generator, ranges: str, scale: float) -> SensorErrors:
    if isinstance(errors, SensorErrors):
        return errors
    if errors == "random":
        return SensorErrors.random(rng, scale=scale, ranges=ranges)
    if errors == "none":
        return SensorErrors.none()
    if isinstance(errors, dict):
        return SensorErrors.from_params(errors)
    raise ValueError(f"errors must be 'random', 'none', a dict or SensorErrors, got {errors!r}")


def _resolve_noise(noise, drift: bool) -> tuple[ImuNoise, Any]:
    if isinstance(noise, ImuNoise):
        return noise, "custom"
    if isinstance(noise, str):
        if noise.strip().lower() != "mems":
            raise ValueError(f"noise must be a factor >= 0 or 'mems', got {noise!r}")
        return ImuNoise.mems(drift=drift), "mems"
    base = ImuNoise.study(float(noise))
    if drift:
        m = ImuNoise.mems(drift=True)
        base.gyro_bias_walk, base.accel_bias_walk = m.gyro_bias_walk, m.accel_bias_walk
    return base, float(noise)


def _uniform_times(duration: float, rate: float) -> np.ndarray:
    if not rate > 0:
        raise ValueError(f"rates must be > 0 Hz, got {rate}")
    n = int(np.floor(duration * rate + 1e-9)) + 1
    return np.arange(n) / rate


def simulate_flight(profile: str, *, seed: int, noise: float | str | ImuNoise = 1.0,
                    errors: str | dict | SensorErrors = "random", imu_rate: float | None = None,
                    gps_rate: float = 5.0, att_rate: float = 10.0,
                    airspeed_rate: float = 10.0, baro_rate: float = 10.0,
                    duration_s: float | None = None,
                    wind_ned=(0.0, 0.0, 0.0), error_ranges: str = "mems",
                    error_scale: float = 1.0, bias_drift: bool = False,
                    gps: GpsNoise | None = None, attitude_noise: AttitudeNoise | None = None,
                    airspeed_noise: AirspeedNoise | None = None, aux_noise: float = 1.0,
                    boot_time_s: float = 10.0, earth_rotation: bool = True,
                    rest_s: tuple[float, float] = (0.0, 0.0),
                    gyro_bias_ramp: float | tuple[float, float, float] = 0.0,
                    pitot: str | dict | PitotErrors = "random",
                    vanes: bool | str | dict | VaneErrors | None = False,
                    compass: bool | str | dict | CompassErrors | None = None,
                    imus: int = 1, gps_lever=None,
                    gps_lever_declared: bool = True) -> SimulatedFlight:
    """Simulate a flight of ``profile`` with known sensor errors.

    Parameters
    ----------
    profile : str
        ``m1``, ``m2``, ``m3``, ``plane``, ``copter`` or ``copter_cal`` (case-insensitive).
    seed : int
        Seeds everything (see the module docstring).
    noise : float, "mems" or ImuNoise
        IMU white noise: a factor K of the study's sigma_gyro = 0.07 rad/s and
        sigma_acc = 0.12 m/s^2, or the MEMS preset.
    errors : "random", "none", dict or SensorErrors
        IMU gains and biases; a dict maps parameter names to values.
    imu_rate : float, optional
        Hz; default the profile's (20 Hz for m1-m3, the study's ~1100
        samples per maneuver; 50 Hz for plane and copter).
    gps_rate, att_rate, airspeed_rate, baro_rate : float
        Hz.
    duration_s : float, optional
        Cut or extend the profile (s).
    wind_ned : sequence of 3 float
        Constant wind (m/s).
    error_ranges : {"mems", "study"}
        Ranges of the random errors (see :mod:`fprlog.sim.sensors`).
    error_scale : float
        Multiplies those ranges.
    bias_drift : bool
        Add a bias random walk (the MEMS preset's intensities).
    gps, attitude_noise, airspeed_noise : optional
        Error models of the aiding sensors (defaults of their classes);
        ``airspeed_noise`` holds the pitot's pressure noise (Pa) and the vanes' (rad).
    aux_noise : float
        Multiplies every aiding-sensor sigma (0 = noise-free GPS, attitude, air data; the
        hidden pitot and vane errors stay: ``pitot="none"``, ``vanes="none"`` remove them).
    boot_time_s : float
        Autopilot boot-clock time (s) at the log's first sample: the profile's start, or
        the start of the pre-flight rest.
    earth_rotation : bool
        The IMU senses the Earth's rotation, as a real one does: the gyro adds
        ``C_nb^T Omega`` and the accelerometer the Coriolis term
        ``C_nb^T (2 Omega x v_ned)``, ``Omega`` the Earth rate at the reference
        latitude in the Earth-fixed tangent frame in which the profile's motion is
        defined (:func:`fprlog.geodesy.earth_rate_ned`). False: the study's flat,
        non-rotating Earth (the IMU senses the profile's motion alone).
    rest_s : (float, float)
        Seconds of rest on the ground before and after the flight (default none): the
        vehicle stands still below the flight's first / last point at a fixed ground
        attitude, and a logging gap of :data:`fprlog.sim.rest.REST_GAP_S` (30 s, taxi and
        take-off not logged) separates each rest from the flight, whose samples are those
        of the same seed without rest (see :mod:`fprlog.sim.rest`). The truth gives
        ``rest_windows`` ([t_start, t_end] on the log clock) and ``rest_gyro_bias``.
    gyro_bias_ramp : float or (3,) float
        Linear gyro-bias change (rad/s per s, per axis) over the whole log, zero at the
        flight's first sample (where ``parameters`` hold); the truth gives
        ``gyro_bias_ramp``.
    pitot : "random", "none", dict or PitotErrors
        The fixed wing's airspeed sensor's hidden errors
        (:func:`fprlog.sim.airdata.resolve_air_data`): drawn per seed (pressure scale
        0.86-1.16, offset +-2 Pa), none, or some of ``pressure_scale``, ``offset_pa``,
        ``ratio_logged`` given (the others drawn).
    vanes : bool, "random", "none", dict or VaneErrors
        Fit angle-of-attack and sideslip vanes (fixed wings only; default none): True or
        ``"random"`` with hidden biases (+-1 deg) and scales (0.95-1.05), ``"none"``
        unbiased, or some of ``alpha_bias``, ``alpha_scale``, ``beta_bias``,
        ``beta_scale`` given.
    compass : None, bool, "random", "none", dict or CompassErrors
        Fit a magnetometer (default none: the log's compass fields, if its format has any,
        hold the error-free field as before): ``"random"`` / True with seeded hidden hard
        iron, soft iron and motor interference and a stale in-flight calibration, ``"none"``
        a perfect one (:func:`fprlog.sim.compass.resolve_compass`); the throttle is
        :func:`fprlog.sim.compass.own_engine_throttle`. The truth gives ``mag``.
    gps_lever : None or (3,) float
        The GPS antenna's position relative to the IMU (m, body axes; default none): the
        GPS measures the antenna's motion (:mod:`fprlog.sim.antenna`); the truth gives
        ``gps_lever_m``.
    gps_lever_declared : bool
        Whether the log's parameters declare that offset (``GPS_POS1_X|Y|Z``).

    imus : int
        IMU instances (1-3): each further one senses the same motion with its own hidden
        gains and biases (drawn like the first's, from a generator of its own, so the first
        IMU and everything else are as with ``imus=1``) and its own white noise; truth
        ``imu2``, ``imu3`` (:func:`add_imus`). Not with rest periods or a bias ramp.
    Returns
    -------
    SimulatedFlight

    Raises
    ------
    ValueError
        Unknown profile, errors or noise; non-positive rates; bad ``rest_s``,
        ``gyro_bias_ramp``, ``pitot``, ``vanes`` or ``compass``; vanes on a quadrotor.
    """
    rest = resolve_rest(rest_s)
    ramp = resolve_ramp(gyro_bias_ramp)
    mag_errors = resolve_compass(seed, compass)
    ss = np.random.SeedSequence(int(seed))
    r_prof, r_err, r_imu, r_gps, r_att, r_arsp = (np.random.default_rng(s) for s in ss.spawn(6))
    prof_seed = int(r_prof.integers(0, 2**31 - 1))
    prof = make_profile(profile, seed=prof_seed, duration_s=duration_s, wind_ned=wind_ned)
    air = resolve_air_data(seed, pitot, vanes)
    if air.vanes is not None and prof.vehicle != "fixed_wing":
        raise ValueError(f"vanes are fitted to fixed wings only, not to a {prof.vehicle}")
    err = _resolve_errors(errors, r_err, error_ranges, error_scale)
    imu_noise, noise_label = _resolve_noise(noise, bias_drift)
    gps = gps or GpsNoise()
    attitude_noise = attitude_noise or AttitudeNoise()
    airspeed_noise = airspeed_noise or AirspeedNoise()
    if not aux_noise >= 0:
        raise ValueError(f"aux_noise must be >= 0, got {aux_noise}")
    imu_rate = float(imu_rate or prof.default_imu_rate)
    dur = prof.duration_s

    t_imu = _uniform_times(dur, imu_rate)
    traj = prof.evaluate(t_imu)
    gyro_true, accel_true = traj.gyro, traj.accel
    if earth_rotation:
        gyro_true, accel_true = _rotating_earth_imu(traj, prof.ref[0])
    gyro, accel, gdrift, adrift = corrupt_imu(err, imu_noise, t_imu, gyro_true, accel_true, r_imu)

    t_gps = _uniform_times(dur, gps_rate)
    tr_gps = prof.evaluate(t_gps - gps.latency)
    lever = resolve_lever(gps_lever)
    pos_g, vel_g = gps.sample(r_gps, t_gps, *antenna_motion(tr_gps.pos_ned, tr_gps.vel_ned,
                                                            tr_gps.euler, tr_gps.gyro, lever),
                              aux_noise)
    lat0, lon0, h0 = prof.ref
    lat, lon, h = ned2geodetic(pos_g[:, 0], pos_g[:, 1], pos_g[:, 2], lat0, lon0, h0)

    t_att = _uniform_times(dur, att_rate)
    tr_att = prof.evaluate(t_att)
    euler = attitude_noise.sample(r_att, t_att, tr_att.euler, aux_noise)
    att_rates = tr_att.gyro + aux_noise * attitude_noise.rate_white * r_att.standard_normal((len(t_att), 3))
    glat, glon, gh = ned2geodetic(tr_att.pos_ned[:, 0], tr_att.pos_ned[:, 1], tr_att.pos_ned[:, 2],
                                  lat0, lon0, h0)

    b = flight_start_offset(boot_time_s, rest)
    log = sensor_log(t_imu + b, gyro, accel, imu_rate, t_gps + b, (lat, lon, h), vel_g,
                     gps.accuracy(aux_noise), t_att + b, euler)
    more_imus = add_imus(log, imus, seed, errors, error_ranges, error_scale, imu_noise,
                         (t_imu + b, gyro_true, accel_true), rest_or_ramp=any(rest) or
                         bool(np.any(ramp != 0.0)))
    t_baro = _uniform_times(dur, baro_rate)
    p_baro, temp_baro = isa_pressure_temperature(_height(prof.evaluate(t_baro).pos_ned, prof.ref))
    as_true = None
    if prof.vehicle == "fixed_wing":
        t_as = _uniform_times(dur, airspeed_rate)
        tr_as = prof.evaluate(t_as)
        p_as, temp_as = isa_pressure_temperature(_height(tr_as.pos_ned, prof.ref))
        as_true = (t_as + b, tr_as.airspeed, density_from_pressure_temperature(p_as, temp_as),
                   temp_as, tr_as.alpha, tr_as.beta)
    attach_air_data(log, air, airspeed_noise, aux_noise, r_arsp,
                    barometer=(t_baro + b, p_baro, temp_baro), airspeed=as_true)
    log.params = {**calibration_params(), "AHRS_EKF_TYPE": 3.0,
                  "ARSPD_TYPE": 2.0 if log.airspeed is not None else 0.0,
                  **(ardupilot_airspeed_params(air.pitot) if log.airspeed is not None else {}),
                  **lever_params(lever, gps_lever_declared)}
    log.meta = {"vehicle_type": prof.vehicle, "autopilot": "ardupilot",
                "firmware": firmware_for(prof.vehicle), "system_id": 1,
                "start_wall_time": WALL_EPOCH, "simulated": True}
    gpos = Stream("global_position", t_att + b,
                  {"lat": glat, "lon": glon, "height": gh, "vel_n": tr_att.vel_ned[:, 0],
                   "vel_e": tr_att.vel_ned[:, 1], "vel_d": tr_att.vel_ned[:, 2]}, source="sim")
    truth = _truth(prof, seed, err, imu_noise, noise_label, bias_drift, gdrift, adrift,
                   earth_rotation,
                   {"imu": imu_rate, "gps": float(gps_rate), "attitude": float(att_rate),
                    "airspeed": float(airspeed_rate) if log.airspeed is not None else None,
                    "barometer": float(baro_rate)},
                   gps, attitude_noise, airspeed_noise, aux_noise, b, len(t_imu))
    truth.update(more_imus)
    truth["air_data"] = air_data_truth(
        air, noise_pa=aux_noise * airspeed_noise.pressure_sigma if log.airspeed is not None
        else None, density_model=DENSITY_MODEL, wind_ned=prof.wind_ned)
    truth.update(lever_truth(lever, gps_lever_declared))
    flight = SimulatedFlight(log=log, truth=truth, trajectory=traj.shifted(b), errors=err,
                             air_data=air,
                             extras={"att_rates": att_rates, "global_position": gpos})
    if any(rest) or np.any(ramp != 0.0):
        down = prof.ref[2] - prof.home_height
        sites = []
        for k in (0, -1):
            pos = np.array([traj.pos_ned[k, 0], traj.pos_ned[k, 1], down])
            p_gnd, temp_gnd = isa_pressure_temperature(_height(pos[None, :], prof.ref))
            sites.append(GroundSite(pos_ned=pos, lat_deg=prof.ref[0], gravity=prof.gravity,
                                    heading=float(traj.euler[k, 2]),
                                    pressure_pa=float(p_gnd[0]), temperature_k=float(temp_gnd[0])))
        sites = tuple(sites)
        extend_flight(flight, rest=rest, ramp=ramp, seed_seq=ss.spawn(1)[0], sites=sites,
                      boot_time_s=float(boot_time_s), err=err, imu_noise=imu_noise,
                      gdrift_end=gdrift[-1], adrift_end=adrift[-1], gps=gps,
                      attitude_noise=attitude_noise, airspeed_noise=airspeed_noise,
                      aux_noise=aux_noise, air_data=air,
                      rates={"imu": imu_rate, "gps": float(gps_rate), "attitude": float(att_rate),
                             "airspeed": float(airspeed_rate) if log.airspeed is not None
                             else None, "barometer": float(baro_rate)},
                      ref=prof.ref, wind=np.asarray(prof.wind_ned, dtype=np.float64),
                      earth_rotation=earth_rotation, inertial_traj_gyro=False,
                      gps_lever=lever)
    if mag_errors is not None:
        thr = own_engine_throttle(traj.accel, traj.airspeed, prof.vehicle, prof.gravity)
        flight.truth["mag"] = attach_compass(
            flight.log, mag_errors, seed, euler=flight.trajectory.euler, t_flight=t_imu + b,
            throttle_flight=thr, reference=prof.ref)
        flight.truth["mag"]["throttle_model"] = ("own engine: fprlog.sim.compass."
                                                 "own_engine_throttle (specific force, airspeed)")
    return flight


def add_imus(log: FlightLog, n: int, seed: int, errors, error_ranges: str, error_scale: float,
             noise: ImuNoise, true_imu: tuple[np.ndarray, np.ndarray, np.ndarray], *,
             rest_or_ramp: bool = False) -> dict[str, Any]:
    """IMU instances 1..n-1 appended to ``log.imu``: the true rates and specific forces
    ``true_imu`` (time s, rad/s, m/s^2) corrupted by each instance's own hidden errors
    (``SensorErrors.random`` from ``SeedSequence([seed, 32, k])``, or none with
    ``errors="none"``; any other ``errors`` is the first IMU's only) and white noise.

    Returns the truth entries ``imu2``, ``imu3``: ``instance``, ``message`` (what the
    writers log it as) and ``parameters`` (as the truth's top-level ``parameters``).

    Raises
    ------
    ValueError
        ``n`` outside 1-3, or further IMUs with rest periods or a bias ramp.
    """
    if not 1 <= int(n) <= 3:
        raise ValueError(f"imus must be 1, 2 or 3, got {n}")
    if n > 1 and rest_or_ramp:
        raise ValueError("further IMUs are not simulated with rest periods or a bias ramp")
    t, gyro_true, accel_true = true_imu
    out: dict[str, Any] = {}
    for k in range(1, int(n)):
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), 32, k]))
        err = (SensorErrors.none() if isinstance(errors, str) and errors == "none"
               else SensorErrors.random(rng, error_scale, error_ranges))
        gyro, accel, _, _ = corrupt_imu(err, noise, t - t[0], gyro_true, accel_true, rng)
        cols = {f"{kind}_{a}": v[:, i] for kind, v in (("gyro", gyro), ("accel", accel))
                for i, a in enumerate("xyz")}
        log.imu.append(Stream("imu", t, cols, source=f"sim imu{k}", instance=k,
                              notes=dict(log.imu[0].notes)))
        out[f"imu{k + 1}"] = {"instance": k, "message": f"SCALED_IMU{k + 1} (tlog), IMU I={k} "
                                                        f"(DataFlash), sensor_gyro[{k}] + "
                                                        f"sensor_accel[{k}] (ULog)",
                              "parameters": {p: {"value": v, "unit": PARAM_UNITS[p]}
                                             for p, v in err.as_params().items()}}
    return out


def sensor_log(t_imu: np.ndarray, gyro: np.ndarray, accel: np.ndarray, imu_rate: float,
               t_gps: np.ndarray, lat_lon_height: tuple[np.ndarray, np.ndarray, np.ndarray],
               vel_gps: np.ndarray, accuracy: tuple[float, float, float], t_att: np.ndarray,
               euler: np.ndarray) -> FlightLog:
    """The FlightLog of a simulated flight's sensors, as a reader returns it (SI units).

    Parameters
    ----------
    t_imu, t_gps, t_att : ndarray
        Boot-clock times (s) of the IMU, GPS and attitude samples.
    gyro, accel : ndarray (n, 3)
        Measured body rates (rad/s) and specific force (m/s^2).
    imu_rate : float
        Hz, noted on the IMU stream.
    lat_lon_height : (ndarray, ndarray, ndarray)
        GPS latitude, longitude (deg) and ellipsoid height (m).
    vel_gps : ndarray (m, 3)
        GPS NED velocity (m/s).
    accuracy : (float, float, float)
        The receiver's horizontal, vertical (m) and speed (m/s) accuracy.
    euler : ndarray (k, 3)
        Logged roll, pitch, yaw (rad).
    """
    lat, lon, h = lat_lon_height
    ng = t_gps.shape[0]
    h_acc, v_acc, s_acc = accuracy
    imu_cols = {"gyro_x": gyro[:, 0], "gyro_y": gyro[:, 1], "gyro_z": gyro[:, 2],
                "accel_x": accel[:, 0], "accel_y": accel[:, 1], "accel_z": accel[:, 2]}
    gps_cols = {"lat": lat, "lon": lon, "height": h, "vel_n": vel_gps[:, 0],
                "vel_e": vel_gps[:, 1], "vel_d": vel_gps[:, 2], "fix_type": np.full(ng, 3),
                "satellites": np.full(ng, 14), "h_acc": np.full(ng, h_acc),
                "v_acc": np.full(ng, v_acc), "s_acc": np.full(ng, s_acc)}
    log = FlightLog(path="<simulated>", format="sim")
    log.imu.append(Stream("imu", t_imu, imu_cols, source="sim", notes={"rate_hz": imu_rate}))
    log.gps.append(Stream("gps", t_gps, gps_cols, source="sim",
                          notes={"height_datum": "ellipsoid"}))
    log.attitude = Stream("attitude", t_att, {"roll": euler[:, 0], "pitch": euler[:, 1],
                                              "yaw": euler[:, 2]}, source="sim")
    return log


def calibration_params() -> dict[str, float]:
    """ArduPilot's IMU calibration parameters as in effect in the simulated log: none.

    INS_GYROFFS_* = 0 (rad/s), INS_ACCOFFS_* = 0 (m/s^2), INS_ACCSCAL_* = 1: the
    logged IMU is the raw sensor, so the truth errors are the whole error.
    """
    p: dict[str, float] = {}
    for ax in "XYZ":
        p[f"INS_GYROFFS_{ax}"] = 0.0
        p[f"INS_ACCOFFS_{ax}"] = 0.0
        p[f"INS_ACCSCAL_{ax}"] = 1.0
    return p


def _height(pos_ned: np.ndarray, ref: tuple[float, float, float]) -> np.ndarray:
    """Ellipsoid height (m, taken as the ISA's height above MSL) of NED positions (n, 3) m
    about ``ref`` (lat deg, lon deg, h m): the height the GPS reports for them."""
    return ned2geodetic(pos_ned[:, 0], pos_ned[:, 1], pos_ned[:, 2], *ref)[2]


def _rotating_earth_imu(traj: Trajectory, lat_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """The IMU signals (rad/s, m/s^2) of ``traj`` on the rotating Earth at ``lat_deg``.

    ``omega_ib = omega_eb + C_nb^T Omega`` and ``f = C_nb^T (a - g + 2 Omega x v)``
    for motion ``v, a`` given in the Earth-fixed tangent frame (Titterton & Weston
    2004, sec. 3.4.2); the centrifugal part is left inside the (normal) gravity.
    """
    omega = earth_rate_ned(lat_deg)
    c_nb = euler2dcm(traj.euler)
    gyro = traj.gyro + np.einsum("nji,j->ni", c_nb, omega)
    accel = traj.accel + np.einsum("nji,nj->ni", c_nb, 2.0 * np.cross(omega, traj.vel_ned))
    return gyro, accel


def _truth(prof, seed, err, imu_noise, noise_label, bias_drift, gdrift, adrift, earth_rotation,
           rates, gps,
           att_noise, as_noise, aux_noise, boot, n_imu) -> dict[str, Any]:
    params = {k: {"value": v, "unit": PARAM_UNITS[k]} for k, v in err.as_params().items()}
    truth: dict[str, Any] = {
        "schema": TRUTH_SCHEMA,
        "generator": f"fprlog {__version__} simulator",
        "profile": prof.name,
        "vehicle": prof.vehicle,
        "seed": int(seed),
        "duration_s": prof.duration_s,
        "boot_time_s": boot,
        "imu_samples": int(n_imu),
        "sensor_model": "measured = gain * true + bias (+ noise), per axis",
        "parameters": params,
        "imu_noise": {"factor": noise_label, **imu_noise.as_dict()},
        "bias_drift": bool(bias_drift),
        "rates_hz": rates,
        "gps_noise": gps.as_dict(),
        "attitude_noise": att_noise.as_dict(),
        "airspeed_noise": as_noise.as_dict() if rates["airspeed"] else None,
        "aux_noise_factor": float(aux_noise),
        "reference": {"lat_deg": prof.ref[0], "lon_deg": prof.ref[1], "height_m": prof.ref[2],
                      "height_datum": "WGS-84 ellipsoid (the simulator takes MSL = ellipsoid)"},
        "home_height_m": prof.home_height,
        "gravity_mps2": prof.gravity,
        "wind_ned_mps": [float(v) for v in prof.wind_ned],
        "frames": "NED navigation frame, body forward-right-down, ZYX Euler angles",
        "earth_model": ("rotating Earth (the IMU senses the Earth rate and Coriolis at the "
                        "reference latitude), constant gravity in the tangent frame"
                        if earth_rotation else "flat, non-rotating earth, constant gravity")
                       + "; GPS via exact WGS-84 NED->geodetic about the reference",
        "earth_rotation": bool(earth_rotation),
    }
    if bias_drift:
        truth["bias_drift_final"] = {
            **{f"gyro_bias_{a}": float(gdrift[-1, i]) for i, a in enumerate("xyz")},
            **{f"accel_bias_{a}": float(adrift[-1, i]) for i, a in enumerate("xyz")}}
    return truth
