"""The International Standard Atmosphere and the air density that turns indicated into true airspeed.

Units: height m (geopotential, taken equal to the height above mean sea level, an error
below 0.1 % of the height at the heights small aircraft fly), pressure Pa, temperature K,
density kg/m^3.

ISA (ISO 2533:1975, the ICAO standard atmosphere): sea-level pressure 101325 Pa and
temperature 288.15 K, a lapse rate of 6.5 K/km up to the tropopause at 11 km, isothermal
(216.65 K) from there to 20 km. The equivalent airspeed an airspeed sensor indicates is
``EAS = TAS * sqrt(rho / rho0)``, so ``TAS = EAS * eas2tas`` with
``eas2tas = sqrt(rho0 / rho)`` (e.g. Jategaonkar 2015, *Flight Vehicle System
Identification*, sec. 10.2; ArduPilot's ``EAS2TAS``).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "RHO0_KGPM3",
    "P0_PA",
    "T0_K",
    "R_AIR_JPKGK",
    "isa_pressure_temperature",
    "isa_density",
    "density_from_pressure_temperature",
    "eas2tas",
]

#: ISA sea-level density (kg/m^3)
RHO0_KGPM3 = 1.225
#: ISA sea-level pressure (Pa)
P0_PA = 101325.0
#: ISA sea-level temperature (K)
T0_K = 288.15
#: specific gas constant of dry air (J/(kg K))
R_AIR_JPKGK = 287.05287
_G0 = 9.80665                    # standard gravity, m/s^2
_LAPSE_KPM = 0.0065              # troposphere lapse rate, K/m
_H_TROPO_M = 11000.0
_T_TROPO_K = T0_K - _LAPSE_KPM * _H_TROPO_M
_P_TROPO_PA = P0_PA * (_T_TROPO_K / T0_K) ** (_G0 / (R_AIR_JPKGK * _LAPSE_KPM))


def isa_pressure_temperature(height_m: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """ISA static pressure (Pa) and temperature (K) at ``height_m`` (m, valid to 20 km).

    Troposphere ``T = T0 - L h``, ``p = p0 (T / T0)^(g0 / (R L))``; above 11 km
    ``p = p11 exp(-g0 (h - 11000) / (R T11))`` at ``T11 = 216.65 K``.
    """
    h = np.asarray(height_m, dtype=np.float64)
    tropo = h <= _H_TROPO_M
    t = np.where(tropo, T0_K - _LAPSE_KPM * h, _T_TROPO_K)
    p = np.where(tropo, P0_PA * (np.maximum(t, 1.0) / T0_K) ** (_G0 / (R_AIR_JPKGK * _LAPSE_KPM)),
                 _P_TROPO_PA * np.exp(-_G0 * (h - _H_TROPO_M) / (R_AIR_JPKGK * _T_TROPO_K)))
    return p, t


def density_from_pressure_temperature(pressure_pa: np.ndarray | float,
                                      temperature_k: np.ndarray | float) -> np.ndarray:
    """Air density (kg/m^3) of dry air by the ideal-gas law ``rho = p / (R T)``."""
    return np.asarray(pressure_pa, dtype=np.float64) / (
        R_AIR_JPKGK * np.asarray(temperature_k, dtype=np.float64))


def isa_density(height_m: np.ndarray | float) -> np.ndarray:
    """ISA air density (kg/m^3) at ``height_m`` (m)."""
    return density_from_pressure_temperature(*isa_pressure_temperature(height_m))


def eas2tas(density_kgpm3: np.ndarray | float) -> np.ndarray:
    """True over equivalent airspeed, ``sqrt(rho0 / rho)`` (1)."""
    return np.sqrt(RHO0_KGPM3 / np.asarray(density_kgpm3, dtype=np.float64))
