"""The central-difference Jacobian against an independent reference: Richardson
extrapolation of central differences at two other, larger steps (O(h^4))."""

import numpy as np
import pytest

from fprlog.bench.scenarios import study_problem
from fprlog.model.parameters import IMU_PARAMS, state_names
from fprlog.model.problem import OutputErrorProblem
from fprlog.sim.aiding import GpsNoise
from fprlog.sim.flight import simulate_flight
from fprlog.sim.simdata import nav_segments

#: the reference's steps (fractions of each parameter's scale): far from CENTRAL_STEP, so
#: that the two cannot agree by construction
H_REF = 2e-3
#: measured worst column error of the Jacobian against the reference (relative to the
#: column's norm; rounding, ~eps |r| / h, dominates in weak columns): study sets 1, 3 and 5
#: 1.3e-8, 7.4e-9, 1.4e-6 (accel_gain_y, the weakest column), nav flight 6.4e-8; bound 3x
WORST = {1: 4e-8, 3: 3e-8, 5: 4e-6, "nav": 2e-7}


def _central(prob, theta, k, h):
    e = np.zeros(prob.n_params)
    e[k] = h * prob.scale[k]
    return (prob.residuals(theta + e) - prob.residuals(theta - e)) / (2 * e[k])


def _fd_agreement(prob, theta):
    """Per column: relative difference between J and the Richardson-extrapolated central
    differences ``(4 D(h / 2) - D(h)) / 3`` at ``h = H_REF``."""
    J = prob.residuals_and_jacobian(theta)[1]
    worst = 0.0
    for k in range(prob.n_params):
        ref = (4.0 * _central(prob, theta, k, H_REF / 2) - _central(prob, theta, k, H_REF)) / 3.0
        worst = max(worst, np.linalg.norm(ref - J[:, k]) / np.linalg.norm(ref))
    return worst, J


@pytest.mark.parametrize("test_set", [1, 3, 5])
def test_jacobian_matches_central_differences_on_study_sets(test_set):
    prob, x_true = study_problem(test_set, noise=1.0, seed=2)
    theta = x_true + 0.3 * prob.scale * np.linspace(-1, 1, prob.n_params)
    worst, J = _fd_agreement(prob, theta)
    assert worst < WORST[test_set]
    assert np.all(np.linalg.norm(J, axis=0) > 0)


def test_jacobian_matches_central_differences_on_nav_flight():
    """Every parameter family: IMU, time offset, wind and its drift, the GPS lever arm,
    output gain/bias (the pitot channel, linear in pressure, among them), initial states, on
    two segments (the block-sparse path)."""
    flight = simulate_flight("m3", seed=11, noise="mems", imu_rate=50, errors="random",
                             gps=GpsNoise(latency=0.05), wind_ned=(3.0, -2.0, 0.0))
    segs = nav_segments(flight, 2)
    names = (list(IMU_PARAMS) + ["gps_time_offset", "wind_n", "wind_e", "wind_n_rate",
                                 "wind_e_rate", "gps_lever_x", "gps_lever_y", "gps_lever_z",
                                 "out.yaw.bias",
                                 "out.pitot_airspeed.gain", "out.pitot_airspeed.bias"]
             + [f"seg1.{s}" for s in state_names(True)] + ["seg0.roll", "seg0.vel_n"])
    prob = OutputErrorProblem(segs, form="nav", estimate=names)
    rng = np.random.default_rng(1)
    theta = prob.x_nominal + rng.uniform(-0.2, 0.2, prob.n_params) * prob.scale
    worst, J = _fd_agreement(prob, theta)
    assert worst < WORST["nav"]
    # seg1's initial state cannot move seg0's residuals: the block structure is real
    seg0_rows = prob.output_slices[0].start, prob.output_slices[len(prob.output_slices) // 2].start
    k = prob.param_names.index("seg1.vel_n")
    assert np.all(J[seg0_rows[0]:seg0_rows[1], k] == 0.0)


def test_jacobians_count_their_simulations():
    """Central: 2n + 1; the optimizer's forward ones (``jacobian``): n + 1."""
    prob, x_true = study_problem(5, noise=0.0)
    prob.nfev = 0
    prob.residuals_and_jacobian(x_true)
    assert prob.nfev == 2 * prob.n_params + 1 == 25
    prob.jacobian(x_true)
    assert prob.nfev == 25 + prob.n_params + 1
    prob.residuals_batch(np.tile(x_true, (7, 1)))
    assert prob.nfev == 25 + 13 + 7


def test_the_optimizers_forward_jacobian_is_close_to_the_central_one():
    """Worst column on study set 5 measured at 2.1e-4 of its norm (the weak accel_gain_y;
    rounding eps |r| / h with h = 1e-7 x the scale); bound about 3x."""
    prob, x_true = study_problem(5, noise=1.0, seed=2)
    theta = x_true + 0.3 * prob.scale * np.linspace(-1, 1, prob.n_params)
    central = prob.residuals_and_jacobian(theta)[1]
    forward = prob.jacobian(theta)
    err = np.linalg.norm(forward - central, axis=0) / np.linalg.norm(central, axis=0)
    assert 0 < err.max() < 7e-4


def test_angle_residuals_that_wrap_between_the_steps_are_unwrapped():
    """A yaw residual at the +-pi wrap: the two differenced points land on either side of
    it, and the column must still be the smooth derivative (not 2 pi / 2h)."""
    flight = simulate_flight("m3", seed=11, noise="mems", imu_rate=50, errors="random")
    segs = nav_segments(flight, 1)
    prob = OutputErrorProblem(segs, form="nav", estimate=["out.yaw.bias", "gyro_bias_z"])
    theta = prob.x_nominal.copy()
    r0 = prob.residuals(theta)
    yaw = prob.output_slices[prob.output_names.index("yaw")]
    # put the first yaw residual just short of +pi: bias = pi - (model - measured)
    k = prob.param_names.index("out.yaw.bias")
    sig = 1.0 / prob._wts[yaw.start]
    theta[k] = np.pi - r0[yaw.start] * sig - 1e-9
    J = prob.residuals_and_jacobian(theta)[1]
    assert prob.residuals(theta)[yaw.start] > 0.99 * np.pi * prob._wts[yaw.start]
    # d yaw residual / d yaw bias is the row weight wherever the residual sits
    np.testing.assert_allclose(J[yaw, k], prob._wts[yaw], rtol=1e-6)
