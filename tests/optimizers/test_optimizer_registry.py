"""The plugin registry: discovery, contract checks, broken plugins never stop the others."""

from __future__ import annotations

import logging

import numpy as np
import pytest

import fprlog.optimizers as opt
from fprlog.errors import PluginError
from fprlog.optimizers.testproblems import bounded_exponential_fit

BUILTINS = {"nelder-mead", "dogleg", "gradient", "cg", "pcg", "gauss-newton",
            "levenberg-marquardt"}


def test_builtins_are_discovered_through_entry_points(fresh_registry):
    infos = {i.name: i for i in opt.describe()}
    assert BUILTINS <= set(infos)
    lm = infos["levenberg-marquardt"]
    assert lm.distribution == "fprlog" and lm.version == __import__("fprlog").__version__
    assert lm.entry_point == ("levenberg-marquardt = "
                              "fprlog.optimizers.levenberg_marquardt:LevenbergMarquardt")
    assert lm.capabilities.needs_jacobian and not lm.capabilities.stochastic
    assert opt.DEFAULT_METHOD in opt.available()


def test_get_imports_only_the_requested_plugin(fake_dist, good_plugin_source):
    fake_dist("fprlog-broken", {"explodes": "fakeplug_explodes:Nope"},
              {"fakeplug_explodes": "raise RuntimeError('boom at import')"})
    fake_dist("fprlog-probe", {"random-probe": "fakeplug_probe:RandomProbe"},
              {"fakeplug_probe": good_plugin_source})
    probe = opt.get("random-probe")
    assert probe.name == "random-probe"
    import sys
    assert "fakeplug_explodes" not in sys.modules      # lazy: never imported by get()


def test_broken_import_is_reported_and_the_others_load(fake_dist, good_plugin_source, caplog):
    fake_dist("fprlog-broken", {"explodes": "fakeplug_explodes2:Nope"},
              {"fakeplug_explodes2": "raise RuntimeError('boom at import')"}, version="0.3")
    fake_dist("fprlog-probe", {"random-probe": "fakeplug_probe2:RandomProbe"},
              {"fakeplug_probe2": good_plugin_source})
    with caplog.at_level(logging.WARNING, logger="fprlog.optimizers.registry"):
        names = opt.available()
    assert "random-probe" in names and BUILTINS <= set(names)
    assert "explodes" not in names
    errs = [e for e in opt.load_errors() if e.distribution == "fprlog-broken"]
    assert len(errs) == 1
    err = errs[0]
    assert err.entry_point == "explodes = fakeplug_explodes2:Nope"
    assert "RuntimeError: boom at import" in str(err) and "fprlog-broken" in str(err)
    assert any("boom at import" in r.getMessage() for r in caplog.records)
    with pytest.raises(PluginError, match="boom at import"):
        opt.get("explodes")


def test_duplicate_name_keeps_the_builtin_and_reports_the_other(fake_dist):
    src = "from fprlog.optimizers.gauss_newton import GaussNewton as Impostor\n"
    fake_dist("fprlog-impostor", {"gauss-newton": "fakeplug_impostor:Impostor",
                                  "cg": "fakeplug_impostor:Impostor"},
              {"fakeplug_impostor": src})
    infos = {i.name: i for i in opt.describe()}
    assert infos["gauss-newton"].distribution == "fprlog"
    assert infos["gauss-newton"].entry_point.endswith("fprlog.optimizers.gauss_newton:GaussNewton")
    dups = [e for e in opt.load_errors() if e.distribution == "fprlog-impostor"]
    assert {e.entry_point for e in dups} == {"gauss-newton = fakeplug_impostor:Impostor",
                                              "cg = fakeplug_impostor:Impostor"}
    assert all("duplicate optimizer name" in str(e) for e in dups)


def test_duplicate_between_two_third_parties_first_alphabetically_wins(fake_dist,
                                                                        good_plugin_source):
    fake_dist("zeta-plugins", {"probe": "fakeplug_z:RandomProbe"}, {"fakeplug_z": good_plugin_source})
    fake_dist("alpha-plugins", {"probe": "fakeplug_a:RandomProbe"}, {"fakeplug_a": good_plugin_source})
    assert {i.name: i for i in opt.describe()}["probe"].distribution == "alpha-plugins"
    assert [e.distribution for e in opt.load_errors()
            if "duplicate" in str(e)] == ["zeta-plugins"]


WRONG_SIGNATURE = '''
from fprlog.optimizers import Capabilities
class Old:
    name = "old"
    summary = "positional-only legacy signature"
    capabilities = Capabilities()
    def minimize(self, problem, x0):
        raise AssertionError("never called")
'''

MISSING_ATTRIBUTES = '''
class Bare:
    summary = ""
    capabilities = {"needs_jacobian": True}
    def minimize(self, problem, x0, *, bounds, rng, options, callback=None):
        pass
'''

FACTORY_RAISES = '''
def make():
    raise OSError("licence server unreachable")
'''


@pytest.mark.parametrize("source, attr, expected", [
    (WRONG_SIGNATURE, "Old", "does not accept (problem, x0, *, bounds, rng, options, callback)"),
    (MISSING_ATTRIBUTES, "Bare", "attribute 'name' must be a non-empty str"),
    (MISSING_ATTRIBUTES, "Bare", "attribute 'summary' must be a non-empty str"),
    (MISSING_ATTRIBUTES, "Bare", "must be a fprlog.optimizers.Capabilities, got dict"),
    (FACTORY_RAISES, "make", "factory raised OSError: licence server unreachable"),
    ("VALUE = 3\n", "VALUE", "is not callable"),
])
def test_contract_breakers_are_reported(fake_dist, source, attr, expected):
    mod = f"fakeplug_contract_{attr.lower()}"
    fake_dist("fprlog-legacy", {"legacy": f"{mod}:{attr}"}, {mod: source}, version="2.0")
    assert "legacy" not in opt.available()
    assert BUILTINS <= set(opt.available())
    (err,) = [e for e in opt.load_errors() if e.distribution == "fprlog-legacy"]
    assert expected in str(err)
    assert err.entry_point == f"legacy = {mod}:{attr}" and err.group == "fprlog.optimizers"
    with pytest.raises(PluginError):
        opt.get("legacy")


def test_unknown_method_lists_the_installed(fresh_registry):
    with pytest.raises(PluginError, match="installed: .*levenberg-marquardt"):
        opt.get("no-such-method")


def test_a_good_plugin_runs_through_minimize(fake_dist, good_plugin_source):
    fake_dist("fprlog-probe", {"random-probe": "fakeplug_probe3:RandomProbe"},
              {"fakeplug_probe3": good_plugin_source})
    p = bounded_exponential_fit()
    a = opt.minimize(p, p.x0, method="random-probe", rng=7, options={"samples": 5})
    b = opt.minimize(p, p.x0, method="random-probe", rng=7, options={"samples": 5})
    assert np.array_equal(a.x, b.x) and a.nfev == 5
    assert ((p.bounds[0] <= a.x) & (a.x <= p.bounds[1])).all()
