"""Air-data sensors of a simulated aircraft, with hidden errors: pitot, vanes, barometer.

Units: speeds m/s, pressures Pa, temperatures K (degC in the logged columns, as the
:class:`~fprlog.flightlog.FlightLog` states them), density kg/m^3, angles rad.

**Pitot-static airspeed sensor** (ArduPilot's ``AP_Airspeed`` model). The sensor
measures the differential (dynamic) pressure of the pitot tube::

    dp_true = EAS^2 / ratio_true,        EAS = TAS sqrt(rho / rho0)
    dp_meas = dp_true + offset_pa + n,   n ~ N(0, noise_pa^2)
    IAS     = sqrt(ARSPD_RATIO * max(dp_meas, 0))

``rho0`` = 1.225 kg/m^3 (:data:`fprlog.atmosphere.RHO0_KGPM3`), ``rho`` the air density
at the aircraft, ``ratio_true`` the installation's true ratio (``EAS^2 = ratio_true *
dp_true``) and ``ARSPD_RATIO`` the one configured in the autopilot
(:data:`ARSPD_RATIO`, ArduPilot's default 1.9936). ``dp_meas`` is what ArduPilot logs as
``ARSP.DiffPress`` (after subtracting the zero offset it measured at boot; ``offset_pa``
is the residual it missed) and ``IAS`` its ``ARSP.Airspeed`` and MAVLink
``VFR_HUD.airspeed``: an indicated (equivalent) airspeed, not the true one. With
``pressure_scale = ARSPD_RATIO / ratio_true``::

    IAS^2 = pressure_scale * EAS^2 + ARSPD_RATIO * (offset_pa + n)

so at zero offset the indicated airspeed is ``airspeed_scale = sqrt(pressure_scale)``
times the equivalent one, and the ratio that would correct it is ``ratio_true``.

**Flow-angle vanes** (where fitted): ``measured = scale * true + bias + n`` for the angle
of attack and the sideslip each, ``n`` white (:attr:`AirspeedNoise.vane_sigma`).

**Barometer**: the static pressure and temperature of the air at the aircraft, exact (no
noise, no bias): the engine's atmosphere (ISA for the own engine, JSBSim's for JSBSim).

Random draws (:func:`resolve_air_data`): the hidden errors come from their own stream,
``SeedSequence(seed)`` child :data:`AIR_DATA_CHILD` in both engines, six uniform draws
in a fixed order (pressure scale, offset, alpha bias, alpha scale, beta bias, beta
scale) whether or not they are used, so the same seed draws the same pitot and vane
errors in both engines and no other stream (IMU errors, trajectory, GPS, attitude) moves.
The white noise of the measurements comes from the engine's air-data noise stream.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any, Mapping

import numpy as np

from fprlog.atmosphere import RHO0_KGPM3, density_from_pressure_temperature
from fprlog.flightlog import FlightLog, Stream
from fprlog.sim.aiding import AirspeedNoise

__all__ = ["ARSPD_RATIO", "PRESSURE_SCALE_RANGE", "OFFSET_RANGE_PA", "VANE_BIAS_RANGE_RAD",
           "VANE_SCALE_RANGE", "AIR_DATA_CHILD", "PitotErrors", "VaneErrors", "AirDataErrors",
           "resolve_air_data", "measure_airspeed", "measure_vanes", "barometer_columns",
           "airspeed_stream", "vane_stream", "barometer_stream", "attach_air_data",
           "logged_density", "air_data_truth", "ardupilot_airspeed_params"]

#: ArduPilot's default ``ARSPD_RATIO`` (``EAS^2 = ratio * dp``, (m/s)^2 / Pa)
ARSPD_RATIO = 1.9936
#: range of the random hidden pressure scale ``ARSPD_RATIO / ratio_true`` (1): about
#: -7 % .. +8 % in indicated airspeed
PRESSURE_SCALE_RANGE = (0.86, 1.16)
#: the random hidden residual zero offset is uniform in +- this (Pa)
OFFSET_RANGE_PA = 2.0
#: the random vane bias is uniform in +- this (rad): 1 deg
VANE_BIAS_RANGE_RAD = float(np.radians(1.0))
#: the random vane scale is uniform in 1 +- this (1)
VANE_SCALE_RANGE = 0.05
#: the ``SeedSequence(seed)`` child that draws the hidden air-data errors (both engines)
AIR_DATA_CHILD = 9
#: 0 degC in K
_ZERO_C_K = 273.15


@dataclass(frozen=True)
class PitotErrors:
    """Hidden errors of a pitot-static airspeed sensor.

    Attributes
    ----------
    pressure_scale : float
        ``ARSPD_RATIO / ratio_true`` (1): how much more dynamic pressure the autopilot
        reads than the configured ratio expects; 1 = correctly configured.
    offset_pa : float
        Residual zero offset of the differential pressure (Pa), left after the boot
        zeroing.
    ratio_logged : float
        The configured ``ARSPD_RATIO`` ((m/s)^2 / Pa), written to the log's parameters.
    """

    pressure_scale: float = 1.0
    offset_pa: float = 0.0
    ratio_logged: float = ARSPD_RATIO

    def __post_init__(self) -> None:
        if not (np.isfinite(self.pressure_scale) and self.pressure_scale > 0):
            raise ValueError(f"pitot pressure_scale must be > 0, got {self.pressure_scale}")
        if not np.isfinite(self.offset_pa):
            raise ValueError(f"pitot offset_pa must be finite, got {self.offset_pa}")
        if not (np.isfinite(self.ratio_logged) and self.ratio_logged > 0):
            raise ValueError(f"ARSPD_RATIO must be > 0, got {self.ratio_logged}")

    @property
    def ratio_true(self) -> float:
        """The installation's true ratio ``EAS^2 / dp_true`` ((m/s)^2 / Pa)."""
        return self.ratio_logged / self.pressure_scale

    @property
    def airspeed_scale(self) -> float:
        """``IAS / EAS`` at zero offset and noise, ``sqrt(pressure_scale)`` (1)."""
        return float(np.sqrt(self.pressure_scale))

    def measure(self, rng: np.random.Generator, eas: np.ndarray,
                noise_pa: float) -> tuple[np.ndarray, np.ndarray]:
        """Indicated airspeed (m/s) and logged differential pressure (Pa) for ``eas`` (m/s).

        ``n`` standard normal draws are taken from ``rng`` whatever ``noise_pa`` is.
        """
        eas = np.asarray(eas, dtype=np.float64)
        dp = (eas * eas / self.ratio_true + self.offset_pa
              + float(noise_pa) * rng.standard_normal(eas.shape))
        return np.sqrt(self.ratio_logged * np.maximum(dp, 0.0)), dp

    def as_dict(self, noise_pa: float) -> dict[str, float]:
        """The truth file's ``air_data.pitot`` block (``noise_pa``: the sigma applied, Pa)."""
        return {"ratio_logged": float(self.ratio_logged), "ratio_true": float(self.ratio_true),
                "pressure_scale": float(self.pressure_scale),
                "airspeed_scale": self.airspeed_scale, "offset_pa": float(self.offset_pa),
                "noise_pa": float(noise_pa)}


@dataclass(frozen=True)
class VaneErrors:
    """Hidden errors of the angle-of-attack and sideslip vanes: ``scale * true + bias``.

    Attributes
    ----------
    alpha_bias, beta_bias : float
        rad.
    alpha_scale, beta_scale : float
        1.
    """

    alpha_bias: float = 0.0
    alpha_scale: float = 1.0
    beta_bias: float = 0.0
    beta_scale: float = 1.0

    def __post_init__(self) -> None:
        for name, v in asdict(self).items():
            if not np.isfinite(v):
                raise ValueError(f"vane {name} must be finite, got {v}")

    def measure(self, rng: np.random.Generator, alpha: np.ndarray, beta: np.ndarray,
                sigma: float) -> tuple[np.ndarray, np.ndarray]:
        """Measured angle of attack and sideslip (rad) for the true ones (rad); white noise
        ``sigma`` (rad), alpha's draws first."""
        alpha = np.asarray(alpha, dtype=np.float64)
        beta = np.asarray(beta, dtype=np.float64)
        a = self.alpha_scale * alpha + self.alpha_bias + sigma * rng.standard_normal(alpha.shape)
        b = self.beta_scale * beta + self.beta_bias + sigma * rng.standard_normal(beta.shape)
        return a, b

    def as_dict(self) -> dict[str, dict[str, float]]:
        """The truth file's ``air_data.vanes`` block."""
        return {"alpha": {"bias_rad": float(self.alpha_bias), "scale": float(self.alpha_scale)},
                "beta": {"bias_rad": float(self.beta_bias), "scale": float(self.beta_scale)}}


@dataclass(frozen=True)
class AirDataErrors:
    """The hidden errors of a flight's air-data sensors.

    Attributes
    ----------
    pitot : PitotErrors
    vanes : VaneErrors or None
        None: no vanes fitted (no ``flow_angles`` stream).
    """

    pitot: PitotErrors
    vanes: VaneErrors | None


def _override(base, spec: Mapping[str, Any], what: str):
    names = set(asdict(base))
    unknown = sorted(set(spec) - names)
    if unknown:
        raise ValueError(f"unknown {what} error(s) {', '.join(unknown)}; "
                         f"choose from {', '.join(sorted(names))}")
    return replace(base, **{k: float(v) for k, v in spec.items()})


def resolve_air_data(seed: int, pitot: str | Mapping[str, float] | PitotErrors = "random",
                     vanes: bool | str | Mapping[str, float] | VaneErrors | None = False
                     ) -> AirDataErrors:
    """The hidden air-data errors of a flight seeded ``seed``.

    Parameters
    ----------
    seed : int
        The flight's seed; the draws come from ``SeedSequence(seed)`` child
        :data:`AIR_DATA_CHILD` (see the module docstring).
    pitot : "random", "none", dict or PitotErrors
        ``"random"``: ``pressure_scale`` uniform in :data:`PRESSURE_SCALE_RANGE` and
        ``offset_pa`` uniform in +-:data:`OFFSET_RANGE_PA`, ``ratio_logged`` =
        :data:`ARSPD_RATIO`; ``"none"``: a perfect sensor (scale 1, offset 0); a dict
        sets some of ``pressure_scale``, ``offset_pa``, ``ratio_logged`` and draws the
        others at random.
    vanes : bool, "random", "none", dict, VaneErrors or None
        False / None: no vanes; True / ``"random"``: biases uniform in
        +-:data:`VANE_BIAS_RANGE_RAD`, scales in 1 +- :data:`VANE_SCALE_RANGE`;
        ``"none"``: perfect vanes (noise only); a dict sets some of ``alpha_bias``,
        ``alpha_scale``, ``beta_bias``, ``beta_scale`` and draws the others.

    Returns
    -------
    AirDataErrors

    Raises
    ------
    ValueError
        Unknown specification or error name, non-positive scale or ratio.
    """
    rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(AIR_DATA_CHILD,)))
    lo, hi = PRESSURE_SCALE_RANGE
    u = rng.uniform(0.0, 1.0, 6)
    drawn_pitot = PitotErrors(pressure_scale=float(lo + (hi - lo) * u[0]),
                              offset_pa=float(OFFSET_RANGE_PA * (2.0 * u[1] - 1.0)))
    drawn_vanes = VaneErrors(alpha_bias=float(VANE_BIAS_RANGE_RAD * (2.0 * u[2] - 1.0)),
                             alpha_scale=float(1.0 + VANE_SCALE_RANGE * (2.0 * u[3] - 1.0)),
                             beta_bias=float(VANE_BIAS_RANGE_RAD * (2.0 * u[4] - 1.0)),
                             beta_scale=float(1.0 + VANE_SCALE_RANGE * (2.0 * u[5] - 1.0)))
    if isinstance(pitot, PitotErrors):
        p = pitot
    elif isinstance(pitot, Mapping):
        p = _override(drawn_pitot, pitot, "pitot")
    elif pitot == "random":
        p = drawn_pitot
    elif pitot == "none":
        p = PitotErrors()
    else:
        raise ValueError(f"pitot must be 'random', 'none', a dict or PitotErrors, got {pitot!r}")
    if vanes is None or vanes is False:
        v = None
    elif isinstance(vanes, VaneErrors):
        v = vanes
    elif isinstance(vanes, Mapping):
        v = _override(drawn_vanes, vanes, "vane")
    elif vanes is True or vanes == "random":
        v = drawn_vanes
    elif vanes == "none":
        v = VaneErrors()
    else:
        raise ValueError(f"vanes must be a bool, 'random', 'none', a dict or VaneErrors, "
                         f"got {vanes!r}")
    return AirDataErrors(pitot=p, vanes=v)


def measure_airspeed(pitot: PitotErrors, rng: np.random.Generator, tas: np.ndarray,
                     density: np.ndarray, temperature_k: np.ndarray,
                     noise_pa: float) -> dict[str, np.ndarray]:
    """The airspeed stream's columns for true airspeed ``tas`` (m/s) in air of ``density``
    (kg/m^3) and ``temperature_k`` (K).

    Returns
    -------
    dict
        ``airspeed`` (indicated, m/s), ``diff_pressure`` (Pa), ``temperature`` (degC, the
        sensor's: the air's).
    """
    eas = np.asarray(tas, dtype=np.float64) * np.sqrt(np.asarray(density, dtype=np.float64)
                                                      / RHO0_KGPM3)
    ias, dp = pitot.measure(rng, eas, noise_pa)
    temp = np.broadcast_to(np.asarray(temperature_k, dtype=np.float64), ias.shape) - _ZERO_C_K
    return {"airspeed": ias, "diff_pressure": dp, "temperature": np.array(temp)}


def measure_vanes(vanes: VaneErrors, rng: np.random.Generator, alpha: np.ndarray,
                  beta: np.ndarray, sigma: float) -> dict[str, np.ndarray]:
    """The flow-angle stream's columns ``alpha``, ``beta`` (rad) for the true angles (rad)."""
    a, b = vanes.measure(rng, alpha, beta, sigma)
    return {"alpha": a, "beta": b}


def barometer_columns(pressure_pa: np.ndarray, temperature_k: np.ndarray) -> dict[str, np.ndarray]:
    """The barometer stream's columns ``pressure`` (Pa) and ``temperature`` (degC)."""
    p = np.asarray(pressure_pa, dtype=np.float64)
    t = np.broadcast_to(np.asarray(temperature_k, dtype=np.float64), p.shape) - _ZERO_C_K
    return {"pressure": p.copy(), "temperature": np.array(t)}


def airspeed_stream(time: np.ndarray, columns: dict[str, np.ndarray]) -> Stream:
    """``log.airspeed``: the indicated airspeed, differential pressure and temperature."""
    return Stream("airspeed", time, columns, source="sim",
                  notes={"airspeed_kind": "indicated",
                         "what": "pitot: indicated (equivalent) airspeed m/s, "
                                 "differential pressure Pa, sensor temperature degC"})


def vane_stream(time: np.ndarray, columns: dict[str, np.ndarray]) -> Stream:
    """``log.extra["flow_angles"]``: the vanes' angle of attack and sideslip (rad)."""
    return Stream("flow_angles", time, columns, source="sim",
                  notes={"what": "air-data vanes: angle of attack and sideslip (rad)"})


def barometer_stream(time: np.ndarray, columns: dict[str, np.ndarray]) -> Stream:
    """``log.extra["barometer"]``: static pressure (Pa) and temperature (degC)."""
    return Stream("barometer", time, columns, source="sim",
                  notes={"what": "barometer: static pressure Pa, temperature degC"})


def attach_air_data(log: FlightLog, errors: AirDataErrors, noise: AirspeedNoise,
                    aux_noise: float, rng: np.random.Generator, *,
                    barometer: tuple[np.ndarray, np.ndarray, np.ndarray],
                    airspeed: tuple[np.ndarray, ...] | None = None) -> None:
    """Put a flight's air data on ``log`` (in place): ``extra["barometer"]`` always, and
    for an aircraft with a pitot ``airspeed`` and, with vanes, ``extra["flow_angles"]``.

    Parameters
    ----------
    log : FlightLog
    errors : AirDataErrors
    noise : AirspeedNoise
        Its sigmas are multiplied by ``aux_noise``.
    aux_noise : float
    rng : numpy.random.Generator
        The air-data noise stream: the pitot's draws first, then the vanes'.
    barometer : (time s, pressure Pa, temperature K)
    airspeed : (time s, TAS m/s, density kg/m^3, temperature K, alpha rad, beta rad), optional
        The true air data at the airspeed sensor's sample times; None without a pitot.
    """
    t_b, p_b, temp_b = barometer
    log.extra["barometer"] = barometer_stream(t_b, barometer_columns(p_b, temp_b))
    if airspeed is None:
        return
    t, tas, rho, temp, alpha, beta = airspeed
    log.airspeed = airspeed_stream(t, measure_airspeed(
        errors.pitot, rng, tas, rho, temp, aux_noise * noise.pressure_sigma))
    if errors.vanes is not None:
        log.extra["flow_angles"] = vane_stream(t, measure_vanes(
            errors.vanes, rng, alpha, beta, aux_noise * noise.vane_sigma))


def logged_density(log: FlightLog, times: np.ndarray) -> np.ndarray:
    """Air density (kg/m^3) at ``times`` (s) from the log's barometer (pressure and
    temperature interpolated linearly, ideal-gas law), as an autopilot computes it for its
    true airspeed (PX4 ``vehicle_air_data.rho``)."""
    baro = log.extra["barometer"]
    p = np.interp(times, baro.time, baro["pressure"])
    temp = np.interp(times, baro.time, baro["temperature"]) + _ZERO_C_K
    return density_from_pressure_temperature(p, temp)


def ardupilot_airspeed_params(pitot: PitotErrors) -> dict[str, float]:
    """ArduPilot's airspeed parameters of a log with this sensor: ``ARSPD_RATIO`` (the
    configured, not the true, ratio), ``ARSPD_OFFSET`` 0 Pa (the simulated sensor's raw
    zero is 0; ``offset_pa`` is the residual), ``ARSPD_AUTOCAL`` 0 (no in-flight ratio
    estimate)."""
    return {"ARSPD_RATIO": float(pitot.ratio_logged), "ARSPD_OFFSET": 0.0, "ARSPD_AUTOCAL": 0.0}


def air_data_truth(errors: AirDataErrors, *, noise_pa: float | None, density_model: str,
                   wind_ned: np.ndarray, wind_mean_ned: np.ndarray | None = None
                   ) -> dict[str, Any]:
    """The truth file's ``air_data`` block.

    Parameters
    ----------
    errors : AirDataErrors
    noise_pa : float or None
        The pressure noise sigma applied (Pa); None without an airspeed sensor (no
        ``pitot`` block then).
    density_model : str
        Where the air density comes from (``"ISA (fprlog.atmosphere)"``,
        ``"JSBSim atmosphere"``).
    wind_ned : ndarray (3,)
        The steady wind (m/s, NED, the direction it blows toward).
    wind_mean_ned : ndarray (3,), optional
        The mean over the flight of the total wind, gusts included (m/s): what a wind
        constant over the flight can be; default the steady wind (no turbulence).
    """
    return {"pitot": None if noise_pa is None else errors.pitot.as_dict(noise_pa),
            "density_model": density_model,
            "wind_ned_mps": [float(v) for v in np.asarray(wind_ned, dtype=np.float64)],
            "wind_mean_ned_mps": [float(v) for v in np.asarray(
                wind_ned if wind_mean_ned is None else wind_mean_ned, dtype=np.float64)],
            "vanes": None if errors.vanes is None or noise_pa is None else errors.vanes.as_dict(),
            "model": "dp = EAS^2 / ratio_true + offset_pa + noise; IAS = sqrt(ratio_logged * "
                     "max(dp, 0)); EAS = TAS sqrt(rho / 1.225); vanes: scale * true + bias "
                     "+ noise"}
