"""The plugin contract for the five genetic algorithms: results, counting, seeds, options."""

from __future__ import annotations

import numpy as np
import pytest

import fprlog.optimizers as opt
from fprlog.optimizers import FunctionProblem
from fprlog.optimizers.genetic import MOGA, NSGA2, SPEA, VEGA, WBGA
from fprlog.optimizers.genetic.pareto import nondominated_mask

ALL = [VEGA, WBGA, MOGA, NSGA2, SPEA]
N_OUT, N_RES = 4, 30
SCALE = np.array([0.01, 0.01, 0.02, 0.02, 0.5])


def grouped_problem(seed: int = 0) -> FunctionProblem:
    """A small nonlinear output-error-like problem: 4 outputs, 5 parameters, zero at truth."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(N_OUT, N_RES, SCALE.size)) / SCALE
    A *= rng.random((N_OUT, 1, SCALE.size)) < 0.8            # some outputs blind to some inputs
    truth = np.array([0.002, -0.003, 0.005, -0.004, 0.1])

    def batch(X):
        D = np.atleast_2d(X) - truth
        R = np.einsum("jkn,bn->bjk", A, D)
        return (R + 0.2 * R ** 2).reshape(D.shape[0], -1)

    slices = [slice(j * N_RES, (j + 1) * N_RES) for j in range(N_OUT)]
    return FunctionProblem(lambda th: batch(th)[0], SCALE.size, (truth - SCALE, truth + SCALE),
                           residuals_batch=batch, output_slices=slices, x_true=truth,
                           name="grouped")


class CountingProblem:
    """Wraps a problem and counts ``objectives_batch`` calls."""

    def __init__(self, inner):
        self.inner = inner
        self.batch_calls = 0
        self.batch_sizes: list[int] = []

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def objectives_batch(self, X):
        self.batch_calls += 1
        self.batch_sizes.append(len(X))
        return self.inner.objectives_batch(X)


@pytest.mark.parametrize("cls", ALL)
def test_result_is_a_nondominated_set_and_an_estimate_inside_the_bounds(cls):
    p = CountingProblem(grouped_problem())
    res = cls().minimize(p, None, bounds=None, rng=np.random.default_rng(0),
                         options={"population": 40, "generations": 15})
    lo, hi = p.bounds
    assert res.success and res.nit == 15 and "15 generations" in res.message
    assert res.pareto_x.shape[1] == 5 and res.pareto_f.shape == (len(res.pareto_x), N_OUT)
    assert nondominated_mask(res.pareto_f).all()
    assert np.all((res.pareto_x >= lo) & (res.pareto_x <= hi))
    assert any(np.array_equal(res.x, row) for row in res.pareto_x)        # min_cost picks a member
    np.testing.assert_allclose(res.cost, p.inner.cost(res.x))
    # one objectives_batch call per generation, of the whole generation
    assert p.batch_calls == 15 and set(p.batch_sizes) == {40}
    # nfev counts every simulation: 15 generations + the final cost of the candidates
    assert 40 * 15 < res.nfev <= 40 * 15 + 40 + 4
    assert res.nfev_per_individual == pytest.approx(res.nfev / 40)
    assert len(res.history) == 15
    assert all(b.cost <= a.cost for a, b in zip(res.history, res.history[1:]))


@pytest.mark.parametrize("cls", ALL)
def test_same_seed_same_result_other_seed_other_result(cls):
    def run(seed):
        return cls().minimize(grouped_problem(), None, bounds=None,
                              rng=np.random.default_rng(seed),
                              options={"population": 30, "generations": 10})

    a, b, c = run(11), run(11), run(12)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.pareto_f, b.pareto_f)
    assert a.nfev == b.nfev and [h.cost for h in a.history] == [h.cost for h in b.history]
    assert not np.array_equal(a.pareto_f, c.pareto_f)


@pytest.mark.parametrize("cls", [MOGA, NSGA2, SPEA])
def test_converges_on_the_grouped_problem(cls):
    p = grouped_problem()
    res = cls().minimize(p, None, bounds=None, rng=np.random.default_rng(3),
                         options={"population": 60, "generations": 60})
    err = np.linalg.norm((res.x - p.x_true) / (2 * SCALE)) * 100
    assert err < 2.0


@pytest.mark.parametrize("rule", ["min_cost", "compromise", "mode"])
def test_every_estimate_rule_returns_a_good_point(rule):
    p = grouped_problem()
    res = NSGA2().minimize(p, None, bounds=None, rng=np.random.default_rng(4),
                           options={"population": 60, "generations": 60, "estimate": rule})
    assert np.linalg.norm((res.x - p.x_true) / (2 * SCALE)) * 100 < 5.0
    assert res.extra["estimate_rule"] == rule


def test_budget_callback_and_include_x0():
    p = grouped_problem()
    res = NSGA2().minimize(p, None, bounds=None, rng=np.random.default_rng(0),
                           options={"population": 20, "generations": 100, "max_nfev": 205})
    assert not res.success and "max_nfev" in res.message and res.nfev <= 205
    seen = []
    res = SPEA().minimize(p, None, bounds=None, rng=np.random.default_rng(0),
                          options={"population": 20, "generations": 100},
                          callback=lambda h: seen.append(h.nfev) or len(seen) == 3)
    assert res.nit == 3 and "callback" in res.message and seen == [20, 40, 60]
    x0 = p.x_true
    res = VEGA().minimize(p, x0, bounds=None, rng=np.random.default_rng(0),
                          options={"population": 20, "generations": 1, "include_x0": True})
    assert np.linalg.norm((res.x - x0) / (2 * SCALE)) < 1e-3            # x0 on the 12-bit grid


def test_options_are_validated():
    p = grouped_problem()
    with pytest.raises(ValueError, match="unknown option"):
        NSGA2().minimize(p, None, bounds=None, rng=np.random.default_rng(0),
                         options={"popsize": 10})
    with pytest.raises(ValueError, match="crossover"):
        MOGA().minimize(p, None, bounds=None, rng=np.random.default_rng(0),
                        options={"crossover": "three_point"})
    with pytest.raises(ValueError, match="finite bounds"):
        SPEA().minimize(FunctionProblem(lambda x: x, 2), None, bounds=None,
                        rng=np.random.default_rng(0), options={})


def test_study_defaults_and_registry_entry_points():
    d = {cls.name: cls().defaults for cls in ALL}
    for opts in d.values():
        assert opts["n_bits"] == 12 and opts["crossover_probability"] == 0.9
        assert opts["mutation_probability"] == 0.01 and opts["population"] == 100
    assert d["moga"]["sigma_share"] == 0.5 and d["moga"]["crossover"] == "per_variable"
    assert d["moga"]["elitism"] == "global" and d["nsga2"]["diversity"] == "crowding"
    assert d["wbga"]["crossover"] == "uniform" and d["vega"]["selection"] == "proportional"
    assert d["nsga2"]["alpha"] == 2.0 and d["spea"]["elite_fraction"] == 1.0
    assert {k: v["generations"] * 100 for k, v in d.items()} == {
        "vega": 29000, "wbga": 19900, "moga": 15000, "nsga2": 18000, "spea": 75000}
    for cls in ALL:
        loaded = opt.get(cls.name)
        assert isinstance(loaded, cls) and loaded.capabilities.multi_objective
        assert loaded.capabilities.batch_evaluation and loaded.capabilities.stochastic


def test_through_the_common_minimize():
    p = grouped_problem()
    res = opt.minimize(p, p.x_true + 0.5 * SCALE, method="nsga2", rng=5,
                       options={"population": 40, "generations": 40})
    assert res.nfev == p.nfev and res.pareto_x is not None
    assert np.linalg.norm((res.x - p.x_true) / (2 * SCALE)) * 100 < 5.0


@pytest.mark.parametrize("cls", ALL)
def test_plugin_conformance_check(cls):
    from fprlog.testing import check_optimizer

    passed = check_optimizer(cls, options={"population": 20, "generations": 8})
    assert "pareto_set" in passed and "reproducible" in passed and "callback_stops" in passed


@pytest.mark.parametrize("elitism", ["external", "global"])
@pytest.mark.parametrize("cls", [VEGA, WBGA, MOGA])
def test_both_kinds_of_elitism_make_progress(cls, elitism):
    p = grouped_problem()
    res = cls().minimize(p, None, bounds=None, rng=np.random.default_rng(6),
                         options={"population": 40, "generations": 40, "elitism": elitism})
    assert res.success and res.extra["options"]["elitism"] == elitism
    assert res.history[-1].cost < 0.1 * res.history[0].cost
    assert np.linalg.norm((res.x - p.x_true) / (2 * SCALE)) * 100 < 15.0


def test_wbga_carries_a_weight_gene_and_x0_fits_in():
    p = grouped_problem()
    wbga = WBGA()
    coding = wbga.make_coding(*p.bounds, wbga.options_class())
    assert coding.n_vars == 6 and coding.n_bits[-1] == 4          # K = 10 -> 4 bits
    idx = wbga.weight_index(coding, np.ones((1, coding.length), np.uint8), 10)
    assert idx[0] == 9
    res = wbga.minimize(p, p.x_true, bounds=None, rng=np.random.default_rng(0),
                        options={"population": 20, "generations": 1, "include_x0": True})
    assert np.linalg.norm((res.x - p.x_true) / (2 * SCALE)) < 1e-3
