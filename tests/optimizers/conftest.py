"""Fixtures for the optimizer tests: fake plugin distributions, fresh registries."""

from __future__ import annotations

import importlib
import importlib.metadata
import textwrap

import pytest

from fprlog.optimizers import registry


@pytest.fixture
def fresh_registry():
    """The registry forgotten before and after the test."""
    registry.refresh()
    yield registry
    registry.refresh()


@pytest.fixture
def fake_dist(tmp_path, monkeypatch, fresh_registry):
    """``fake_dist(name, version, entry_points, modules)`` adds a fake distribution.

    ``entry_points`` maps entry-point names in group ``fprlog.optimizers`` to
    ``module:attr``; ``modules`` maps module names to their source, written to a
    folder put on ``sys.path``. ``importlib.metadata.entry_points`` is
    monkeypatched to return the real entry points plus the fake ones (each with
    its fake ``Distribution`` attached, as installed ones have).
    """
    real = importlib.metadata.entry_points
    fakes: list = []
    mods, meta = tmp_path / "modules", tmp_path / "metadata"   # only modules/ is on sys.path
    mods.mkdir()
    meta.mkdir()
    monkeypatch.syspath_prepend(str(mods))

    def patched(**params):
        eps = list(real(**params))
        if params.get("group") in (None, registry.GROUP):
            eps += fakes
        return importlib.metadata.EntryPoints(eps)

    monkeypatch.setattr(importlib.metadata, "entry_points", patched)

    def install(name: str, entry_points: dict[str, str], modules: dict[str, str] | None = None,
                version: str = "1.0"):
        for mod, src in (modules or {}).items():
            (mods / f"{mod}.py").write_text(textwrap.dedent(src))
        info = meta / f"{name.replace('-', '_')}-{version}.dist-info"
        info.mkdir()
        (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n")
        lines = [f"[{registry.GROUP}]"] + [f"{k} = {v}" for k, v in entry_points.items()]
        (info / "entry_points.txt").write_text("\n".join(lines) + "\n")
        dist = importlib.metadata.PathDistribution(info)
        fakes.extend(dist.entry_points.select(group=registry.GROUP))
        importlib.invalidate_caches()
        registry.refresh()
        return dist

    return install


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
