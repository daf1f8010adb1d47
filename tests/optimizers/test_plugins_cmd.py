"""``fprlog plugins`` lists the optimizers and the plugins that failed."""

from __future__ import annotations

import json

from fprlog.cli import main

BUILTINS = {"nelder-mead", "dogleg", "gradient", "cg", "pcg", "gauss-newton",
            "levenberg-marquardt"}


def test_json_lists_one_object_per_optimizer(fresh_registry, capsys):
    assert main(["plugins", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert isinstance(rows, list)
    by_name = {r["name"]: r for r in rows}
    assert BUILTINS <= set(by_name)
    for row in rows:
        assert {"name", "summary", "capabilities", "distribution", "version"} <= set(row)
        assert set(row["capabilities"]) == {"needs_jacobian", "multi_objective",
                                            "batch_evaluation", "stochastic"}
    assert by_name["gauss-newton"]["distribution"] == "fprlog"
    assert by_name["levenberg-marquardt"]["default"] is True


def test_text_lists_failures_with_their_reason(fake_dist, capsys):
    fake_dist("fprlog-broken", {"explodes": "fakeplug_cli_broken:X"},
              {"fakeplug_cli_broken": "import no_such_module_anywhere\n"}, version="0.9")
    assert main(["plugins"]) == 0
    out, err = capsys.readouterr()
    lines = out.splitlines()
    assert lines[0].split()[:3] == ["name", "capabilities", "distribution"]
    gn = next(line for line in lines if line.startswith("gauss-newton "))
    assert "jacobian" in gn and "fprlog 0.1.0" in gn
    assert "failed to load" in out
    broken = next(line for line in lines if "explodes" in line)
    assert "fprlog-broken" in broken and "No module named 'no_such_module_anywhere'" in broken
    assert "explodes" not in err                        # not logged a second time


def test_json_puts_failures_on_stderr(fake_dist, capsys):
    fake_dist("fprlog-broken", {"explodes": "fakeplug_cli_broken2:X"},
              {"fakeplug_cli_broken2": "raise ImportError('nope')\n"})
    assert main(["plugins", "--json"]) == 0
    out, err = capsys.readouterr()
    assert "explodes" not in {r["name"] for r in json.loads(out)}
    assert "fprlog-broken" in err and "nope" in err
