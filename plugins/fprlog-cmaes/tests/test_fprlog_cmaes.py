"""fprlog-cmaes is discovered, listed, runs, and passes fprlog's conformance check.

Copy this file into your own plugin: change the names, keep the four tests.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import fprlog.optimizers as opt
from fprlog.cli import main
from fprlog.optimizers.testproblems import bounded_exponential_fit, rosenbrock
from fprlog.testing import check_optimizer

# fprlog's own test run collects this file too; say how to install rather than crash.
CMAES = pytest.importorskip(
    "fprlog_cmaes", reason="fprlog-cmaes not installed: pip install -e plugins/fprlog-cmaes").CMAES


def test_discovered_through_the_entry_point():
    opt.refresh()
    assert "cmaes" in opt.available()
    info = {i.name: i for i in opt.describe()}["cmaes"]
    assert info.distribution == "fprlog-cmaes" and info.version == "0.1.0"
    assert info.capabilities.stochastic and info.capabilities.batch_evaluation
    assert isinstance(opt.get("cmaes"), CMAES)
    assert not [e for e in opt.load_errors() if e.distribution == "fprlog-cmaes"]


def test_listed_by_fprlog_plugins(capsys):
    assert main(["plugins", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    assert rows["cmaes"]["distribution"] == "fprlog-cmaes"
    assert rows["cmaes"]["capabilities"]["stochastic"] is True
    assert main(["plugins"]) == 0
    assert "fprlog-cmaes 0.1.0" in capsys.readouterr().out


def test_runs_and_finds_the_minimum():
    p = bounded_exponential_fit()
    res = opt.minimize(p, p.x0, method="cmaes", rng=1)
    np.testing.assert_allclose(res.x, p.x_true, atol=1e-4)
    assert res.success and res.nfev == p.nfev <= 3000
    q = rosenbrock()
    lo, hi = np.array([-2.0, -2.0]), np.array([2.0, 2.0])
    res = opt.minimize(q, q.x0, method="cmaes", bounds=(lo, hi), rng=2)
    np.testing.assert_allclose(res.x, [1.0, 1.0], atol=1e-4)


def test_passes_the_conformance_check():
    passed = check_optimizer(CMAES, options={"max_nfev": 600})
    assert "reproducible" in passed and "bounds_respected" in passed
