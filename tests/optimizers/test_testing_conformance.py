"""fprlog.testing.check_optimizer passes good optimizers and names what bad ones break."""

from __future__ import annotations

import numpy as np
import pytest

import fprlog.optimizers as opt
from fprlog.optimizers import Capabilities, HistoryEntry, OptimizeResult
from fprlog.optimizers.levenberg_marquardt import LevenbergMarquardt
from fprlog.testing import CHECKS, check_optimizer, i4_percent


@pytest.mark.parametrize("method", ["nelder-mead", "dogleg", "gradient", "cg", "pcg",
                                    "gauss-newton", "levenberg-marquardt"])
def test_builtins_conform(method):
    assert check_optimizer(opt.get(method)) == list(CHECKS)


def test_a_class_is_accepted_as_the_factory():
    assert "contract" in check_optimizer(LevenbergMarquardt)


class Sloppy:
    """Breaks several rules at once; each flag below turns one off."""

    name = "sloppy"
    summary = "deliberately non-conforming"
    capabilities = Capabilities(stochastic=False)

    def __init__(self, **flaws):
        self.flaws = flaws

    def minimize(self, problem, x0, *, bounds, rng, options, callback=None):
        f = self.flaws
        lo, hi = bounds
        n0 = problem.nfev
        x = np.array(x0, float)
        if f.get("mutate_x0"):
            x0[0] = lo[0]
        best = x.copy()
        history = []
        for k in range(5):
            trial = rng.uniform(lo, hi) if f.get("random") else best * 0.9 + 0.1 * problem.x_true
            if f.get("outside"):
                trial = hi + 1.0
            c = problem.cost(trial)
            if c < problem.cost(best) or f.get("outside") or f.get("random"):
                best = trial
            entry = HistoryEntry(best.copy(), float(c), problem.nfev - n0)
            history.append(entry)
            if callback is not None and callback(entry) is True and not f.get("ignore_stop"):
                break
        nfev = 0 if f.get("lie") else problem.nfev - n0
        return OptimizeResult(x=best, success=False, message="done", nfev=nfev,
                              nit=len(history), history=history)


@pytest.mark.parametrize("flaw, check, reason", [
    ("lie", "nfev_counted", "result.nfev = 0 but the problem counted"),
    ("outside", "bounds_respected", "9 of 10 simulated points lie outside the bounds"),
    ("mutate_x0", "x0_untouched", "x0 was modified"),
    ("ignore_stop", "callback_stops", "callback returned True but was called 5 times"),
    ("random", "reproducible", "capabilities.stochastic is False but another seed"),
])
def test_each_violation_is_named(flaw, check, reason):
    with pytest.raises(AssertionError) as info:
        check_optimizer(Sloppy(**{flaw: True}))
    text = str(info.value)
    assert f"{check}: {reason}" in text
    assert "unknown_option_rejected: an unknown option must raise ValueError" in text


def test_skip_leaves_checks_out():
    passed = check_optimizer(Sloppy(), skip=["unknown_option_rejected"])
    assert "unknown_option_rejected" not in passed and "nfev_counted" in passed
    with pytest.raises(ValueError, match="unknown checks"):
        check_optimizer(Sloppy(), skip=["no-such-check"])


def test_contract_failure_stops_early():
    class NoCaps:
        name, summary, capabilities = "x", "y", None

        def minimize(self, problem, x0, *, bounds, rng, options, callback=None):
            raise AssertionError("must not be run")

    with pytest.raises(AssertionError, match="contract: attribute 'capabilities'"):
        check_optimizer(NoCaps())


def test_i4_percent_divides_by_the_full_width_as_the_studys_tables():
    # table 6.1: a gyro bias of 0.16552 with range 0.6 is printed as 13.793 %
    assert i4_percent([0.16552], [0.0], [0.6]) == pytest.approx(13.793, abs=1e-3)
    assert i4_percent([1.3, 0.4], [1.0, 0.0], [0.5, 0.5]) == pytest.approx(50.0)
