"""Simulated annealing (Metropolis), study sec. 4.9: settings, rule, stopping, accuracy."""

from __future__ import annotations

import numpy as np
import pytest

import fprlog.optimizers as opt
from fprlog.optimizers import FunctionProblem
from fprlog.optimizers.annealing import (SimulatedAnnealing, corana_update, energy_of,
                                         metropolis, reflect)

TRUTH = np.array([0.3, -0.2, 0.1, 0.05])
LO, HI = TRUTH - 1.0, TRUTH + 1.0


def quadratic(seed: int = 0, stiff: float = 30.0) -> FunctionProblem:
    """Residuals A (x - truth), with one direction ``stiff`` times stiffer than another."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(40, 4)) * np.array([1.0, 3.0, 10.0, stiff])
    return FunctionProblem(lambda x: A @ (x - TRUTH), 4, (LO, HI), x_true=TRUTH)


def test_reflect_mirrors_at_the_bounds():
    lo, hi = np.array([0.0, -1.0, 0.0]), np.array([1.0, 1.0, np.inf])
    np.testing.assert_allclose(reflect(np.array([1.2, -1.5, -3.0]), lo, hi), [0.8, -0.5, -3.0])
    np.testing.assert_allclose(reflect(np.array([2.3, 0.3, 5.0]), lo, hi), [0.3, 0.3, 5.0])
    x = np.random.default_rng(0).uniform(-10, 10, size=(100, 2))
    y = reflect(x, lo[:2], hi[:2])
    assert np.all((y >= lo[:2]) & (y <= hi[:2]))


def test_energies():
    r = np.array([3.0, 4.0])
    assert energy_of(r, "mse") == 12.5 and energy_of(r, "cost") == 12.5
    assert energy_of(r, "rmse") == pytest.approx(np.sqrt(12.5))
    assert energy_of(r, "log_mse") == pytest.approx(np.log(12.5))
    assert energy_of(np.array([np.nan]), "mse") == np.inf


def test_metropolis_rule_eq_4_70():
    rng = np.random.default_rng(1)
    assert metropolis(-1.0, 1e-9, rng) and metropolis(0.0, 1e-9, rng)
    assert not metropolis(np.inf, 1e9, rng)
    accepted = np.mean([metropolis(1.0, 2.0, rng) for _ in range(20000)])
    assert accepted == pytest.approx(np.exp(-0.5), abs=0.01)


def test_corana_step_rule():
    v = np.ones(4)
    new = corana_update(v, tried=np.array([10, 10, 10, 0]), taken=np.array([10, 5, 0, 0]))
    np.testing.assert_allclose(new, [3.0, 1.0, 1 / 3, 1.0])


def test_study_settings_cost_401_simulations():
    p = quadratic()
    x0 = TRUTH + 0.5
    res = SimulatedAnnealing().minimize(p, x0, bounds=None, rng=np.random.default_rng(2),
                                        options={})
    assert res.nfev == 401 and res.nit == 40 and res.success      # the study's I3 for SA
    assert len(res.history) == 40
    assert res.cost <= p.cost(x0) and res.cost == pytest.approx(p.cost(res.x))
    assert np.all((res.x >= LO) & (res.x <= HI))
    assert res.extra["final_temperature"] == pytest.approx(10 * 0.92 ** 39)
    assert all(b.cost <= a.cost for a, b in zip(res.history, res.history[1:]))


def test_temperature_controls_uphill_acceptance():
    p = quadratic()
    sa = SimulatedAnnealing()
    cold = sa.minimize(p, TRUTH, bounds=None, rng=np.random.default_rng(3),
                       options={"t0": 1e-12, "max_cycles": 5})
    hot = sa.minimize(p, TRUTH, bounds=None, rng=np.random.default_rng(3),
                      options={"t0": 1e12, "max_cycles": 5})
    assert cold.extra["acceptance_rate"] == 0.0               # nothing beats the minimum
    assert hot.extra["acceptance_rate"] == 1.0
    np.testing.assert_array_equal(cold.x, TRUTH)              # best state visited is returned


def test_seeded_runs_repeat():
    p = quadratic()
    a = SimulatedAnnealing().minimize(p, TRUTH + 0.4, bounds=None, rng=np.random.default_rng(7),
                                      options={"move": "coordinate"})
    b = SimulatedAnnealing().minimize(p, TRUTH + 0.4, bounds=None, rng=np.random.default_rng(7),
                                      options={"move": "coordinate"})
    c = SimulatedAnnealing().minimize(p, TRUTH + 0.4, bounds=None, rng=np.random.default_rng(8),
                                      options={"move": "coordinate"})
    np.testing.assert_array_equal(a.x, b.x)
    assert a.nfev == b.nfev and not np.array_equal(a.x, c.x)


def test_stopping_rules():
    p = quadratic()
    sa = SimulatedAnnealing()
    stall = sa.minimize(p, TRUTH, bounds=None, rng=np.random.default_rng(0),
                        options={"stall_cycles": 3})
    assert stall.success and stall.nit == 3 and "unchanged" in stall.message
    budget = sa.minimize(p, TRUTH + 0.3, bounds=None, rng=np.random.default_rng(0),
                         options={"max_nfev": 55})
    assert not budget.success and budget.nfev == 55 and "max_nfev" in budget.message
    cb = sa.minimize(p, TRUTH + 0.3, bounds=None, rng=np.random.default_rng(0), options={},
                     callback=lambda h: h.nfev >= 31)
    assert not cb.success and cb.nit == 3 and cb.nfev == 31
    with pytest.raises(ValueError, match="unknown option"):
        sa.minimize(p, TRUTH, bounds=None, rng=np.random.default_rng(0), options={"T0": 1})
    with pytest.raises(ValueError, match="cooling"):
        sa.minimize(p, TRUTH, bounds=None, rng=np.random.default_rng(0), options={"cooling": 1.5})


def test_coordinate_moves_with_adapted_steps_find_an_ill_conditioned_minimum():
    p = quadratic(stiff=300.0)
    errs = []
    for seed in range(3):
        x0 = np.random.default_rng(50 + seed).uniform(LO, HI)
        res = opt.minimize(p, x0, method="annealing", rng=seed,
                           options={"move": "coordinate", "max_cycles": 150})
        errs.append(np.linalg.norm((res.x - TRUTH) / (HI - LO)))
        assert res.nfev == 1501
    assert max(errs) < 0.01


def test_plugin_conformance_check():
    from fprlog.testing import check_optimizer

    passed = check_optimizer(SimulatedAnnealing, options={"max_cycles": 10})
    assert {"reproducible", "callback_stops", "bounds_respected", "progress"} <= set(passed)


def test_study_set4_without_noise_reaches_i4_below_5_percent():
    """Test set 4 (M3, six biases, y2, no noise), starts drawn as the study drew them.

    The study's own settings (box moves of fixed radius, 40 cycles) leave SA at
    I4,% ~ 30-50 % here, as in the study (tables 6.11-6.15); one-parameter moves
    with Corana's step adaptation and 200 cooling cycles (2001 simulations) reach it.
    """
    from fprlog.bench.scenarios import study_problem
    from fprlog.testing import i4_percent

    problem, truth = study_problem(test_set=4, noise=0.0, seed=0)
    lo, hi = problem.bounds
    for seed in (0, 1):
        x0 = np.random.default_rng(100 + seed).uniform(lo, hi)
        res = SimulatedAnnealing().minimize(problem, x0, bounds=None,
                                            rng=np.random.default_rng(seed),
                                            options={"move": "coordinate", "max_cycles": 200})
        assert res.nfev == 2001
        assert i4_percent(res.x, truth, (hi - lo) / 2) < 5.0
