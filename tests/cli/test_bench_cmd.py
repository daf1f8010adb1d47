"""Issue 29, item 4: ``fprlog bench`` says true timings (the scenarios' CPU, the kernels' load or
compilation apart) and exits 4 when a check is not met."""

from __future__ import annotations

import re

from fprlog.cli import main


def test_unmet_check_exits_4_and_timings_are_true(tmp_path, capsys):
    # 40 steepest-descent simulations cannot reach the truth of set 5 (12 parameters)
    code = main(["bench", "--quick", "-a", "gradient", "--sets", "5", "--noise", "0,1",
                 "--no-plots", "--out", str(tmp_path)])
    out, err = capsys.readouterr()
    assert code == 4, out + err
    assert "1 check(s) not met" in out and "exit code 4" in out
    md = (tmp_path / "study.md").read_text(encoding="utf-8")
    assert "FAIL (I4,% < 1 %)" in md and "not checked (--quick)" in md
    # each scenario's CPU is shown at a resolution that can tell it from zero
    cpu = re.findall(r"in (\d+) ms CPU|in (\d+\.\d) s CPU", err)
    assert len(cpu) == 2 and all(ms != "0" and s != "0.0" for ms, s in cpu), err
    assert err.index("loading the model kernels") < err.index("[1/2]")
    m = re.search(r"wall time (\d+) s: (\d+) s loading \(or compiling\) the model kernels, then "
                  r"the scenarios' (\d+ ms|\d+\.\d s) CPU", out)
    assert m and int(m.group(2)) <= int(m.group(1)), out
    assert m.group(0) in md


def test_quick_run_with_its_checks_met_exits_0(tmp_path, capsys):
    code = main(["bench", "--quick", "-a", "gauss-newton", "--sets", "4", "--noise", "0,1",
                 "--no-plots", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 0 and "not met" not in out
