"""Are the reported sigmas honest? Coverage of 2-sigma intervals over simulated flights.

Run: ``python benchmarks/bench_sigma_coverage.py [--flights 50] [--profile m3]
[--segments 2] [--rate 50]``. Each flight has random MEMS-range sensor errors,
MEMS IMU noise and the simulator's default GPS (white + Gauss-Markov wander),
attitude (Gauss-Markov + white) and airspeed noise; all 12 IMU parameters and the
segments' initial states are fitted (:func:`fprlog.model.simdata.sigma_trial`).
Prints the fraction of gyro-bias estimates within 2 reported sigmas of the truth,
for the coloured-residual covariance (Morelli & Klein) and the plain white-noise
one. Honest sigmas give ~95 %.
"""

from __future__ import annotations

import argparse
import datetime
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flights", type=int, default=50)
    ap.add_argument("--profile", default="m3")
    ap.add_argument("--segments", type=int, default=2)
    ap.add_argument("--rate", type=float, default=50.0)
    ap.add_argument("--seed0", type=int, default=1000)
    args = ap.parse_args()
    from fprlog.model.simdata import GYRO_BIASES, sigma_trial

    t0 = time.perf_counter()
    zc, zw = [], []
    for k in range(args.flights):
        out = sigma_trial(args.profile, args.seed0 + k, n_segments=args.segments,
                          imu_rate=args.rate)
        zc.append(out["z_colored"])
        zw.append(out["z_white"])
    zc, zw = np.abs(np.array(zc)), np.abs(np.array(zw))
    print(f"sigma coverage, {datetime.date.today()}: profile {args.profile}, "
          f"{args.segments} segment(s), IMU {args.rate:g} Hz, {args.flights} flights, "
          f"{time.perf_counter() - t0:.0f} s")
    print(f"{'parameter':14s} {'colored':>8s} {'white':>8s}  (fraction within 2 sigma)")
    for j, name in enumerate(GYRO_BIASES):
        print(f"{name:14s} {np.mean(zc[:, j] <= 2):8.1%} {np.mean(zw[:, j] <= 2):8.1%}")
    print(f"{'all gyro biases':14s} {np.mean(zc <= 2):8.1%} {np.mean(zw <= 2):8.1%}")
    print(f"median |error| / sigma: colored {np.median(zc):.2f}, white {np.median(zw):.2f} "
          f"(honest: 0.67)")


if __name__ == "__main__":
    main()
