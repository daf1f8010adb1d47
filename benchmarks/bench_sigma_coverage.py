"""Are the reported sigmas honest? Coverage of 2-sigma intervals over simulated flights.

Run: ``python benchmarks/bench_sigma_coverage.py [--flights 50] [--profile m3]
[--segments 2] [--rate 50] [--replays 100] [--only imu|attitude|gps|white]
[--out FILE.md]``. Each flight has random MEMS-range sensor errors, MEMS IMU
noise and the simulator's default GPS (white + Gauss-Markov wander), attitude
(Gauss-Markov + white) and airspeed noise; all 12 IMU parameters and the
segments' initial states are fitted (:func:`fprlog.sim.simdata.sigma_trial`).
Prints the fraction of gyro- and accelerometer-bias estimates within 2 reported
sigmas of the truth and the median |error| / sigma (0.67 for honest Gaussian
sigmas, coverage 95.4 %) for three covariances: the default one (IMU process noise
by replays + slow attitude / GPS errors + the white remainder), the residual
autocorrelation correction alone (Morelli & Klein) and the plain white one.

``--only`` keeps a single noise source (the others set to their white parts or
zero) and gives the error model that source's true parameters: the diagnosis of
which source breaks which covariance.
"""

from __future__ import annotations

import argparse
import datetime
import os
import time

import numpy as np
from fprlog.bench.machine import cpu_name

ZERO_ATT = {"roll": 0.0, "pitch": 0.0, "yaw": 0.0}
ZERO_GPS = {"pos_n": 0.0, "pos_e": 0.0, "pos_d": 0.0}


def isolated(source: str) -> dict:
    """simulate_flight and error-model keywords keeping one noise source."""
    from fprlog.sim.aiding import AttitudeNoise, GpsNoise
    from fprlog.sim.sensors import ImuNoise

    kw = dict(noise=ImuNoise(0.0, 0.0), gps=GpsNoise(wander_h=0.0, wander_v=0.0),
              attitude_noise=AttitudeNoise(gm_roll_pitch=0.0, gm_yaw=0.0),
              model=dict(attitude_error=ZERO_ATT, gps_wander=ZERO_GPS))
    if source == "imu":
        kw["noise"] = "mems"
    elif source == "attitude":
        kw["attitude_noise"] = AttitudeNoise()
        kw["model"] = dict(gps_wander=ZERO_GPS)
    elif source == "gps":
        g = GpsNoise()
        kw["gps"] = g
        kw["model"] = dict(attitude_error=ZERO_ATT, gps_wander_tau=g.wander_tau,
                           gps_wander={"pos_n": g.wander_h, "pos_e": g.wander_h,
                                       "pos_d": g.wander_v})
    elif source != "white":
        raise SystemExit(f"--only: unknown noise source {source!r}")
    return kw


def _row(label: str, z: np.ndarray) -> str:
    gyro, acc = z[:, :3], z[:, 3:]
    axes = " / ".join(f"{np.mean(gyro[:, j] <= 2):.0%}" for j in range(3))
    return (f"| {label} | {np.mean(gyro <= 2):.1%} | {axes} | {np.median(gyro):.2f} "
            f"| {np.mean(acc <= 2):.1%} | {np.median(acc):.2f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flights", type=int, default=50)
    ap.add_argument("--profile", default="m3")
    ap.add_argument("--segments", type=int, default=2)
    ap.add_argument("--rate", type=float, default=50.0)
    ap.add_argument("--seed0", type=int, default=1000)
    ap.add_argument("--replays", type=int, default=None, help="IMU noise replays per flight")
    ap.add_argument("--only", default=None, help="keep one noise source: imu, attitude, gps, white")
    ap.add_argument("--out", default=None, help="also write the table to this markdown file")
    args = ap.parse_args()
    from fprlog.model.problem import IMU_REPLAYS
    from fprlog.sim.simdata import ACCEL_BIASES, GYRO_BIASES, sigma_trial

    kw = isolated(args.only) if args.only else {}
    t0 = time.perf_counter()
    out = [sigma_trial(args.profile, args.seed0 + k, n_segments=args.segments,
                       imu_rate=args.rate, names=GYRO_BIASES + ACCEL_BIASES,
                       replays=args.replays, **kw) for k in range(args.flights)]
    elapsed = time.perf_counter() - t0
    z = {key: np.abs([o[key] for o in out]) for key in ("z_colored", "z_residual", "z_white")}
    cpu = cpu_name()
    lines = [
        f"sigma coverage, {datetime.date.today()}, {cpu}, {os.cpu_count()} cores: profile "
        f"{args.profile}, {args.segments} segment(s), IMU {args.rate:g} Hz, {args.flights} "
        f"flights (seeds {args.seed0}-{args.seed0 + args.flights - 1}), noise "
        f"{'only ' + args.only if args.only else 'all sources'}, "
        f"{args.replays or IMU_REPLAYS} IMU replays, {elapsed:.0f} s",
        "",
        "| covariance | gyro biases within 2 sigma | x / y / z | median abs(z) gyro "
        "| accel biases within 2 sigma | median abs(z) accel |",
        "|---|---|---|---|---|---|",
        _row("error model (default)", z["z_colored"]),
        _row("residual colour only", z["z_residual"]),
        _row("white", z["z_white"]),
        "",
        "honest Gaussian sigmas: 95.4 % within 2 sigma, median abs(z) = 0.67",
    ]
    text = "\n".join(lines)
    print(text)
    if args.out:
        tmp = args.out + ".tmp"
        with open(tmp, "w") as fh:
            fh.write(text + "\n")
        os.replace(tmp, args.out)


if __name__ == "__main__":
    main()
