"""Speed and accuracy of ``fprlog calibrate`` on the sample log and on simulated flights.

Run: ``/tmp/venv/bin/python benchmarks/bench_calibrate.py [--seeds N]``.

1. ``fprlog calibrate sample_logs/m3_plane.tlog`` as a subprocess (UKF included), three
   times: wall time, CPU time and the machine's load average at the start (the machine is
   shared; CPU time is the figure that does not depend on the other users).
2. With ``--seeds N``: N simulated 3-minute flights of each kind (fixed-wing tlog with
   RAW_IMU at 50 Hz, multirotor .bin at 100 Hz; random errors in the simulator's MEMS
   ranges, MEMS noise), calibrated with the default options; for every sensor parameter
   the largest error, the largest |error| / sigma and how often it was identifiable.
   The acceptance limits of issue 8 are printed beside them.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "sample_logs" / "m3_plane.tlog"
LIMITS = {"gyro_bias": 0.0005, "accel_bias": 0.03, "gyro_gain": 0.005, "accel_gain": 0.01}


def time_sample(runs: int = 3) -> None:
    exe = Path(sys.executable).with_name("fprlog")
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(runs):
            load = os.getloadavg()[0]
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            subprocess.run([str(exe), "calibrate", str(SAMPLE), "--quiet", "--out", tmp],
                           check=True)
            wall = time.perf_counter() - t0
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
            rep = json.loads((Path(tmp) / "m3_plane.calibration.json").read_text())
            stages = ", ".join(f"{s} {v:.2f}" for s, v in rep["timing"].items())
            print(f"run {k + 1}: wall {wall:.1f} s, CPU {cpu:.1f} s, load {load:.1f}; "
                  f"stages (s): {stages}")


def accuracy(seeds: int) -> None:
    sys.path.insert(0, str(REPO / "tests"))
    from fprlog.calibrate import calibrate
    from fprlog.sim import simulate_flight
    from fprlog.sim.writers import write_log
    from calibrate_cases import SIMULATED

    stats: dict[tuple[str, str], dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, (fname, kw) in SIMULATED.items():
            for seed in range(seeds):
                kw2 = dict(kw, seed=1000 + seed)
                flight = simulate_flight(kw2.pop("profile"), **kw2)
                path, tpath = write_log(flight, Path(tmp) / f"{seed}_{fname}")
                truth = json.loads(tpath.read_text())["parameters"]
                rep = calibrate(str(path)).report
                for n, p in rep["parameters"].items():
                    if n not in truth:
                        continue
                    s = stats.setdefault((name, n), {"err": 0.0, "z": 0.0, "ident": 0, "n": 0})
                    err = abs(p["value"] - truth[n]["value"])
                    s["n"] += 1
                    if p["identifiable"]:
                        s["ident"] += 1
                        s["err"] = max(s["err"], err)
                        s["z"] = max(s["z"], err / p["sigma"])
                    elif "_bias_" in n:
                        s["err"] = max(s["err"], err)
    print(f"{'flight':7} {'parameter':14} {'max err':>9} {'limit':>7} {'max z':>6} ident.")
    for (name, n), s in stats.items():
        print(f"{name:7} {n:14} {s['err']:9.5f} {LIMITS[n[:-2]]:7.4f} {s['z']:6.2f} "
              f"{s['ident']}/{s['n']}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--seeds", type=int, default=0)
    a = ap.parse_args()
    time_sample(a.runs)
    if a.seeds:
        accuracy(a.seeds)


if __name__ == "__main__":
    main()
