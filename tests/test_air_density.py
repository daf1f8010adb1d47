"""The air density at the airspeed samples: the best source the log holds, in order."""

import numpy as np
import pytest

from fprlog.air_density import DENSITY_SIGMA_REL, airspeed_density
from fprlog.atmosphere import RHO0_KGPM3, density_from_pressure_temperature, isa_density
from fprlog.flightlog import FlightLog, Stream

T = np.linspace(0.0, 10.0, 11)


def _log(*, density=None, pressure=None, baro_temp=None, pitot_temp=None) -> FlightLog:
    cols = {"airspeed": np.full(T.size, 20.0)}
    if pitot_temp is not None:
        cols["temperature"] = np.full(T.size, pitot_temp)
    log = FlightLog(path="x.bin", format="dataflash")
    log.airspeed = Stream("airspeed", T, cols, notes={"airspeed_kind": "indicated"})
    baro = {k: np.full(T.size, v) for k, v in (("density", density), ("pressure", pressure),
                                                ("temperature", baro_temp)) if v is not None}
    if baro:
        log.extra["barometer"] = Stream("barometer", T, baro)
    return log


HEIGHT = np.full(T.size, 850.0)


@pytest.mark.parametrize("kw, source, rho", [
    ({"density": 1.10, "pressure": 90000.0, "baro_temp": 20.0}, "logged density", 1.10),
    ({"pressure": 90000.0, "baro_temp": 40.0, "pitot_temp": 10.0},
     "barometer and airspeed-sensor temperature",
     float(density_from_pressure_temperature(90000.0, 283.15))),
    ({"pressure": 90000.0, "baro_temp": 20.0}, "barometer pressure and temperature",
     float(density_from_pressure_temperature(90000.0, 293.15))),
    ({}, "ISA at the GPS height", float(isa_density(850.0))),
    # a pitot temperature of 85 degC is a sensor's, not the air's: the barometer's is used
    ({"pressure": 90000.0, "baro_temp": 20.0, "pitot_temp": 85.0},
     "barometer pressure and temperature",
     float(density_from_pressure_temperature(90000.0, 293.15))),
])
def test_density_comes_from_the_best_source_the_log_holds(kw, source, rho):
    d = airspeed_density(_log(**kw), T, T, HEIGHT)
    assert d.source == source and d.sigma_rel == DENSITY_SIGMA_REL[source]
    assert np.allclose(d.density_kgpm3, rho, rtol=1e-12)          # tolerance: relative, 1
    assert np.allclose(d.eas2tas, np.sqrt(RHO0_KGPM3 / rho), rtol=1e-12)


def test_prepare_converts_only_an_indicated_airspeed():
    """An indicated airspeed enters the model times EAS2TAS; a true one as logged."""
    from fprlog.sim.flight import simulate_flight
    from fprlog.prepare import prepare

    log = simulate_flight("plane", seed=3, noise="mems", duration_s=40).log
    p = prepare(log)
    assert p.airspeed_kind == "indicated"
    assert np.allclose(p.airspeed_true, p.airspeed * p.airspeed_density.eas2tas)
    log.airspeed.notes["airspeed_kind"] = "true"
    q = prepare(log)
    assert q.airspeed_kind == "true" and q.airspeed_density is None
    assert np.array_equal(q.airspeed_true, q.airspeed)
