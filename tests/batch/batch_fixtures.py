"""Small simulated fleets for the batch tests (written by the project's simulator).

Each log is a 40 s copter flight with the IMU at 25 Hz, random hidden sensor
errors, and alternately a DataFlash ``.bin`` and a ``.tlog``; "corrupt" logs
are random bytes under a log extension. :data:`FAST` are calibration settings
that keep one log to a second or two (biases only, one segment, no UKF).
"""

from __future__ import annotations

import functools
import tempfile
from pathlib import Path

import numpy as np

from fprlog.sim import simulate_flight
from fprlog.sim.writers import write_log

#: calibration settings of the batch tests
FAST = {"params": ["gyro_bias_x", "gyro_bias_y", "gyro_bias_z", "accel_bias_x",
                   "accel_bias_y", "accel_bias_z"],
        "ukf": False, "robust_rounds": 0, "max_segments": 1}


def write_fleet(folder: Path, n: int, *, corrupt: tuple[int, ...] = (), seed0: int = 100
                ) -> list[Path]:
    """Write ``n`` logs into ``folder`` (indices in ``corrupt`` are garbage); return the paths."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i in range(n):
        ext = ".bin" if i % 2 == 0 else ".tlog"
        path = folder / f"flight{i:02d}{ext}"
        if i in corrupt:
            path.write_bytes(np.random.default_rng(seed0 + i).bytes(20_000))
        else:
            flight = simulate_flight("copter", seed=seed0 + i, noise="mems", imu_rate=25.0,
                                     duration_s=40.0)
            write_log(flight, path)
        paths.append(path)
    return paths


@functools.lru_cache(maxsize=None)
def fleet(n: int, corrupt: tuple[int, ...] = ()) -> tuple[Path, ...]:
    """A fleet written once per test process (see :func:`write_fleet`)."""
    folder = Path(tempfile.mkdtemp(prefix=f"fprlog_batch_{n}_"))
    return tuple(write_fleet(folder, n, corrupt=corrupt))
