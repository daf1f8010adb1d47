"""Speed of the kinematic model: one simulation, a batch of 100, a 12-parameter Jacobian.

Run: ``python benchmarks/bench_model.py [--repeat N] [--accuracy]``. The problem is the study's
test set 5 (M3, 1101 IMU samples at 20 Hz, outputs y2, theta2), the model the
source study ran in Simulink at ~0.8 s per simulation (dissertation sec. 6.2).
Prints the best of ``--repeat`` timings of each case, all measured in the same
run so that their ratios stay meaningful on a shared machine. ``--accuracy``
adds the integration error against the simulator's exact signals versus the IMU
rate (noise-free flights, true sensor errors, navigation form).
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import time

import numpy as np

STUDY_SECONDS_PER_SIM = 0.8


def _best(fn, repeat: int) -> tuple[float, float]:
    """Best wall time and best process CPU time (all threads) of ``repeat`` calls (s).

    The CPU time is less sensitive to other processes on a shared machine than the
    wall time (hardware instruction counters are not exposed in this VM).
    """
    fn()
    best, best_cpu = np.inf, np.inf
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    return best, best_cpu


def accuracy_table(profiles=("m3", "plane", "copter"), rates=(20, 50, 100, 200, 400)) -> None:
    """Print the RMS model-minus-truth error of position, velocity and attitude vs IMU rate."""
    from fprlog.model.parameters import IMU_PARAMS
    from fprlog.model.problem import OutputErrorProblem
    from fprlog.sim.simdata import nav_segments
    from fprlog.sim.flight import simulate_flight

    print("integration error vs IMU rate (RMS over the flight; noise-free, 60 s)")
    print(f"{'profile':8s} {'rate Hz':>7s} {'pos m':>9s} {'vel m/s':>9s} {'att rad':>9s}")
    for prof in profiles:
        for rate in rates:
            fl = simulate_flight(prof, seed=1, noise=0.0, aux_noise=0.0, imu_rate=rate,
                                 duration_s=60.0, errors="random")
            (seg,) = nav_segments(fl, exact_initial_state=True, use_airspeed=False)
            p = OutputErrorProblem(seg, form="nav")
            x = np.array([fl.errors.as_params()[n] for n in IMU_PARAMS])
            d = p.predict(x) - p.measurements()
            err = {}
            for name, sl in zip(p.output_names, p.output_slices):
                e = d[sl]
                if name in ("roll", "yaw"):
                    e = (e + np.pi) % (2 * np.pi) - np.pi
                err.setdefault(name[:3], []).append(np.mean(e**2))
            rms = {k: np.sqrt(np.sum(v)) for k, v in err.items()}
            print(f"{prof:8s} {rate:7g} {rms['pos']:9.1e} {rms['vel']:9.1e} "
                  f"{np.sqrt(rms['rol']**2 + rms['pit']**2 + rms['yaw']**2):9.1e}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--batch", type=int, default=100)
    ap.add_argument("--accuracy", action="store_true",
                    help="also print the integration error table")
    args = ap.parse_args()

    import numba
    from threadpoolctl import threadpool_limits

    from fprlog.bench.scenarios import study_problem

    t0 = time.perf_counter()
    prob, x = study_problem(5, noise=1.0, seed=0)
    setup = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    X = x + rng.uniform(-1, 1, (args.batch, prob.n_params)) * prob.scale
    with threadpool_limits(1, user_api="blas"):
        single, single_cpu = _best(lambda: prob.residuals(X[0]), args.repeat)
        batch, batch_cpu = _best(lambda: prob.residuals_batch(X), max(3, args.repeat // 4))
        jac, jac_cpu = _best(lambda: prob.jacobian(X[0]), max(3, args.repeat // 4))
        cjac, cjac_cpu = _best(lambda: prob.residuals_and_jacobian(X[0]), max(3, args.repeat // 4))
    n_imu = prob.segments[0].t.size
    per_batch = batch / args.batch
    rows = [
        ("one simulation", single * 1e6, single_cpu * 1e6, "us",
         STUDY_SECONDS_PER_SIM / single),
        (f"batch of {args.batch}, per simulation", per_batch * 1e6,
         batch_cpu / args.batch * 1e6, "us", STUDY_SECONDS_PER_SIM / per_batch),
        (f"Jacobian, {prob.n_params} parameters (forward, {prob.n_params + 1} sims)", jac * 1e3,
         jac_cpu * 1e3, "ms", STUDY_SECONDS_PER_SIM * (prob.n_params + 1) / jac),
        (f"Jacobian, {prob.n_params} parameters (central, {2 * prob.n_params + 1} sims)",
         cjac * 1e3, cjac_cpu * 1e3, "ms", STUDY_SECONDS_PER_SIM * (prob.n_params + 1) / cjac),
    ]
    cpu = platform.processor() or platform.machine()
    print(f"fprlog model benchmark, {datetime.date.today()}, {cpu}, {os.cpu_count()} cores, "
          f"numba {numba.__version__} ({numba.config.NUMBA_NUM_THREADS} threads), "
          f"load average {os.getloadavg()[0]:.2f}")
    print(f"problem: study test set 5, {n_imu} IMU samples, {prob.n_residuals} residuals, "
          f"setup {setup:.2f} s")
    print(f"{'case':46s} {'wall time':>11s} {'CPU time':>11s}   {'x study speed':>14s}")
    for name, value, cpu, unit, speedup in rows:
        print(f"{name:46s} {value:8.1f} {unit:2s} {cpu:8.1f} {unit:2s}   {speedup:14,.0f}")
    print("CPU time: process CPU time of all threads (with 2 threads, the core-time spent)")
    print("study: 0.8 s per simulation (Simulink, 3 GHz PC, 2007); a forward-difference "
          "Jacobian of 12 parameters cost it 13 simulations (10.4 s)")
    print(f"targets: <= 50 us per simulation in a batch of 100 -> "
          f"{'met' if per_batch <= 50e-6 else 'NOT met'}; <= 5 ms per 12-parameter Jacobian "
          f"(the optimizer's) -> {'met' if jac <= 5e-3 else 'NOT met'}")
    if args.accuracy:
        accuracy_table()


if __name__ == "__main__":
    main()
