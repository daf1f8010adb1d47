"""Where the GLS estimator's efficiency gap comes from (issue 33): the process-noise part of
its sigma, drawn from the whitener's own per-channel model against the error model's
multi-channel IMU replays.

Run: ``python benchmarks/bench_gls_efficiency.py [LOG ...] [--md FILE]`` (default: the two
JSBSim flights of ``../shared/independent_flights``; results file
``benchmarks/results/bench_gls_efficiency.md``). Each log is calibrated with ``--estimator
gls`` (no UKF); at the estimate, per IMU parameter, it prints the Cramer-Rao bound
(:func:`fprlog.model.whitening.crlb`), the GLS sigma's output-noise part (draws of the
modelled white and Gauss-Markov errors), and its process part twice: from the 100 replays
(what the report uses) and from 100 draws of the whitener's per-channel chain of integrators
(the same ``q1..q3`` it whitens with). If the second sigma matches the bound and the first
does not, the gap is the process noise's structure the per-channel model leaves out (the
coupling between channels). The results file records date, commit, machine and load.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared" / "independent_flights"
DEFAULT_LOGS = ("jsbsim_fixedwing_raw50_mag.tlog", "jsbsim_multirotor_hr100_mag.tlog")
K = 100


def chain_draws(w, k: int, rng: np.random.Generator) -> np.ndarray:
    """``k`` draws (k, m) of each channel's modelled process part (the chain of integrators)."""
    out = np.zeros((k, w.m))
    for c in w.channels:
        st = np.zeros((k, 3))
        for i in range(c.rows.size):
            if i == 0 or c.start[i] != c.start[i - 1]:
                st[:] = 0.0
                dt = c.time[i] - c.start[i]
            else:
                dt = c.time[i] - c.time[i - 1]
            q1, q2, q3 = np.clip(c.q[i], 0.0, None)
            F = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
            Q = (q1 * np.diag([dt, 0.0, 0.0])
                 + q2 * np.array([[dt ** 3 / 3, dt ** 2 / 2, 0], [dt ** 2 / 2, dt, 0], [0, 0, 0]])
                 + q3 * np.array([[dt ** 5 / 20, dt ** 4 / 8, dt ** 3 / 6],
                                  [dt ** 4 / 8, dt ** 3 / 3, dt ** 2 / 2],
                                  [dt ** 3 / 6, dt ** 2 / 2, dt]]))
            vals, vecs = np.linalg.eigh(Q)
            L = vecs * np.sqrt(np.clip(vals, 0.0, None))
            st = st @ F.T + rng.standard_normal((k, 3)) @ L.T
            out[:, c.rows[i]] = c.gain[i] * st[:, 0]
    return out


def flight_rows(log: Path) -> list[str]:
    from fprlog.calibrate import CalibrationOptions, calibrate
    from fprlog.model.whitening import GLSProblem, _scaled_inverse, crlb, gls_covariance, noise_model
    from fprlog.noise import white_noise_sigma

    cal = calibrate(str(log), CalibrationOptions(ukf=False, estimator="gls"))
    problem, x, prep = cal.problem, cal.x, cal.prepared
    imu = np.concatenate([white_noise_sigma(prep.gyro), white_noise_sigma(prep.accel)])
    errors = problem.error_model(x, imu_sigma=imu, reuse=True)
    w = noise_model(problem, x, errors)
    _, Jw = GLSProblem(problem, w).residuals_and_jacobian(x)
    bound = crlb(Jw, np.arange(problem.n_common))
    parts = gls_covariance(Jw, w, errors)
    S = (w.apply(chain_draws(w, K, np.random.default_rng(1)).T).T @ Jw) @ _scaled_inverse(Jw)
    model = S.T @ S / K
    rows = []
    for i, n in enumerate(problem.common):
        if not n.startswith(("gyro_", "accel_")):
            continue
        so, sp, sm = (np.sqrt(parts["output"][i, i]), np.sqrt(parts["process"][i, i]),
                      np.sqrt(model[i, i]))
        rows.append(f"| {log.stem} | {n} | {bound[i]:.2e} | {so:.2e} | {sp:.2e} | {sm:.2e} | "
                    f"{np.hypot(so, sp):.2e} ({bound[i] / np.hypot(so, sp):.2f}) | "
                    f"{np.hypot(so, sm):.2e} ({bound[i] / np.hypot(so, sm):.2f}) |")
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("logs", nargs="*", type=Path)
    ap.add_argument("--md", type=Path, default=REPO / "benchmarks" / "results"
                    / "bench_gls_efficiency.md")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(REPO))
    from fprlog.bench.machine import machine_line

    logs = args.logs or [SHARED / n for n in DEFAULT_LOGS if (SHARED / n).is_file()]
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True, cwd=REPO).stdout.strip()
    L = ["# GLS efficiency: the process part of the sigma, replays against the per-channel model",
         "", f"- date and machine: {machine_line()}", f"- fprlog {commit}",
         "- command: `python benchmarks/bench_gls_efficiency.py"
         + "".join(f" {p}" for p in (argv or sys.argv[1:])) + "`", "",
         "Units SI (rad/s, 1, m/s^2). sigma = sqrt(output^2 + process^2); in brackets crlb / sigma.",
         "", "| flight | parameter | crlb | output part | process: replays | process: "
         "per-channel model | sigma, replays | sigma, per-channel model |",
         "|---|---|---|---|---|---|---|---|"]
    for log in logs:
        L += flight_rows(log)
    text = "\n".join(L) + "\n"
    args.md.write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
