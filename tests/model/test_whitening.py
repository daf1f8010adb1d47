"""Whitening of the coloured output errors: the filter against a dense Cholesky, the
bound, the GLS problem on a simulated flight."""

import numpy as np
import pytest

from fprlog.model.whitening import (ChannelNoise, GLSProblem, Whitener, crlb, dense_covariance,
                                    gls_covariance, noise_model, process_levels)


def _channel(rng, n=120, gap=True):
    """Two segments of irregular sampling, a gap between them, all three process levels."""
    t1 = np.cumsum(rng.uniform(0.05, 0.3, n // 2))
    t2 = t1[-1] + (5.0 if gap else 0.0) + np.cumsum(rng.uniform(0.05, 0.3, n - n // 2))
    t = np.r_[t1, t2]
    start = np.r_[np.full(n // 2, -0.4), np.full(n - n // 2, t2[0] - 0.2)]
    q = np.r_[np.tile([0.3, 0.02, 0.001], (n // 2, 1)), np.tile([0.1, 0.05, 0.0], (n - n // 2, 1))]
    return ChannelNoise("c", np.arange(n), t, rng.uniform(0.5, 1.5, n),
                        rng.uniform(0.5, 2.0, n), 7.0, rng.uniform(0.8, 1.2, n), q, start)


def _brownian_integrals(ts: np.ndarray, draws: int, rng) -> tuple:
    """Monte-Carlo paths of W, int W, int int W on a fine grid, sampled at ``ts``."""
    dt = 1e-3
    grid = np.arange(0.0, ts.max() + dt, dt)
    dW = rng.standard_normal((draws, grid.size)) * np.sqrt(dt)
    W = np.cumsum(dW, axis=1)
    I1 = np.cumsum(W, axis=1) * dt
    I2 = np.cumsum(I1, axis=1) * dt
    idx = np.searchsorted(grid, ts)
    return W[:, idx], I1[:, idx], I2[:, idx]


def test_the_dense_autocovariances_are_those_of_brownian_motion_and_its_integrals():
    """The test's reference Sigma must not share the filter's equations: check its process
    kernel against simulated paths of W and its integrals."""
    rng = np.random.default_rng(3)
    ts = np.array([0.3, 0.8, 1.5])
    W, I1, I2 = _brownian_integrals(ts, 20000, rng)
    for q, path in (([1, 0, 0], W), ([0, 1, 0], I1), ([0, 0, 1], I2)):
        c = ChannelNoise("c", np.arange(3), ts, np.zeros(3), np.zeros(3), 0.0, np.ones(3),
                         np.tile(q, (3, 1)).astype(float), np.zeros(3))
        emp = path.T @ path / path.shape[0]
        np.testing.assert_allclose(dense_covariance(c), emp, rtol=0.06,
                                   atol=0.02 * emp.max())


def test_filter_innovations_equal_the_inverse_cholesky_factor():
    rng = np.random.default_rng(1)
    c = _channel(rng)
    S = dense_covariance(c)
    L = np.linalg.cholesky(S)
    Y = rng.standard_normal((c.rows.size, 3))
    w = Whitener([c], c.rows.size)
    np.testing.assert_allclose(w.apply(Y), np.linalg.solve(L, Y), rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(w.log_det(), np.linalg.slogdet(S)[1], rtol=1e-9)
    # vectors and matrices whiten alike; rows in no channel pass through
    w2 = Whitener([c], c.rows.size + 2)
    y = np.r_[Y[:, 0], 5.0, -1.0]
    np.testing.assert_allclose(w2.apply(y)[-2:], [5.0, -1.0])
    np.testing.assert_allclose(w2.apply(y)[:-2], w.apply(Y[:, 0]))


def test_a_wrong_autocovariance_does_not_whiten():
    """The comparison can fail: the same filter against a Sigma with another time constant."""
    rng = np.random.default_rng(2)
    c = _channel(rng, gap=False)
    other = ChannelNoise(**{**c.__dict__, "gm_tau": 2 * c.gm_tau})
    Y = rng.standard_normal((c.rows.size, 2))
    got = Whitener([c], c.rows.size).apply(Y)
    ref = np.linalg.solve(np.linalg.cholesky(dense_covariance(other)), Y)
    assert np.max(np.abs(got - ref)) > 1e-3


def test_process_levels_recover_the_intensities():
    s = np.linspace(0.1, 30.0, 200)
    q = np.array([2e-4, 3e-6, 1e-8])
    var = q[0] * s + q[1] * s ** 3 / 3 + q[2] * s ** 5 / 20
    np.testing.assert_allclose(process_levels(var, s), q, rtol=1e-6)
    assert np.all(process_levels(np.zeros(5), s[:5]) == 0)


def test_crlb_is_the_dense_gls_bound():
    rng = np.random.default_rng(4)
    c = _channel(rng)
    J = rng.standard_normal((c.rows.size, 3)) * [1.0, 1e-3, 1e3]
    S = dense_covariance(c)
    ref = np.sqrt(np.diag(np.linalg.inv(J.T @ np.linalg.solve(S, J))))
    Jw = Whitener([c], c.rows.size).apply(J)
    np.testing.assert_allclose(crlb(Jw), ref, rtol=1e-6)
    np.testing.assert_allclose(crlb(Jw, np.array([2])), ref[2:], rtol=1e-6)


# ------------------------------------------------------------------ on a simulated flight
@pytest.fixture(scope="module")
def m3_joint():
    from fprlog.model.joint import JointProblem, robust_fit
    from fprlog.model.parameters import IMU_PARAMS
    from fprlog.sim.flight import simulate_flight
    from fprlog.sim.simdata import nav_segments

    flight = simulate_flight("m3", seed=5, noise="mems", errors="random", imu_rate=50.0)
    segs = nav_segments(flight, 2)
    prob = JointProblem(segs, list(IMU_PARAMS))
    fit = robust_fit(prob, prob.x_nominal, method="levenberg-marquardt", rounds=1)
    return flight, prob, fit.x


def test_noise_model_covers_every_used_row_and_whitens_the_replays(m3_joint):
    _, prob, x = m3_joint
    errors = prob.error_model(x, replays=40, seed=0)
    w = noise_model(prob, x, errors)
    use, slices = prob.used_rows()
    rows = np.sort(np.concatenate([c.rows for c in w.channels]))
    np.testing.assert_array_equal(rows, np.flatnonzero(~prob.prior_rows[use]))
    names = {c.name for c in w.channels}
    assert {"pos_n", "vel_n", "roll", "yaw"} <= names
    by = {c.name: c for c in w.channels}
    # velocity: the integrated IMU noise found in the replays; attitude: its slow error
    assert by["vel_n"].q.max() > 0 and by["yaw"].gm_sigma.max() > 0
    # the replays' velocity errors grow along a segment; whitened they no longer do
    P = errors.process[:, by["vel_n"].rows]
    assert np.abs(P[:, -20:]).mean() > 3 * np.abs(P[:, :20]).mean()
    Pw = w.apply(errors.process.T).T[:, by["vel_n"].rows]
    assert np.abs(Pw[:, -20:]).mean() < 1.5 * np.abs(Pw[:, :20]).mean()


def test_gls_problem_satisfies_the_contract_and_its_fit_moves_little(m3_joint):
    from fprlog.optimizers import minimize
    from fprlog.optimizers.base import Problem

    flight, prob, x = m3_joint
    errors = prob.error_model(x, replays=40, seed=0)
    w = noise_model(prob, x, errors)
    gls = GLSProblem(prob, w)
    assert isinstance(gls, Problem)
    n0 = prob.nfev
    R = gls.residuals_batch(np.vstack([x, x]))
    assert R.shape == (2, w.m) and prob.nfev - n0 == 2
    assert gls.objectives(x).shape == (gls.n_objectives,)
    res = minimize(gls, x, method="levenberg-marquardt")
    assert gls.cost(res.x) <= gls.cost(x) + 1e-9
    r, Jw = gls.residuals_and_jacobian(res.x)
    nc = prob.n_common
    bound = crlb(Jw, np.arange(nc))
    parts = gls_covariance(Jw, w, errors)
    sigma = np.sqrt(np.diag(parts["process"] + parts["output"]))[:nc]
    assert np.all(np.isfinite(bound)) and np.all(bound > 0)
    # the bound of the model is what the Monte-Carlo sigma approaches, up to the
    # correlation between channels the whitener leaves out
    ratio = bound / sigma
    assert np.all(ratio > 0.2) and np.all(ratio < 3.0)
    truth = flight.truth["parameters"]
    err = np.array([res.x[i] - truth[n]["value"] for i, n in enumerate(prob.common)])
    assert np.mean(np.abs(err / sigma) < 3) > 0.8
