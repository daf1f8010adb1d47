"""Accuracy and speed of fprlog.geodesy (pymap3d underneath) over the flight envelope.

Run: ``/tmp/venv/bin/python benchmarks/bench_geodesy.py [N]`` (default N = 200000 points,
uniform over the globe, heights -100 m .. 20 km). Prints the worst geodetic -> ECEF ->
geodetic round-trip errors and the conversion rates.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from fprlog import geodesy


def main(n: int = 200_000) -> None:
    rng = np.random.default_rng(0)
    lat, lon = rng.uniform(-90, 90, n), rng.uniform(-180, 180, n)
    h = rng.uniform(-100, 20_000, n)
    t0 = time.perf_counter()
    x, y, z = geodesy.geodetic2ecef(lat, lon, h)
    t1 = time.perf_counter()
    la, lo, hh = geodesy.ecef2geodetic(x, y, z)
    t2 = time.perf_counter()
    geodesy.ecef2ned(x, y, z, 47.4, 8.5, 488.0)
    t3 = time.perf_counter()
    inner = np.abs(lat) < 89.99
    dlon = np.abs((lo - lon + 180) % 360 - 180)[inner]
    print(f"points: {n}")
    print(f"round trip max |dlat| {np.max(np.abs(la - lat)):.1e} deg, "
          f"max |dlon| {np.max(dlon):.1e} deg, max |dh| {np.max(np.abs(hh - h)):.1e} m")
    for name, dt in (("geodetic2ecef", t1 - t0), ("ecef2geodetic", t2 - t1),
                     ("ecef2ned", t3 - t2)):
        print(f"{name:14s} {n / dt / 1e6:6.2f} M points/s ({dt * 1e3:.0f} ms)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 200_000)
