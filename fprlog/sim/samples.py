"""Regenerate the repository's ``sample_logs/``: ``python -m fprlog.sim.samples [DIR]``.

=====================  ==========================================================
file                   flight
=====================  ==========================================================
``m3_plane.tlog``      fixed wing, ``plane`` profile (300 s: climb, turns both
                       ways, elevator / aileron / rudder doublets, speed changes,
                       a bank-to-bank roll sequence), RAW_IMU 50 Hz, GPS 5 Hz,
                       ATTITUDE / VFR_HUD / SCALED_PRESSURE 5 Hz, MEMS
                       noise and errors, a pitot with seeded hidden scale
                       and offset errors
``copter_quad.bin``    quadrotor, ``copter`` profile (240 s: hover, translations,
                       climbs, yaw turns, attitude steps), IMU 25 Hz, GPS 5 Hz,
                       ATT / BARO 10 Hz, MEMS noise and errors
``m2_study.csv``       the study's M2 (elevator doublet, 55 s, 1101 samples at
                       20 Hz), its noise (K = 1) and instrument ranges, GPS 1 Hz,
                       a perfect pitot and unbiased vanes (the study's air data)
=====================  ==========================================================

Each comes with ``<name>.truth.json``. The files are a pure function of the
code and these settings: running the module again reproduces them byte for byte.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path
from typing import Any

from fprlog.sim.flight import simulate_flight
from fprlog.sim.writers import write_log

__all__ = ["SAMPLES", "write_samples"]

#: file name -> simulate_flight keyword arguments
SAMPLES: dict[str, dict[str, Any]] = {
    "m3_plane.tlog": dict(profile="plane", seed=2007, noise="mems", errors="random",
                          error_ranges="mems", imu_rate=50.0, gps_rate=5.0, att_rate=5.0,
                          airspeed_rate=5.0, baro_rate=5.0),
    "copter_quad.bin": dict(profile="copter", seed=2023, noise="mems", errors="random",
                            error_ranges="mems", imu_rate=25.0, gps_rate=5.0, att_rate=10.0),
    "m2_study.csv": dict(profile="m2", seed=2007, noise=1.0, errors="random",
                         error_ranges="study", gps_rate=1.0, att_rate=20.0, airspeed_rate=20.0,
                         baro_rate=20.0, pitot="none", vanes="none"),
}


_logger = logging.getLogger(__name__)

def write_samples(directory: str | Path) -> list[Path]:
    """Write every sample log and its truth file into ``directory`` (created if needed)."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for name, kwargs in SAMPLES.items():
        kw = dict(kwargs)
        flight = simulate_flight(kw.pop("profile"), **kw)
        written.extend(write_log(flight, out / name))
    return written


def main(argv: list[str] | None = None) -> int:
    """Command-line entry: ``python -m fprlog.sim.samples [DIR]`` (default ``sample_logs``)."""
    args = sys.argv[1:] if argv is None else argv
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    for path in write_samples(args[0] if args else "sample_logs"):
        _logger.info("%s (%d bytes)", path, path.stat().st_size)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
