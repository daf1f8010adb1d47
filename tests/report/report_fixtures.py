"""Test fixtures for the report tests: a ``fprlog.calibration/1`` result of a real fit.

FIXTURE, not the calibrate command: until ``fprlog calibrate`` (issue 8) exists this
builds the JSON report the way the schema in ARCHITECTURE.md describes it, from
fprlog's own pieces run on a log file: read_log -> prepare -> find_segments ->
OutputErrorProblem over the used segments -> fit_identifiable (estimates, sigmas,
identifiability) [-> run_ukf]. Results are cached per (path, options) for the session.
"""

from __future__ import annotations

import functools
import hashlib
import json
from pathlib import Path

import numpy as np

from fprlog import __version__
from fprlog.io import read_log
from fprlog.model.fit import fit_identifiable
from fprlog.model.parameters import IMU_PARAMS, state_names
from fprlog.model.problem import OutputErrorProblem
from fprlog.model.segment import segment_from_prepared
from fprlog.prepare import prepare
from fprlog.segments import find_segments
from fprlog.sim import simulate_flight
from fprlog.sim.sensors import PARAM_UNITS
from fprlog.sim.writers import write_log

SIM_SEED = 12
_CACHE: dict = {}


def simulated_log(directory: Path, *, profile: str = "plane", duration_s: float = 100.0,
                  fmt: str = "bin", seed: int = SIM_SEED) -> tuple[Path, dict]:
    """Write a simulated flight (MEMS noise, random errors) and return (log path, truth)."""
    flight = simulate_flight(profile, seed=seed, noise="mems", duration_s=duration_s)
    path, tpath = write_log(flight, directory / f"{profile}_{seed}.{fmt}")
    return path, json.loads(tpath.read_text())


def _sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def fit_result(path: Path, *, imu: int = 0, max_segments: int = 2, ukf: bool = False,
               params: tuple[str, ...] = IMU_PARAMS):
    """(result dict, UkfResult or None) for the log at ``path``; cached."""
    key = (str(path), imu, max_segments, ukf, params)
    if key in _CACHE:
        return _CACHE[key]
    flog = read_log(path)
    prep = prepare(flog, imu=imu)
    segs = find_segments(prep)
    used = sorted([s for s in segs if s.used], key=lambda s: -s.mean_score)[:max_segments]
    used_ids = {id(s) for s in used}
    for s in segs:
        if s.used and id(s) not in used_ids:
            s.used, s.reason = False, "not among the fixture's best segments"
    used = sorted(used, key=lambda s: s.t_start)
    model_segs = [segment_from_prepared(prep, s.t_start, s.t_end, label=f"seg{k}")
                  for k, s in enumerate(used)]
    names = list(params) + [f"seg{k}.{st}" for k in range(len(used)) for st in state_names(True)]
    prob = OutputErrorProblem(model_segs, estimate=names)
    fit = fit_identifiable(prob)
    parameters = {}
    for n in params:
        ok = fit.identifiable[n]
        parameters[n] = {"value": fit.values[n], "sigma": fit.sigma[n] if ok else None,
                         "unit": PARAM_UNITS[n], "identifiable": bool(ok)}
    for n in names[len(params):]:
        parameters[n] = {"value": fit.values[n], "sigma": None, "unit": "", "identifiable": True}
    fprob = fit.problem
    err = fprob.predict(fit.x) - fprob.measurements()
    rms = [np.sqrt(np.mean(err[s][fprob.valid[s]] ** 2)) for s in fprob.output_slices]
    ukf_result = None
    ukf_json = None
    if ukf:
        from fprlog.ukf import run_ukf

        ukf_result = run_ukf(prep, segments=[(s.t_start, s.t_end) for s in used])
        ukf_json = ukf_result.as_json()
    result = {
        "schema": "fprlog.calibration/1",
        "fprlog_version": __version__,
        "log": {"path": str(path), "format": flog.format, "sha256": _sha256(path),
                "duration_s": flog.duration, "vehicle": flog.meta.get("vehicle_type"),
                "firmware": flog.meta.get("firmware"), "imu": imu},
        "segments": [s.as_dict() for s in segs],
        "method": {"name": "levenberg-marquardt (test fixture: fit_identifiable)",
                   "options": {"imu": imu, "segments": "auto"}},
        "parameters": parameters,
        "ukf": ukf_json,
        "onboard": None,
        "fit": {n: float(v) for n, v in zip(fprob.output_names, rms)},
        "warnings": ["test fixture <not from fprlog calibrate> & escaped"],
        "timing": {"fit_s": 0.0},
    }
    _CACHE[key] = (result, ukf_result)
    return _CACHE[key]


@functools.lru_cache(maxsize=None)
def shared_dir() -> Path:
    """A per-process temporary folder for logs shared by several test modules."""
    import tempfile

    return Path(tempfile.mkdtemp(prefix="fprlog_report_tests_"))
