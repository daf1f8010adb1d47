"""The study's test set 4 (M3, six biases, outputs y2, no noise): I4,% of the estimates.

10 000 simulations per genetic run (the study's runs took 15 000-75 000). NSGA-II,
SPEA and MOGA must reach I4,% < 5 % (the study: ~10-20 %); VEGA and WBGA, the
study's weakest, are measured in the slow variant and in benchmarks/bench_genetic.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from fprlog.optimizers.genetic import MOGA, NSGA2, SPEA, VEGA, WBGA
from fprlog.testing import i4_percent

RUNS = {
    "nsga2": (NSGA2, {"population": 100, "generations": 100}),
    "spea": (SPEA, {"population": 100, "generations": 100}),
    "moga": (MOGA, {"population": 50, "generations": 200}),
}
WEAK = {"vega": (VEGA, {"generations": 100}), "wbga": (WBGA, {"generations": 100})}


@pytest.fixture(scope="module")
def set4():
    from fprlog.bench.scenarios import study_problem

    problem, truth = study_problem(test_set=4, noise=0.0, seed=0)
    lo, hi = problem.bounds
    return problem, truth, (hi - lo) / 2


def run(set4, cls, options, seed=1):
    problem, truth, half = set4
    n0 = problem.nfev
    res = cls().minimize(problem, None, bounds=None, rng=np.random.default_rng(seed),
                         options=options)
    assert res.nfev == problem.nfev - n0
    return res, i4_percent(res.x, truth, half)


@pytest.mark.parametrize("name", sorted(RUNS))
def test_reaches_i4_below_5_percent(set4, name, record_property):
    cls, options = RUNS[name]
    res, i4 = run(set4, cls, options)
    record_property("i4_percent", round(i4, 3))
    assert 10_000 < res.nfev <= 10_000 + 2 * options["population"]
    assert res.nfev_per_individual == pytest.approx(res.nfev / options["population"])
    assert i4 < 5.0
    assert res.cost < res.history[0].cost


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(WEAK))
def test_vega_and_wbga_figures(set4, name, record_property):
    cls, options = WEAK[name]
    res, i4 = run(set4, cls, options)
    record_property("i4_percent", round(i4, 3))
    assert i4 < 60.0 and res.cost < res.history[0].cost
