"""Where the GLS estimator's efficiency gap comes from (issue 33): the process-noise part of
its sigma, drawn from the whitener's own model (the INS error state) against the error
model's IMU replays through the nonlinear model.

Run: ``python benchmarks/bench_gls_efficiency.py [LOG ...] [--md FILE]`` (default: the two
JSBSim flights of ``../shared/independent_flights``; results file
``benchmarks/results/bench_gls_efficiency.md``). Each log is calibrated with ``--estimator
gls`` (no UKF); at the estimate, per IMU parameter, it prints the Cramer-Rao bound
(:func:`fprlog.model.whitening.crlb`), the GLS sigma's output-noise part (draws of the
modelled white and Gauss-Markov errors), and its process part twice: from the 100 replays
(what the report uses) and from 100 draws of the whitener's INS error state
(:meth:`fprlog.model.whitening.Whitener.process_draws`, the covariance it whitens with). If
the second sigma matches the bound and the first does not, the gap is process-noise
structure the whitener's model leaves out. The results file records date, commit, machine and load.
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


def flight_rows(log: Path) -> list[str]:
    from fprlog.calibrate import CalibrationOptions, calibrate
    from fprlog.model.whitening import GLSProblem, _scaled_inverse, crlb, gls_covariance, noise_model
    from fprlog.noise import white_noise_sigma

    cal = calibrate(str(log), CalibrationOptions(ukf=False, estimator="gls"))
    problem, x, prep = cal.problem, cal.x, cal.prepared
    imu = np.concatenate([white_noise_sigma(prep.gyro), white_noise_sigma(prep.accel)])
    errors = problem.error_model(x, imu_sigma=imu, reuse=True)
    w = noise_model(problem, x, errors, imu_sigma=imu)
    _, Jw = GLSProblem(problem, w).residuals_and_jacobian(x)
    bound = crlb(Jw, np.arange(problem.n_common))
    parts = gls_covariance(Jw, w, errors)
    S = (w.apply(w.process_draws(K, np.random.default_rng(1)).T).T @ Jw) @ _scaled_inverse(Jw)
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
    L = ["# GLS efficiency: the process part of the sigma, replays against the whitener's model",
         "", f"- date and machine: {machine_line()}", f"- fprlog {commit}",
         "- command: `python benchmarks/bench_gls_efficiency.py"
         + "".join(f" {p}" for p in (argv or sys.argv[1:])) + "`", "",
         "Units SI (rad/s, 1, m/s^2). sigma = sqrt(output^2 + process^2); in brackets crlb / sigma.",
         "", "| flight | parameter | crlb | output part | process: replays | process: "
         "whitener's model | sigma, replays | sigma, whitener's model |",
         "|---|---|---|---|---|---|---|---|"]
    for log in logs:
        L += flight_rows(log)
    text = "\n".join(L) + "\n"
    args.md.write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
