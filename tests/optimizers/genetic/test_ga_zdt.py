"""ZDT1 / ZDT2 (30 variables): NSGA-II and SPEA reach IGD < 0.01 within 25 000 evaluations.

Binary coding, 12 bits per variable; per-bit mutation at 1/L (L = 360 bits; the
study's 0.01 is ~1/L for its 6-parameter problems). NSGA-II with Deb et al.'s
crowding distance (its default); SPEA with N = 80 and an external set of 100 (an IGD below
0.01 needs ~100 front points: 20 evenly spread ones alone give ~0.02).
VEGA, WBGA and MOGA are measured in benchmarks/bench_genetic.py; here they
must at least improve on the random initial population.
"""

from __future__ import annotations

import numpy as np
import pytest

from fprlog.optimizers.genetic import MOGA, NSGA2, SPEA, VEGA, WBGA
from fprlog.optimizers.mo_problems import igd, zdt1, zdt2, zdt_front

BUDGET = 25_000
CONFIGS = {
    "nsga2": (NSGA2, {"population": 100, "generations": 249, "mutation": "bit",
                      "mutation_probability": 1 / 360, "max_nfev": BUDGET}),
    "spea": (SPEA, {"population": 80, "generations": 311, "elite_fraction": 1.25,
                    "mutation": "bit", "mutation_probability": 1 / 360, "max_nfev": BUDGET}),
}
PROBLEMS = {"zdt1": zdt1, "zdt2": zdt2}


@pytest.mark.parametrize("kind", sorted(PROBLEMS))
@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_reaches_the_true_front(name, kind):
    cls, options = CONFIGS[name]
    problem = PROBLEMS[kind]()
    res = cls().minimize(problem, None, bounds=None, rng=np.random.default_rng(2024),
                         options=options)
    assert res.success and res.nfev <= BUDGET
    assert igd(res.pareto_f, zdt_front(kind)) < 0.01
    assert res.pareto_f[:, 0].min() < 0.02 and res.pareto_f[:, 0].max() > 0.98   # whole extent


@pytest.mark.parametrize("cls", [VEGA, WBGA, MOGA])
def test_weaker_methods_still_improve_on_the_initial_population(cls):
    problem = zdt1()
    res = cls().minimize(problem, None, bounds=None, rng=np.random.default_rng(7),
                         options={"population": 100, "generations": 60,
                                  "mutation": "bit", "mutation_probability": 1 / 360})
    first = res.history[0]
    assert 100 * 60 < res.nfev <= 100 * 60 + len(res.pareto_x)   # + the final candidates
    start = igd(zdt1().objectives_batch(np.random.default_rng(7).random((100, 30))),
                zdt_front("zdt1"))
    assert igd(res.pareto_f, zdt_front("zdt1")) < 0.5 * start
    assert res.history[-1].cost < first.cost


def test_igd_is_zero_on_the_front_and_grows_off_it():
    ref = zdt_front("zdt1", 200)
    assert igd(ref, ref) == 0.0
    assert igd(np.array([[0.0, 0.0]]), np.array([[1.0, 0.0], [0.0, 2.0]])) == 1.5
    assert 0.05 < igd(ref + 0.1, ref) <= 0.1 * np.sqrt(2)
    x = np.zeros((3, 30))
    x[:, 0] = [0.0, 0.25, 1.0]
    np.testing.assert_allclose(zdt1().objectives_batch(x), [[0, 1], [0.25, 0.5], [1, 0]])
    np.testing.assert_allclose(zdt2().objectives_batch(x), [[0, 1], [0.25, 0.9375], [1, 0]])
