"""The one plugin mechanism (fprlog.plugins) behind the optimizer and the reader registries."""

from __future__ import annotations

import logging
import sys

import pytest

from fprlog.errors import PluginError
from fprlog.io import registry as readers
from fprlog.optimizers import registry as optimizers
from fprlog.plugins import PluginRegistry

# (kind, registry module, its entry-point group, errors(), loaded names())
KINDS = {
    "optimizer": (optimizers, optimizers.GROUP, optimizers.load_errors, optimizers.available),
    "reader": (readers, readers.ENTRY_POINT_GROUP, readers.reader_errors,
               lambda: sorted(readers.available_readers())),
}


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_a_plugin_raising_on_load_is_named_in_its_error(kind, fake_dist, caplog):
    module, group, errors, names = KINDS[kind]
    module_name = f"fprlog_fake_{kind}_boom"
    fake_dist("fprlog-fake-broken", {"boom": f"{module_name}:Thing"},
              {module_name: "raise RuntimeError('exploded while loading')\n"}, group=group)
    with caplog.at_level(logging.WARNING, logger=module.__name__):
        loaded = names()
    assert "boom" not in loaded and loaded                          # the others still load
    (err,) = [e for e in errors() if e.distribution == "fprlog-fake-broken"]
    assert isinstance(err, PluginError)
    assert err.entry_point == f"boom = {module_name}:Thing" and err.group == group
    assert str(err) == (f"plugin 'boom = {module_name}:Thing' from distribution "
                        f"'fprlog-fake-broken' (group {group}): import failed: "
                        "RuntimeError: exploded while loading")
    logged = [r for r in caplog.records if "exploded while loading" in r.getMessage()]
    assert len(logged) == 1 and logged[0].name == module.__name__   # logged once, by its registry
    errors()
    assert len([r for r in caplog.records if "exploded" in r.getMessage()]) == 1


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_a_factory_that_raises_and_a_contract_breaker_are_named(kind, fake_dist):
    module, group, errors, names = KINDS[kind]
    module_name = f"fprlog_fake_{kind}_bad"
    fake_dist("fprlog-fake-bad", {"raises": f"{module_name}:Raises",
                                  "shapeless": f"{module_name}:Shapeless"},
              {module_name: """
                     def Raises():
                         raise ValueError("no thanks")

                     class Shapeless:
                         pass
              """}, group=group)
    names()
    by_ep = {e.entry_point.split(" = ")[0]: str(e) for e in errors()
             if e.distribution == "fprlog-fake-bad"}
    assert set(by_ep) == {"raises", "shapeless"}
    assert by_ep["raises"].endswith("factory raised ValueError: no thanks")
    assert f"'shapeless = {module_name}:Shapeless'" in by_ep["shapeless"]
    assert f"breaks the {kind} contract: " in by_ep["shapeless"]


def test_get_imports_only_that_plugin_and_raises_its_error(fake_dist):
    group = "fprlog.test-plugins"
    fake_dist("fprlog-fake-mixed", {"good": "fprlog_fake_good:make",
                                    "bad": "fprlog_fake_bad_import:make"},
              {"fprlog_fake_good": "def make():\n    return 'a plugin'\n",
               "fprlog_fake_bad_import": "raise ImportError('nope')\n"}, group=group)
    reg: PluginRegistry[str] = PluginRegistry(group, "widget")
    assert reg.names() == ["bad", "good"]
    assert reg.get("good").obj == "a plugin"
    assert "fprlog_fake_bad_import" not in sys.modules                 # lazy: never imported
    with pytest.raises(PluginError, match=r"plugin 'bad = fprlog_fake_bad_import:make'.*nope"):
        reg.get("bad")
    with pytest.raises(PluginError, match=r"no widget of that name is installed \(installed: "
                                          r"bad, good\)"):
        reg.get("ugly")
    (loaded,) = reg.loaded()
    assert (loaded.name, loaded.distribution, loaded.version) == ("good", "fprlog-fake-mixed",
                                                                  "1.0")
    assert [e.entry_point for e in reg.errors()] == ["bad = fprlog_fake_bad_import:make"]
    generation = reg.generation
    reg.refresh()
    assert reg.generation == generation + 1
