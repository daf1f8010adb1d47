"""Why the GLS sigma of copter_cal's accel_bias_x is short (issue 33): the error by noise source.

One seeded ``copter_cal`` flight (the tests' seed 47) is simulated with all its noise, and
again with only some of its sources (the IMU noise always on; GPS and attitude-estimate
noise switched off part by part, each source's realization unchanged). For each, the GLS
estimate (``--estimator gls``) is compared with its sigma, and its error is decomposed by
output channel: at the true IMU parameters (local states refitted), one GLS step
``-(J_w^T J_w)^-1 J_w^T r_w`` reproduces the estimate's error, and splits into each
channel's share, beside that share's 1-sigma under the whitener's own noise model.

    python benchmarks/bench_gls_sigma.py [--seed 47] [--param accel_bias_x] [--sweep 10]

``--sweep N`` adds both estimators on ``copter_cal`` seeds 1..N (all noise): per class the
RMS of error / sigma and the share within 2 sigma, to tell a tail draw from a shortfall.

Writes benchmarks/results/bench_gls_sigma.md (date, commit, machine, load).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import fprlog.calibrate.pipeline as pipeline
from fprlog.calibrate import CalibrationOptions, calibrate
from fprlog.model.whitening import GLSProblem, noise_model
from fprlog.sim import simulate_flight
from fprlog.sim.aiding import AttitudeNoise, GpsNoise
from fprlog.sim.writers import write_log

ATT_OFF = AttitudeNoise(gm_roll_pitch=0.0, gm_yaw=0.0, white=0.0, rate_white=0.0)
CASES = {
    "all noise": {},
    "IMU only (aux_noise 0)": {"aux_noise": 0.0},
    "IMU + attitude (GPS off)": {"gps": GpsNoise(0.0, 0.0, 0.0, 0.0, 120.0, 0.0, 0.0)},
    "IMU + GPS (attitude off)": {"attitude_noise": ATT_OFF},
    "IMU + GPS velocity white": {"attitude_noise": ATT_OFF,
                                 "gps": GpsNoise(0.0, 0.0, 0.0, 0.0, 120.0, 0.08, 0.12)},
    "IMU + GPS position white": {"attitude_noise": ATT_OFF,
                                 "gps": GpsNoise(0.3, 0.5, 0.0, 0.0, 120.0, 0.0, 0.0)},
    "IMU + GPS wander": {"attitude_noise": ATT_OFF,
                         "gps": GpsNoise(0.0, 0.0, 1.0, 1.5, 120.0, 0.0, 0.0)},
}


def _inverse(J: np.ndarray) -> np.ndarray:
    norms = np.linalg.norm(J, axis=0)
    norms[norms == 0] = 1.0
    Jn = J / norms
    return np.linalg.pinv(Jn.T @ Jn, rcond=1e-12, hermitian=True) / np.outer(norms, norms)


def run_case(seed: int, param: str, kw: dict) -> dict:
    """GLS error, sigma parts and per-channel decomposition of ``param`` for one flight."""
    flight = simulate_flight("copter_cal", seed=seed, noise="mems", errors="random",
                             imu_rate=100.0, gps_rate=5.0, att_rate=10.0, duration_s=180.0, **kw)
    path, tpath = write_log(flight, Path(tempfile.mkdtemp()) / "f.bin")
    truth = json.loads(tpath.read_text())["parameters"]
    cap = {}
    original = pipeline.efficient_estimate

    def keep(problem, x, a, prep, method, mopts, o):
        x_new, a_new = original(problem, x, a, prep, method, mopts, o)
        cap.update(problem=problem, x_oe=np.array(x), x=x_new, a=a_new, o=o)
        return x_new, a_new

    pipeline.efficient_estimate = keep
    try:
        calibrate(str(path), CalibrationOptions(ukf=False, estimator="gls"))
    finally:
        pipeline.efficient_estimate = original
    problem, x, a, o = cap["problem"], cap["x"], cap["a"], cap["o"]
    errors = problem.error_model(cap["x_oe"], imu_sigma=np.asarray(a.imu_sigma, float),
                                 seed=o.seed, reuse=True)
    w = noise_model(problem, cap["x_oe"], errors, seed=o.seed)
    gls = GLSProblem(problem, w)
    names, nc = list(problem.common), problem.n_common
    i = names.index(param)
    xt = np.array(x)
    for k, n in enumerate(names):
        if n in truth:
            xt[k] = truth[n]["value"]
    for _ in range(3):                    # the local states refitted at the true parameters
        rw, Jw = gls.residuals_and_jacobian(xt)
        xt[nc:] += np.linalg.lstsq(Jw[:, nc:], -rw, rcond=None)[0]
    rw, Jw = gls.residuals_and_jacobian(xt)
    Ainv = _inverse(Jw)
    step = -(Ainv @ (Jw.T @ rw))
    rw_hat, _ = gls.residuals_and_jacobian(x)
    chans = []
    for c in w.channels:
        e = rw_hat[c.rows]
        chans.append({"name": c.name, "var_whitened": float(e @ e / e.size),
                      "share": float(-(Ainv @ (Jw[c.rows].T @ rw[c.rows]))[i]),
                      "share_sigma": float(math.sqrt((Ainv @ Jw[c.rows].T @ Jw[c.rows] @ Ainv)[i, i]))})
    s = a.sigma[param]
    return {"error": float(x[i] - truth[param]["value"]), "one_step": float(step[i]),
            "sigma": s["sigma"], "sigma_output": s["sigma_output_noise"],
            "sigma_imu": s["sigma_imu_noise"], "sigma_held": s["sigma_held"], "channels": chans}


def sweep(n: int) -> dict:
    """error / sigma of every identified IMU parameter, both estimators, seeds 1..n."""
    out: dict = {}
    for seed in range(1, n + 1):
        flight = simulate_flight("copter_cal", seed=seed, noise="mems", errors="random",
                                 imu_rate=100.0, gps_rate=5.0, att_rate=10.0, duration_s=180.0)
        path, tpath = write_log(flight, Path(tempfile.mkdtemp()) / "f.bin")
        truth = json.loads(tpath.read_text())["parameters"]
        for est in ("output-error", "gls"):
            rep = calibrate(str(path), CalibrationOptions(ukf=False, estimator=est)).report
            for name, p in rep["parameters"].items():
                if name.startswith(("gyro_", "accel_")) and name in truth and p["identifiable"]:
                    z = (p["value"] - truth[name]["value"]) / p["sigma"]
                    out.setdefault((est, name.rsplit("_", 1)[0]), []).append(z)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=47)
    ap.add_argument("--param", default="accel_bias_x")
    ap.add_argument("--sweep", type=int, default=0)
    ap.add_argument("--md", default="benchmarks/results/bench_gls_sigma.md")
    args = ap.parse_args()
    t0 = time.time()
    out = {name: run_case(args.seed, args.param, kw) for name, kw in CASES.items()}
    zs = sweep(args.sweep) if args.sweep else {}
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    dirty = subprocess.run(["git", "status", "--porcelain", "fprlog"], capture_output=True,
                           text=True).stdout.strip()
    lines = [f"# bench_gls_sigma: the GLS error of {args.param} by noise source (issue 33)", "",
             f"- date and machine: {time.strftime('%Y-%m-%dT%H:%M:%S')}; {platform.processor() or platform.machine()}, "
             f"{os.cpu_count()} cores, Python {platform.python_version()}; load average "
             + ", ".join(f"{v:.1f}" for v in os.getloadavg()),
             f"- command: `python benchmarks/bench_gls_sigma.py --seed {args.seed} --param {args.param}"
             f"{f' --sweep {args.sweep}' if args.sweep else ''}`",
             f"- fprlog {commit}{' + uncommitted changes under fprlog/' if dirty else ''}; "
             f"copter_cal, seed {args.seed}, 180 s, .bin IMU 100 Hz, GPS 5 Hz, ATT 10 Hz; "
             f"wall {time.time() - t0:.0f} s", "",
             "| noise in the flight | error | sigma | output part | IMU part | held part | abs(error) / sigma |",
             "|---|---|---|---|---|---|---|"]
    for name, r in out.items():
        lines.append(f"| {name} | {r['error']:.4f} | {r['sigma']:.4f} | {r['sigma_output']:.4f} | "
                     f"{r['sigma_imu']:.4f} | {r['sigma_held']:.4f} | {abs(r['error']) / r['sigma']:.1f} |")
    lines += ["", "Per output channel: the share of the error (one GLS step from the truth; "
              "their sum is the error) and that share's 1-sigma under the whitener's model; "
              "var = the whitened post-fit residuals' variance (1 if the model is right).", ""]
    for name, r in out.items():
        lines += [f"### {name}: error {r['error']:.4f} (one step from the truth {r['one_step']:.4f})", "",
                  "| channel | share | model 1-sigma | share / sigma | var |", "|---|---|---|---|---|"]
        for c in r["channels"]:
            lines.append(f"| {c['name']} | {c['share']:.2e} | {c['share_sigma']:.2e} | "
                         f"{c['share'] / c['share_sigma']:.1f} | {c['var_whitened']:.2f} |")
        lines.append("")
    if zs:
        lines += [f"## Both estimators over copter_cal seeds 1-{args.sweep} (all noise)", "",
                  "| estimator | class | n | RMS error / sigma | within 2 sigma | max abs(error) / sigma |",
                  "|---|---|---|---|---|---|"]
        for (est, cls), z in sorted(zs.items()):
            z = np.asarray(z)
            lines.append(f"| {est} | {cls} | {z.size} | {np.sqrt(np.mean(z ** 2)):.2f} | "
                         f"{100 * np.mean(np.abs(z) <= 2):.0f} % | {np.abs(z).max():.2f} |")
        lines.append("")
    Path(args.md).write_text("\n".join(lines) + "\n")
    print(args.md)


if __name__ == "__main__":
    main()
