"""The error model of OutputErrorProblem: IMU noise replays, slow attitude and GPS errors."""

import numpy as np
import pytest

from fprlog.optimizers import minimize
from fprlog.model.parameters import IMU_PARAMS, state_names
from fprlog.model.problem import AIR_DATA_ERROR, AIR_DATA_ERROR_TAU, ATTITUDE_ERROR, \
    ATTITUDE_ERROR_TAU, GPS_WANDER_TAU, \
    OutputErrorProblem
from fprlog.sim.flight import simulate_flight
from fprlog.sim.simdata import nav_segments


@pytest.fixture(scope="module")
def m3_problem():
    flight = simulate_flight("m3", seed=5, noise="mems", errors="random", imu_rate=50.0)
    segs = nav_segments(flight, 2)
    free = list(IMU_PARAMS) + [f"seg{k}.{s}" for k in range(2) for s in state_names(True)]
    prob = OutputErrorProblem(segs, form="nav", estimate=free)
    theta = minimize(prob, prob.x_nominal, method="levenberg-marquardt").x
    prob.reweight(theta)
    return flight, prob, minimize(prob, theta, method="levenberg-marquardt").x


def test_imu_noise_level_is_recovered_from_the_samples(m3_problem):
    flight, prob, _ = m3_problem
    sig = prob.imu_noise_sigma()
    noise = flight.truth["imu_noise"]
    np.testing.assert_allclose(sig[:3], noise["gyro_sigma"], rtol=0.1)
    np.testing.assert_allclose(sig[3:], noise["accel_sigma"], rtol=0.1)


def test_replays_are_linear_reproducible_and_counted(m3_problem):
    _, prob, theta = m3_problem
    sig = prob.imu_noise_sigma()
    n0 = prob.nfev
    a = prob.imu_replays(theta, 3, sigma=sig, seed=1)
    assert prob.nfev - n0 == 4
    b = prob.imu_replays(theta, 3, sigma=2 * sig, seed=1)
    assert a.shape == (3, prob.n_residuals)
    np.testing.assert_array_equal(a, prob.imu_replays(theta, 3, sigma=sig, seed=1))
    # the noise is small: the residual response is nearly linear in it
    assert np.linalg.norm(b - 2 * a) < 0.02 * np.linalg.norm(2 * a)
    # the integrated noise grows along each segment (a random walk)
    rows = prob.output_slices[prob.output_names.index("seg0.vel_n")]
    early, late = np.abs(a[:, rows][:, :20]).mean(), np.abs(a[:, rows][:, -20:]).mean()
    assert late > 3 * early
    assert not np.any(a[:, ~prob.valid])


def test_markov_errors_span_the_segments_with_the_documented_defaults(m3_problem):
    _, prob, theta = m3_problem
    model = prob.error_model(theta, replays=0)
    assert model.process is None
    by = {mk.name: mk for mk in model.markov}
    assert set(by) == {"roll", "pitch", "yaw", "pos_n", "pos_e", "pos_d", "pitot_airspeed"}
    # the air data's turbulence error, in the channel's unit
    air = by["pitot_airspeed"]
    assert air.tau == AIR_DATA_ERROR_TAU
    np.testing.assert_allclose(air.sigma, AIR_DATA_ERROR["pitot_airspeed"]
                               / prob.sigmas()[prob.valid][air.rows])
    yaw = by["yaw"]
    t = prob.row_times()[prob.valid]
    assert yaw.tau == ATTITUDE_ERROR_TAU and by["pos_n"].tau == GPS_WANDER_TAU
    # one error for both segments: its rows cover the whole flight
    span = t[yaw.rows].max() - t[yaw.rows].min()
    assert span > 0.9 * (prob.segments[1].t[-1] - prob.segments[0].t[0])
    w = 1.0 / prob.sigmas()[prob.valid]
    np.testing.assert_allclose(yaw.sigma, ATTITUDE_ERROR["yaw"] * w[yaw.rows])
    # GPS wander from the receiver's h_acc unless given
    h_acc = prob.segments[0].groups[0].sigma["pos_n"]
    np.testing.assert_allclose(by["pos_n"].sigma / w[by["pos_n"].rows], np.max(h_acc))
    given = prob.error_model(theta, replays=0, gps_wander={"pos_n": 0.0},
                             attitude_error={"roll": 0.0})
    assert {mk.name for mk in given.markov} == {"pitch", "yaw", "pos_e", "pos_d",
                                                "pitot_airspeed"}


def test_covariance_adds_what_the_residuals_cannot_show(m3_problem):
    _, prob, theta = m3_problem
    model = prob.error_model(theta, replays=30)
    # the parts of the prior error model (the simulator's own noise levels)
    full = prob.covariance(theta, errors=model, adapt_levels=False)
    resid = prob.covariance(theta, errors=False)
    white = prob.covariance(theta, colored=False)
    np.testing.assert_allclose(full.cov, sum(full.components.values()), rtol=1e-9,
                               atol=1e-12 * np.abs(full.cov).max())
    i = [prob.param_names.index(f"gyro_bias_{a}") for a in "xyz"]
    assert np.all(full.sigma[i] > 3 * white.sigma[i])
    assert np.all(resid.sigma[i] > white.sigma[i])
    # the IMU noise matters for the roll and pitch gyro biases, the slow (attitude) errors
    # for all three
    total = full.cov.diagonal()[i]
    assert np.all(full.components["process"].diagonal()[i[:2]] > 0.1 * total[:2])
    assert np.all(full.components["markov"].diagonal()[i] > 0.05 * total)
    assert np.all(full.components["process"].diagonal() > 0)
    assert np.all(full.components["markov"].diagonal() > 0)
    np.testing.assert_allclose(full.sigma_white, white.sigma)
