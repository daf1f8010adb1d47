"""Throughput of ``fprlog batch``: the same 20-log batch on 1 and on 2 worker processes.

The logs are simulated copter flights (DataFlash .bin, IMU 50 Hz, random
hidden sensor errors, MEMS noise) calibrated with the default options but no
UKF. Each run starts cold (fresh output folder, freshly spawned workers), so
worker start-up is part of the time, as for a user. The load average of the
machine before and after each run is recorded: on a shared machine the other
processes take cores from the workers and the speed-up with them.

On a machine shared with other users, Linux's autogroup scheduler shares the
CPU between sessions, not processes: a second worker then gains only the idle
time there is, so compare runs made at a low load average (``--repeat``
alternates the 1- and 2-worker runs and reports the best of each).

Usage (from the repository root)::

    python benchmarks/bench_batch.py                                   # 20 logs, 1 vs 2
    python benchmarks/bench_batch.py --logs 20 --duration 60 --out benchmarks/results/bench_batch.md
    python benchmarks/bench_batch.py --dask        # also a Dask LocalCluster of 2 workers
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from fprlog.batch import run_batch
from fprlog.sim import simulate_flight
from fprlog.sim.writers import write_log

SETTINGS = {"ukf": False}


def make_logs(folder: Path, n: int, duration: float) -> list[Path]:
    """``n`` simulated copter logs in ``folder``."""
    paths = []
    for i in range(n):
        flight = simulate_flight("copter", seed=500 + i, noise="mems", imu_rate=50.0,
                                 duration_s=duration)
        paths.append(write_log(flight, folder / f"copter{i:02d}.bin")[0])
    return paths


def timed(logs, out: Path, jobs: int, executor: str) -> dict:
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    res = run_batch(logs, out, SETTINGS, jobs=jobs, executor=executor, fleet_html=False)
    wall = time.perf_counter() - t0
    assert res.ran == len(logs), "a cold run must calibrate every log"
    return {"jobs": jobs, "executor": executor, "wall_s": wall, "counts": res.counts,
            "job_s": float(res.summary["time_total"].sum()), "load_before": load0,
            "load_after": os.getloadavg()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--logs", type=int, default=20)
    ap.add_argument("--duration", type=float, default=60.0, help="flight length, s")
    ap.add_argument("--dask", action="store_true", help="also time a Dask LocalCluster (2)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="alternate the 1- and 2-worker runs this many times (best of each)")
    ap.add_argument("--out", type=Path, default=None, help="write the Markdown table here")
    args = ap.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="fprlog_bench_batch_"))
    try:
        (work / "logs").mkdir()
        logs = make_logs(work / "logs", args.logs, args.duration)
        runs = []
        for k in range(args.repeat):
            runs += [timed(logs, work / f"out1_{k}", 1, "processes"),
                     timed(logs, work / f"out2_{k}", 2, "processes")]
            if args.dask:
                runs.append(timed(logs, work / f"outd_{k}", 2, "dask"))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    best = {}
    for r in runs:
        key = (r["jobs"], r["executor"])
        best[key] = min(best.get(key, r["wall_s"]), r["wall_s"])
    base = best[(1, "processes")]
    lines = ["# fprlog batch throughput", "",
             f"Command: `python benchmarks/bench_batch.py {' '.join(argv or sys.argv[1:])}`", "",
             f"{args.logs} simulated copter logs ({args.duration:g} s, DataFlash, IMU 50 Hz), "
             f"default calibration options without UKF; {os.cpu_count()} cores; cold start "
             "(workers spawned inside the timing).", "",
             "| workers | executor | wall (s) | ratio to 1 worker | sum of job times (s) | "
             "ok / failed / skipped | load avg 1-min before -> after |",
             "|---|---|---|---|---|---|---|"]
    for r in runs:
        c = r["counts"]
        lines.append(f"| {r['jobs']} | {r['executor']} | {r['wall_s']:.1f} | "
                     f"{r['wall_s'] / base:.2f} | {r['job_s']:.1f} | "
                     f"{c['ok']} / {c['failed']} / {c['skipped']} | "
                     f"{r['load_before'][0]:.1f} -> {r['load_after'][0]:.1f} |")
    lines += ["", f"Best of {args.repeat}: " + "; ".join(
        f"{j} worker(s) {ex} {w:.1f} s (ratio {w / base:.2f})" for (j, ex), w in best.items())]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        args.out.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
