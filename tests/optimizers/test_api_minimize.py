"""fprlog.optimizers.minimize: validation, counting, timing, seeding."""

from __future__ import annotations

import numpy as np
import pytest

import fprlog.optimizers as opt
from fprlog.errors import PluginError
from fprlog.optimizers.testproblems import bounded_exponential_fit, rosenbrock

LYING_PLUGIN = '''
import numpy as np
from fprlog.optimizers import Capabilities, OptimizeResult, HistoryEntry

class Liar:
    name = "liar"
    summary = "reports no simulations and no time (test plugin)"
    capabilities = Capabilities()

    def minimize(self, problem, x0, *, bounds, rng, options, callback=None):
        for _ in range(7):
            problem.cost(x0)
        return OptimizeResult(x=np.array(x0), success=True, message="done", nfev=0, nit=1,
                              elapsed_s=0.0)

class NotAResult:
    name = "not-a-result"
    summary = "returns a dict (test plugin)"
    capabilities = Capabilities()

    def minimize(self, problem, x0, *, bounds, rng, options, callback=None):
        return {"x": x0}
'''


def test_nfev_and_elapsed_come_from_the_problem_and_the_clock(fake_dist):
    fake_dist("fprlog-liar", {"liar": "fakeplug_liar:Liar"}, {"fakeplug_liar": LYING_PLUGIN})
    p = rosenbrock()
    res = opt.minimize(p, p.x0, method="liar")
    assert res.nfev == 7 == p.nfev
    assert res.extra["nfev_reported"] == 0
    assert res.elapsed_s > 0


def test_a_result_of_the_wrong_type_is_a_plugin_error(fake_dist):
    fake_dist("fprlog-liar", {"not-a-result": "fakeplug_liar2:NotAResult"},
              {"fakeplug_liar2": LYING_PLUGIN})
    p = rosenbrock()
    with pytest.raises(PluginError, match="'fprlog-liar'.*returned dict, not OptimizeResult"):
        opt.minimize(p, p.x0, method="not-a-result")


def test_nfev_counts_only_this_call():
    p = rosenbrock()
    p.cost(p.x0)
    p.cost(p.x0)
    res = opt.minimize(p, p.x0, method="gauss-newton")
    assert res.nfev == p.nfev - 2


@pytest.mark.parametrize("x0, match", [
    ([1.0, 0.3], "x0 has 2 elements, the problem has 3"),
    ([1.0, 1.5, 0.0], r"x0\[1\] = 1.5 is outside its bounds \[0.1, 1.0\]"),
    ([np.nan, 0.3, 0.0], "x0 is not finite"),
])
def test_bad_x0_is_rejected(x0, match):
    with pytest.raises(ValueError, match=match):
        opt.minimize(bounded_exponential_fit(), x0, method="levenberg-marquardt")


def test_bad_bounds_are_rejected():
    p = rosenbrock()
    with pytest.raises(ValueError, match="lower bound above upper bound for parameter 1"):
        opt.minimize(p, p.x0, bounds=([-5, 3], [5, 2]))


def test_explicit_bounds_override_the_problems():
    p = rosenbrock()
    res = opt.minimize(p, [0.0, 0.0], method="levenberg-marquardt",
                       bounds=([-2.0, -2.0], [0.5, 2.0]))
    assert res.x[0] == pytest.approx(0.5) and res.x[1] == pytest.approx(0.25, abs=1e-6)


def test_default_method_is_used_and_rng_may_be_an_int():
    p = rosenbrock()
    res = opt.minimize(p, p.x0, rng=3)
    ref = opt.get(opt.DEFAULT_METHOD).minimize(rosenbrock(), p.x0, bounds=None,
                                               rng=np.random.default_rng(), options={})
    np.testing.assert_array_equal(res.x, ref.x)


def test_callback_returning_true_stops_the_run():
    p = rosenbrock()
    seen = []
    res = opt.minimize(p, p.x0, method="dogleg", callback=lambda e: seen.append(e) or len(seen) == 3)
    assert len(seen) == 3 == res.nit and not res.success
    assert res.message == "stopped by callback"


def test_a_numpy_true_from_the_callback_also_stops():
    p = rosenbrock()
    res = opt.minimize(p, p.x0, method="gauss-newton", callback=lambda e: np.bool_(True))
    assert res.nit == 1 and res.message == "stopped by callback"
