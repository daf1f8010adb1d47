"""Identifiability screening and honest sigmas (fprlog.model.fit)."""

import numpy as np
import pytest

from fprlog.model.fit import fit_identifiable
from fprlog.model.parameters import IMU_PARAMS, state_names
from fprlog.model.problem import OutputErrorProblem
from fprlog.sim.flight import simulate_flight
from fprlog.sim.simdata import nav_segments


@pytest.fixture(scope="module")
def m1_fit():
    """M1: wings level, constant altitude, almost no lateral specific force."""
    flight = simulate_flight("m1", seed=2, noise="mems", errors="random")
    (seg,) = nav_segments(flight)
    names = list(IMU_PARAMS) + [f"seg0.{s}" for s in state_names(True)]
    prob = OutputErrorProblem(seg, form="nav", estimate=names)
    return flight, prob, fit_identifiable(prob)


def test_no_lateral_excitation_leaves_accel_gain_y_at_one(m1_fit):
    flight, prob, res = m1_fit
    assert res.identifiable["accel_gain_y"] is False
    assert res.values["accel_gain_y"] == 1.0
    assert np.isnan(res.sigma["accel_gain_y"])
    assert "accel_gain_y" in res.reasons
    assert "accel_gain_y" not in res.problem.param_names
    # the well-excited biases stay identifiable, with finite sigmas near the truth
    truth = flight.errors.as_params()
    for name in ("gyro_bias_x", "gyro_bias_y", "accel_bias_y"):
        assert res.identifiable[name]
        assert abs(res.values[name] - truth[name]) < 0.1 * prob.scale[prob.param_names.index(name)]
        assert 0 < res.sigma[name] < np.inf
    # the original problem is left as it was
    assert prob.param_names[:12] == list(IMU_PARAMS)


def test_screening_reports_every_fixed_parameter(m1_fit):
    _, prob, res = m1_fit
    fixed = [n for n, ok in res.identifiable.items() if not ok]
    assert set(fixed) == set(res.reasons)
    assert set(res.problem.param_names) == {n for n, ok in res.identifiable.items() if ok}
    assert res.nfev > 0 and res.rounds >= 2
