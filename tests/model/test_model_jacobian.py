"""The complex-step Jacobian against central differences over a step-size sweep."""

import numpy as np
import pytest

from fprlog.bench.scenarios import study_problem
from fprlog.model.parameters import IMU_PARAMS, state_names
from fprlog.model.problem import OutputErrorProblem
from fprlog.sim.aiding import GpsNoise
from fprlog.sim.flight import simulate_flight
from fprlog.sim.simdata import nav_segments

STEPS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7)


def _fd_agreement(prob, theta):
    """Per column: best relative difference between J and central differences."""
    J = prob.jacobian(theta)
    worst = 0.0
    for k in range(prob.n_params):
        e = np.zeros(prob.n_params)
        best = np.inf
        for h in STEPS:
            e[k] = h * prob.scale[k]
            fd = (prob.residuals(theta + e) - prob.residuals(theta - e)) / (2 * e[k])
            best = min(best, np.linalg.norm(fd - J[:, k]) / np.linalg.norm(J[:, k]))
        worst = max(worst, best)
    return worst, J


@pytest.mark.parametrize("test_set", [1, 3, 5])
def test_jacobian_matches_central_differences_on_study_sets(test_set):
    prob, x_true = study_problem(test_set, noise=1.0, seed=2)
    theta = x_true + 0.3 * prob.scale * np.linspace(-1, 1, prob.n_params)
    worst, J = _fd_agreement(prob, theta)
    assert worst < 1e-6
    assert np.all(np.linalg.norm(J, axis=0) > 0)


def test_jacobian_matches_central_differences_on_nav_flight():
    """Every parameter family: IMU, time offset, wind and its drift, output gain/bias (the
    pitot channel, linear in pressure, among them), initial states, on two segments (the
    block-sparse complex-step path)."""
    flight = simulate_flight("m3", seed=11, noise="mems", imu_rate=50, errors="random",
                             gps=GpsNoise(latency=0.05), wind_ned=(3.0, -2.0, 0.0))
    segs = nav_segments(flight, 2)
    names = (list(IMU_PARAMS) + ["gps_time_offset", "wind_n", "wind_e", "wind_n_rate",
                                 "wind_e_rate", "out.yaw.bias",
                                 "out.pitot_airspeed.gain", "out.pitot_airspeed.bias"]
             + [f"seg1.{s}" for s in state_names(True)] + ["seg0.roll", "seg0.vel_n"])
    prob = OutputErrorProblem(segs, form="nav", estimate=names)
    rng = np.random.default_rng(1)
    theta = prob.x_nominal + rng.uniform(-0.2, 0.2, prob.n_params) * prob.scale
    worst, J = _fd_agreement(prob, theta)
    assert worst < 1e-6
    # seg1's initial state cannot move seg0's residuals: the block structure is real
    seg0_rows = prob.output_slices[0].start, prob.output_slices[len(prob.output_slices) // 2].start
    k = prob.param_names.index("seg1.vel_n")
    assert np.all(J[seg0_rows[0]:seg0_rows[1], k] == 0.0)


def test_jacobian_counts_one_simulation_per_parameter():
    prob, x_true = study_problem(5, noise=0.0)
    prob.nfev = 0
    prob.jacobian(x_true)
    assert prob.nfev == 12
    prob.residuals_batch(np.tile(x_true, (7, 1)))
    assert prob.nfev == 19
