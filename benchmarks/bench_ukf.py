"""Runtime and accuracy of the UKF baseline (fprlog.ukf.run_ukf) on 3-minute simulated flights.

Run: ``python benchmarks/bench_ukf.py [--write]``. For the
simulator's ``plane`` and ``copter`` profiles (180 s, seed 1, IMU at 50 Hz,
GPS 5 Hz, attitude 10 Hz, airspeed 10 Hz on the plane) and two IMU noise
levels, it times ``run_ukf`` (filter + RTS smoother, all twelve sensor
parameters) at 10 and 20 Hz filter rates and reports the largest gyro-bias
error, the largest |error| / sigma over the identifiable parameters and the
NIS mean-square range. It then times one predict + update step of
:class:`fprlog.ukf.engine.BatchUKF` against filterpy's own
``UnscentedKalmanFilter`` (per-sigma-point ``fx`` / ``hx`` calls) on the same
29-state model. ``--write`` stores the tables in
``benchmarks/results/bench_ukf.md``. Timings are wall-clock on a shared
machine; the load average at the start is printed with them.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

from fprlog.prepare import prepare
from fprlog.sim.flight import simulate_flight
from fprlog.ukf import run_ukf
from fprlog.ukf.engine import BatchUKF, merwe_points
from fprlog.ukf.measurements import MeasurementModel
from fprlog.ukf.strapdown import SENSOR_PARAMS, StateLayout, Step, strapdown_fx

RESULTS = Path(__file__).resolve().parent / "results" / "bench_ukf.md"


def flight_rows() -> list[str]:
    rows = ["| profile | IMU noise | filter rate | steps | run_ukf (s) | max gyro bias error "
            "(rad/s) | max abs(error)/sigma | NIS mean square (min..max) |",
            "|---|---|---|---|---|---|---|---|"]
    for profile in ("plane", "copter"):
        for noise in ("mems", 1.0):
            sim = simulate_flight(profile, seed=1, noise=noise, duration_s=180.0)
            prepared = prepare(sim.log)
            truth = {k: v["value"] for k, v in sim.truth["parameters"].items()}
            for rate in (10.0, 20.0):
                t0 = time.perf_counter()
                res = run_ukf(prepared, options={"rate_hz": rate})
                dt = time.perf_counter() - t0
                gyro = max(abs(res.parameters[n]["value"] - truth[n])
                           for n in SENSOR_PARAMS if n.startswith("gyro_bias"))
                z = max(abs(p["value"] - truth[n]) / p["sigma"]
                        for n, p in res.parameters.items() if p["identifiable"])
                ms = [s.mean_square for s in res.nis.values()]
                label = "MEMS (0.003 rad/s, 0.03 m/s^2)" if noise == "mems" else \
                    "study (0.07 rad/s, 0.12 m/s^2)"
                rows.append(f"| {profile} | {label} | {rate:.0f} Hz | {res.times.size} | "
                            f"{dt:.1f} | {gyro:.1e} | {z:.2f} | {min(ms):.2f}..{max(ms):.2f} |")
                print(rows[-1], flush=True)
    return rows


def step_rows(n_steps: int = 200) -> list[str]:
    layout = StateLayout(SENSOR_PARAMS, att_error=True, gps_error=True, wind=True)
    fx = strapdown_fx(layout)
    model = MeasurementModel(layout)
    hx = model.hx("gps_pos", (0, 1, 2))
    x0 = np.zeros(layout.n)
    x0[[layout.index(n) for n in SENSOR_PARAMS if "_gain_" in n]] = 1.0
    P0 = np.diag(np.full(layout.n, 1e-4))
    step = Step(0.0, 0.05, np.array([0.001, 0.002, 0.003]), np.array([0.0, 0.0, -0.49]), 9.8)
    R = np.eye(3)
    out = []
    for name, cls, points in (
            ("filterpy UnscentedKalmanFilter (per sigma point)", UnscentedKalmanFilter,
             MerweScaledSigmaPoints(layout.n, alpha=0.1, beta=2.0, kappa=0.0)),
            ("fprlog BatchUKF (vectorised)", BatchUKF, merwe_points(layout.n))):
        kf = cls(dim_x=layout.n, dim_z=3, dt=0.05, hx=hx, fx=fx, points=points,
                 x_mean_fn=layout.mean, residual_x=layout.residual, state_add=layout.add)
        kf.x, kf.P, kf.Q = x0.copy(), P0.copy(), np.eye(layout.n) * 1e-8
        t0 = time.perf_counter()
        for _ in range(n_steps):
            kf.predict(dt=step)
            kf.update(np.zeros(3), R=R)
        out.append((name, (time.perf_counter() - t0) / n_steps * 1e6))
    rows = ["| implementation | one predict + GPS update, 29 states (us) |", "|---|---|"]
    rows += [f"| {name} | {us:.0f} |" for name, us in out]
    for r in rows[2:]:
        print(r, flush=True)
    return rows


def main(write: bool) -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_accuracy import fprlog_commit

    from fprlog.bench.machine import machine_line

    start = machine_line()
    load = os.getloadavg()[0]
    print(f"load average (1 min) at start: {load:.2f} on {os.cpu_count()} cores", flush=True)
    steps = step_rows()
    flights = flight_rows()
    if write:
        text = ["# UKF baseline: runtime and accuracy", "",
                f"Command: `python benchmarks/bench_ukf.py --write` at {fprlog_commit()}", "",
                f"- start: {start}", f"- end: {machine_line()}",
                "- wall-clock times; on a loaded machine they are upper bounds", "",
                "## One filter step", "", *steps, "",
                "## 3-minute simulated flights (180 s, seed 1, all 12 sensor parameters)", "",
                "run_ukf time is filter + RTS smoother + parameter extraction.", "", *flights, ""]
        RESULTS.parent.mkdir(parents=True, exist_ok=True)
        tmp = RESULTS.with_suffix(".tmp")
        tmp.write_text("\n".join(text))
        os.replace(tmp, RESULTS)
        print(f"written {RESULTS}")


if __name__ == "__main__":
    main("--write" in sys.argv[1:])
