"""Properties each algorithm must have by construction (study ch. 4)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares, minimize as scipy_minimize

import fprlog.optimizers as opt
from fprlog.optimizers import FunctionProblem
from fprlog.optimizers._lsq import LsqState
from fprlog.optimizers.conjugate_gradient import incomplete_cholesky
from fprlog.optimizers.dogleg import Dogleg, dogleg_step
from fprlog.optimizers.testproblems import rosenbrock


def linear_problem(A, b, bounds=None):
    return FunctionProblem(lambda x: A @ x - b, A.shape[1], bounds, jacobian=lambda x: A)


@pytest.fixture
def ill_conditioned():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(30, 5)) * np.array([1.0, 3.0, 10.0, 30.0, 100.0])
    b = rng.normal(size=30)
    return A, b, np.linalg.lstsq(A, b, rcond=None)[0]


# Nelder-Mead -----------------------------------------------------------------

def test_nelder_mead_takes_the_same_path_as_scipy():
    """Same coefficients (eq. 4.5), same simplex, same rules => same iterates as scipy."""
    p = rosenbrock()
    sim0 = np.array([[-1.2, 1.0], [-1.26, 1.0], [-1.2, 1.05]])
    ours = opt.minimize(p, p.x0, method="nelder-mead",
                        options={"initial_simplex": sim0, "max_iter": 119, "xtol": 0.0,
                                 "max_restarts": 0, "x_scale": "none"})
    calls = {"n": 0}

    def f(x):
        calls["n"] += 1
        return rosenbrock().cost(x)

    ref = scipy_minimize(f, p.x0, method="Nelder-Mead",
                         options={"initial_simplex": sim0, "maxiter": 120, "xatol": 0.0,
                                  "fatol": 0.0})
    np.testing.assert_array_equal(ours.x, ref.x)
    assert ours.nfev == ref.nfev
    assert ours.nit == ref.nit - 1 == 119           # scipy counts iterations from 1


def test_nelder_mead_restarts_and_respects_coefficient_rules():
    p = rosenbrock()
    res = opt.minimize(p, p.x0, method="nelder-mead", options={"max_restarts": 2})
    assert 1 <= res.restarts <= 2
    with pytest.raises(ValueError, match="eq. 4.4"):
        opt.minimize(p, p.x0, method="nelder-mead", options={"chi": 0.9})


def test_nelder_mead_stops_on_best_to_worst_distance():
    p = rosenbrock()
    loose = opt.minimize(p, p.x0, method="nelder-mead", options={"xtol": 1e-2, "max_restarts": 0})
    tight = opt.minimize(rosenbrock(), p.x0, method="nelder-mead",
                         options={"xtol": 1e-8, "max_restarts": 0})
    assert loose.success and loose.nfev < tight.nfev
    assert np.linalg.norm(tight.x - 1) < np.linalg.norm(loose.x - 1)


# Gauss-Newton ----------------------------------------------------------------

@pytest.mark.parametrize("solver", ["svd", "qr"])
def test_gauss_newton_solves_linear_least_squares_in_one_step(ill_conditioned, solver):
    A, b, x_star = ill_conditioned
    p = linear_problem(A, b)
    res = opt.minimize(p, np.zeros(5), method="gauss-newton", options={"solver": solver})
    np.testing.assert_allclose(res.x, x_star, rtol=1e-10, atol=1e-12)
    assert res.nit <= 2


def test_gauss_newton_svd_gives_the_minimum_norm_step_when_rank_deficient():
    """Study sec. 4.5.1: J without full column rank -> the minimum-norm solution."""
    rng = np.random.default_rng(5)
    A = rng.normal(size=(20, 3))
    A = np.column_stack([A, A[:, 0] + A[:, 1]])          # rank 3, 4 unknowns
    b = rng.normal(size=20)
    res = opt.minimize(linear_problem(A, b), np.zeros(4), method="gauss-newton",
                       options={"x_scale": "none"})
    np.testing.assert_allclose(res.x, np.linalg.pinv(A) @ b, atol=1e-10)


def test_gauss_newton_never_forms_the_normal_equations(ill_conditioned):
    """With cond(J) ~ 1e9 the normal equations (cond ~ 1e18) would lose every digit."""
    A, b, _ = ill_conditioned
    A = A * np.array([1.0, 1.0, 1.0, 1.0, 1e-7])
    x_star = np.linalg.lstsq(A, b, rcond=None)[0]
    res = opt.minimize(linear_problem(A, b), np.zeros(5), method="gauss-newton",
                       options={"x_scale": "none", "rcond": 1e-14})
    np.testing.assert_allclose(res.x, x_star, rtol=1e-6)


# Levenberg-Marquardt ---------------------------------------------------------

def test_lm_follows_marquardts_schedule_on_a_linear_problem(ill_conditioned):
    """Every lambda/nu trial succeeds on a linear problem: lambda_k = lambda0 / nu^k."""
    A, b, x_star = ill_conditioned
    res = opt.minimize(linear_problem(A, b), np.zeros(5), method="levenberg-marquardt",
                       options={"lambda0": 1e3, "nu": 10.0, "max_iter": 4, "gtol": 0.0})
    assert res.extra["lambda"] == pytest.approx(1e3 / 10.0 ** 4)
    assert res.extra["trials"] == 4                   # one simulation per iteration


def test_lm_raises_lambda_until_the_cost_drops():
    p = rosenbrock()
    res = opt.minimize(p, p.x0, method="levenberg-marquardt",
                       options={"lambda0": 1e-8, "max_iter": 1, "damping": "identity",
                                "x_scale": "none"})
    assert res.extra["lambda"] > 1e-8                 # the small-lambda steps were rejected
    assert res.cost < rosenbrock().cost(p.x0)


def test_lm_agrees_with_minpack_where_minpack_applies():
    t = np.linspace(0, 3, 30)
    y = 1.5 * np.exp(-0.7 * t) + 0.2 * np.sin(3 * t)

    def res_fn(x):
        return x[0] * np.exp(-x[1] * t) + x[2] - y

    def jac(x):
        e = np.exp(-x[1] * t)
        return np.column_stack([e, -x[0] * t * e, np.ones_like(t)])

    p = FunctionProblem(res_fn, 3, jacobian=jac)
    ours = opt.minimize(p, np.array([1.0, 1.0, 0.0]), method="levenberg-marquardt")
    ref = least_squares(res_fn, [1.0, 1.0, 0.0], jac=jac, method="lm", xtol=1e-15, ftol=1e-15)
    np.testing.assert_allclose(ours.x, ref.x, rtol=1e-7)


# Dogleg ----------------------------------------------------------------------

def test_dogleg_step_cases_of_powell():
    cauchy, gn = np.array([1.0, 0.0]), np.array([2.0, 2.0])
    np.testing.assert_allclose(dogleg_step(cauchy, gn, 0.5), [0.5, 0.0])      # eq. 4.48
    np.testing.assert_allclose(dogleg_step(cauchy, gn, 3.0), gn)              # GN inside
    step = dogleg_step(cauchy, gn, 2.0)                                       # eq. 4.49
    assert np.linalg.norm(step) == pytest.approx(2.0)
    beta = (step - cauchy) / (gn - cauchy)
    assert beta[0] == pytest.approx(beta[1]) and 0 < beta[0] < 1


def test_dogleg_initial_radius_is_the_studys():
    p = rosenbrock()
    x0 = p.x0
    state = LsqState(p, x0, *p.bounds, np.ones(2))
    mem = Dogleg().start(state, {"delta0": None})
    assert mem["delta"] == pytest.approx(1e-5 * (1 + np.linalg.norm(x0)))


# Conjugate gradients ---------------------------------------------------------

@pytest.mark.parametrize("beta", ["polak-ribiere", "fletcher-reeves"])
def test_cg_solves_a_quadratic_in_n_iterations(ill_conditioned, beta):
    """Exact steps on a quadratic make CG the linear CG method: n steps suffice."""
    A, b, x_star = ill_conditioned
    res = opt.minimize(linear_problem(A, b), np.zeros(5), method="cg",
                       options={"beta": beta, "x_scale": "none", "gtol": 1e-6})
    np.testing.assert_allclose(res.x, x_star, rtol=1e-6)
    assert res.success and res.nit <= 5 + 1


def test_steepest_descent_zigzags_where_cg_does_not():
    """Study fig. 4.11: steepest descent needs many more iterations on an elongated bowl."""
    rng = np.random.default_rng(4)
    A = rng.normal(size=(30, 5)) * np.array([1.0, 1.5, 2.0, 3.0, 4.0])
    b = rng.normal(size=30)
    x_star = np.linalg.lstsq(A, b, rcond=None)[0]
    kw = {"x_scale": "none", "gtol": 1e-9, "max_iter": 5000}
    sd = opt.minimize(linear_problem(A, b), np.zeros(5), method="gradient", options=kw)
    cg = opt.minimize(linear_problem(A, b), np.zeros(5), method="cg", options=kw)
    np.testing.assert_allclose(sd.x, x_star, rtol=1e-5)
    assert sd.success and sd.nit > 5 * cg.nit


def test_pcg_with_complete_factor_takes_gauss_newton_steps(ill_conditioned):
    A, b, x_star = ill_conditioned
    res = opt.minimize(linear_problem(A, b), np.zeros(5), method="pcg",
                       options={"drop_tol": 0.0, "x_scale": "none", "gtol": 1e-8})
    np.testing.assert_allclose(res.x, x_star, rtol=1e-8)
    assert res.nit <= 2


def test_pcg_diagonal_preconditioner_beats_plain_cg_on_bad_scaling(ill_conditioned):
    A, b, _ = ill_conditioned
    A = A * np.array([1.0, 1e2, 1e4, 1e-2, 1.0])
    kw = {"x_scale": "none", "gtol": 1e-9, "max_iter": 5000, "restart_every": 50}
    cg = opt.minimize(linear_problem(A, b), np.zeros(5), method="cg", options=kw)
    pcg = opt.minimize(linear_problem(A, b), np.zeros(5), method="pcg",
                       options={**kw, "preconditioner": "diagonal"})
    assert pcg.nit < cg.nit


def test_incomplete_cholesky_matches_on_its_pattern():
    rng = np.random.default_rng(2)
    M = rng.normal(size=(8, 8))
    a = M @ M.T + 8 * np.eye(8)
    L_full = incomplete_cholesky(a, np.ones((8, 8), bool))
    np.testing.assert_allclose(L_full, np.linalg.cholesky(a), rtol=1e-12)
    band = np.abs(np.subtract.outer(np.arange(8), np.arange(8))) <= 1
    L = incomplete_cholesky(a, band)
    assert np.all(L[~np.tril(band)] == 0.0)                  # no fill-in
    np.testing.assert_allclose((L @ L.T)[band], a[band], rtol=1e-12)   # IC(0) property
