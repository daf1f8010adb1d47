"""The air density at each airspeed sample, which turns the indicated airspeed into true airspeed.

An airspeed sensor indicates the equivalent airspeed ``EAS = TAS sqrt(rho / rho0)``
(ArduPilot ``ARSP.Airspeed`` and ``VFR_HUD.airspeed``, PX4 ``indicated_airspeed_m_s``);
the kinematic model's airspeed is the true one, so each indicated sample is multiplied
by ``EAS2TAS = sqrt(rho0 / rho)`` (:func:`fprlog.atmosphere.eas2tas`). The density
comes, per sample, from the best the log holds:

1. a logged density (PX4 ``vehicle_air_data.rho``);
2. else the logged static pressure (barometer) and a temperature: the airspeed sensor's
   own (it sits in the airflow), else the barometer's (inside the airframe, often warmer
   than the air), by the ideal-gas law;
3. else the International Standard Atmosphere at the GPS height (the height above the
   ellipsoid or above mean sea level, as the log gives it).

A density error ``e`` (relative) scales the true airspeed by ``1 + e/2`` and the
airspeed sensor's pressure scale by ``1 + e``. :data:`DENSITY_SIGMA_REL` states the
1-sigma assumed for each source (a temperature 3 K off moves the density by 1 %; a day
10 K off the standard one, by 3.5 %); the air-data result carries it beside the
estimate's own sigma.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fprlog.atmosphere import (density_from_pressure_temperature, eas2tas,
                               isa_pressure_temperature)
from fprlog.flightlog import FlightLog, Stream

__all__ = ["AirDensity", "airspeed_density", "DENSITY_SIGMA_REL"]

#: 1-sigma relative density error assumed per source (1)
DENSITY_SIGMA_REL = {"logged density": 0.01, "barometer and airspeed-sensor temperature": 0.01,
                     "barometer pressure and temperature": 0.03,
                     "ISA at the GPS height": 0.035}
#: air temperatures (degC) outside this range are a sensor's, not the air's: not used
_AIR_TEMPERATURE_C = (-60.0, 50.0)


@dataclass(frozen=True)
class AirDensity:
    """Density at the airspeed samples.

    Attributes
    ----------
    density_kgpm3 : ndarray (n,)
        Air density (kg/m^3).
    eas2tas : ndarray (n,)
        ``sqrt(rho0 / rho)`` (1).
    source : str
        A key of :data:`DENSITY_SIGMA_REL`.
    """

    density_kgpm3: np.ndarray
    eas2tas: np.ndarray
    source: str

    @property
    def sigma_rel(self) -> float:
        """1-sigma relative error assumed for the source (1)."""
        return DENSITY_SIGMA_REL[self.source]


def _column_at(stream: Stream | None, name: str, t: np.ndarray,
               valid: tuple[float, float] | None = None) -> np.ndarray | None:
    """``stream[name]`` interpolated at ``t`` (held at the ends), or None when absent."""
    if stream is None or name not in stream or len(stream) == 0:
        return None
    x = np.asarray(stream[name], dtype=np.float64)
    ok = np.isfinite(x) & np.isfinite(stream.time)
    if valid is not None:
        ok &= (x >= valid[0]) & (x <= valid[1])
    if np.count_nonzero(ok) == 0:
        return None
    ts, xs = stream.time[ok], x[ok]
    order = np.argsort(ts, kind="stable")
    return np.interp(t, ts[order], xs[order])


def airspeed_density(log: FlightLog, t_airspeed: np.ndarray, t_gps: np.ndarray,
                     gps_height_m: np.ndarray) -> AirDensity:
    """The air density at the airspeed sample times ``t_airspeed`` (s).

    Parameters
    ----------
    log : FlightLog
        For ``extra["barometer"]`` (pressure Pa, temperature degC, density kg/m^3) and the
        airspeed stream's ``temperature`` (degC).
    t_airspeed : ndarray (n,)
        Times (s) of the airspeed samples used.
    t_gps, gps_height_m : ndarray (k,)
        GPS times (s) and heights (m), for the standard atmosphere when the log has no
        barometer.
    """
    t = np.asarray(t_airspeed, dtype=np.float64)
    baro = log.extra.get("barometer")
    rho = _column_at(baro, "density", t, (0.05, 2.0))
    source = "logged density"
    if rho is None:
        p = _column_at(baro, "pressure", t, (1e3, 1.2e5))
        temp = _column_at(log.airspeed, "temperature", t, _AIR_TEMPERATURE_C)
        source = "barometer and airspeed-sensor temperature"
        if temp is None:
            temp = _column_at(baro, "temperature", t, _AIR_TEMPERATURE_C)
            source = "barometer pressure and temperature"
        if p is not None and temp is not None:
            rho = density_from_pressure_temperature(p, temp + 273.15)
        else:
            h = np.interp(t, t_gps, gps_height_m)
            rho = density_from_pressure_temperature(*isa_pressure_temperature(h))
            source = "ISA at the GPS height"
    return AirDensity(rho, eas2tas(rho), source)
