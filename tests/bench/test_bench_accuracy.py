"""``benchmarks/bench_accuracy.py``: the quick run's table and the plain baseline's accuracy.

The quick run calibrates with the baseline only (``--only baseline``): one ``fprlog calibrate``
of even a 60 s flight takes minutes on a loaded machine. fprlog's side of the table is checked
with a synthetic report through the same scoring and rendering code.
"""

from __future__ import annotations

import json
import math

import numpy as np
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


def test_heading_turns_counts_full_turns_of_the_track():
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 120.0, 0.2)
    course = np.radians(6.0 * t)                           # 6 deg/s for 120 s: 720 deg
    vn = 25 * np.cos(course) + rng.normal(0, 0.08, t.size)
    ve = 25 * np.sin(course) + rng.normal(0, 0.08, t.size)
    assert bench.heading_turns(t, vn, ve) == pytest.approx(2.0, abs=0.02)
    # a left and a right turn both count (the 1 s block holding the reversal averages a
    # few degrees away); straight flight and the ground do not
    back = np.where(t < 60, course, np.radians(720.0) - course)
    assert bench.heading_turns(t, 25 * np.cos(back), 25 * np.sin(back)) == pytest.approx(2.0,
                                                                                       abs=0.05)
    straight = bench.heading_turns(t, 25 + rng.normal(0, 0.08, t.size),
                                   rng.normal(0, 0.08, t.size))
    assert straight < 0.05
    assert bench.heading_turns(t, rng.normal(0, 0.3, t.size), rng.normal(0, 0.3, t.size)) == 0


def _air_truth(vanes=True):
    return {"pitot": {"ratio_logged": 2.0, "ratio_true": 1.8, "pressure_scale": 2.0 / 1.8,
                      "airspeed_scale": (2.0 / 1.8) ** 0.5, "offset_pa": -1.0, "noise_pa": 3.0},
            "density_model": "ISA", "wind_ned_mps": [4.0, -3.0, 0.0],
            "vanes": {"alpha": {"bias_rad": 0.01, "scale": 1.02}} if vanes else None}


def _air_est(ps, parameter="ARSPD_RATIO", wind=(4.1, -3.0), identifiable=True):
    est = 2.0 / ps if parameter == "ARSPD_RATIO" else ps ** -0.5
    return {"pressure_scale": {"value": ps, "sigma": 0.002, "sigma_with_density": 0.011,
                               "identifiable": identifiable},
            "ratio": {"parameter": parameter, "logged": 2.0 if parameter == "ARSPD_RATIO" else 1.0,
                      "estimate": est if identifiable else None, "sigma": 0.004,
                      "sigma_with_density": 0.018, "identifiable": identifiable, "onboard": None},
            "wind": {"n": wind[0], "e": wind[1], "sigma_n": 0.02, "sigma_e": 0.02,
                     "identifiable": True},
            "vanes": {"alpha": {"gain": 1.025, "gain_sigma": 0.005, "bias": 0.012,
                                "bias_sigma": 0.001}}}


def test_air_errors_against_the_truth_block():
    truth = _air_truth()
    ps = 2.0 / 1.8 * 1.005                                  # reads 0.5 % high in pressure
    e = bench.air_errors(_air_est(ps), truth)
    assert e["ratio_err_pct"] == pytest.approx(100 * (1 / 1.005 - 1))
    assert e["ratio_sigma_pct"] == pytest.approx(100 * 0.018 / 1.8)
    assert e["ps_z"] == pytest.approx((ps - 2.0 / 1.8) / 0.002)
    assert e["ps_z_density"] == pytest.approx((ps - 2.0 / 1.8) / 0.011)
    assert e["wind_err_mps"] == pytest.approx(0.1)
    assert e["vanes"]["alpha"]["bias_err"] == pytest.approx(0.002)
    assert e["vanes"]["alpha"]["gain_z"] == pytest.approx(1.0)
    # PX4: the ARSPD_RATIO equivalent, and ASPD_SCALE against 1 / airspeed_scale
    px4 = bench.air_errors(_air_est(ps, "ASPD_SCALE_1"), truth)
    assert px4["ratio_err_pct"] == pytest.approx(e["ratio_err_pct"])
    assert px4["param_err_pct"] == pytest.approx(100 * (1.005 ** -0.5 - 1))
    assert "ratio_err_pct" not in bench.air_errors(_air_est(ps, identifiable=False), truth)


def _air_row(name, turns, est, truth):
    row = {"flight": name, "turns": turns, "air_truth": truth,
           "fprlog": {"status": "ok", "air": est}}
    if est and truth:
        row["fprlog"]["air_errors"] = bench.air_errors(est, truth)
    return row


def test_air_section_and_targets():
    truth = _air_truth()
    good = _air_row("good", 2.4, _air_est(2.0 / 1.8 * 1.003), truth)
    few = _air_row("straight", 0.3, _air_est(2.0 / 1.8 * 1.05, wind=(9.0, 0.0)), truth)
    checks = {name.split(" (")[0]: (v, ok) for name, v, ok in bench.air_check([good, few])}
    assert checks["ratio abs(error) <= 1 %"][1] is True       # the straight flight is not counted
    assert checks["wind error <= 0.3 m/s"] == ("worst 0.10 m/s of 1", True)
    bad = _air_row("bad", 3.0, _air_est(2.0 / 1.8 * 1.02), truth)
    held = _air_row("held", 2.0, _air_est(1.1, identifiable=False), truth)
    checks = {name.split(" (")[0]: (v, ok) for name, v, ok in
              bench.air_check([good, bad, held])}
    assert checks["ratio abs(error) <= 1 %"] == ("worst 1.96 % of 2; 1 not determined", False)
    md = "\n".join(bench.render_air([good, few, {"flight": "copter", "air_truth": None}]))
    assert "## Air data (issue 22)" in md and "| good | 2.4 | ARSPD_RATIO | 2 |" in md
    assert "fewer than 2 turns: not counted" in md and "copter" not in md
    assert "| pressure scale within 2 sigma" in md
    none = "\n".join(bench.render_air([{"flight": "x", "air_truth": None}]))
    assert "no air-data truth" in none
    # a flight with truth that fprlog did not run on
    assert "fprlog not run" in "\n".join(bench.render_air([{"flight": "b", "air_truth": truth}]))


def test_air_section_tables_are_well_formed():
    truth = _air_truth()
    rows = [_air_row("good", 2.4, _air_est(2.0 / 1.8 * 1.003), truth),
            _air_row("px4", 3.1, _air_est(2.0 / 1.8, "ASPD_SCALE_1"), truth),
            {"flight": "b", "air_truth": truth}]
    table = [line for line in bench.render_air(rows) if line.startswith("|")]
    head = [line for line in table if line.startswith("| flight")][0]
    for line in table:
        n = line.count("|")
        assert n == head.count("|") or n == 6, line       # the flights table or the targets


def test_the_wind_triangle_baseline_is_scored_beside_fprlog():
    truth = _air_truth(vanes=False)
    base = {"method": "GPS wind triangle (no IMU)", "pressure_scale": 2.0 / 1.8 * 1.03,
            "pressure_scale_sigma": 0.01, "wind_n": 4.5, "wind_e": -3.0, "wind_n_sigma": 0.1,
            "wind_e_sigma": 0.1, "samples": 900, "heading_change_deg": 800.0, "rmse_mps": 0.3,
            "inflation": 4.0, "ratio": {"parameter": "ARSPD_RATIO", "logged": 2.0,
                                        "estimate": 1.8 / 1.03, "sigma": 0.02,
                                        "sigma_with_density": 0.03, "identifiable": True}}
    est = {**_air_est(2.0 / 1.8 * 1.003), "baseline": bench.baseline_air(base)}
    row = _air_row("good", 2.4, est, truth)
    row["fprlog"]["air_errors_baseline"] = bench.air_errors(est["baseline"], truth)
    b = row["fprlog"]["air_errors_baseline"]
    assert b["ratio_err_pct"] == pytest.approx(100 * (1 / 1.03 - 1))
    assert b["wind_err_mps"] == pytest.approx(0.5) and b["ps_z_density"] is None
    checks = {name.split(" (")[0]: ok for name, _, ok in
              bench.air_check([row], "air_errors_baseline")}
    assert checks == {"ratio abs(error) <= 1 %": False, "wind error <= 0.3 m/s": False}
    md = "\n".join(bench.render_air([row]))
    assert "| -2.91, 0.50 |" in md
    assert "| ratio abs(error) <= 1 % (every flight with >= 2 full turns) | worst 0.30 % of 1 " \
           "| PASS | worst 2.91 % of 1 | FAIL |" in md


def test_p95_over_all_parameters_counts_a_held_one_at_nominal_minus_truth():
    """Issue 30: a flagged parameter leaves the identified-only percentile but enters ``p95
    all`` at |nominal - truth|, so flagging what it gets wrong does not help an estimator."""
    truth = {n: (1.0 if "gain" in n else 0.0) for n in bench.NAMES}
    truth.update(accel_bias_x=0.30, accel_gain_y=1.02)
    rows = []
    for k in range(20):                  # 20 flights: the percentiles are over 60 per class
        row = {"flight": f"f{k}", "status": "ok", "noise": {}, "truth": truth,
               "fprlog": _fake(1e-3, 1e-3, flagged=["accel_bias_x", "accel_gain_y"]),
               "baseline": _fake(2e-3, 1e-3)}
        rows.append(row)
    f = bench.score(rows, "fprlog")
    assert f["accel_bias"]["p95"] == pytest.approx(1e-3) and f["accel_bias"]["n"] == 40
    assert f["accel_bias"]["n_all"] == 60
    # a third of the class held, off by 0.30: the 95th percentile over all is that error
    assert f["accel_bias"]["p95_all"] == pytest.approx(0.30)
    assert f["accel_gain"]["p95_all"] == pytest.approx(0.02)
    # nothing held: both percentiles agree
    assert f["gyro_bias"]["p95_all"] == f["gyro_bias"]["p95"] == pytest.approx(1e-3)
    b = bench.score(rows, "baseline")
    assert b["accel_bias"]["p95_all"] == b["accel_bias"]["p95"] == pytest.approx(2e-3)
    # one held of 60, far off, sits above the 95th percentile: it moves it little
    few = [dict(r, fprlog=_fake(1e-3, 1e-3, flagged=["accel_bias_x"] if k == 0 else []))
           for k, r in enumerate(rows)]
    assert bench.score(few, "fprlog")["accel_bias"]["p95_all"] == pytest.approx(1e-3)
    # a flagged parameter of a row without truth is left out of p95 all
    bare = [{k: v for k, v in r.items() if k != "truth"} for r in rows]
    assert bench.score(bare, "fprlog")["accel_bias"]["n_all"] == 40
    # the target check and the table carry both
    checks = {name: (v, ok) for name, v, ok in bench.target_check(f)}
    assert checks["accel_bias p95 <= 0.0200"] == ("0.0010", True)
    assert checks["accel_bias p95 over all parameters (not identifiable at nominal) <= 0.0200"] \
        == ("0.3000", False)
    for r in rows:
        r.update(bench.asdict(bench.Flight(engine="jsbsim", model="c172x", vehicle="fixed_wing",
                                           seed=1, turbulence="light")), target=True,
                 log_kind="tlog RAW_IMU 50 Hz")
    md = bench.render(rows, ["# t"])
    head = next(ln for ln in md.splitlines() if ln.startswith("| group | class |"))
    assert "| fprlog p95 | fprlog p95 all | fprlog flagged |" in head
    line = next(ln for ln in md.splitlines() if ln.startswith("| TARGET") and "| accel_bias |" in ln)
    assert line.count("|") == head.count("|")
    assert "| 0.0010 | 0.3000 | 33 % |" in line
    assert "| fprlog p95 over all parameters ahead of the baseline on every class | " \
           "gyro_bias, gyro_gain | FAIL |" in md


def test_markdown_from_a_recorded_json(tmp_path):
    """--from-json renders the tables again from the rows without running a flight."""
    row = {"flight": "f", "status": "ok", "noise": {}, "truth": {n: 0.0 for n in bench.NAMES},
           "log_kind": "bin", "target": False, "engine": "own", "vehicle": "fixed_wing",
           "fmt": "bin", "imu": "raw", "latency": 0.0, "duration": 180.0, "rest": "",
           "fprlog": _fake(1e-4, 1e-4), "baseline": _fake(2e-4, 1e-4)}
    rec = tmp_path / "rows.json"
    rec.write_text(json.dumps({"header": ["# recorded", "- date and machine: then"],
                               "rows": [row]}))
    md = tmp_path / "out.md"
    assert bench.main(["--from-json", str(rec), "--md", str(md)]) == 0
    text = md.read_text()
    assert text.startswith("# recorded\n- date and machine: then\n- Markdown rendered again from ")
    assert "(no flight re-run" in text and "| own fixed_wing | gyro_bias | 1 |" in text


def test_shared_jsbsim_flights_keep_the_earth_rotation(tmp_path, monkeypatch):
    """The shared folder's older flights come from a flat, non-rotating Earth; its JSBSim
    flights (truth ``generator`` naming JSBSim) from a rotating one: only the first get
    ``--no-earth-rotation``."""
    monkeypatch.setattr(bench, "_cal_help", ["  --no-earth-rotation  ..."])
    for stem, generator, flat in (("old", None, True),
                                  ("jsb", "JSBSim 1.3.3 flight dynamics, own autopilot", False)):
        log = tmp_path / f"{stem}.tlog"
        log.write_bytes(b"")
        truth = {} if generator is None else {"generator": generator}
        (tmp_path / f"{stem}.truth.json").write_text(json.dumps(truth))
        f = bench.Flight(engine="shared", model=stem, vehicle="fixed_wing")
        assert bench.flat_earth_args(f, log) == (["--no-earth-rotation"] if flat else [])
