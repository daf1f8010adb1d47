"""The one identifiability rule (fprlog.calibrate.identify) on a flight that cannot give
everything: M1, wings level at constant altitude, almost no lateral specific force."""

from __future__ import annotations

import pytest

from fprlog.calibrate import CalibrationOptions, calibrate_log
from fprlog.model.parameters import IMU_PARAMS
from fprlog.sim.flight import simulate_flight


@pytest.fixture(scope="module")
def m1():
    flight = simulate_flight("m1", seed=2, noise="mems", errors="random")
    cal = calibrate_log(flight.log, CalibrationOptions(ukf=False, rest=False, min_flight_s=20.0))
    return flight, cal


def test_no_lateral_excitation_holds_accel_gain_y_at_one(m1):
    flight, cal = m1
    p = cal.report["parameters"]
    assert p["accel_gain_y"]["identifiable"] is False
    assert p["accel_gain_y"]["value"] == 1.0 and p["accel_gain_y"]["sigma"] is None
    assert p["accel_gain_y"]["reason"]
    assert "accel_gain_y" not in cal.problem.param_names
    truth = flight.errors.as_params()
    scale = dict(zip(cal.problem.param_names, cal.problem.scale))
    for name in ("gyro_bias_x", "gyro_bias_y"):
        assert p[name]["identifiable"]
        assert 0 < p[name]["sigma"] <= 0.1 * scale[name]          # the rule's own limit
        assert abs(p[name]["value"] - truth[name]) < 4 * p[name]["sigma"]


def test_every_held_parameter_has_its_reason_and_the_free_set_is_the_problem(m1):
    _, cal = m1
    a = cal.assessment
    held = [n for n in IMU_PARAMS if not a.identifiable[n]]
    # reasons also name the air-data parameters the flight does not determine
    assert held and set(held) == {n for n in a.reasons if n in IMU_PARAMS} - set(a.sources)
    free = [n for n in IMU_PARAMS if a.identifiable[n]]
    effective = set(a.effective)
    assert set(free) | effective == {n for n in cal.problem.param_names if n in IMU_PARAMS}
