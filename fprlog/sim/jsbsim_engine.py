"""An independent physics engine: flights flown by JSBSim, logged like the own simulator's.

:func:`simulate_jsbsim_flight` flies a JSBSim aircraft model (full 6-DoF
nonlinear aerodynamics and propulsion, rotating WGS-84 Earth, J2 gravity,
Dryden turbulence) through a seeded manoeuvre schedule with the small PID
autopilot of :mod:`fprlog.sim.autopilot`, samples what a strapdown IMU at the
centre of gravity measures, corrupts it with the sensor errors and noise of
:mod:`fprlog.sim.sensors`, derives GPS, attitude and airspeed with the models
of :mod:`fprlog.sim.aiding`, and returns the same
:class:`~fprlog.sim.flight.SimulatedFlight` as
:func:`fprlog.sim.flight.simulate_flight`, so the log writers write it unchanged.

Truth IMU (body axes forward-right-down, SI units):

* gyro = JSBSim's inertial body rates ``velocities/{pi,qi,ri}-rad_sec`` (rad/s;
  ``velocities/p-rad_sec`` is the rate relative to the rotating Earth and
  misses the Earth rate, 7.29e-5 rad/s);
* specific force = ``forces/fb{x,y,z}-total-lbs / inertia/mass-slugs`` (ft/s^2,
  times 0.3048 -> m/s^2): every non-gravitational force of the same integration
  step (``accelerations/N*`` lag the forces by one step).

Air data (:mod:`fprlog.sim.airdata`) come from JSBSim's own atmosphere, not fprlog's
ISA: the pitot sees the true airspeed ``velocities/vtrue-kts`` in air of density
``atmosphere/rho-slugs_ft3``, the barometer reads ``atmosphere/P-psf`` and
``atmosphere/T-R``; on the ground (rest periods) the pressure is carried down from
the flight's first / last sample by the hydrostatic equation through JSBSim's
temperature profile (``FGAtmosphere.get_temperature``).

Units are converted once here: ft -> m (0.3048 exactly), kt -> m/s (1852/3600), slug/ft^3
-> kg/m^3, lbf/ft^2 -> Pa, degR -> K (5/9).
``jsbsim`` is imported when a flight is simulated, never at module import, and
nothing in the estimation path imports this module.

Randomness: ``numpy.random.SeedSequence(seed)`` spawns the streams, children 0-5
in the roles of :func:`~fprlog.sim.flight.simulate_flight` (schedule, sensor
errors, IMU noise, GPS, attitude, air-data noise: the same seed draws the same sensor
errors in both engines), child 6 draws the wind, child 7 seeds JSBSim's own
generator (``simulation/randomseed``, used by its turbulence), child 8 the rest
periods (``rest_s``, :mod:`fprlog.sim.rest`), child 9 the hidden air-data errors,
as in the own engine (:func:`fprlog.sim.airdata.resolve_air_data`), and children 10 and 11
the compass's hidden errors and noise (:mod:`fprlog.sim.compass`). Same seed and
arguments -> the same flight, bit for bit.
"""

from __future__ import annotations

import logging
import math
import os
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Iterator

import numpy as np

from fprlog.atmosphere import R_AIR_JPKGK
from fprlog.flightlog import Stream
from fprlog.geodesy import geodetic2ned, ned2geodetic, normal_gravity
from fprlog.rotations import euler2dcm, wrap_pi
from fprlog.sim.aiding import AirspeedNoise, AttitudeNoise, GpsNoise
from fprlog.sim.antenna import antenna_motion, lever_params, lever_truth, resolve_lever
from fprlog.sim.compass import CompassErrors, attach_compass, resolve_compass
from fprlog.sim.airdata import (PitotErrors, VaneErrors, air_data_truth,
                                ardupilot_airspeed_params, attach_air_data, resolve_air_data)
from fprlog.sim.autopilot import (AirState, Controls, FixedWingAutopilot, Manoeuvre,
                                  MultirotorAutopilot, make_schedule)
from fprlog.sim.flight import (TRUTH_SCHEMA, WALL_EPOCH, SimulatedFlight, _resolve_errors,
                               _resolve_noise, _uniform_times, add_imus, calibration_params,
                               firmware_for, sensor_log)
from fprlog.sim.profiles import SITL_REF
from fprlog.sim.rest import (GroundSite, extend_flight, flight_start_offset, resolve_ramp,
                             resolve_rest)
from fprlog.sim.sensors import PARAM_UNITS, ImuNoise, SensorErrors, corrupt_imu
from fprlog.sim.trajectory import Trajectory

__all__ = ["simulate_jsbsim_flight", "AIRCRAFT", "TURBULENCE", "JsbsimUnavailable",
           "jsbsim_version", "INSTALL_HINT", "DENSITY_MODEL"]

_logger = logging.getLogger(__name__)

FT = 0.3048
KT = 1852.0 / 3600.0
_LBF = 4.4482216152605                 # N
_SLUG = _LBF / FT                      # kg (1 lbf s^2 / ft)
SLUG_FT3 = _SLUG / FT**3               # slug/ft^3 -> kg/m^3
PSF = _LBF / FT**2                     # lbf/ft^2 -> Pa
RANKINE = 5.0 / 9.0                    # degR -> K
_G0 = 9.80665                          # standard gravity of the hydrostatic equation, m/s^2
#: the JSBSim engine's air density, static pressure and temperature (truth ``air_data``)
DENSITY_MODEL = "JSBSim atmosphere"
#: the one-line hint shown when JSBSim is not installed
INSTALL_HINT = ("JSBSim is not installed: pip install -e '.[jsbsim]' in fprlog's folder "
                "(or pip install jsbsim)")


@dataclass(frozen=True)
class _Aircraft:
    vehicle: str
    cruise: float            # fixed wing: TAS set point, m/s
    speed_range: tuple[float, float]
    agl: float               # flying height above the home, m
    doublet_scale: float = 1.0
    climb_scale: float = 1.0  # multiplies the scheduled climb and descent rates


#: aircraft the engine can fly, with their vehicle class
AIRCRAFT: dict[str, _Aircraft] = {
    "c172p": _Aircraft("fixed_wing", 50.0, (40.0, 57.0), 400.0),
    "c172x": _Aircraft("fixed_wing", 50.0, (40.0, 57.0), 400.0),
    "J3Cub": _Aircraft("fixed_wing", 32.0, (27.0, 38.0), 500.0, 1.3, 0.6),
    "F450": _Aircraft("quadrotor", 0.0, (0.0, 8.0), 60.0),
}

#: turbulence level -> (JSBSim turb-type, MIL-F-8785C severity index, wind at 20 ft, m/s)
TURBULENCE: dict[str, tuple[int, int, float]] = {
    "none": (0, 0, 0.0),
    "light": (3, 3, 15.0 * KT),       # ttMilspec (Dryden); 15 kt at 20 ft: light
    "moderate": (3, 4, 30.0 * KT),    # 30 kt at 20 ft: moderate
}


class JsbsimUnavailable(ImportError):
    """The ``jsbsim`` package is not installed (message: :data:`INSTALL_HINT`)."""


def _import_jsbsim():
    try:
        import jsbsim  # noqa: PLC0415 - optional dependency, imported lazily
    except ImportError as exc:
        raise JsbsimUnavailable(INSTALL_HINT) from exc
    return jsbsim


def jsbsim_version() -> str:
    """The installed JSBSim's version (raises :class:`JsbsimUnavailable` without it)."""
    return str(_import_jsbsim().__version__)


@contextmanager
def _quiet_fds() -> Iterator[None]:
    """Send the C++ library's stdout/stderr chatter (model-loading warnings) to /dev/null."""
    saved = []
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
    except OSError:
        yield
        return
    try:
        for fd in (1, 2):
            try:
                saved.append((fd, os.dup(fd)))
                os.dup2(devnull, fd)
            except OSError:
                pass
        yield
    finally:
        for fd, copy in saved:
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)


# recorded at the IMU rate: (name, JSBSim property, factor to SI)
_RECORD = (
    ("lat", "position/lat-geod-deg", 1.0), ("lon", "position/long-gc-deg", 1.0),
    ("h", "position/geod-alt-ft", FT),
    ("vn", "velocities/v-north-fps", FT), ("ve", "velocities/v-east-fps", FT),
    ("vd", "velocities/v-down-fps", FT),
    ("phi", "attitude/phi-rad", 1.0), ("theta", "attitude/theta-rad", 1.0),
    ("psi", "attitude/psi-rad", 1.0),
    ("pi", "velocities/pi-rad_sec", 1.0), ("qi", "velocities/qi-rad_sec", 1.0),
    ("ri", "velocities/ri-rad_sec", 1.0),
    ("p", "velocities/p-rad_sec", 1.0), ("q", "velocities/q-rad_sec", 1.0),
    ("r", "velocities/r-rad_sec", 1.0),
    ("fx", "forces/fbx-total-lbs", 1.0), ("fy", "forces/fby-total-lbs", 1.0),
    ("fz", "forces/fbz-total-lbs", 1.0), ("mass", "inertia/mass-slugs", 1.0),
    ("u", "velocities/u-fps", FT), ("v", "velocities/v-fps", FT), ("w", "velocities/w-fps", FT),
    ("tas", "velocities/vtrue-kts", KT), ("alpha", "aero/alpha-rad", 1.0),
    ("beta", "aero/beta-rad", 1.0),
    ("wn", "atmosphere/total-wind-north-fps", FT), ("we", "atmosphere/total-wind-east-fps", FT),
    ("wd", "atmosphere/total-wind-down-fps", FT),
    ("rho", "atmosphere/rho-slugs_ft3", SLUG_FT3), ("p_static", "atmosphere/P-psf", PSF),
    ("temp", "atmosphere/T-R", RANKINE),
    ("time", "simulation/sim-time-sec", 1.0),
    ("throttle", "fcs/throttle-cmd-norm", 1.0),
)


#: JSBSim integrators (3 = Adams-Bashforth 2). JSBSim's default for the rotational rate and
#: attitude is rectangular Euler, whose attitude drifts from the integral of its own reported
#: rates by ~0.01 deg per 20 s at 500 Hz; AB2 brings that to ~4e-4 deg.
_INTEGRATORS = {"simulation/integrator/rate/rotational": 3,
                "simulation/integrator/position/rotational": 3}


def _interp(t: np.ndarray, tr: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Linear interpolation of the columns of ``y`` (n, ...) sampled at ``tr`` onto ``t``."""
    if y.ndim == 1:
        return np.interp(t, tr, y)
    return np.column_stack([np.interp(t, tr, y[:, i]) for i in range(y.shape[1])])


def _euler_interp(t: np.ndarray, tr: np.ndarray, euler: np.ndarray) -> np.ndarray:
    e = euler.copy()
    e[:, 2] = np.unwrap(e[:, 2])
    out = _interp(t, tr, e)
    out[:, 2] = wrap_pi(out[:, 2])
    return out


class _Fdm:
    """A configured JSBSim FGFDMExec with cached property nodes."""

    def __init__(self, jsbsim, aircraft: str, dt: float, seed: int) -> None:
        jsbsim.FGJSBBase().debug_lvl = 0
        with _quiet_fds():
            self.fdm = jsbsim.FGFDMExec(None)
            self.fdm.set_debug_level(0)
            # some aircraft files (c172x) carry an <output> directive whose CSV JSBSim
            # opens at load time: keep it out of the user's folder, and switch it off
            self._output_dir = tempfile.TemporaryDirectory(prefix="fprlog_jsbsim_")
            self.fdm.set_output_path(self._output_dir.name)
            if not self.fdm.load_model(aircraft):
                raise ValueError(f"JSBSim could not load aircraft {aircraft!r}")
            self.fdm.disable_output()
        self.fdm.set_dt(dt)
        self.fdm["simulation/randomseed"] = int(seed)
        for _p, _v in _INTEGRATORS.items():
            self.fdm[_p] = _v
        pm = self.fdm.get_property_manager()
        self._nodes = [pm.get_node(p) for _, p, _ in _RECORD]
        self._factors = np.array([f for _, _, f in _RECORD])

    def __getitem__(self, name: str) -> float:
        return float(self.fdm[name])

    def __setitem__(self, name: str, value: float) -> None:
        self.fdm[name] = value

    def record(self) -> list[float]:
        return [n.get_double_value() for n in self._nodes]

    def air_state(self) -> AirState:
        f = self.fdm
        return AirState(phi=f["attitude/phi-rad"], theta=f["attitude/theta-rad"],
                        psi=f["attitude/psi-rad"], p=f["velocities/p-rad_sec"],
                        q=f["velocities/q-rad_sec"], r=f["velocities/r-rad_sec"],
                        alt=f["position/geod-alt-ft"] * FT,
                        climb=-f["velocities/v-down-fps"] * FT,
                        tas=f["velocities/vtrue-kts"] * KT, beta=f["aero/beta-rad"],
                        vel_ned=(f["velocities/v-north-fps"] * FT, f["velocities/v-east-fps"] * FT,
                                 f["velocities/v-down-fps"] * FT))


def _set_controls_fixed_wing(fdm: _Fdm, c: Controls) -> None:
    fdm["fcs/aileron-cmd-norm"] = c.aileron
    fdm["fcs/elevator-cmd-norm"] = c.elevator
    fdm["fcs/rudder-cmd-norm"] = c.rudder
    fdm["fcs/throttle-cmd-norm"] = c.throttle


def _set_controls_copter(fdm: _Fdm, c: Controls) -> None:
    # F450 FCS: refRoll_rps = 0.75 aileron-cmd-norm, ... (rate loops engaged by fcs/ScasEngage);
    # its yaw-rate loop reads sensor/imu/gyroZ_rps, from a sensor file the wheel does not ship:
    # feed it the true yaw rate at the autopilot rate
    fdm["sensor/imu/gyroZ_rps"] = fdm["velocities/ri-rad_sec"]
    fdm["fcs/aileron-cmd-norm"] = max(-1.0, min(1.0, c.aileron / 0.75))
    fdm["fcs/elevator-cmd-norm"] = max(-1.0, min(1.0, c.elevator / 0.75))
    fdm["fcs/rudder-cmd-norm"] = max(-1.0, min(1.0, c.rudder / 0.75))
    fdm["fcs/throttle-cmd-norm"] = c.throttle


def _initial_conditions(fdm: _Fdm, spec: _Aircraft, home, psi0: float, speed: float) -> None:
    """Start ``spec.agl`` above ``home`` (lat deg, lon deg, height m), heading ``psi0`` (rad),
    true airspeed ``speed`` (m/s)."""
    lat, lon, h_home = home
    fdm["ic/lat-geod-deg"] = lat
    fdm["ic/long-gc-deg"] = lon
    fdm["ic/terrain-elevation-ft"] = h_home / FT
    fdm["ic/h-sl-ft"] = (h_home + spec.agl) / FT
    fdm["ic/psi-true-deg"] = math.degrees(psi0)
    fdm["ic/vt-kts"] = speed / KT


def _start_fixed_wing(fdm: _Fdm, spec: _Aircraft, home, psi0: float, wind) -> Controls:
    _initial_conditions(fdm, spec, home, psi0, spec.cruise)
    fdm["ic/gamma-deg"] = 0.0
    fdm["propulsion/set-running"] = -1
    with _quiet_fds():
        fdm.fdm.run_ic()
    fdm["fcs/mixture-cmd-norm"] = 1.0
    fdm["fcs/throttle-cmd-norm"] = 0.65
    with _quiet_fds():
        try:
            fdm["simulation/do_simple_trim"] = 1
        except Exception as exc:  # noqa: BLE001 - JSBSim raises a generic TrimFailure
            _logger.debug("JSBSim trim failed (%s); the autopilot settles the aircraft", exc)
    trim = Controls(aileron=fdm["fcs/aileron-cmd-norm"],
                    elevator=fdm["fcs/elevator-cmd-norm"] + fdm["fcs/pitch-trim-cmd-norm"],
                    rudder=fdm["fcs/rudder-cmd-norm"], throttle=fdm["fcs/throttle-cmd-norm"])
    fdm["fcs/pitch-trim-cmd-norm"] = 0.0
    fdm["fcs/elevator-cmd-norm"] = trim.elevator
    _set_wind(fdm, wind)
    return trim


def _start_copter(fdm: _Fdm, spec: _Aircraft, home, psi0: float, wind) -> float:
    _initial_conditions(fdm, spec, home, psi0, 0.0)
    fdm["propulsion/set-running"] = -1
    with _quiet_fds():
        fdm.fdm.run_ic()
    fdm["fcs/ScasEngage"] = 1.0
    _set_wind(fdm, wind)
    return 0.42


def _set_wind(fdm: _Fdm, wind) -> None:
    fdm["atmosphere/wind-north-fps"] = float(wind[0]) / FT
    fdm["atmosphere/wind-east-fps"] = float(wind[1]) / FT
    fdm["atmosphere/wind-down-fps"] = float(wind[2]) / FT


def _set_turbulence(fdm: _Fdm, level: str) -> None:
    ttype, sev, w20 = TURBULENCE[level]
    fdm["atmosphere/turb-type"] = ttype
    fdm["atmosphere/turbulence/milspec/severity"] = sev
    fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = w20 / FT


def _resolve_wind(wind_ned, rng: np.random.Generator, vehicle: str) -> np.ndarray:
    # the draw happens whether or not it is used, so the other streams never shift
    speed = rng.uniform(2.0, 7.0) if vehicle == "fixed_wing" else rng.uniform(1.0, 4.0)
    direction = rng.uniform(0.0, 2.0 * np.pi)
    if wind_ned is None:
        return np.array([speed * np.cos(direction), speed * np.sin(direction), 0.0])
    w = np.asarray(wind_ned, dtype=np.float64).reshape(-1)
    if w.shape != (3,) or not np.all(np.isfinite(w)):
        raise ValueError(f"wind_ned must be 3 finite values (m/s), got {wind_ned!r}")
    return w


def _ground_air(fdm: _Fdm, p_air: float, h_air: float, h_ground: float) -> tuple[float, float]:
    """Static pressure (Pa) and temperature (K) of JSBSim's atmosphere at ``h_ground`` (m),
    from the pressure ``p_air`` (Pa) at ``h_air`` (m): ``dp / p = -g0 dh / (R T(h))``
    integrated (trapezoid, 64 steps) through JSBSim's temperature ``T(h)``."""
    atm = fdm.fdm.get_atmosphere()
    hs = np.linspace(float(h_ground), float(h_air), 65)
    temp = np.array([atm.get_temperature(h / FT) for h in hs]) * RANKINE
    inv = 1.0 / temp
    integral = float(np.sum(0.5 * (inv[1:] + inv[:-1]) * np.diff(hs)))
    return float(p_air * math.exp(_G0 * integral / R_AIR_JPKGK)), float(temp[0])


def simulate_jsbsim_flight(aircraft: str = "c172p", *, seed: int, duration_s: float = 180.0,
                           turbulence: str = "light", wind_ned=None, imu_rate: float = 50.0,
                           gps_rate: float = 5.0, att_rate: float = 10.0,
                           airspeed_rate: float = 10.0, baro_rate: float = 10.0,
                           noise: float | str | ImuNoise = "mems",
                           errors: str | dict | SensorErrors = "random",
                           error_ranges: str = "mems", error_scale: float = 1.0,
                           bias_drift: bool = False, gps: GpsNoise | None = None,
                           attitude_noise: AttitudeNoise | None = None,
                           airspeed_noise: AirspeedNoise | None = None, aux_noise: float = 1.0,
                           boot_time_s: float = 10.0, sim_rate_min: float = 500.0,
                           home: tuple[float, float, float] = SITL_REF,
                           schedule: list[Manoeuvre] | None = None,
                           rest_s: tuple[float, float] = (0.0, 0.0),
                           gyro_bias_ramp: float | tuple[float, float, float] = 0.0,
                           pitot: str | dict | PitotErrors = "random",
                           vanes: bool | str | dict | VaneErrors | None = False,
                           compass: bool | str | dict | CompassErrors | None = None,
                           imus: int = 1, gps_lever=None,
                           gps_lever_declared: bool = True) -> SimulatedFlight:
    """Fly ``aircraft`` in JSBSim through a seeded manoeuvre schedule; return the logged flight.

    Parameters
    ----------
    aircraft : str
        A key of :data:`AIRCRAFT`: ``c172p``, ``c172x``, ``J3Cub`` (fixed wings) or
        ``F450`` (quadrotor).
    seed : int
        Seeds everything (see the module docstring).
    duration_s : float
        Length of the log (s); the aircraft is trimmed and flown 10 s before it starts.
    turbulence : {"none", "light", "moderate"}
        JSBSim's MIL-F-8785C Dryden turbulence (:data:`TURBULENCE`).
    wind_ned : sequence of 3 float, optional
        Steady wind (m/s, NED, the direction it blows towards); default a seeded
        draw of 2-7 m/s (fixed wing) or 1-4 m/s (quadrotor) from a random direction.
    imu_rate : float
        Hz (50 default; 100-400 for high-rate logs). JSBSim integrates at
        ``imu_rate * ceil(sim_rate_min / imu_rate)`` Hz and the IMU is sampled
        every that many steps.
    gps_rate, att_rate, airspeed_rate, baro_rate : float
        Hz.
    noise : float, "mems" or ImuNoise
        IMU white noise, as :func:`~fprlog.sim.flight.simulate_flight` (default MEMS).
    errors : "random", "none", dict or SensorErrors
        IMU gains and biases.
    error_ranges : {"mems", "study"}
    error_scale : float
    bias_drift : bool
        Add the MEMS bias random walk.
    gps, attitude_noise, airspeed_noise : optional
        Aiding-sensor error models (their classes' defaults); ``gps.latency`` (s,
        0..1) delays every fix.
    aux_noise : float
        Multiplies every aiding-sensor sigma.
    boot_time_s : float
        Boot-clock time (s) at the start of the log (of the pre-flight rest when there is
        one; the truth's ``boot_time_s`` is the flight's start).
    sim_rate_min : float
        Lowest JSBSim integration rate (Hz).
    home : (lat deg, lon deg, height m)
        Take-off point: the ground is at its height (MSL = WGS-84 ellipsoid in
        JSBSim); the flight starts ``agl`` m above it.
    schedule : list of Manoeuvre, optional
        Fly this schedule instead of a seeded one.
    rest_s : (float, float)
        Seconds of rest on the ground before and after the flight (default none), as in
        :func:`~fprlog.sim.flight.simulate_flight` (:mod:`fprlog.sim.rest`): a synthetic
        rest at the home height below the flight's first / last point, WGS-84 normal
        gravity and the Earth rate there, separated from the flown part by a 30 s logging
        gap; JSBSim flies only the airborne part, whose samples are unchanged.
    gyro_bias_ramp : float or (3,) float
        Linear gyro-bias change (rad/s per s) over the whole log, zero at the flight's
        first sample.
    pitot, vanes
        The hidden air-data errors and whether vanes are fitted, as
        :func:`~fprlog.sim.flight.simulate_flight` (the same seed draws the same ones).
    compass : None, bool, "random", "none", dict or CompassErrors
        Fit a magnetometer, as :func:`~fprlog.sim.flight.simulate_flight` (the same seed
        draws the same errors); the motor interference follows JSBSim's throttle command
        ``fcs/throttle-cmd-norm`` (0..1).
    gps_lever, gps_lever_declared
        The GPS antenna's hidden offset from the IMU (m, body axes) and whether the log's
        parameters declare it, as :func:`~fprlog.sim.flight.simulate_flight`.

    imus : int
        IMU instances (1-3), as :func:`~fprlog.sim.flight.simulate_flight`'s (the further
        ones sense JSBSim's rates and specific force at the CG, like the first).

    Returns
    -------
    SimulatedFlight
        As :func:`~fprlog.sim.flight.simulate_flight`; the truth also gives
        ``engine``, ``aircraft``, ``turbulence``, ``manoeuvres`` and the JSBSim rates.

    Raises
    ------
    JsbsimUnavailable
        ``jsbsim`` is not installed.
    ValueError
        Unknown aircraft or turbulence, bad rates, latency, ``rest_s``,
        ``gyro_bias_ramp``, ``pitot`` or ``vanes``, vanes on the quadrotor, or the
        aircraft left controlled flight (height below 30 m above the home or non-finite
        state).
    """
    rest = resolve_rest(rest_s)
    ramp = resolve_ramp(gyro_bias_ramp)
    if aircraft not in AIRCRAFT:
        match = {k.lower(): k for k in AIRCRAFT}.get(str(aircraft).lower())
        if match is None:
            raise ValueError(f"unknown aircraft {aircraft!r}; choose {', '.join(AIRCRAFT)}")
        aircraft = match
    if turbulence not in TURBULENCE:
        raise ValueError(f"unknown turbulence {turbulence!r}; choose {', '.join(TURBULENCE)}")
    if not duration_s > 0:
        raise ValueError(f"duration must be > 0 s, got {duration_s}")
    for r in (imu_rate, gps_rate, att_rate, airspeed_rate, baro_rate, sim_rate_min):
        if not r > 0:
            raise ValueError(f"rates must be > 0 Hz, got {r}")
    gps = gps or GpsNoise()
    if not 0.0 <= gps.latency <= 1.0:
        raise ValueError(f"GPS latency must be in 0..1 s, got {gps.latency}")
    if not aux_noise >= 0:
        raise ValueError(f"aux_noise must be >= 0, got {aux_noise}")
    attitude_noise = attitude_noise or AttitudeNoise()
    airspeed_noise = airspeed_noise or AirspeedNoise()
    jsbsim = _import_jsbsim()
    spec = AIRCRAFT[aircraft]
    fixed_wing = spec.vehicle == "fixed_wing"
    air = resolve_air_data(seed, pitot, vanes)
    mag_errors = resolve_compass(seed, compass)
    if air.vanes is not None and not fixed_wing:
        raise ValueError(f"vanes are fitted to fixed wings only, not to the {aircraft}")

    ss = np.random.SeedSequence(int(seed))
    r_sched, r_err, r_imu, r_gps, r_att, r_arsp, r_wind, r_jsb = (
        np.random.default_rng(s) for s in ss.spawn(8))
    err = _resolve_errors(errors, r_err, error_ranges, error_scale)
    imu_noise, noise_label = _resolve_noise(noise, bias_drift)
    wind = _resolve_wind(wind_ned, r_wind, spec.vehicle)
    jsb_seed = int(r_jsb.integers(1, 2**31 - 1))
    psi0 = float(r_sched.uniform(-np.pi, np.pi))
    if schedule is None:
        schedule = make_schedule(r_sched, float(duration_s), vehicle=spec.vehicle,
                                 cruise_speed=spec.cruise, speed_range=spec.speed_range)
        for m in schedule:
            if m.kind.endswith("_doublet") and fixed_wing:
                m.value *= spec.doublet_scale
            elif m.kind in ("climb", "descent"):
                m.value *= spec.climb_scale

    imu_rate = float(imu_rate)
    k_sub = max(1, int(math.ceil(sim_rate_min / imu_rate - 1e-9)))
    sim_rate = imu_rate * k_sub
    dt = 1.0 / sim_rate
    ctrl_every = max(1, int(round(sim_rate / 100.0)))
    warmup_s, pre_s = 10.0, 1.0
    n_warm = int(round(warmup_s * sim_rate))
    n_pre_rec = int(round(pre_s * imu_rate))
    n_imu = int(np.floor(duration_s * imu_rate + 1e-9)) + 1
    n_rec = n_pre_rec + n_imu

    wall0 = time.perf_counter()
    fdm = _Fdm(jsbsim, aircraft, dt, jsb_seed)
    if fixed_wing:
        trim = _start_fixed_wing(fdm, spec, home, psi0, wind)
        s0 = fdm.air_state()
        pilot = FixedWingAutopilot(schedule, trim, alt0=s0.alt, psi0=psi0, tas0=spec.cruise,
                                   theta0=s0.theta, v_min=spec.speed_range[0] - 1.0)
        setter = _set_controls_fixed_wing
    else:
        hover = _start_copter(fdm, spec, home, psi0, wind)
        s0 = fdm.air_state()
        pilot = MultirotorAutopilot(schedule, hover_throttle=hover, alt0=s0.alt, psi0=psi0)
        setter = _set_controls_copter
    _set_turbulence(fdm, turbulence)

    rec = np.empty((n_rec, len(_RECORD)))
    # the log's t = 0 is JSBSim step n_warm; records start pre_s earlier, every k_sub steps
    first_rec_step = n_warm - n_pre_rec * k_sub
    total_steps = n_warm + (n_imu - 1) * k_sub
    ctrl_dt = ctrl_every * dt
    h_floor = home[2] + (30.0 if fixed_wing else 15.0)
    j = 0
    run = fdm.fdm.run
    for step in range(1, total_steps + 1):
        if (step - 1) % ctrl_every == 0:
            s = fdm.air_state()
            if not s.alt > h_floor or not math.isfinite(s.tas):
                raise ValueError(f"{aircraft} left controlled flight at t = "
                                 f"{(step - 1 - n_warm) * dt:.2f} s (height {s.alt:.1f} m)")
            setter(fdm, pilot((step - 1 - n_warm) * dt, s, ctrl_dt))
        run()
        if step >= first_rec_step and (step - first_rec_step) % k_sub == 0:
            rec[j] = fdm.record()
            j += 1
    assert j == n_rec, (j, n_rec)
    rec *= fdm._factors
    cols = {name: rec[:, i] for i, (name, _, _) in enumerate(_RECORD)}
    wall = time.perf_counter() - wall0
    _logger.info("JSBSim %s: %d steps at %g Hz in %.2f s", aircraft, total_steps, sim_rate, wall)

    t_rec = (np.arange(n_rec) - n_pre_rec) / imu_rate
    sim_t = cols["time"] - n_warm * dt
    if not np.allclose(sim_t, t_rec, atol=1e-6):
        raise RuntimeError("JSBSim clock out of step with the IMU sampling")
    lat0, lon0, h0 = (float(cols["lat"][n_pre_rec]), float(cols["lon"][n_pre_rec]),
                      float(cols["h"][n_pre_rec]))
    pos_rec = np.column_stack(geodetic2ned(cols["lat"], cols["lon"], cols["h"], lat0, lon0, h0))
    vel_rec = np.column_stack([cols["vn"], cols["ve"], cols["vd"]])
    euler_rec = np.column_stack([cols["phi"], cols["theta"], cols["psi"]])
    euler_rec[:, 2] = wrap_pi(euler_rec[:, 2])
    gyro_rec = np.column_stack([cols["pi"], cols["qi"], cols["ri"]])
    accel_rec = np.column_stack([cols["fx"], cols["fy"], cols["fz"]]) / cols["mass"][:, None] * FT

    sl = slice(n_pre_rec, n_rec)
    t_imu = t_rec[sl]
    dcm = euler2dcm(euler_rec[sl])
    traj = Trajectory(
        time=t_imu, pos_ned=pos_rec[sl], vel_ned=vel_rec[sl], euler=euler_rec[sl],
        gyro=gyro_rec[sl], accel=accel_rec[sl],
        vel_body=np.column_stack([cols["u"], cols["v"], cols["w"]])[sl],
        airspeed=cols["tas"][sl], alpha=cols["alpha"][sl], beta=cols["beta"][sl],
        wind_ned=wind.copy(), gravity=float(normal_gravity(lat0, h0)),
        ref=(lat0, lon0, h0), profile=f"jsbsim-{aircraft}",
        accel_ned=np.gradient(vel_rec[sl], t_imu, axis=0), dcm=dcm)
    gyro, accel, gdrift, adrift = corrupt_imu(err, imu_noise, t_imu, traj.gyro, traj.accel, r_imu)

    t_gps = _uniform_times(duration_s, gps_rate)
    pos_true = _interp(t_gps - gps.latency, t_rec, pos_rec)
    vel_true = _interp(t_gps - gps.latency, t_rec, vel_rec)
    lever = resolve_lever(gps_lever)
    if np.any(lever):
        # the antenna's motion, with JSBSim's body rate relative to the Earth
        eul_gps = _euler_interp(t_gps - gps.latency, t_rec, euler_rec)
        rate_gps = _interp(t_gps - gps.latency, t_rec,
                           np.column_stack([cols["p"], cols["q"], cols["r"]]))
        pos_true, vel_true = antenna_motion(pos_true, vel_true, eul_gps, rate_gps, lever)
    pos_g, vel_g = gps.sample(r_gps, t_gps, pos_true, vel_true, aux_noise)
    lat, lon, h = ned2geodetic(pos_g[:, 0], pos_g[:, 1], pos_g[:, 2], lat0, lon0, h0)

    t_att = _uniform_times(duration_s, att_rate)
    euler_att = _euler_interp(t_att, t_rec, euler_rec)
    euler = attitude_noise.sample(r_att, t_att, euler_att, aux_noise)
    att_rates = (_interp(t_att, t_rec, gyro_rec)
                 + aux_noise * attitude_noise.rate_white * r_att.standard_normal((len(t_att), 3)))
    pos_att = _interp(t_att, t_rec, pos_rec)
    vel_att = _interp(t_att, t_rec, vel_rec)
    glat, glon, gh = ned2geodetic(pos_att[:, 0], pos_att[:, 1], pos_att[:, 2], lat0, lon0, h0)

    b = flight_start_offset(boot_time_s, rest)
    log = sensor_log(t_imu + b, gyro, accel, imu_rate, t_gps + b, (lat, lon, h), vel_g,
                     gps.accuracy(aux_noise), t_att + b, euler)
    more_imus = add_imus(log, imus, seed, errors, error_ranges, error_scale, imu_noise,
                         (t_imu + b, traj.gyro, traj.accel),
                         rest_or_ramp=any(rest) or bool(np.any(ramp != 0.0)))
    t_baro = _uniform_times(duration_s, baro_rate)
    as_true = None
    if fixed_wing:
        t_as = _uniform_times(duration_s, airspeed_rate)
        as_true = (t_as + b, _interp(t_as, t_rec, cols["tas"]), _interp(t_as, t_rec, cols["rho"]),
                   _interp(t_as, t_rec, cols["temp"]), _interp(t_as, t_rec, cols["alpha"]),
                   _interp(t_as, t_rec, cols["beta"]))
    attach_air_data(log, air, airspeed_noise, aux_noise, r_arsp,
                    barometer=(t_baro + b, _interp(t_baro, t_rec, cols["p_static"]),
                               _interp(t_baro, t_rec, cols["temp"])), airspeed=as_true)
    log.params = {**calibration_params(), "AHRS_EKF_TYPE": 3.0,
                  "ARSPD_TYPE": 2.0 if log.airspeed is not None else 0.0,
                  **(ardupilot_airspeed_params(air.pitot) if log.airspeed is not None else {}),
                  **lever_params(lever, gps_lever_declared)}
    log.meta = {"vehicle_type": spec.vehicle, "autopilot": "ardupilot",
                "firmware": firmware_for(spec.vehicle), "system_id": 1,
                "start_wall_time": WALL_EPOCH, "simulated": True}
    gpos = Stream("global_position", t_att + b,
                  {"lat": glat, "lon": glon, "height": gh, "vel_n": vel_att[:, 0],
                   "vel_e": vel_att[:, 1], "vel_d": vel_att[:, 2]}, source="sim")

    version = str(jsbsim.__version__)
    params = {k: {"value": v, "unit": PARAM_UNITS[k]} for k, v in err.as_params().items()}
    ttype, sev, w20 = TURBULENCE[turbulence]
    truth: dict[str, Any] = {
        "schema": TRUTH_SCHEMA,
        "generator": f"fprlog jsbsim engine (JSBSim {version}, aircraft {aircraft})",
        "engine": "jsbsim",
        "aircraft": aircraft,
        "profile": f"jsbsim-{aircraft}",
        "vehicle": spec.vehicle,
        "seed": int(seed),
        "duration_s": float(duration_s),
        "boot_time_s": b,
        "imu_samples": int(n_imu),
        "sensor_model": "measured = gain * true + bias (+ noise), per axis",
        "parameters": params,
        "imu_noise": {"factor": noise_label, **imu_noise.as_dict()},
        "bias_drift": bool(bias_drift),
        "rates_hz": {"imu": imu_rate, "gps": float(gps_rate), "attitude": float(att_rate),
                     "airspeed": float(airspeed_rate) if fixed_wing else None,
                     "barometer": float(baro_rate),
                     "jsbsim": sim_rate, "autopilot": sim_rate / ctrl_every},
        "gps_noise": gps.as_dict(),
        "attitude_noise": attitude_noise.as_dict(),
        "airspeed_noise": airspeed_noise.as_dict() if fixed_wing else None,
        "aux_noise_factor": float(aux_noise),
        "reference": {"lat_deg": lat0, "lon_deg": lon0, "height_m": h0,
                      "height_datum": "WGS-84 ellipsoid (JSBSim has no geoid: MSL = ellipsoid)"},
        "home_height_m": float(home[2]),
        "gravity_mps2": float(normal_gravity(lat0, h0)),
        "gravity_note": "WGS-84 normal gravity (gravitation + centrifugal) at the reference; "
                        "JSBSim integrates J2 gravitation on the rotating Earth",
        "wind_ned_mps": [float(v) for v in wind],
        "turbulence": {"level": turbulence, "model": "JSBSim MIL-F-8785C Dryden (ttMilspec)"
                       if ttype else "none", "turb_type": ttype, "severity": sev,
                       "windspeed_at_20ft_mps": w20,
                       "rms_mps": [float(x) for x in np.std(
                           np.column_stack([cols["wn"], cols["we"], cols["wd"]])[sl] - wind,
                           axis=0)]},
        "frames": "NED navigation frame, body forward-right-down, ZYX Euler angles",
        "earth_model": "JSBSim: rotating WGS-84 Earth",
        "imu_model": "strapdown IMU at the CG: gyro = velocities/{pi,qi,ri}-rad_sec (inertial "
                     "rates), accel = forces/fb{x,y,z}-total-lbs / inertia/mass-slugs (specific "
                     "force), sampled every JSBSim step multiple of the IMU period",
        "airspeed_model": ("pitot (fprlog.sim.airdata) on the true airspeed velocities/vtrue-kts "
                           "(wind and turbulence included) in JSBSim's density "
                           "atmosphere/rho-slugs_ft3: the log holds the indicated airspeed"
                           if fixed_wing else None),
        "air_data": air_data_truth(
            air, noise_pa=aux_noise * airspeed_noise.pressure_sigma if fixed_wing else None,
            density_model=DENSITY_MODEL, wind_ned=wind,
            wind_mean_ned=np.mean(np.column_stack([cols["wn"], cols["we"], cols["wd"]])[sl],
                                  axis=0)),
        "manoeuvres": [m.as_dict() for m in schedule],
        **lever_truth(lever, gps_lever_declared),
    }
    if bias_drift:
        truth["bias_drift_final"] = {
            **{f"gyro_bias_{a}": float(gdrift[-1, i]) for i, a in enumerate("xyz")},
            **{f"accel_bias_{a}": float(adrift[-1, i]) for i, a in enumerate("xyz")}}
    extras = {"att_rates": att_rates, "global_position": gpos,
              "earth_relative_rates": np.column_stack([cols["p"], cols["q"], cols["r"]])[sl],
              "wind_total_ned": np.column_stack([cols["wn"], cols["we"], cols["wd"]])[sl],
              "jsbsim_wall_s": wall}
    truth.update(more_imus)
    flight = SimulatedFlight(log=log, truth=truth, trajectory=traj.shifted(b), errors=err,
                             air_data=air, extras=extras)
    if any(rest) or np.any(ramp != 0.0):
        sites = []
        for k in (n_pre_rec, n_rec - 1):
            lat_k, lon_k = float(cols["lat"][k]), float(cols["lon"][k])
            ground = np.array(geodetic2ned(lat_k, lon_k, float(home[2]), lat0, lon0, h0),
                              dtype=np.float64).reshape(3)
            p_gnd, temp_gnd = _ground_air(fdm, float(cols["p_static"][k]), float(cols["h"][k]),
                                          float(home[2]))
            sites.append(GroundSite(pos_ned=ground, lat_deg=lat_k,
                                    gravity=float(normal_gravity(lat_k, float(home[2]))),
                                    heading=float(euler_rec[k, 2]), pressure_pa=p_gnd,
                                    temperature_k=temp_gnd))
        extend_flight(flight, rest=rest, ramp=ramp, seed_seq=ss.spawn(1)[0], sites=tuple(sites),
                      boot_time_s=float(boot_time_s), err=err, imu_noise=imu_noise,
                      gdrift_end=gdrift[-1], adrift_end=adrift[-1], gps=gps,
                      attitude_noise=attitude_noise, airspeed_noise=airspeed_noise,
                      aux_noise=aux_noise, air_data=air,
                      rates={"imu": imu_rate, "gps": float(gps_rate), "attitude": float(att_rate),
                             "airspeed": float(airspeed_rate) if fixed_wing else None,
                             "barometer": float(baro_rate)},
                      ref=(lat0, lon0, h0), wind=wind, earth_rotation=True,
                      inertial_traj_gyro=True, gps_lever=lever)
    if mag_errors is not None:
        flight.truth["mag"] = attach_compass(
            flight.log, mag_errors, seed, euler=flight.trajectory.euler, t_flight=t_imu + b,
            throttle_flight=np.clip(cols["throttle"][sl], 0.0, 1.0), reference=(lat0, lon0, h0))
        flight.truth["mag"]["throttle_model"] = "JSBSim fcs/throttle-cmd-norm"
    return flight
