"""The IMU noise fprlog measures in the rest windows (issue 32 items 3-4), against the
simulator's truth, and what real IMUs give.

Run: ``python benchmarks/bench_imu_noise.py [--seeds 5] [--rest-s 300] [--short-rest-s 40]
[--out FILE.md]``
(default ``benchmarks/results/bench_imu_noise.md``).

1. **Simulator**: the own engine's ``plane`` and ``copter`` profiles with the ``mems`` IMU
   (white 0.003 rad/s and 0.03 m/s^2 per sample), ``--rest-s`` seconds of rest before the
   flight and 60 s after, plus :class:`fprlog.sim.sensors.ImuEnvironment`: flicker bias
   instability B = 5e-4 rad/s and 5e-3 m/s^2 and a board warming from 30 towards 45 degC
   (time constant 200 s) with seeded bias temperature slopes; written as DataFlash
   (float32) and read back; then the plane again with ``--short-rest-s`` of rest, too
   short for the floor. Per flight and sensor: the measured random walk, bias
   instability and temperature slope over the truth (ratio, and the error over the
   reported sigma for the slope), the worst axis shown.
2. **Real logs** in ``../shared/real_logs`` (skipped when absent): ``fprlog calibrate LOG
   --json J --no-ukf`` in-process, and the ``imu_noise`` block: the window, the gyro's
   angle random walk (deg/sqrt(h)), the accelerometer's velocity random walk, the bias
   instability (or its bound), the flight's white noise over the rest's and what the
   error model used.

The results file records date, commit, machine and load.
"""

from __future__ import annotations

import argparse
import math
import shlex
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

from bench_accuracy import fprlog_commit  # noqa: E402
from fprlog.bench.machine import machine_line  # noqa: E402

REAL_LOGS = REPO.parent / "shared" / "real_logs"
B_GYRO, B_ACCEL = 5e-4, 5e-3
GYRO = ("gyro_x", "gyro_y", "gyro_z")
ACCEL = ("accel_x", "accel_y", "accel_z")


def _worst(values: list[float]) -> float:
    """The value farthest from 1 (a ratio)."""
    return max(values, key=lambda v: abs(math.log(v)) if v > 0 else math.inf)


def sim_rows(seeds: int, rest_s: float, profiles=("plane", "copter")) -> list[str]:
    from fprlog.imu_noise import measure_imu_noise
    from fprlog.io import read_log
    from fprlog.sim.flight import simulate_flight
    from fprlog.sim.sensors import ImuEnvironment, apply_imu_environment
    from fprlog.sim.writers import write_log

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for profile in profiles:
            for seed in range(1, seeds + 1):
                t0 = time.perf_counter()
                rng = np.random.default_rng(1000 + seed)
                env = ImuEnvironment(start_c=30.0, end_c=45.0, time_constant_s=200.0,
                                     gyro_temp_slope=rng.uniform(-3e-4, 3e-4, 3),
                                     accel_temp_slope=rng.uniform(-3e-3, 3e-3, 3),
                                     gyro_bias_instability=B_GYRO,
                                     accel_bias_instability=B_ACCEL)
                f = simulate_flight(profile, seed=seed, noise="mems", rest_s=(rest_s, 60.0))
                apply_imu_environment(f, env, seed=seed)
                path = Path(tmp) / f"{profile}_{seed}.bin"
                write_log(f, path)
                m = measure_imu_noise(read_log(str(path)))
                truth = f.truth["imu_noise"]
                rate = m.rate_hz
                n_g = float(truth["gyro_sigma"]) / math.sqrt(rate)
                n_a = float(truth["accel_sigma"]) / math.sqrt(rate)
                arw = _worst([m.axes[a].random_walk / n_g for a in GYRO])
                vrw = _worst([m.axes[a].random_walk / n_a for a in ACCEL])
                big = _worst([m.axes[a].bias_instability / B_GYRO for a in GYRO])
                bia = _worst([m.axes[a].bias_instability / B_ACCEL for a in ACCEL])
                zb = [abs(m.axes[a].bias_instability - bt) / m.axes[a].bias_instability_sigma
                      for a, bt in zip(GYRO + ACCEL, [B_GYRO] * 3 + [B_ACCEL] * 3)
                      if m.axes[a].bias_instability_sigma]
                zbm = max(zb) if zb else float("nan")
                short = sum(m.axes[a].bias_instability_status.startswith("too short")
                            for a in GYRO + ACCEL)
                k = list(env.gyro_temp_slope) + list(env.accel_temp_slope)
                z = [(m.temperature[a].slope - kk) / m.temperature[a].sigma
                     for a, kk in zip(GYRO + ACCEL, k) if m.temperature[a].identifiable]
                zmax = max(abs(v) for v in z) if z else float("nan")
                rows.append(f"| {profile} | {seed} | {m.window_s:.0f} | {rate:.0f} | "
                            f"{arw:.3f} | {vrw:.3f} | {big:.2f} | {bia:.2f} | {zbm:.1f} | "
                            f"{short} of 6 | "
                            f"{len(z)} of 6 | {zmax:.1f} | {time.perf_counter() - t0:.1f} |")
    return rows


def real_rows() -> list[str]:
    from fprlog.calibrate import CalibrationOptions, calibrate
    from fprlog.errors import FprlogError

    rows = []
    if not REAL_LOGS.is_dir():
        return ["| (../shared/real_logs absent) | | | | | | | |"]
    for path in sorted(REAL_LOGS.iterdir()):
        if path.suffix not in (".bin", ".ulg", ".tlog"):
            continue
        try:
            rep = calibrate(str(path), CalibrationOptions(ukf=False)).report
        except FprlogError as exc:
            rows.append(f"| {path.name} | not calibrated: {str(exc).splitlines()[0][:90]} "
                        "| | | | | | |")
            continue
        b = rep.get("imu_noise") or {}
        if not b.get("axes"):
            rows.append(f"| {path.name} | {b.get('reason', 'no rest window')} | | | | | | |")
            continue
        ax = b["axes"]
        arw = ", ".join(f"{ax[a]['random_walk_deg_per_sqrt_h']:.3g}" if ax[a]["random_walk"]
                        else "-" for a in GYRO)
        vrw = ", ".join(f"{ax[a]['random_walk']:.2g}" if ax[a]["random_walk"] else "-"
                        for a in ACCEL)
        bi = ", ".join(("< " if ax[a]["bias_instability_status"].startswith("too short")
                        else "") + f"{math.degrees(ax[a]['bias_instability']) * 3600:.3g}"
                       for a in GYRO if ax[a]["bias_instability"] is not None)
        used = b.get("used") or {}
        rate = float(rep["log"]["imu_rate_hz"])
        ratio = ", ".join(
            f"{used[a]['flight_sigma_per_sample'] / (ax[a]['random_walk'] * math.sqrt(rate)):.2g}"
            for a in GYRO + ACCEL if a in used and ax[a]["random_walk"])
        measured = sum(u["source"].startswith("measured") for u in used.values())
        span = (b.get("temperature") or {}).get("span_c")
        rows.append(f"| {path.name} | {b['window_s']:.0f} s at {b['rate_hz']:.0f} Hz | {arw} | "
                    f"{vrw} | {bi} | {ratio} | {measured} of 6 | "
                    f"{'-' if span is None else f'{span:.1f}'} |")
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--rest-s", type=float, default=300.0)
    ap.add_argument("--short-rest-s", type=float, default=40.0)
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "results" / "bench_imu_noise.md"))
    args = ap.parse_args(argv)
    cmd = "python benchmarks/bench_imu_noise.py " + " ".join(
        shlex.quote(a) for a in (argv or sys.argv[1:]))
    head = ["# IMU noise from the rest windows against the simulator's truth, and real IMUs "
            "(issue 32 items 3-4)", "",
            f"- {machine_line()}; fprlog {fprlog_commit()}; `{cmd.strip()}`", "",
            f"## Simulator: mems IMU, flicker B = {B_GYRO:g} rad/s and {B_ACCEL:g} m/s^2, a "
            f"30 -> 45 degC warm-up, {args.rest_s:.0f} s rest before the flight", "",
            "Measured over truth, the worst of the three axes: random walk (ARW for the gyro, "
            "VRW for the accelerometer), bias instability; 'too short': axes whose minimum is "
            "at tau = T/10 (an upper bound); the largest |error| / reported sigma of the "
            "measured B; temperature slope: identifiable axes and the largest |error| / "
            "reported sigma.", "",
            "| profile | seed | window s | rate Hz | gyro ARW | accel VRW | gyro B | accel B "
            "| B max abs(err)/sigma | B too short | slope identifiable | slope max abs(err)/sigma "
            "| s |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    body = sim_rows(args.seeds, args.rest_s)
    body += ["", f"The plane with {args.short_rest_s:.0f} s of rest before the flight (the "
             "60 s after it is then the longest window, T/10 = 6 s): short of the floor on "
             "some axes; B there is the bound where 'too short'.", "", *head[-2:],
             *sim_rows(args.seeds, args.short_rest_s, ("plane",))]
    real = ["", "## Real logs (../shared/real_logs)", "",
            "Gyro angle random walk in deg/sqrt(h) (x, y, z), accel velocity random walk in "
            "m/s/sqrt(s), gyro bias instability in deg/h ('<': an upper bound, the window "
            "too short), the flight's white noise (second differences) over the rest's per "
            "axis (gyro x, y, z, accel x, y, z), how many axes the error model took from "
            "the rest, the IMU temperature's span over the rest windows (degC).", "",
            "| log | rest window | gyro ARW | accel VRW | gyro B deg/h | flight / rest "
            "| measured used | temp span |", "|---|---|---|---|---|---|---|---|",
            *real_rows()]
    Path(args.out).write_text("\n".join(head + body + real) + "\n")
    print("\n".join(head + body + real))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
