"""benchmarks/compare_accuracy_runs.py: identical runs give zeros, a change is found."""

from __future__ import annotations

import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "compare_accuracy_runs.py"
spec = importlib.util.spec_from_file_location("compare_accuracy_runs", SCRIPT)
compare = importlib.util.module_from_spec(spec)
spec.loader.exec_module(compare)


def _run(value: float, flagged=("accel_gain_y",)) -> dict:
    return {"rows": [{"flight": "f1", "fprlog": {"estimates": {"gyro_bias_x": value},
                                                 "sigmas": {"gyro_bias_x": 1e-4},
                                                 "flagged": list(flagged)}},
                     {"flight": "f2", "fprlog": {"status": "failed (exit 3)"}}]}


def test_identical_runs_give_zero():
    rows = dict((r[0], r) for r in compare.changes(_run(1e-3), _run(1e-3)))
    assert rows["f1"][1] == 0.0 and rows["f1"][2] is True
    assert rows["f2"][1] is None and "failed" in rows["f2"][3]


def test_a_change_is_measured_in_sigmas_and_flags_compared():
    rows = dict((r[0], r) for r in compare.changes(_run(1e-3), _run(1.2e-3, ())))
    assert abs(rows["f1"][1] - 2.0) < 1e-9 and rows["f1"][2] is False


def test_air_data_estimates_count_where_both_runs_have_them():
    before, after = _run(1e-3), _run(1e-3)
    after["rows"][0]["fprlog"]["air"] = {"pressure_scale": {"value": 1.08, "sigma": 0.002},
                                         "wind": {"n": 3.0, "e": -4.0, "sigma_n": 0.02,
                                                  "sigma_e": 0.02}}
    # the run before air data has none: nothing to compare, still zero
    assert dict((r[0], r) for r in compare.changes(before, after))["f1"][1] == 0.0
    before["rows"][0]["fprlog"]["air"] = {"pressure_scale": {"value": 1.083, "sigma": 0.002},
                                          "wind": {"n": 3.0, "e": -4.0}}
    assert abs(dict((r[0], r) for r in compare.changes(before, after))["f1"][1] - 1.5) < 1e-9


def test_percentiles_identified_and_over_all_parameters():
    """p95 per class before and after; a parameter flagged after counts at |nominal - truth| in
    'p95 all' (bench_accuracy.score)."""
    names = [f"{c}_{a}" for c in ("gyro_bias", "gyro_gain", "accel_bias", "accel_gain")
             for a in "xyz"]

    def run(flagged):
        est = {"errors": {n: 1e-4 for n in names}, "sigmas": {n: 1e-4 for n in names},
               "estimates": {n: 0.0 for n in names}, "flagged": flagged, "rmse": {},
               "wall_s": 1.0, "cpu_s": 1.0}
        return {"rows": [{"flight": "f1", "status": "ok", "noise": {},
                          "truth": {n: (1.05 if n == "accel_gain_x" else
                                        1.0 if "gain" in n else 0.0) for n in names},
                          "fprlog": est}]}

    n, rows = compare.percentiles(run([]), run(["accel_gain_x"]))
    assert n == 1 and len(rows) == 2 + 4                       # no baseline in these runs
    gain = next(r for r in rows if "| accel_gain |" in r)
    cells = [c.strip() for c in gain.split("|")[1:-1]]
    assert cells[2:4] == ["0.01 %", "0.01 %"]                    # identified-only: unchanged
    assert cells[4] == "0.01 %" and float(cells[5].rstrip(" %")) > 4.0   # 5 % held, after


def test_sigma_changes_are_relative_and_skip_flights_without_sigmas():
    before, after = _run(1e-3), _run(1e-3)
    assert compare.sigma_changes(before, after) == {"f1": 0.0}
    after["rows"][0]["fprlog"]["sigmas"]["gyro_bias_x"] = 1.1e-4
    assert abs(compare.sigma_changes(before, after)["f1"] - 0.1) < 1e-12
