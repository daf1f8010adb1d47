"""Every built-in converges on the standard problems within its documented budget."""

from __future__ import annotations

import numpy as np
import pytest

import fprlog.optimizers as opt
from fprlog.optimizers.testproblems import TEST_PROBLEMS, bounded_exponential_fit
from fprlog.testing import RecordingProblem

DETERMINISTIC = ["nelder-mead", "dogleg", "gradient", "cg", "pcg", "gauss-newton",
                 "levenberg-marquardt"]

# (max |x - x*|, max cost) reached with default options, i.e. within each method's
# documented budget (docs/optimizers.md). Powell's function is quartic near its
# singular minimiser, so |x| ~ cost**0.25. Steepest descent is the exception the
# study describes (sec. 4.4.1, fig. 4.11): on Powell's function the Jacobian
# scaling taken at x0 does not suit the singular minimiser and it crawls.
TOL = {"rosenbrock": (1e-6, 1e-12), "powell-singular": (1e-2, 1e-12),
       "bounded-exponential-fit": (1e-6, None)}
TOL_GRADIENT = {"powell-singular": (0.1, 1e-5)}


@pytest.mark.parametrize("problem", list(TEST_PROBLEMS))
@pytest.mark.parametrize("method", DETERMINISTIC)
def test_converges_within_budget(method, problem):
    p = TEST_PROBLEMS[problem]()
    res = opt.minimize(p, p.x0, method=method)
    xtol, ctol = (TOL_GRADIENT if method == "gradient" else TOL).get(problem, TOL[problem])
    assert np.linalg.norm(res.x - p.x_true) < xtol, res.message
    if ctol is not None:
        assert res.cost < ctol
    else:
        q = TEST_PROBLEMS[problem]()
        assert res.cost <= q.cost(p.x_true) * (1 + 1e-9)
    assert res.nfev == p.nfev > 0
    assert res.nit == len(res.history) > 0
    assert res.history[-1].cost == pytest.approx(res.cost)
    assert res.elapsed_s > 0
    if method != "gradient" or problem != "powell-singular":
        assert res.success, res.message


@pytest.mark.parametrize("method", DETERMINISTIC)
def test_active_bound_is_reached_and_never_crossed(method):
    p = RecordingProblem(bounded_exponential_fit())
    res = opt.minimize(p, p.x0, method=method)
    lo, hi = p.bounds
    pts = np.array(p.evaluated)
    assert ((pts >= lo) & (pts <= hi)).all()
    assert res.x[1] == pytest.approx(1.0, abs=1e-7)        # b on its upper bound


@pytest.mark.parametrize("method", DETERMINISTIC)
def test_history_costs_never_increase_and_nfev_grows(method):
    p = TEST_PROBLEMS["rosenbrock"]()
    res = opt.minimize(p, p.x0, method=method, options={"max_iter": 5})
    costs = [h.cost for h in res.history]
    nfev = [h.nfev for h in res.history]
    assert all(b <= a for a, b in zip(costs, costs[1:]))
    assert all(b > a for a, b in zip(nfev, nfev[1:]))
    assert res.nit == 5 and not res.success and "max_iter" in res.message


@pytest.mark.parametrize("method", DETERMINISTIC)
def test_max_nfev_budget_is_respected_to_within_one_iteration(method):
    p = TEST_PROBLEMS["powell-singular"]()
    res = opt.minimize(p, p.x0, method=method, options={"max_nfev": 20})
    assert not res.success and "max_nfev" in res.message
    assert 20 <= res.nfev <= 20 + 2 + p.n_params       # one iteration may finish


@pytest.mark.parametrize("method", DETERMINISTIC)
def test_unknown_option_is_rejected(method):
    p = TEST_PROBLEMS["rosenbrock"]()
    with pytest.raises(ValueError, match="unknown option.*tolerance.*valid"):
        opt.minimize(p, p.x0, method=method, options={"tolerance": 1e-3})
