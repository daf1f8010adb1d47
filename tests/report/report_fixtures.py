"""Test fixtures for the report tests: ``fprlog.calibration/1`` results the pipeline produced.

:func:`fit_result` runs :func:`fprlog.calibrate.calibrate` itself on a log (simulated here,
or a real one) and returns its JSON result and UKF run, cached per (path, options) for the
session; one warning with markup characters is added so that the renderers' escaping is
tested on a real result.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path

from fprlog.calibrate import CalibrationOptions, calibrate
from fprlog.model.parameters import IMU_PARAMS
from fprlog.sim import simulate_flight
from fprlog.sim.writers import write_log

SIM_SEED = 12
#: a warning the renderers must show as text
MARKUP_WARNING = "test fixture <not from fprlog calibrate> & escaped"
_CACHE: dict = {}


def simulated_log(directory: Path, *, profile: str = "plane", duration_s: float = 100.0,
                  fmt: str = "bin", seed: int = SIM_SEED) -> tuple[Path, dict]:
    """Write a simulated flight (MEMS noise, random errors) and return (log path, truth)."""
    flight = simulate_flight(profile, seed=seed, noise="mems", duration_s=duration_s)
    path, tpath = write_log(flight, directory / f"{profile}_{seed}.{fmt}")
    return path, json.loads(tpath.read_text())


def fit_result(path: Path, *, imu: int = 0, max_segments: int = 2, ukf: bool = False,
               params: tuple[str, ...] = IMU_PARAMS):
    """(result dict, UkfResult or None) of ``fprlog calibrate`` on the log at ``path``, using
    at most ``max_segments`` segments; cached."""
    key = (str(path), imu, max_segments, ukf, params)
    if key in _CACHE:
        return _CACHE[key]
    cal = calibrate(str(path), CalibrationOptions(imu=imu, max_segments=max_segments, ukf=ukf,
                                                  params=params))
    result = json.loads(json.dumps(cal.report))
    result["warnings"].append(MARKUP_WARNING)
    _CACHE[key] = (result, cal.ukf)
    return _CACHE[key]


@functools.lru_cache(maxsize=None)
def shared_dir() -> Path:
    """A per-process temporary folder for logs shared by several test modules."""
    import tempfile

    return Path(tempfile.mkdtemp(prefix="fprlog_report_tests_"))
