"""``benchmarks/bench_accuracy.py``: the quick run's table and the plain baseline's accuracy.

The quick run calibrates with the baseline only (``--only baseline``): one ``fprlog calibrate``
of even a 60 s flight takes minutes on a loaded machine. fprlog's side of the table is checked
with a synthetic report through the same scoring and rendering code.
"""

from __future__ import annotations

import json
import math

import pytest
from benchmark_scripts import load



bench = load("bench_accuracy")


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("acc")
    assert bench.main(["--quick", "--only", "baseline", "--out", str(out),
                       "--json", str(out / "rows.json")]) == 0
    return out


def test_quick_writes_the_side_by_side_table(quick):
    md = (quick / "bench_accuracy.md").read_text(encoding="utf-8")
    assert "| group | class | n fl. | fprlog median | fprlog p95" in md
    assert "| own fixed_wing | gyro_bias | 1 |" in md and "| own quadrotor | accel_bias | 1 |" in md
    assert "- command: `python benchmarks/bench_accuracy.py --quick --only baseline" in md
    rows = json.loads((quick / "rows.json").read_text())["rows"]
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert all(r["baseline"]["status"].startswith("ok") and "fprlog" not in r for r in rows)
    # cached: a rerun reuses the logs and the baseline's results
    assert bench.main(["--quick", "--only", "baseline", "--out", str(quick),
                       "--json", str(quick / "rows2.json")]) == 0
    rows2 = json.loads((quick / "rows2.json").read_text())["rows"]
    assert all(r["log"] == "cached" and r["baseline"]["status"] == "ok (cached)" for r in rows2)


def test_baseline_gyro_biases_on_the_own_plane_flight(quick):
    rows = json.loads((quick / "rows.json").read_text())["rows"]
    plane = next(r for r in rows if r["model"] == "plane")["baseline"]
    for a in "xyz":
        n = f"gyro_bias_{a}"
        # the MEMS range is 1 deg/s = 1.7e-2 rad/s; nominal (0) would miss by up to that
        assert abs(plane["errors"][n]) < 1e-3, (n, plane["errors"][n])
        assert 0 < plane["sigmas"][n] < 1e-3
    assert plane["rmse"]["pos_n"] < 2.0 and plane["rmse"]["roll"] < 0.02


def _fake(err, sigma, flagged=(), rmse=1.0):
    names = bench.NAMES
    return {"status": "ok", "errors": {n: err for n in names}, "sigmas": {n: sigma for n in names},
            "estimates": {}, "flagged": list(flagged), "rmse": {"pos_d": rmse}, "wall_s": 1.0,
            "cpu_s": 1.0}


def test_scoring_and_target_check_on_synthetic_rows():
    f = bench.Flight(engine="jsbsim", model="c172x", vehicle="fixed_wing", seed=1,
                     turbulence="light")
    assert f.is_target and "-light" in f.name
    row = {"flight": f.name, **bench.asdict(f), "log_kind": f.log_kind, "target": True,
           "status": "ok", "noise": {"pos_d": 1.0}, "log": "cached",
           "fprlog": _fake(1e-5, 1e-5, rmse=1.2),
           "baseline": _fake(1e-5, 1e-6, flagged=["accel_bias_z", "accel_gain_x", "accel_gain_y"],
                             rmse=2.0)}
    s = bench.score([row], "fprlog")
    assert s["gyro_bias"]["p95"] == pytest.approx(1e-5) and s["gyro_bias"]["coverage"] == 1.0
    assert s["accel_bias"]["flagged"] == 0
    b = bench.score([row], "baseline")
    assert b["accel_bias"]["flagged"] == pytest.approx(1 / 3) and b["accel_bias"]["coverage"] == 0
    assert math.isnan(b["accel_gain"]["p95"]) or b["accel_gain"]["n"] == 1
    checks = {name: ok for name, _, ok in bench.target_check(b)}
    assert checks["flagged <= 2 of 12 (worst flight)"] is False
    assert checks["accel_bias_z identified (every flight)"] is False
    md = bench.render([row], ["# t"])
    assert "## Issue 17 target" in md and "| gyro_bias p95 <= 1.00e-04 | 1.00e-05 | PASS |" in md
    assert "every output RMSE <= 1.5x noise (worst flight) | pos_d 1.20x | PASS | pos_d 2.00x | FAIL" in md
