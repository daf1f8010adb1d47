"""Covariance and identifiability on linear problems whose answer is known."""

import numpy as np
import pytest

from fprlog.model.uncertainty import (ar1_coefficient, correlation_length, identifiability,
                                      parameter_covariance)


def _ar1(rng, n, phi, sigma=1.0):
    e = rng.normal(0.0, sigma, n)
    x = np.empty(n)
    x[0] = e[0] / np.sqrt(1 - phi**2)
    for i in range(1, n):
        x[i] = phi * x[i - 1] + e[i]
    return x


def _design(n):
    t = np.linspace(0.0, 1.0, n)
    return np.column_stack([np.ones(n), t, np.sin(6 * t)])


def _coverage(phi, colored, trials=300, n=400, seed=1):
    rng = np.random.default_rng(seed)
    X = _design(n)
    truth = np.array([0.3, -1.0, 2.0])
    inside = 0
    for _ in range(trials):
        y = X @ truth + _ar1(rng, n, phi, 0.1)
        est, *_ = np.linalg.lstsq(X, y, rcond=None)
        r = y - X @ est
        # residuals of the cost are r(theta) = X theta - y: J = X
        cov = parameter_covariance(X, -r, colored=colored)
        inside += np.all(np.abs(est - truth) <= 2 * cov.sigma)
    return inside / trials


def test_white_noise_white_covariance_matches_ols_formula():
    rng = np.random.default_rng(0)
    X = _design(200)
    y = X @ np.array([1.0, 2.0, 3.0]) + rng.normal(0, 0.5, 200)
    est, *_ = np.linalg.lstsq(X, y, rcond=None)
    r = X @ est - y
    cov = parameter_covariance(X, r, colored=False)
    expected = np.linalg.inv(X.T @ X) * (r @ r) / (r.size - 3)
    np.testing.assert_allclose(cov.cov_white, expected, rtol=1e-10)
    np.testing.assert_allclose(cov.cov, cov.cov_white)


def test_colored_correction_restores_coverage_that_white_loses():
    white = _coverage(0.95, colored=False)
    col = _coverage(0.95, colored=True)
    # joint 2-sigma coverage of 3 parameters; ideal ~0.87. Strongly autocorrelated
    # residuals make the plain formula badly overconfident.
    assert white < 0.2
    assert 0.78 < col < 0.97


def test_colored_equals_white_for_white_residuals_on_average():
    rng = np.random.default_rng(3)
    X = _design(2000)
    y = X @ np.ones(3) + rng.normal(0, 1, 2000)
    est, *_ = np.linalg.lstsq(X, y, rcond=None)
    cov = parameter_covariance(X, X @ est - y)
    np.testing.assert_allclose(cov.sigma, cov.sigma_white, rtol=0.25)


@pytest.mark.parametrize("phi", [0.0, 0.5, 0.9])
def test_ar1_coefficient_recovers_phi(phi):
    rng = np.random.default_rng(7)
    assert ar1_coefficient(_ar1(rng, 20000, phi)) == pytest.approx(phi, abs=0.02)


def test_correlation_length_of_ar1_grows_with_phi():
    rng = np.random.default_rng(2)
    short = correlation_length(_ar1(rng, 5000, 0.5))
    long_ = correlation_length(_ar1(rng, 5000, 0.98))
    assert short < 10
    assert long_ > 5 * short


def test_slices_are_treated_separately():
    rng = np.random.default_rng(4)
    X = _design(300)
    r1 = rng.normal(0, 1.0, 300)
    r2 = rng.normal(0, 10.0, 300)
    J = np.vstack([X, X])
    cov = parameter_covariance(J, np.concatenate([r1, r2]), [slice(0, 300), slice(300, 600)],
                               colored=False)
    np.testing.assert_allclose(cov.residual_var, [r1 @ r1 / 300, r2 @ r2 / 300])


def test_identifiability_flags_insensitive_and_collinear_parameters():
    rng = np.random.default_rng(5)
    n = 500
    t = np.linspace(0, 1, n)
    J = np.column_stack([np.ones(n), t, np.zeros(n), 2 * t + 1e-9 * rng.normal(size=n)])
    r = rng.normal(0, 0.01, n)
    names = ["a", "b", "dead", "b_copy"]
    ident = identifiability(J, r, names, scale=np.ones(4))
    assert ident.identifiable.tolist()[:3] == [True, True, False] or \
        ident.identifiable.tolist() == [True, False, False, True]
    assert not ident.identifiable[2]
    assert ident.identifiable.sum() == 2
    assert "dead" in ident.reasons
    assert np.isfinite(ident.condition_number)


@pytest.mark.parametrize("rel_max, expected", [(1e-6, 0), (10.0, 2)])
def test_identifiability_threshold_on_relative_sigma(rel_max, expected):
    rng = np.random.default_rng(6)
    X = _design(300)[:, :2]
    ident = identifiability(X, rng.normal(0, 1, 300), ["a", "b"], np.ones(2),
                            rel_sigma_max=rel_max, colored=False)
    assert ident.identifiable.sum() == expected


# ---------------------------------------------------------------- error models
from fprlog.model.uncertainty import ErrorModel, MarkovError, exp_correlation_apply  # noqa: E402


def _gm(rng, t, sigma, tau, trials):
    """Stationary Gauss-Markov samples (len(t), trials) from the exact covariance."""
    C = np.exp(-np.abs(t[:, None] - t[None, :]) / tau)
    L = np.linalg.cholesky(C + 1e-12 * np.eye(t.size))
    return sigma * L @ rng.normal(size=(t.size, trials))


def test_exp_correlation_apply_matches_the_dense_kernel():
    rng = np.random.default_rng(8)
    t = np.sort(np.concatenate([rng.uniform(0, 10, 40), rng.uniform(30, 40, 25)]))
    G = rng.normal(size=(t.size, 3))
    E = np.exp(-np.abs(t[:, None] - t[None, :]) / 7.0)
    np.testing.assert_allclose(exp_correlation_apply(G, t, 7.0), E @ G, rtol=1e-12, atol=1e-12)


def _slow_error_trials(trials=200, seed=9):
    """Linear fits to data with a slow Gauss-Markov error (tau = 3x the record) plus
    white noise: |error| / sigma of the slope with and without the error model, and
    the white variance recovered."""
    rng = np.random.default_rng(seed)
    n, tau, s_gm, s_w = 300, 90.0, 0.5, 0.1
    t = np.linspace(0.0, 30.0, n)
    X = np.column_stack([np.ones(n), t])
    Y = (X @ np.array([1.0, 0.2]))[:, None] + _gm(rng, t, s_gm, tau, trials) \
        + rng.normal(0, s_w, (n, trials))
    errors = ErrorModel(markov=[MarkovError(np.arange(n), t, np.full(n, s_gm), tau)])
    z_model, z_hac, wv = [], [], []
    for y in Y.T:
        est, *_ = np.linalg.lstsq(X, y, rcond=None)
        with_model = parameter_covariance(X, X @ est - y, errors=errors, adapt_levels=False)
        without = parameter_covariance(X, X @ est - y)
        z_model.append((est[1] - 0.2) / with_model.sigma[1])
        z_hac.append((est[1] - 0.2) / without.sigma[1])
        wv.append(with_model.white_var[0])
    return np.abs(z_model), np.abs(z_hac), np.array(wv), s_w**2


def test_markov_error_model_gives_honest_sigmas_where_residual_colour_cannot():
    z_model, z_hac, white_var, true_var = _slow_error_trials()
    # the fit absorbs most of the slow error: the residuals cannot show it
    assert np.mean(z_hac <= 2) < 0.5
    assert 0.9 <= np.mean(z_model <= 2) <= 0.99
    assert 0.55 < np.median(z_model) < 0.8
    # what is left in the residuals beyond the modelled error is the white noise
    assert np.median(white_var) == pytest.approx(true_var, rel=0.3)


def test_process_replays_give_the_covariance_of_the_noise_they_sample():
    """Replays of a known coloured perturbation: the steps' covariance is the exact
    sandwich A^-1 J^T C J A^-1, and the white remainder nets their visible part out."""
    rng = np.random.default_rng(10)
    n = 400
    X = _design(n)
    L = np.tril(np.ones((n, n))) * 0.05            # random walk: integrated white noise
    C = L @ L.T
    P = (L @ rng.normal(size=(n, 4000))).T
    r = L @ rng.normal(size=n)
    r = r - X @ np.linalg.lstsq(X, r, rcond=None)[0]
    cov = parameter_covariance(X, r, errors=ErrorModel(process=P))
    Ainv = np.linalg.inv(X.T @ X)
    exact = Ainv @ X.T @ C @ X @ Ainv
    np.testing.assert_allclose(np.sqrt(np.diag(cov.components["process"])),
                               np.sqrt(np.diag(exact)), rtol=0.05)
    # the residuals hold nothing but the modelled error: the white remainder is at its floor
    assert cov.white_var[0] <= 0.011 * (r @ r) / (n - 3)
    np.testing.assert_allclose(cov.cov, sum(cov.components.values()))


def test_error_model_passes_through_identifiability():
    rng = np.random.default_rng(11)
    n = 300
    t = np.linspace(0, 30, n)
    X = np.column_stack([np.ones(n), t])
    r = rng.normal(0, 0.01, n)
    big = ErrorModel(markov=[MarkovError(np.arange(n), t, np.full(n, 10.0), 100.0)])
    assert identifiability(X, r, ["a", "b"], np.ones(2)).identifiable.all()
    # a slow error of 10 units leaves the offset undetermined at a scale of 1
    ident = identifiability(X, r, ["a", "b"], np.ones(2), errors=big, adapt_levels=False)
    assert not ident.identifiable[0]
    # residuals of 0.01 show no such error: measured from them, it no longer holds the offset
    assert identifiability(X, r, ["a", "b"], np.ones(2), errors=big).identifiable.all()


# ---------------------------------------------------------------- slow-error levels from residuals
from fprlog.model.uncertainty import markov_levels  # noqa: E402


@pytest.mark.parametrize("true_scale", [0.0, 0.3, 1.0, 2.0])
def test_markov_levels_measure_the_slow_error_the_residuals_hold(true_scale):
    """Two segments of 30 s at 5 Hz, each fitting an offset and a slope, with white noise
    (sigma 1) and a Gauss-Markov error of ``true_scale`` x the prior (3, tau 60 s): the level
    found is within its own 2 sd + 30 % of the truth, and never below it by more than that."""
    rng = np.random.default_rng(int(true_scale * 10) + 3)
    t = np.concatenate([np.arange(0, 30, 0.2), 40 + np.arange(0, 30, 0.2)])
    n = t.size
    seg = (t >= 40).astype(float)
    X = np.column_stack([1 - seg, seg, (1 - seg) * t, seg * (t - 40)])
    prior = 3.0
    found = []
    for _ in range(40):
        e = _gm(rng, t, prior * true_scale, 60.0, 1)[:, 0] if true_scale else np.zeros(n)
        y = e + rng.normal(0, 1.0, n)
        r = y - X @ np.linalg.lstsq(X, y, rcond=None)[0]
        model = ErrorModel(markov=[MarkovError(np.arange(n), t, np.full(n, prior), 60.0, "x")])
        _, (lv,) = markov_levels(X, -r, model, seed=1)
        found.append((lv.estimate, lv.sd, lv.scale))
    est, sd, scale = np.array(found).T
    # the moment estimate of the variance factor is unbiased: its mean over 40 flights
    assert np.mean(est) == pytest.approx(true_scale**2, abs=0.3 * true_scale**2 + 3 * np.mean(sd)
                                         / np.sqrt(40))
    # the scale used is the estimate plus one sd: at least the truth in most flights
    assert np.mean(scale >= 0.8 * true_scale) >= 0.8


# ---------------------------------------------------------------- structural bias / gain correlation
from fprlog.model.uncertainty import bias_gain_pairs, centred_correlation  # noqa: E402


def _gravity_regression(spread, n=20000, noise=0.05, seed=12):
    """Jacobian and residuals of ``y = b + k x`` with ``x = -9.8 + spread * N(0, 1)`` (m/s^2),
    the z accelerometer's bias and gain; plus an unrelated well-determined ``c``."""
    rng = np.random.default_rng(seed)
    x = -9.8 + spread * rng.normal(size=n)
    J = np.column_stack([np.ones(n), x, np.sin(np.linspace(0, 20, n))])
    return J, rng.normal(0, noise, n), ["accel_bias_z", "accel_gain_z", "c"]


def test_bias_gain_pairs_by_name():
    names = ["gyro_bias_x", "accel_gain_z", "accel_bias_z", "gyro_gain_y", "seg0.vel_n"]
    assert bias_gain_pairs(names) == [(2, 1)]


def test_centring_removes_the_structural_correlation():
    J, r, names = _gravity_regression(0.3)
    cov = parameter_covariance(J, r, colored=False)
    assert abs(cov.correlation[0, 1]) > 0.999            # mean(x) / rms(x)
    corr = centred_correlation(cov.cov, J, names)
    assert abs(corr[0, 1]) < 1e-3
    # sigmas are not changed by the centring: only the correlations are
    np.testing.assert_allclose(np.diag(corr), 1.0)


def test_correlated_but_determined_pair_stays_undetermined_pair_goes():
    scale = np.array([0.8, 0.05, 1.0])                    # MEMS ranges: 0.8 m/s^2, 5 %
    # 0.3 m/s^2 of vertical acceleration: correlation 0.9995 but sigma(k) 0.024 x its range
    J, r, names = _gravity_regression(0.3)
    ident = identifiability(J, r, names, scale, rel_sigma_max=0.1, colored=False)
    assert ident.identifiable.all(), ident.reasons
    assert ident.max_correlation[0] < 0.1                # judged centred
    assert ident.relative_sigma[1] < 0.05
    # near-hover (0.003 m/s^2): the gain's sigma is ~8 x its range, it goes; the bias
    # (with the gain held) is determined and stays
    J, r, names = _gravity_regression(0.003)
    ident = identifiability(J, r, names, scale, rel_sigma_max=0.1, colored=False)
    assert ident.identifiable.tolist() == [True, False, True]
    assert "1-sigma" in ident.reasons["accel_gain_z"]


def test_numerically_singular_information_is_refused_even_with_small_sigmas():
    n = 2000
    t = np.linspace(0, 1, n)
    J = np.column_stack([np.ones(n), 1.0 + 1e-6 * t])   # cond ~ 1e13
    r = np.random.default_rng(13).normal(0, 1e-9, n)
    ident = identifiability(J, r, ["a", "b"], np.ones(2), colored=False, corr_max=1.0)
    assert ident.identifiable.sum() == 1
    (why,) = ident.reasons.values()
    assert "numerically singular" in why
    assert identifiability(J, r, ["a", "b"], np.ones(2), colored=False, corr_max=1.0,
                           cond_max=1e15).identifiable.all()


def test_white_level_survives_a_slow_error_modelled_too_large():
    """A Gauss-Markov error modelled 3x too large would leave no white remainder (the 1 %
    floor); the residuals' first differences, which the slow error hardly reaches, still
    give the white level (issue 33: the attitude channels' remainder sat at its floor)."""
    rng = np.random.default_rng(12)
    n = 600
    t = np.arange(n) * 0.1
    X = np.column_stack([np.ones(n), t / t[-1]])
    slow = np.empty(n)
    slow[0] = rng.normal()
    a = np.exp(-0.1 / 30.0)
    for i in range(1, n):
        slow[i] = a * slow[i - 1] + np.sqrt(1 - a * a) * rng.normal()
    white = 0.1
    r = 1.0 * slow + rng.normal(0, white, n)
    r = r - X @ np.linalg.lstsq(X, r, rcond=None)[0]
    too_big = ErrorModel(markov=[MarkovError(np.arange(n), t, np.full(n, 3.0), 30.0)])
    cov = parameter_covariance(X, r, errors=too_big, adapt_levels=False)
    # the first differences' level: the white variance plus the slow error's share of
    # them, s^2 (1 - a) (a third of it here), far above the floor
    assert cov.white_var[0] == pytest.approx(white ** 2 + (1 - a), rel=0.1)
    assert cov.white_var[0] > 10 * 0.01 * (r @ r) / (n - 2)
