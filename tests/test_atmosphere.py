"""The ISA against the ICAO standard atmosphere's tabulated values (ISO 2533:1975)."""

import numpy as np
import pytest

from fprlog.atmosphere import (RHO0_KGPM3, density_from_pressure_temperature, eas2tas,
                               isa_density, isa_pressure_temperature)

# height (m), pressure (Pa), temperature (K), density (kg/m^3): ICAO standard atmosphere table
ISA_TABLE = [
    (0.0, 101325.0, 288.15, 1.2250),
    (1000.0, 89874.6, 281.65, 1.1116),
    (3000.0, 70108.5, 268.65, 0.90912),
    (11000.0, 22632.1, 216.65, 0.36392),
    (15000.0, 12044.6, 216.65, 0.19367),
]


@pytest.mark.parametrize("height_m, p_pa, t_k, rho", ISA_TABLE)
def test_isa_matches_the_icao_table(height_m, p_pa, t_k, rho):
    p, t = isa_pressure_temperature(height_m)
    assert float(p) == pytest.approx(p_pa, rel=2e-5)        # tolerance: relative, 1
    assert float(t) == pytest.approx(t_k, abs=0.01)         # K
    assert float(isa_density(height_m)) == pytest.approx(rho, rel=2e-4)


def test_eas2tas_is_one_at_sea_level_and_grows_with_height():
    assert float(eas2tas(RHO0_KGPM3)) == pytest.approx(1.0, abs=1e-12)
    r = eas2tas(isa_density(np.array([0.0, 850.0, 3000.0])))
    assert np.all(np.diff(r) > 0)
    assert float(r[1]) == pytest.approx(1.0419, abs=2e-4)   # 850 m, 1


def test_density_from_pressure_temperature_is_the_ideal_gas_law():
    assert float(density_from_pressure_temperature(101325.0, 288.15)) == pytest.approx(
        1.2250, rel=1e-4)
