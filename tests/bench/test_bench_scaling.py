"""``benchmarks/bench_scaling.py``: its coverage, sigma-ratio and target logic and its tables,
on synthetic rows (a real run calibrates minutes of flight; ``--quick`` is the development run)."""

from __future__ import annotations

from dataclasses import asdict

import pytest
from benchmark_scripts import load



bench = load("bench_scaling")


def _row(engine, minutes, sigma, z=(1.0, 1.0, 1.0), rate=200.0, seed=5, quick=False):
    c = bench.Case(engine, minutes, rate, seed)
    params = {n: {"sigma": s, "identifiable": s is not None, "error": None if s is None else zz * s,
                  "z": None if s is None else zz}
              for n, s, zz in zip(bench.GYRO, sigma, z)}
    params["accel_gain_x"] = {"sigma": None, "identifiable": False, "error": 0.01, "z": None}
    return {"case": asdict(c), "name": c.name, "label": c.label, "status": "ok", "wall_s": 12.0,
            "cpu_s": 11.0, "peak_mb": 300.0, "load": 1.0, "segments_used": 6,
            "segments_found": 6, "fit_imu_rate_hz": 50.0, "parameters": params, "quick": quick}


def test_coverage_counts_identifiable_pairs_within_two_sigma():
    rows = [_row("own", 3, (1e-3, 1e-3, None), z=(0.5, 2.5, 0)),
            _row("own", 3, (1e-3, 1e-3, 1e-3), z=(2.0, 1.0, 3.0), seed=6)]
    assert bench.coverage(rows) == (3, 5)       # the held ones do not count; 2.0 is within


def test_sigma_ratio_per_engine_axis_and_seed():
    rows = [_row("own", 3, (1e-3, 2e-3, 1e-3)), _row("own", 60, (2e-4, 1e-3, None)),
            _row("jsbsim", 3, (1e-3, 1e-3, 1e-3)), _row("own", 60, (1e-4,) * 3, rate=400.0)]
    r = bench.sigma_ratios(rows, 3, 60)
    assert list(r) == ["own"]        # jsbsim has no 60-minute run; 400 Hz is no length row
    assert r["own"]["x"] == [0.2] and r["own"]["y"] == [0.5] and r["own"]["z"] == [None]


def test_targets_pass_and_fail_and_quick_runs_read_na():
    rows = [_row(e, m, (1e-3,) * 3 if m == 3 else (2e-4,) * 3) for e in ("own", "jsbsim")
            for m in (3, 15, 60)]
    pairs = [{"ratio": 0.4}, {"ratio": 0.7}]
    t = {x["criterion"]: x for x in bench.targets(rows, pairs, [3, 15, 60], quick=False)}
    assert t["60-min 200 Hz calibrate wall, worst run"]["pass"] is True
    assert t["gyro_bias_x sigma 60 / 3 min, own, per seed"]["pass"] is True
    assert t["2-sigma coverage, 3 min, identifiable sensor parameters"]["pass"] is False  # 100 %
    assert t["3-min 50 Hz tlog: fprlog wall / baseline wall, median of pairs"]["pass"] is False
    rows[2]["wall_s"] = 61.0
    t = {x["criterion"]: x for x in bench.targets(rows, pairs, [3, 15, 60], quick=False)}
    assert t["60-min 200 Hz calibrate wall, worst run"]["pass"] is False

    quick = [_row("own", m, (1e-3,) * 3, quick=True) for m in (3, 6)]
    tq = bench.targets(quick, [], [3, 6], quick=True)
    assert tq[0]["measured"] == "not run (quick)" and tq[0]["pass"] is None
    assert all(x["pass"] is None for x in tq if "sigma 6 / 3 min" in x["criterion"])


def test_readme_table_has_length_and_rate_rows_and_marks_quick_ones():
    rows = [_row("own", 3, (1e-3, 2e-3, 3e-3), quick=True), _row("own", 6, (1e-3,) * 3, quick=True),
            _row("own", 3, (1e-3,) * 3, rate=50.0, quick=True),
            _row("own", 3, (1e-3,) * 3, seed=6, quick=True)]
    text = bench.readme_table(rows, seed0=5, rate_minutes=3)
    length, rate = text.split("Against IMU rate")
    assert "| own simulator, 3 min, 200 Hz (quick) | 6 of 6 | 50 | 12.0 | 300 | 1.00e-03 / " \
           "2.00e-03 / 3.00e-03 |" in length
    assert "6 min" in length and "50 Hz" not in length
    assert rate.index("50 Hz") < rate.index("200 Hz") and "6 min" not in rate
    assert text.count("(quick)") == 4             # 2 length and 2 rate rows; seed 6 is not there


def test_by_length_takes_medians_over_seeds_own_engine_first():
    rows = [_row("jsbsim", 3, (1e-4,) * 3), _row("own", 3, (1e-3,) * 3, z=(1.0, 3.0, 1.0)),
            _row("own", 3, (3e-3,) * 3, seed=6), _row("own", 3, (9e-3,) * 3, seed=7)]
    g = bench.by_length(rows)
    assert [(x["engine"], x["runs"]) for x in g] == [("own", 3), ("jsbsim", 1)]
    assert g[0]["sigma"] == [3e-3] * 3
    assert g[0]["abs_error"] == pytest.approx([3e-3] * 3)     # y: 3e-3 (z = 3), 3e-3, 9e-3
    assert g[0]["coverage"] == (8, 9)


def test_issue_28_targets_the_100_hz_tlogs_and_the_identifiability_stage():
    def tlog(minutes, wall, peak, fit, ident):
        c = bench.Case("jsbsim", minutes, 100.0, 5, fmt="tlog")
        r = _row("jsbsim", minutes, (1e-4,) * 3)
        r.update(case=asdict(c), name=c.name, label=c.label, wall_s=wall, peak_mb=peak,
                 timing={"fit": fit, "identifiability": ident})
        return r

    rows = [tlog(20, 15.0, 700.0, 5.0, 4.0), tlog(60, 50.0, 1500.0, 20.0, 19.0)]
    t = {x["criterion"]: x for x in bench.targets(rows, [], [3, 15, 60], quick=False)}
    assert t["20-min 100 Hz JSBSim tlog calibrate wall (issue 28)"]["pass"] is True
    assert t["60-min 100 Hz JSBSim tlog peak memory (issue 28)"]["pass"] is True
    assert t["identifiability stage / fit stage, worst run (issue 28)"]["pass"] is True
    rows[0].update(wall_s=21.0, timing={"fit": 5.0, "identifiability": 6.0})
    rows[1]["peak_mb"] = 2100.0
    t = {x["criterion"]: x for x in bench.targets(rows, [], [3, 15, 60], quick=False)}
    assert t["20-min 100 Hz JSBSim tlog calibrate wall (issue 28)"]["pass"] is False
    assert t["60-min 100 Hz JSBSim tlog peak memory (issue 28)"]["pass"] is False
    worst = t["identifiability stage / fit stage, worst run (issue 28)"]
    assert worst["pass"] is False and worst["measured"].startswith("1.20 (JSBSim c172p, 20 min")
    # the 100 Hz tlogs are not length rows (those are the 200 Hz .bin sweep)
    assert bench.length_rows(rows) == []
    assert bench.Case("jsbsim", 20, 100.0, 5, fmt="tlog").simulate_args(bench.Path("x.tlog")) == [
        "simulate", "x.tlog", "--seed", "5", "--duration", "1200", "--imu-rate", "100",
        "--engine", "jsbsim", "--aircraft", "c172p"]
