"""``fprlog plan`` against what a calibration of the planned flight achieves (issue 33, item 3).

For each vehicle class: design the plan (:func:`fprlog.plan.design.design_plan`, predicted on
JSBSim flights with seed 0), write it as a ``.waypoints`` mission, read the mission back, fly
it in JSBSim (``fprlog simulate --engine jsbsim --plan``'s path: other seeds, so other sensor
errors, noise, wind and turbulence), write each flight as a DataFlash ``.bin`` log (the
format the plan is predicted for, ``fprlog plan --log-format bin``), calibrate the file
(``fprlog calibrate``'s pipeline, UKF off) and compare
per parameter the predicted 1-sigma with the achieved (reported) one and count the
identified parameters.

Targets: fixed wing, a plan of at most 6 minutes with all 12 identified (at most 1 held) and
predicted / achieved sigma within 30 %; multirotor, the gyro gains and accel z bias and gain
identified.

Usage: ``python benchmarks/bench_plan.py [--quick] [--seeds N] [--write-advice]`` writes
``benchmarks/results/bench_plan.md`` (``--quick``: one seed, fixed wing only, no file unless
``--out``); ``--write-advice`` also rewrites ``fprlog/plan/advice_table.json``, the table
``calibrate``'s "to identify it, fly: ..." reads. One process, BLAS single-threaded.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

HOME = (-35.363261, 149.165230, 584.0)
TARGET_S, TARGET_REL = 360.0, 0.30
MULTIROTOR_MUST = ("gyro_gain_x", "gyro_gain_y", "gyro_gain_z", "accel_bias_z", "accel_gain_z")


def run_vehicle(vehicle: str, seeds: list[int], folder: Path) -> dict:
    from fprlog.calibrate.options import CalibrationOptions
    from fprlog.calibrate.pipeline import calibrate
    from fprlog.plan.design import design_plan, fly_steps
    from fprlog.sim.writers import write_log
    from fprlog.plan.mission import items_from_steps, read_mission, steps_from_items, write_mission

    t0 = time.perf_counter()
    plan = design_plan(vehicle, HOME)
    t_plan = time.perf_counter() - t0
    path = folder / f"{vehicle}.waypoints"
    path.write_text(write_mission(path, items_from_steps(plan.steps, vehicle, HOME), vehicle))
    items, v_back = read_mission(path)
    steps = steps_from_items(items, v_back)
    flights = []
    for s in seeds:
        log, _ = write_log(fly_steps(steps, v_back, HOME, seed=s), folder / f"{vehicle}{s}.bin")
        cal = calibrate(str(log), CalibrationOptions(ukf=False, seed=s))
        params = cal.report["parameters"]
        flights.append({"seed": s, "params": params})
    return {"plan": plan, "flights": flights, "t_plan": t_plan}


def _table(vehicle: str, res: dict) -> list[str]:
    from fprlog.report.units import human_unit

    plan = res["plan"]
    pred = plan.prediction
    seeds = [f["seed"] for f in res["flights"]]
    out = [f"### {vehicle}: {plan.duration_s:.0f} s plan, blocks {', '.join(plan.blocks)}", "",
           f"Designed in {res['t_plan']:.1f} s. Achieved: seeds {', '.join(map(str, seeds))}.", "",
           "| parameter | unit | predicted 1-sigma | achieved 1-sigma (mean) | achieved / predicted"
           " (mean; flights' range) | identified (of seeds) |", "|---|---|---|---|---|---|"]
    rel = {}
    for n, th in pred.threshold.items():
        unit, f, _ = human_unit(n)
        ach = [fl["params"][n]["sigma"] for fl in res["flights"]
               if fl["params"][n].get("identifiable") and fl["params"][n].get("sigma")]
        ident = sum(bool(fl["params"][n].get("identifiable")) for fl in res["flights"])
        mean = float(np.mean(ach)) if ach else None
        ratio = "-"
        if mean is not None:
            rel[n] = mean / pred.sigma[n]
            ratio = (f"{rel[n]:.2f} ({min(ach) / pred.sigma[n]:.2f}-"
                     f"{max(ach) / pred.sigma[n]:.2f})")
        out.append(f"| {n} | {unit} | {pred.sigma[n] * f:.3g} | "
                   f"{'-' if mean is None else f'{mean * f:.3g}'} | {ratio} | "
                   f"{ident}/{len(seeds)} |")
    counts = [sum(bool(fl["params"][n].get("identifiable")) for n in pred.threshold)
              for fl in res["flights"]]
    within = [n for n, r in rel.items() if abs(r - 1.0) <= TARGET_REL]
    out += ["", f"Identified per flight: {', '.join(map(str, counts))} of 12. Predicted and "
                f"achieved sigma within {TARGET_REL:.0%}: {len(within)} of {len(rel)} "
                f"identified parameters"
                + (f" (outside: {', '.join(n for n in rel if n not in within)})"
                   if len(within) < len(rel) else "") + "."]
    if vehicle == "fixed_wing":
        ok = (plan.duration_s <= TARGET_S and min(counts) >= 11 and len(within) == len(rel))
    else:
        ok = all(all(fl["params"][n].get("identifiable") for n in MULTIROTOR_MUST)
                 for fl in res["flights"])
    out += [f"Target {'met' if ok else 'NOT met'}.", ""]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="one seed, fixed wing only")
    ap.add_argument("--seeds", type=int, default=3, help="flights per vehicle class")
    ap.add_argument("--out", type=Path, default=None, help="results file")
    ap.add_argument("--write-advice", action="store_true",
                    help="rewrite fprlog/plan/advice_table.json from the plans designed")
    a = ap.parse_args(argv)
    from bench_accuracy import fprlog_commit

    from fprlog.bench.machine import machine_line
    from fprlog.plan.advice import write_table
    from fprlog.plan.design import advice_entries
    from fprlog.threads import single_blas_thread

    vehicles = ["fixed_wing"] if a.quick else ["fixed_wing", "multirotor"]
    seeds = [1] if a.quick else list(range(1, a.seeds + 1))
    out = a.out or (None if a.quick else Path(__file__).parent / "results" / "bench_plan.md")
    cmd = "python benchmarks/bench_plan.py" + (" --quick" if a.quick else f" --seeds {a.seeds}")
    lines = ["# fprlog plan: predicted against achieved 1-sigma", "",
             f"{machine_line()}; commit {fprlog_commit()}", "", f"Command: `{cmd}`", ""]
    results = {}
    with tempfile.TemporaryDirectory() as tmp, single_blas_thread():
        for v in vehicles:
            results[v] = run_vehicle(v, seeds, Path(tmp))
            lines += _table(v, results[v])
    text = "\n".join(lines)
    print(text)
    if out is not None:
        out.write_text(text + "\n")
    if a.write_advice:
        write_table({v: advice_entries(r["plan"]) for v, r in results.items()},
                    {"command": cmd + " --write-advice", "commit": fprlog_commit(),
                     "machine": machine_line()})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
