"""The study's test set 4 (M3, six biases, outputs y2), noise 0: accuracy of each method.

Starting points as the study drew them: uniform in truth +- instrument range
(seeded). I4,% = distance of the mode estimate from truth in percent of the
full range widths (fprlog.bench.indices, as the original's tables). The quick
variant (default) uses the first few of the 20 starts; the full 20-start study
is marked slow (``pytest -m slow``); ``benchmarks/bench_optimizers.py`` records
both cost and accuracy for all 20.
"""

from __future__ import annotations

import numpy as np
import pytest

import fprlog.optimizers as opt
scenarios = pytest.importorskip("fprlog.bench.scenarios")
indices = pytest.importorskip("fprlog.bench.indices")

N_STARTS = 20
SEED = 2007
# method -> (I4,% limit, options, simulations per run allowed, quick starts, stop at target)
# Budgets from benchmarks/results/optimizers_set4.md (worst of the 20 starts):
# the five "< 1 %" methods run to their own convergence; steepest descent and
# Nelder-Mead are stopped by the callback once their best point is within the
# 5 % target, and must get there within the budget the docs record for them
# (docs/optimizers.md; steepest descent's path over ~1000 simulations is
# sensitive to the model's rounding, so its budget has headroom).
CASES = {
    "gauss-newton": (1.0, {}, 150, 2, False),
    "levenberg-marquardt": (1.0, {}, 150, 2, False),
    "dogleg": (1.0, {}, 200, 2, False),
    "pcg": (1.0, {}, 250, 2, False),
    "cg": (1.0, {}, 1000, 1, False),
    "gradient": (5.0, {}, 2500, 1, True),
    "nelder-mead": (5.0, {}, 1600, 1, True),
}


@pytest.fixture(scope="module")
def set4():
    problem, x_true = scenarios.study_problem(test_set=4, noise=0.0, seed=0)
    lo, hi = problem.bounds
    starts = np.random.default_rng(SEED).uniform(lo, hi, size=(N_STARTS, problem.n_params))
    return problem, x_true, starts


def _study(set4, method, n_starts):
    problem, x_true, starts = set4
    limit, options, budget, _, stop_at_target = CASES[method]
    lo, hi = problem.bounds

    def at_target(entry):
        return bool(np.linalg.norm(indices.percent_error(entry.x, x_true, lo, hi)) < limit)

    estimates, nfev = [], []
    for x0 in starts[:n_starts]:
        res = opt.minimize(problem, x0, method=method, options=options,
                           callback=at_target if stop_at_target else None)
        estimates.append(res.x)
        nfev.append(res.nfev)
        assert ((lo <= res.x) & (res.x <= hi)).all()
        assert res.success or (stop_at_target and res.message == "stopped by callback")
    i4 = indices.study_indices(np.array(estimates), x_true, lo, hi, nfev).I4_pct
    assert i4 < limit, f"{method}: I4,% = {i4:.3g} from {n_starts} starts"
    assert max(nfev) <= budget, f"{method}: {max(nfev)} simulations > budget {budget}"
    return i4


@pytest.mark.parametrize("method", list(CASES))
def test_set4_quick(set4, method):
    _study(set4, method, CASES[method][3])


@pytest.mark.slow
@pytest.mark.parametrize("method", list(CASES))
def test_set4_twenty_starts(set4, method):
    _study(set4, method, N_STARTS)
