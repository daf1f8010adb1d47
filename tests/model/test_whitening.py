"""Whitening of the coloured output errors: the filter against a dense Cholesky, the
bound, the GLS problem on a simulated flight."""

import numpy as np
import pytest

from fprlog.model.joint import common_system

from fprlog.model.whitening import (ChannelNoise, GLSProblem, SegmentProcess, Whitener, crlb,
                                    dense_covariance, gls_covariance, ins_error_covariance,
                                    noise_model)


def _whitener(rng, n=90, gap=True, tau=7.0):
    """Two channels sampled irregularly over two segments (a gap between them), one with
    a Gauss-Markov error, both seeing a random 9-state random walk per segment."""
    t1 = np.cumsum(rng.uniform(0.05, 0.3, n // 2))
    t2 = t1[-1] + (5.0 if gap else 0.0) + np.cumsum(rng.uniform(0.05, 0.3, n - n // 2))
    t = np.r_[t1, t2]
    rows = np.arange(n)
    a, b = rows[::2], rows[1::2]
    chans = [ChannelNoise("a", a, t[a], rng.uniform(0.5, 1.5, a.size),
                          rng.uniform(0.5, 2.0, a.size), tau),
             ChannelNoise("b", b, t[b], rng.uniform(0.5, 1.5, b.size), np.zeros(b.size), 0.0)]
    segs = []
    for sel in (rows[:n // 2], rows[n // 2:]):
        inc = rng.standard_normal((sel.size, 9, 3)) * 0.1
        cov = np.cumsum(inc @ inc.transpose(0, 2, 1), axis=0)
        segs.append(SegmentProcess(sel, t[sel], rng.standard_normal((sel.size, 9)), cov))
    return Whitener(chans, segs, n)


def test_the_dense_covariance_is_that_of_the_drawn_random_walk():
    """The test's reference Sigma must not share the filter's equations: its process
    block against the sample covariance of drawn paths of the INS error state."""
    rng = np.random.default_rng(3)
    w = _whitener(rng, n=20)
    D = w.process_draws(40000, rng)
    emp = D.T @ D / D.shape[0]
    ref = dense_covariance(w) - dense_covariance(Whitener(
        w.channels, [SegmentProcess(s.rows, s.time, s.sens, 0 * s.cov) for s in w.segments],
        w.m))
    np.testing.assert_allclose(emp, ref, atol=0.04 * np.abs(ref).max())


def test_filter_innovations_equal_the_inverse_cholesky_factor():
    rng = np.random.default_rng(1)
    w = _whitener(rng)
    S = dense_covariance(w)
    L = np.linalg.cholesky(S)
    Y = rng.standard_normal((w.m, 3))
    np.testing.assert_allclose(w.apply(Y), np.linalg.solve(L, Y), rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(w.log_det(), np.linalg.slogdet(S)[1], rtol=1e-9)
    # vectors and matrices whiten alike; rows in no channel pass through
    w2 = Whitener(w.channels, w.segments, w.m + 2)
    y = np.r_[Y[:, 0], 5.0, -1.0]
    np.testing.assert_allclose(w2.apply(y)[-2:], [5.0, -1.0])
    np.testing.assert_allclose(w2.apply(y)[:-2], w.apply(Y[:, 0]))


def test_a_wrong_covariance_does_not_whiten():
    """The comparison can fail: the same filter against a Sigma with another time constant,
    or without the coupling of the channels through the shared state."""
    rng = np.random.default_rng(2)
    w = _whitener(rng, gap=False)
    Y = rng.standard_normal((w.m, 2))
    got = w.apply(Y)
    other = Whitener([ChannelNoise(**{**c.__dict__, "gm_tau": 2 * c.gm_tau}) for c in w.channels],
                     w.segments, w.m)
    ref = np.linalg.solve(np.linalg.cholesky(dense_covariance(other)), Y)
    assert np.max(np.abs(got - ref)) > 1e-3
    S = dense_covariance(w)
    a, b = w.channels[0].rows, w.channels[1].rows
    S[np.ix_(a, b)] = 0.0
    S[np.ix_(b, a)] = 0.0
    ref = np.linalg.solve(np.linalg.cholesky(S), Y)
    assert np.max(np.abs(got - ref)) > 1e-3


def test_ins_error_covariance_at_rest_is_the_closed_form():
    """Level and at rest (f^n = -g down): the pitch error is a random walk of the gyro's y
    noise, the north velocity its tilt integrated plus the accelerometer's walk:
    xi_theta = int w_gy, xi_vN = int (g s w_gy + w_aN) ds, so Var xi_vN = g^2 q t^3 / 3
    + q_a t and Cov(xi_theta, xi_vN) = g q t^2 / 2 (q = sigma^2 h the noise densities)."""
    h, n, g = 0.02, 1501, 9.81
    t = np.arange(n) * h
    gyro = np.zeros((n, 3))
    accel = np.tile([0.0, 0.0, -g], (n, 1))
    sg, sa = 1e-3, 2e-2
    C = ins_error_covariance(t, gyro, accel, np.zeros(3), np.array([sg, sg, sg, sa, sa, sa]))
    T = t[-1]
    qg, qa = sg ** 2 * h, sa ** 2 * h
    # order: vel_n vel_e vel_d roll pitch yaw pos_n pos_e pos_d
    np.testing.assert_allclose(C[-1, 4, 4], qg * T, rtol=2e-3)
    np.testing.assert_allclose(C[-1, 0, 0], g ** 2 * qg * T ** 3 / 3 + qa * T, rtol=5e-3)
    np.testing.assert_allclose(C[-1, 4, 0], g * qg * T ** 2 / 2, rtol=5e-3)
    np.testing.assert_allclose(C[-1, 3, 1], -g * qg * T ** 2 / 2, rtol=5e-3)
    np.testing.assert_allclose(C[-1, 2, 2], qa * T, rtol=2e-3)
    # the position: xi_pN = int (g s^2 / 2 w_gy + s w_aN) ds
    np.testing.assert_allclose(C[-1, 6, 6], g ** 2 * qg * T ** 5 / 20 + qa * T ** 3 / 3,
                               rtol=5e-3)
    assert np.all(np.diff(C[:, 0, 0]) >= 0)


def test_crlb_is_the_dense_gls_bound():
    rng = np.random.default_rng(4)
    w = _whitener(rng)
    J = rng.standard_normal((w.m, 3)) * [1.0, 1e-3, 1e3]
    S = dense_covariance(w)
    ref = np.sqrt(np.diag(np.linalg.inv(J.T @ np.linalg.solve(S, J))))
    Jw = w.apply(J)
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
    assert by["yaw"].gm_sigma.max() > 0
    # the replays' velocity errors grow along a segment; whitened they no longer do
    P = errors.process[:, by["vel_n"].rows]
    growth = np.abs(P[:, -20:]).mean() / np.abs(P[:, :20]).mean()
    assert growth > 3
    Pw = w.apply(errors.process.T).T[:, by["vel_n"].rows]
    assert np.abs(Pw[:, -20:]).mean() / np.abs(Pw[:, :20]).mean() < growth / 2
    assert np.mean(Pw ** 2) < 1.0
    # the channels' levels from the innovations: the whitened residuals come close to unit
    # mean square per channel (the shared INS state keeps the IMU's level), which the error
    # model's own levels do not give
    _, r, _, _ = common_system(prob, x)
    dev = np.abs(np.log([np.mean(w.apply(r)[c.rows] ** 2) for c in w.channels]))
    w0 = noise_model(prob, x, errors, level_rounds=0)
    dev0 = np.abs(np.log([np.mean(w0.apply(r)[c.rows] ** 2) for c in w0.channels]))
    assert np.median(dev) < 0.1 and dev.max() < 0.7 and dev0.max() > 2 * dev.max()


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
    # the bound of the model is what the Monte-Carlo sigma approaches
    ratio = bound / sigma
    assert np.all(ratio > 0.5) and np.all(ratio < 2.0)
    truth = flight.truth["parameters"]
    err = np.array([res.x[i] - truth[n]["value"] for i, n in enumerate(prob.common)])
    assert np.mean(np.abs(err / sigma) < 3) > 0.8


def test_the_ins_error_state_has_the_replays_covariance(m3_joint):
    """Independent of the filter: the sample covariance of the IMU-noise replays through
    the nonlinear model against M_i C(t) M_j^T, per channel and between channels."""
    _, prob, x = m3_joint
    errors = prob.error_model(x, replays=100, seed=1)
    w = noise_model(prob, x, errors)
    name = {r: c.name for c in w.channels for r in c.rows}
    for s in w.segments:
        P = errors.process[:, s.rows]
        emp = P.T @ P / P.shape[0]
        names = np.array([name[r] for r in s.rows])
        model = np.einsum("ia,iab,ib->i", s.sens, s.cov, s.sens)
        # over the segment's second half: 100 replays give a variance to about 14 %
        for n in ("roll", "pitch", "yaw", "vel_n", "vel_e", "pos_n", "pos_e"):
            sel = np.flatnonzero(names == n)
            sel = sel[sel.size // 2:]
            ratio = np.diag(emp)[sel].sum() / model[sel].sum()
            assert 0.7 < ratio < 1.4, (n, ratio)
        for a, b in (("pitch", "vel_n"), ("roll", "vel_e"), ("pitch", "pos_n")):
            i, j = np.flatnonzero(names == a)[-1], np.flatnonzero(names == b)[-1]
            k = i if s.time[i] <= s.time[j] else j
            c_model = s.sens[i] @ s.cov[k] @ s.sens[j] / np.sqrt(model[i] * model[j])
            c_emp = emp[i, j] / np.sqrt(emp[i, i] * emp[j, j])
            assert abs(c_model) > 0.2 and abs(c_emp - c_model) < 0.2, (a, b, c_emp, c_model)


def test_gls_jacobians_from_the_blocks_are_the_dense_ones_whitened(m3_joint):
    """The whitened Jacobians built from the blocks' used rows and whitened in place are,
    bit for bit, the dense Jacobian's used rows, weighted, whitened; ``overwrite`` whitens
    the array given and leaves a copy's result unchanged."""
    _, prob, x = m3_joint
    errors = prob.error_model(x, replays=8, seed=0)
    w = noise_model(prob, x, errors)
    gls = GLSProblem(prob, w)
    use, _ = prob.used_rows()
    wt = prob.row_weight[use]
    r, J = prob.raw_residuals_and_jacobian(x)
    got_r, got_J = gls.residuals_and_jacobian(x)
    np.testing.assert_array_equal(got_r, w.apply(r[use] * wt))
    np.testing.assert_array_equal(got_J, w.apply(J[use] * wt[:, None]))
    np.testing.assert_array_equal(gls.jacobian(x), w.apply(prob.jacobian(x)[use]))
    M = J[use] * wt[:, None]
    ref = w.apply(M)
    out = w.apply(M, overwrite=True)
    assert out is M
    np.testing.assert_array_equal(out, ref)


def test_a_child_compiles_the_whitening_kernels_for_the_types_a_whitener_passes(tmp_path):
    """compile_kernels in one process fills the cache; a second process finds them cached
    and whitens a channel built as noise_model builds one without compiling (no miss)."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "FPRLOG_CACHE_DIR": str(tmp_path)}
    first = subprocess.run([sys.executable, "-c",
                            "from fprlog.model.whitening import compile_kernels as c; c()"],
                           env=env, capture_output=True, text=True, timeout=900)
    assert first.returncode == 0, first.stderr
    check = (
        "import numpy as np\n"
        "from fprlog.jit import compile_stats\n"
        "from fprlog.model.whitening import (ChannelNoise, SegmentProcess, Whitener,\n"
        "                                   ins_error_covariance, kernels_are_cached)\n"
        "assert kernels_are_cached()\n"
        "t = np.arange(50.0) * 0.1; sel = np.arange(50)[::2]\n"
        "c = ChannelNoise('x', sel, t[sel], np.ones(50)[sel], np.ones(50)[sel], 3.0)\n"
        "cov = np.cumsum(np.ones((25, 9, 9)) * np.eye(9), axis=0)\n"
        "s = SegmentProcess(sel, t[sel], np.ascontiguousarray(np.ones((50, 9))[sel]), cov)\n"
        "Whitener([c], [s], 50).apply(np.ones((50, 2)))\n"
        "ins_error_covariance(t, np.ones((50, 3)), np.ones((50, 3)), np.zeros(3), np.ones(6),\n"
        "                     earth_rate=np.zeros(3))\n"
        "st = compile_stats()\n"
        "for k in ('_ins_cov_kernel', '_gains', '_apply'):\n"
        "    s = st['fprlog.model.whitening.' + k]\n"
        "    assert s['cache_hits'] >= 1 and s['cache_misses'] == 0, (k, s)\n")
    second = subprocess.run([sys.executable, "-c", check], env=env, capture_output=True,
                            text=True, timeout=600)
    assert second.returncode == 0, second.stderr
