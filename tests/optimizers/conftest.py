"""Fixtures for the optimizer tests: fresh registries, a valid plugin's source (the fake
plugin distributions, ``fake_dist``, are in ``tests/conftest.py``)."""

from __future__ import annotations

import pytest

from fprlog.optimizers import registry


@pytest.fixture
def fresh_registry():
    """The registry forgotten before and after the test."""
    registry.refresh()
    yield registry
    registry.refresh()


@pytest.fixture
def good_plugin_source() -> str:
    """Source of a tiny valid plugin module defining ``RandomProbe``."""
    return _GOOD_PLUGIN


_GOOD_PLUGIN = '''
import numpy as np
from fprlog.optimizers import Capabilities, OptimizeResult, HistoryEntry

class RandomProbe:
    """A tiny valid plugin: best of a few uniform samples."""
    name = "random-probe"
    summary = "best of uniform samples (test plugin)"
    capabilities = Capabilities(stochastic=True)

    def minimize(self, problem, x0, *, bounds, rng, options, callback=None):
        n0 = problem.nfev
        lo, hi = bounds
        pts = rng.uniform(lo, hi, size=(int((options or {}).get("samples", 8)), len(lo)))
        costs = [problem.cost(p) for p in pts]
        k = int(np.argmin(costs))
        h = HistoryEntry(pts[k], float(costs[k]), problem.nfev - n0)
        if callback is not None:
            callback(h)
        return OptimizeResult(x=pts[k], success=True, message="done",
                              nfev=problem.nfev - n0, nit=1, cost=float(costs[k]), history=[h])
'''
