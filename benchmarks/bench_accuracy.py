"""Accuracy of ``fprlog calibrate`` on seeded flights, side by side with a plain baseline (issue 17).

Run: ``.venv/bin/python benchmarks/bench_accuracy.py [--flights N] [--quick] [--jobs 2]
[--out DIR] [--only fprlog|baseline] [--json FILE] [--md FILE]``; ``--from-json FILE``
renders the Markdown again from a recorded ``--json`` file without running a flight.

Flights: fprlog's own simulator (``fprlog simulate --profile plane|copter_cal``) and the JSBSim
engine (``fprlog simulate --engine jsbsim --aircraft c172x|J3Cub|F450``), as 50 Hz RAW_IMU
tlogs and 100-400 Hz HIGHRES_IMU tlog / DataFlash / ULog logs; no, light and moderate turbulence;
GPS latency 0 and 0.15 s; 3- and 10-minute flights; MEMS IMU noise and error ranges. The full
list has 41 seeded flights, ordered so that the first N of ``--flights N`` span every kind; the two
shared independent flights (``../shared/independent_flights/*.tlog``) are added when present.
A flight whose engine or format is not there is reported as "engine not available".

Each flight is simulated once into the out dir (the file name holds engine, model, seed and
options, so reruns reuse it), then calibrated by ``fprlog calibrate LOG --json J --no-ukf -q``
(a subprocess; the UKF is off, it does not change the estimates) and by the plain baseline
(``benchmarks/baseline_estimator.py``, no fprlog code; its results are cached by the baseline's
source hash). Both are scored against the truth JSON:

* per parameter class and group (engine, vehicle): median and 95th percentile of |error| over the
  parameters the estimator reports identifiable, the 95th percentile over all parameters (a
  flagged one counted at |nominal - truth|, the value it is held at: ``p95 all``), the share
  it flags not identifiable, and the 2-sigma coverage (|error| <= 2 sigma) of the
  identifiable ones;
* fit RMSE per output over that output's noise (the truth file's GPS / attitude / airspeed noise:
  white and wander together, ``sqrt(white^2 + wander^2)``), median over the group's flights;
* wall and CPU time per flight.

Air data (issue 22), on every flight whose truth file has the simulator's ``air_data`` block
(a pitot with a hidden pressure scale, offset and noise; the wind; vanes on request): the
estimated ratio parameter (``air_data.airspeed.ratio.estimate``: ArduPilot ``ARSPD_RATIO``; for a
PX4 log its ARSPD_RATIO equivalent, the logged ratio over the pressure scale, and its
``ASPD_SCALE`` against ``1 / airspeed_scale``) against ``ratio_true`` in %, the pressure scale's
error in sigmas (the fit's and with the density's error), the wind error (m/s, the horizontal
vector against the flight's mean wind ``wind_mean_ned_mps``, gusts included, which is all a
wind constant over the flight can be; the error against the steady ``wind_ned_mps`` is in the
JSON as ``wind_err_steady_mps``) and each vane's bias and scale error. The targets (|ratio
error| <= 1 %, wind error <= 0.3 m/s) count the flights with at least two full turns: 720 deg
of cumulative heading change of the GPS ground track (1 s means, ground speed >= 3 m/s), read
from the log. A flight without the block says "no air-data truth".

Compass (issue 31), on every flight whose truth file has a ``mag`` block (the shared JSBSim
flights, every simulated one; two 5-minute JSBSim flights, c172x and F450 in light
turbulence, are in the list for it): fprlog's correction and the baselines' scored after
the written correction by ``benchmarks/bench_compass.py`` (RMS field error, worst heading
error, parameters' errors in sigmas).

The issue's target row (3-minute JSBSim fixed wing, 50 Hz RAW_IMU tlog, light turbulence) is
checked with pass / fail. Results go to ``benchmarks/results/bench_accuracy.md`` (``--quick``: into
the out dir), per-flight rows to ``--json``.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import hashlib
import json
import math
import os
import re
import shlex
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_compass import mag_truth, render_compass, score_compass  # noqa: E402
from bench_lever import lever_truth, render_lever, score_lever  # noqa: E402
BASELINE = Path(__file__).resolve().with_name("baseline_estimator.py")
SHARED = REPO.parent / "shared" / "independent_flights"
RESULTS = REPO / "benchmarks" / "results" / "bench_accuracy.md"
CLASSES = ("gyro_bias", "gyro_gain", "accel_bias", "accel_gain")
NAMES = [f"{c}_{a}" for c in CLASSES for a in "xyz"]
OUTPUTS = ("roll", "pitch", "yaw", "vel_n", "vel_e", "vel_d", "pos_n", "pos_e", "pos_d", "airspeed")
#: issue 17's target, 95th percentile of |error| per class (gains as fractions)
TARGET = {"gyro_bias": 1e-4, "gyro_gain": 0.003, "accel_bias": 0.02, "accel_gain": 0.005}
TARGET_FLAGGED, TARGET_COVERAGE, TARGET_RMSE = 2, (0.90, 0.98), 1.5
#: issue 22's air-data targets on flights with at least AIR_MIN_TURNS full turns: |ratio error|
#: (%) and the horizontal wind error (m/s)
AIR_TARGET_RATIO_PCT, AIR_TARGET_WIND_MPS, AIR_MIN_TURNS = 1.0, 0.3, 2.0
SIM_TIMEOUT_S, CAL_TIMEOUT_S = 1800, 3600
THREAD_ENV = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                               "NUMBA_NUM_THREADS")}


@dataclass(frozen=True)
class Flight:
    engine: str                 # own | jsbsim | shared
    model: str                  # profile (own) or aircraft (jsbsim) or file stem (shared)
    vehicle: str                # fixed_wing | quadrotor
    seed: int = 0
    fmt: str = "tlog"           # tlog | bin | ulg
    imu: str = "raw"            # raw | highres (tlog only)
    rate: float = 50.0
    latency: float = 0.0
    duration: float = 180.0
    turbulence: str = "-"       # none | light | moderate (jsbsim)
    rest: str = ""              # "PRE,POST" s on the ground (fprlog simulate --rest-s)
    ramp: str = ""              # "X,Y,Z" rad/s per s gyro-bias ramp (--gyro-bias-ramp)
    cal_args: str = ""          # extra fprlog calibrate arguments (e.g. --bias-drift)
    wind: str = ""              # "N,E" m/s steady wind (fprlog simulate --wind)
    vanes: bool = False         # angle-of-attack and sideslip vanes (ulg only)
    lever: str = ""             # "X,Y,Z" m GPS antenna offset (--gps-lever)
    lever_declared: bool = False  # the log's parameters declare it (else --gps-lever-undeclared)
    imus: int = 1               # IMU instances (fprlog simulate --imus)

    @property
    def name(self) -> str:
        if self.engine == "shared":
            return f"shared-{self.model}"
        turb = f"-{self.turbulence}" if self.engine == "jsbsim" else ""
        imu = "-hr" if self.fmt == "tlog" and self.imu == "highres" else ""
        rest = f"-rest{self.rest.replace(',', '-')}" if self.rest else ""
        ramp = "-ramp" if self.ramp else ""
        wind = f"-wind{self.wind.replace(',', '_')}" if self.wind else ""
        vanes = "-vanes" if self.vanes else ""
        lever = ("-gpslever" + ("-declared" if self.lever_declared else "")) if self.lever else ""
        imus = f"-{self.imus}imu" if self.imus > 1 else ""
        return (f"{self.engine}-{self.model}-s{self.seed}-{self.fmt}{imu}-{self.rate:g}hz"
                f"-lat{self.latency:g}-{self.duration:g}s{turb}{rest}{ramp}{wind}{vanes}{imus}"
                f"{lever}")

    @property
    def log_kind(self) -> str:
        if self.fmt == "tlog":
            return f"tlog {'HIGHRES_IMU' if self.imu == 'highres' else 'RAW_IMU'} {self.rate:g} Hz"
        return f"{self.fmt} {self.rate:g} Hz"

    @property
    def is_target(self) -> bool:
        return (self.engine == "jsbsim" and self.vehicle == "fixed_wing" and self.fmt == "tlog"
                and self.imu == "raw" and self.rate == 50 and self.duration == 180
                and self.turbulence == "light" and not self.rest)

    def simulate_args(self, out: Path) -> list[str]:
        a = ["simulate", str(out), "--seed", str(self.seed), "--noise", "mems",
             "--imu-rate", f"{self.rate:g}", "--duration", f"{self.duration:g}",
             "--gps-latency", f"{self.latency:g}"]
        if self.engine == "own":
            a += ["--profile", self.model]
        else:
            a += ["--engine", "jsbsim", "--aircraft", self.model, "--turbulence", self.turbulence]
        if self.fmt == "tlog" and self.imu == "highres":
            a += ["--imu-message", "highres"]
        if self.rest:
            a += ["--rest-s", self.rest]
        if self.ramp:
            a += ["--gyro-bias-ramp", self.ramp]
        if self.wind:
            a += ["--wind", self.wind]
        if self.vanes:
            a += ["--vanes"]
        if self.lever:
            a += ["--gps-lever", self.lever] + ([] if self.lever_declared else
                                                ["--gps-lever-undeclared"])
        if self.imus > 1:
            a += ["--imus", str(self.imus)]
        return a


def full_flights() -> list[Flight]:
    """The full list, round-robin over its kinds so that any first N spans them."""
    own_p = dict(engine="own", model="plane", vehicle="fixed_wing")
    own_c = dict(engine="own", model="copter_cal", vehicle="quadrotor")
    c172 = dict(engine="jsbsim", model="c172x", vehicle="fixed_wing", turbulence="light")
    f450 = dict(engine="jsbsim", model="F450", vehicle="quadrotor", turbulence="light")
    kinds = [
        [Flight(**c172, seed=s) for s in range(1, 7)],                       # the target row
        [Flight(**own_p, seed=s) for s in range(1, 5)],
        [Flight(**own_c, seed=s) for s in range(1, 4)],
        [Flight(**f450, seed=s) for s in range(1, 4)],
        [Flight(**own_p, seed=11, fmt="bin", rate=400),                      # high-rate logs
         Flight(**c172, seed=11, imu="highres", rate=200),
         Flight(**own_c, seed=12, fmt="ulg", rate=250),
         Flight(**c172, seed=12, fmt="bin", rate=400),
         Flight(**f450, seed=13, fmt="ulg", rate=200),
         Flight(**own_p, seed=13, imu="highres", rate=200),
         Flight(**c172, seed=14, fmt="ulg", rate=250),
         Flight(**own_c, seed=14, fmt="bin", rate=400),
         Flight(**{**f450, "seed": 15}, imu="highres", rate=100)],
        [Flight(**{**c172, "turbulence": t}, seed=s)                         # turbulence
         for t, s in (("none", 21), ("moderate", 23), ("none", 22), ("moderate", 24))]
        + [Flight(**{**f450, "turbulence": "moderate"}, seed=25),
           Flight(**{**f450, "turbulence": "none"}, seed=26)],
        [Flight(**own_p, seed=31, latency=0.15), Flight(**c172, seed=31, latency=0.15),
         Flight(**own_c, seed=33, latency=0.15), Flight(**c172, seed=32, latency=0.15),
         Flight(**own_p, seed=32, latency=0.15)],
        [Flight(**own_p, seed=41, duration=600), Flight(**c172, seed=41, duration=600),
         Flight(**own_c, seed=42, fmt="bin", rate=100, duration=600),
         Flight(**f450, seed=42, duration=600)],
        [Flight(engine="jsbsim", model="J3Cub", vehicle="fixed_wing", turbulence="light", seed=51)],
        rest_flights(),
        air_data_flights(),
    ]
    out = []
    for i in range(max(map(len, kinds))):
        out += [k[i] for k in kinds if i < len(k)]
    return out + compass_flights() + imu_flights() + lever_flights()


def imu_flights() -> list[Flight]:
    """Issue 32: an own-simulator 3-minute fixed wing with a second IMU (the shared JSBSim
    compass flights have one too: SCALED_IMU2, truth ``imu2``)."""
    return [Flight(engine="own", model="plane", vehicle="fixed_wing", seed=61, imus=2)]


def compass_flights() -> list[Flight]:
    """Issue 31: 5-minute JSBSim fixed wing and quadrotor in light turbulence (every
    simulated flight has a compass; these are the issue's rows), after the round-robin list
    so that ``--flights N`` picks what it picked before."""
    return [Flight(engine="jsbsim", model="c172x", vehicle="fixed_wing", turbulence="light",
                   seed=81, duration=300),
            Flight(engine="jsbsim", model="F450", vehicle="quadrotor", turbulence="light",
                   seed=82, duration=300)]


def lever_flights() -> list[Flight]:
    """Issue 32: 5-minute flights with turns and a hidden GPS antenna offset the log does not
    declare (benchmarks/bench_lever.py scores them): fixed wings and multirotors, own engine
    and JSBSim, DataFlash (with the GPS vertical velocity) and one tlog (without); and the
    first of them again with the offset declared, the fit then starting at the truth."""
    plane = dict(engine="own", model="plane", vehicle="fixed_wing", duration=300,
                 lever="0.3,0.05,-0.2")
    copter = dict(engine="own", model="copter_cal", vehicle="quadrotor", duration=300,
                  lever="0.06,0.04,-0.12")
    return [Flight(**plane, seed=91, fmt="bin"), Flight(**plane, seed=91, fmt="bin",
                                                        lever_declared=True),
            Flight(**plane, seed=92),
            Flight(**plane, seed=93, fmt="bin"),
            Flight(engine="jsbsim", model="c172x", vehicle="fixed_wing", turbulence="light",
                   seed=94, fmt="bin", duration=300, lever="0.3,0.05,-0.2"),
            Flight(**copter, seed=95, fmt="bin"),
            Flight(engine="jsbsim", model="F450", vehicle="quadrotor", turbulence="light",
                   seed=96, fmt="bin", duration=300, lever="0.06,0.04,-0.12")]


def rest_flights() -> list[Flight]:
    """Issue 18: flights with 60 s on the ground before and after (and one with a gyro-bias
    ramp, calibrated with --bias-drift), each calibrated with and without the rest windows
    in the fit."""
    own_p = dict(engine="own", model="plane", vehicle="fixed_wing", rest="60,60")
    own_c = dict(engine="own", model="copter", vehicle="quadrotor", rest="60,60")
    c172 = dict(engine="jsbsim", model="c172x", vehicle="fixed_wing", turbulence="light",
                rest="60,60")
    f450 = dict(engine="jsbsim", model="F450", vehicle="quadrotor", turbulence="light",
                rest="60,60")
    return [Flight(**c172, seed=61), Flight(**own_p, seed=61), Flight(**f450, seed=62),
            Flight(**own_c, seed=62), Flight(**c172, seed=63), Flight(**own_p, seed=63),
            Flight(**f450, seed=64), Flight(**own_c, seed=64),
            Flight(**own_p, seed=65, ramp="2e-6,-1.5e-6,1e-6", cal_args="--bias-drift"),
            Flight(**c172, seed=65, ramp="2e-6,-1.5e-6,1e-6", cal_args="--bias-drift")]


def air_data_flights() -> list[Flight]:
    """Issue 22: fixed-wing flights long enough for at least two full turns (the air-data
    targets count those only), in a steady wind, with and without turbulence, two of them
    with vanes (ULog)."""
    own_p = dict(engine="own", model="plane", vehicle="fixed_wing", duration=900)
    c172 = dict(engine="jsbsim", model="c172x", vehicle="fixed_wing", duration=480)
    return [Flight(**c172, turbulence="none", seed=71, wind="5,-3"),
            Flight(**own_p, seed=71, wind="4,-3"),
            Flight(**c172, turbulence="light", seed=72, wind="-3,4"),
            Flight(**own_p, seed=72, fmt="ulg", wind="-2,5", vanes=True),
            Flight(**c172, turbulence="none", seed=73, fmt="ulg", wind="3,3", vanes=True),
            Flight(**c172, turbulence="light", seed=74, wind="0,-6")]


def quick_flights() -> list[Flight]:
    return [Flight(engine="own", model="plane", vehicle="fixed_wing", seed=1, duration=60),
            Flight(engine="own", model="copter_cal", vehicle="quadrotor", seed=2, fmt="bin",
                   rate=100, duration=60)]


def shared_flights() -> list[Flight]:
    if not SHARED.is_dir():
        return []
    out = []
    for p in sorted(SHARED.glob("*.tlog")):
        if not p.with_name(p.stem + ".truth.json").is_file():
            continue
        t = json.loads(p.with_name(p.stem + ".truth.json").read_text())
        out.append(Flight(engine="shared", model=p.stem,
                          vehicle="quadrotor" if t.get("kind") == "copter" else "fixed_wing",
                          imu="highres" if t.get("imu_message") == "HIGHRES_IMU" else "raw",
                          rate=float(t.get("imu_hz", 50))))
    return out


# ---------------------------------------------------------------- running
def _exe() -> str:
    cand = Path(sys.executable).with_name("fprlog")
    return str(cand if cand.exists() else REPO / ".venv" / "bin" / "fprlog")


def _run(cmd: list[str], stdout: Path, timeout: float) -> tuple[int, float, float, str]:
    """(exit code, wall s, CPU s of the child, stderr tail); CPU from wait4, so load-independent."""
    env = {**os.environ, **THREAD_ENV}
    with open(stdout, "wb") as out, tempfile.TemporaryFile() as err:
        t0 = time.perf_counter()
        p = subprocess.Popen(cmd, stdout=out, stderr=err, env=env, cwd=REPO)
        timer = threading.Timer(timeout, p.kill)
        timer.start()
        _, status, ru = os.wait4(p.pid, 0)
        timer.cancel()
        p.returncode = os.waitstatus_to_exitcode(status)
        wall = time.perf_counter() - t0
        err.seek(0)
        tail = err.read().decode(errors="replace").strip().splitlines()[-3:]
    return p.returncode, wall, ru.ru_utime + ru.ru_stime, " | ".join(tail)


_engine_lock = threading.Lock()
_engine_ok: dict[str, str | None] = {}


def engine_problem(engine: str) -> str | None:
    """None when ``fprlog simulate --engine ENGINE`` exists, else why not."""
    if engine in ("own", "shared"):
        return None
    with _engine_lock:
        if engine not in _engine_ok:
            help_text = subprocess.run([_exe(), "simulate", "--help"], capture_output=True,
                                       text=True, cwd=REPO).stdout
            if "--engine" not in help_text:
                _engine_ok[engine] = "engine not available (no --engine in fprlog simulate)"
            elif not (REPO / "fprlog" / "sim" / "jsbsim_engine.py").is_file():
                _engine_ok[engine] = "engine not available (no fprlog/sim/jsbsim_engine.py)"
            else:
                _engine_ok[engine] = None
        return _engine_ok[engine]


def sim_code_sha() -> str:
    """Hash of the simulator's code (fprlog/sim and the simulate command): the cache key's version."""
    h = hashlib.sha256()
    for p in sorted((REPO / "fprlog" / "sim").rglob("*.py")) + [REPO / "fprlog" / "cli" / "simulate_cmd.py"]:
        h.update(p.relative_to(REPO).as_posix().encode() + b"\0" + p.read_bytes())
    return h.hexdigest()[:16]


def ensure_log(f: Flight, out: Path) -> tuple[Path | None, str]:
    """The flight's log (simulated now or reused when the simulator code is unchanged), or None
    and why not."""
    if f.engine == "shared":
        return SHARED / f"{f.model}.tlog", "shared"
    log = out / f"{f.name}.{f.fmt}"
    truth = out / f"{f.name}.truth.json"
    stamp = out / f"{f.name}.sim.sha"
    sha = sim_code_sha()
    if log.is_file() and truth.is_file() and stamp.is_file() and stamp.read_text() == sha:
        return log, "cached"
    why = engine_problem(f.engine)
    if why:
        return None, why
    code, wall, _, err = _run([_exe(), *f.simulate_args(log)], out / f"{f.name}.sim.txt",
                              SIM_TIMEOUT_S)
    if code != 0 or not log.is_file():
        low = err.lower()
        if f.engine == "jsbsim" and ("jsbsim" in low and ("unavailable" in low or "no module" in low
                                                           or "not installed" in low)):
            return None, f"engine not available ({err[-200:]})"
        return None, f"simulate failed (exit {code}): {err[-300:]}"
    stamp.write_text(sha)
    return log, f"simulated in {wall:.0f} s"


def truth_of(f: Flight, log: Path) -> tuple[dict, dict]:
    """(parameter -> true value, output -> noise sigma)."""
    p = log.with_name(log.stem + ".truth.json")
    t = json.loads(p.read_text())
    if f.engine == "shared":        # the shared generator's own format; noise from its README
        vals = {f"{c}_{a}": float(t[c][i]) for c in CLASSES for i, a in enumerate("xyz")}
        noise = {"pos_n": 0.4, "pos_e": 0.4, "pos_d": 0.8, "vel_n": 0.08, "vel_e": 0.08,
                 "vel_d": 0.08, "roll": 0.003, "pitch": 0.003, "yaw": 0.003}
        return vals, noise
    vals = {n: float(v["value"]) for n, v in t["parameters"].items() if n in NAMES}
    k = float(t.get("aux_noise_factor", 1.0))
    g, a = t.get("gps_noise", {}), t.get("attitude_noise", {})
    h = math.hypot(g.get("pos_white_h", 0), g.get("wander_h", 0))
    v = math.hypot(g.get("pos_white_v", 0), g.get("wander_v", 0))
    rp = math.hypot(a.get("gm_roll_pitch", 0), a.get("white", 0))
    yaw = math.hypot(a.get("gm_yaw", 0), a.get("white", 0))
    noise = {"pos_n": h, "pos_e": h, "pos_d": v, "vel_n": g.get("vel_white_h", 0),
             "vel_e": g.get("vel_white_h", 0), "vel_d": g.get("vel_white_v", 0),
             "roll": rp, "pitch": rp, "yaw": yaw}
    if (t.get("airspeed_noise") or {}).get("sigma"):
        noise["airspeed"] = t["airspeed_noise"]["sigma"]
    return vals, {o: s * k for o, s in noise.items() if s > 0}


_cal_help: list[str] = []


def flat_earth_args(f: Flight, log: Path) -> list[str]:
    """``--no-earth-rotation`` for a log from a flat, non-rotating-Earth generator (the shared
    flights, by their README, but for its JSBSim ones, whose truth names JSBSim and which fly
    a rotating Earth; a truth file saying ``earth_rotation: false``), when fprlog has it."""
    if f.engine == "shared":
        t = json.loads(log.with_name(log.stem + ".truth.json").read_text())
        flat = "jsbsim" not in str(t.get("generator", "")).lower()
    else:
        flat = json.loads(log.with_name(log.stem + ".truth.json").read_text()).get(
            "earth_rotation", True) is False
    if not flat:
        return []
    with _engine_lock:
        if not _cal_help:
            _cal_help.append(subprocess.run([_exe(), "calibrate", "--help"], capture_output=True,
                                            text=True, cwd=REPO).stdout)
    return ["--no-earth-rotation"] if "--no-earth-rotation" in _cal_help[0] else []


def run_fprlog(f: Flight, log: Path, out: Path, mode: str = "run", *, tag: str = "fprlog",
               extra_args: tuple[str, ...] = ()) -> dict:
    """``mode``: run (always), reuse (a previous result in OUT if there is one), cached (only that).
    ``tag`` names the result files; ``extra_args`` go to ``fprlog calibrate``."""
    js = out / f"{f.name}.{tag}.json"
    meta = out / f"{f.name}.{tag}.meta.json"
    log_sha = hashlib.sha256(log.read_bytes()).hexdigest()[:12]
    m = json.loads(meta.read_text()) if meta.is_file() else {}
    if mode != "run" and js.is_file() and m.get("log_sha") == log_sha:
        code, wall, cpu, commit, cached = m["exit"], m["wall_s"], m["cpu_s"], m["commit"], True
    elif mode == "cached":
        return {"status": "not run (no cached fprlog result)"}
    else:
        js.unlink(missing_ok=True)
        commit = fprlog_commit()
        extra = flat_earth_args(f, log) + f.cal_args.split() + list(extra_args)
        code, wall, cpu, err = _run([_exe(), "calibrate", str(log), "--json", str(js), "--no-ukf",
                                     "-q", *extra], out / f"{f.name}.{tag}.txt", CAL_TIMEOUT_S)
        if not js.is_file():
            return {"status": f"failed (exit {code}): {err[-300:]}", "wall_s": wall, "cpu_s": cpu}
        meta.write_text(json.dumps({"exit": code, "wall_s": wall, "cpu_s": cpu, "commit": commit,
                                    "log_sha": log_sha, "args": extra}))
        cached = False
    rep = json.loads(js.read_text())
    params = rep["parameters"]
    est = {n: params[n]["value"] for n in NAMES if n in params}
    sig = {n: params[n]["sigma"] for n in NAMES if n in params}
    crlbs = {n: params[n]["crlb"] for n in NAMES if params.get(n, {}).get("crlb") is not None}
    flagged = [n for n in NAMES if n in params and not params[n]["identifiable"]]
    rmse = {ch: v["rmse"] for ch, v in (rep.get("fit") or {}).items() if v.get("rmse") is not None}
    rest = (rep.get("references") or {}).get("rest") or {}
    drift = {n: params[n] for n in ("gyro_drift_x", "gyro_drift_y", "gyro_drift_z") if n in params}
    return {"status": ("ok" if code == 0 else f"ok (exit {code})") + (" (cached)" if cached else ""),
            "estimates": est, "sigmas": sig, "crlbs": crlbs, "flagged": flagged, "rmse": rmse,
            "wall_s": wall,
            "cpu_s": cpu, "commit": commit,
            "reasons": {n: params[n].get("reason", "") for n in flagged},
            "rest_s": sum(w["duration_s"] for w in rest.get("windows") or []),
            "drift": drift, "air": fprlog_air(rep), "imus": fprlog_imus(rep)}


def fprlog_imus(rep: dict) -> list[dict]:
    """The further IMU blocks of a result (``imus``, issue 32): instance, estimates, sigmas,
    flagged, and the differences to the primary (value, sigma, sigma_independent)."""
    out = []
    for b in rep.get("imus") or []:
        p = b.get("parameters")
        if b.get("primary") or not p:
            continue
        out.append({"instance": b["instance"], "source": b.get("source"),
                    "estimates": {n: p[n]["value"] for n in NAMES if n in p},
                    "sigmas": {n: p[n]["sigma"] for n in NAMES if n in p},
                    "flagged": [n for n in NAMES if n in p and not p[n]["identifiable"]],
                    "rmse": {ch: v["rmse"] for ch, v in (b.get("fit") or {}).items()
                             if v.get("rmse") is not None},
                    "differences": b.get("differences") or {}})
    return out


def imu_truths(f: Flight, log: Path) -> dict[int, dict[str, float]]:
    """Instance -> parameter -> true value of the further IMUs in a truth file: ``imu2``,
    ``imu3`` as the shared generator writes them (vectors per class) or as fprlog's simulator
    does (``instance``, ``parameters``)."""
    t = json.loads(log.with_name(log.stem + ".truth.json").read_text())
    out = {}
    for k in (1, 2):
        b = t.get(f"imu{k + 1}")
        if not b:
            continue
        if "parameters" in b:
            out[int(b.get("instance", k))] = {n: float(v["value"]) for n, v in
                                              b["parameters"].items() if n in NAMES}
        else:
            out[k] = {f"{c}_{a}": float(b[c][i]) for c in CLASSES for i, a in enumerate("xyz")
                      if c in b}
    return out


def score_imus(row: dict, f: Flight, log: Path) -> None:
    """``fprlog_imu<k>`` entries of a row, scored like ``fprlog``: the errors of each further
    IMU against its truth, and of its differences to the primary (in their sigma, correlated
    and independent)."""
    fp = row.get("fprlog") or {}
    truths = imu_truths(f, log)
    for b in fp.get("imus") or []:
        t = truths.get(b["instance"])
        if not t:
            continue
        r = {**b, "status": fp["status"], "wall_s": fp["wall_s"], "cpu_s": fp["cpu_s"],
             "errors": {n: b["estimates"][n] - t[n] for n in NAMES
                        if n in t and n in b["estimates"]}}
        r["difference_z"] = {
            n: {"correlated": (d["value"] - (t[n] - row["truth"][n])) / d["sigma"],
                "independent": (d["value"] - (t[n] - row["truth"][n])) / d["sigma_independent"],
                "sigma_ratio": d["sigma"] / d["sigma_independent"]}
            for n, d in b["differences"].items() if n in t and n in row["truth"] and d["sigma"]}
        row[f"fprlog_imu{b['instance']}"] = r



def fprlog_air(rep: dict) -> dict | None:
    """The air-data estimates of a ``fprlog calibrate`` result (its ``air_data`` block), flat:
    pressure_scale {value, sigma, sigma_with_density, identifiable}, ratio {parameter, logged,
    estimate, sigma, sigma_with_density, identifiable, onboard}, wind {n, e, sigma_n, sigma_e}
    (m/s toward) and identifiable, vanes {alpha|beta: {gain, gain_sigma, bias, bias_sigma}}
    (rad), baseline (the plain wind triangle's, :func:`baseline_air`); None without any."""
    air = rep.get("air_data") or {}
    asp = air.get("airspeed") or {}
    out: dict = {}
    ps = asp.get("pressure_scale")
    if ps:
        out["pressure_scale"] = {k: ps.get(k) for k in ("value", "sigma", "sigma_with_density",
                                                        "identifiable")}
    r = asp.get("ratio")
    if r:
        out["ratio"] = {**{k: r.get(k) for k in ("parameter", "logged", "estimate", "sigma",
                                                 "sigma_with_density", "identifiable")},
                        "onboard": (r.get("onboard") or {}).get("value")}
    w = air.get("wind")
    if w:
        out["wind"] = {"n": w["wind_n"]["value"], "e": w["wind_e"]["value"],
                       "sigma_n": w["wind_n"].get("sigma"), "sigma_e": w["wind_e"].get("sigma"),
                       "identifiable": bool(w["wind_n"].get("identifiable")
                                            and w["wind_e"].get("identifiable"))}
    vanes = {ch: {"gain": v["gain"]["value"], "gain_sigma": v["gain"].get("sigma"),
                  "bias": v["bias"]["value"], "bias_sigma": v["bias"].get("sigma")}
             for ch, v in (air.get("flow_angles") or {}).items()}
    if vanes:
        out["vanes"] = vanes
    base = asp.get("baseline")
    if base:
        out["baseline"] = baseline_air(base)
    return out or None


def baseline_air(base: dict) -> dict:
    """The plain GPS wind triangle's estimates (``air_data.airspeed.baseline``,
    :mod:`fprlog.wind_triangle`) in :func:`fprlog_air`'s layout."""
    br = base.get("ratio") or {}
    return {"pressure_scale": {"value": base["pressure_scale"],
                               "sigma": base.get("pressure_scale_sigma"),
                               "sigma_with_density": None, "identifiable": br.get("identifiable",
                                                                                   True)},
            "ratio": {k: br.get(k) for k in ("parameter", "logged", "estimate", "sigma",
                                             "sigma_with_density", "identifiable")},
            "wind": {"n": base["wind_n"], "e": base["wind_e"], "sigma_n": base.get("wind_n_sigma"),
                     "sigma_e": base.get("wind_e_sigma"), "identifiable": True},
            "heading_change_deg": base.get("heading_change_deg")}


def _baseline_sha() -> str:
    return hashlib.sha256(BASELINE.read_bytes()).hexdigest()[:16]


def run_baseline(f: Flight, log: Path, out: Path) -> dict:
    js = out / f"{f.name}.baseline.json"
    sha = _baseline_sha() + "/" + hashlib.sha256(log.read_bytes()).hexdigest()[:12]
    if js.is_file():
        try:
            old = json.loads(js.read_text())
            if old.get("baseline_sha") == sha and old.get("status") == "ok":
                return {**old, "status": "ok (cached)"}
        except json.JSONDecodeError:
            pass
    # GLOBAL_POSITION_INT is the GPS NED velocity in the shared files only (their README); in
    # fprlog's simulated tlogs it is the true state (an ideal EKF), so the baseline leaves it out.
    cmd = [sys.executable, str(BASELINE), str(log)] + (["--gpi-velocity"] if f.engine == "shared" else [])
    tmp = out / f"{f.name}.baseline.tmp"
    code, wall, cpu, err = _run(cmd, tmp, CAL_TIMEOUT_S)
    if code != 0:
        tmp.unlink(missing_ok=True)
        return {"status": f"failed (exit {code}): {err[-300:]}", "wall_s": wall, "cpu_s": cpu}
    res = json.loads(tmp.read_text())
    tmp.unlink()
    row = {"status": "ok", "estimates": res["estimates"], "sigmas": res["sigmas"],
           "flagged": res["flagged"], "reasons": res["flag_reasons"], "rmse": res["rmse"],
           "wall_s": wall, "cpu_s": cpu, "used": res["used"], "baseline_sha": sha}
    js.write_text(json.dumps(row, indent=1))
    return row


def run_flight(f: Flight, out: Path, only: str | None, fprlog_mode: str = "run",
               variants: dict[str, str] | None = None) -> dict:
    row = {"flight": f.name, **asdict(f), "log_kind": f.log_kind, "target": f.is_target}
    log, how = ensure_log(f, out)
    row["log"] = how
    if log is None:
        row["status"] = how
        return row
    row["status"] = "ok"
    truth, noise = truth_of(f, log)
    if f.ramp:
        truth = truth_with_ramp(f, log, truth)
    row["truth"], row["noise"] = truth, noise
    row["air_truth"] = air_truth_of(log)
    runs = [("fprlog", lambda *a: run_fprlog(*a, mode=fprlog_mode)), ("baseline", run_baseline)]
    if variants:
        runs = variant_runs(variants, fprlog_mode) + runs[1:]
    if f.rest:
        runs.insert(1, ("fprlog_norest", lambda *a: run_fprlog(
            *a, mode=fprlog_mode, tag="fprlog_norest", extra_args=("--no-rest-fit",))))
    for est, fn in runs:
        if only in (None, est.split("_")[0]):
            r = fn(f, log, out)
            if "estimates" in r:
                r["errors"] = {n: r["estimates"][n] - truth[n] for n in NAMES
                               if n in truth and n in r["estimates"]}
            if r.get("air") and row["air_truth"]:
                r["air_errors"] = air_errors(r["air"], row["air_truth"])
                if r["air"].get("baseline"):
                    r["air_errors_baseline"] = air_errors(r["air"]["baseline"], row["air_truth"])
            row[est] = r
    if row["air_truth"] and any((row.get(e) or {}).get("air") for e in ("fprlog",
                                                                       "fprlog_norest")):
        row["turns"] = track_turns(log)
    lever = lever_truth(log)
    if lever and (out / f"{f.name}.fprlog.json").is_file():
        row["gps_lever"] = score_lever(out / f"{f.name}.fprlog.json", lever)
    score_imus(row, f, log)
    mag = mag_truth(log)
    js = out / f"{f.name}.fprlog.json"
    if mag and "estimates" in (row.get("fprlog") or {}) and js.is_file():
        row["compass"] = score_compass(js, log, mag)
    return row


def variant_runs(variants: dict[str, str], fprlog_mode: str) -> list:
    """``--variant TAG=ARGS``: one fprlog run per variant, as row key ``fprlog_TAG``."""
    return [(f"fprlog_{tag}", lambda *a, tag=tag, args=args: run_fprlog(
        *a, mode=fprlog_mode, tag=f"fprlog_{tag}", extra_args=tuple(shlex.split(args))))
            for tag, args in variants.items()]


def render_variants(rows: list[dict], tags: list[str]) -> list[str]:
    """The ``--variant`` runs side by side per group and class: |error| median and p95,
    2-sigma coverage, the ensemble's RMS error over the RMS Cramer-Rao bound, and the
    median efficiency crlb / sigma (issue 33)."""
    if not tags:
        return []
    L = ["", "## Estimators side by side (--variant)", "",
         "Over the parameters each run reports identifiable. RMS err / RMS crlb: the "
         "ensemble's root-mean-square error over the root-mean-square Cramer-Rao bound "
         "(1 = the bound reached); eff. = median crlb / sigma.", "",
         "| group | class | variant | n | median | p95 | cov 2 sigma | RMS err / RMS crlb | eff. |",
         "|---|---|---|---|---|---|---|---|---|"]
    for g, rs in groups(rows):
        for c in CLASSES:
            for tag in tags:
                e, s, b = [], [], []
                for row in rs:
                    r = row.get(f"fprlog_{tag}") or {}
                    for n in (f"{c}_{a}" for a in "xyz"):
                        if n in r.get("errors", {}) and n not in r["flagged"]:
                            e.append(abs(r["errors"][n]))
                            s.append(r["sigmas"].get(n) or math.nan)
                            b.append((r.get("crlbs") or {}).get(n, math.nan))
                if not e:
                    continue
                e, s, b = map(np.asarray, (e, s, b))
                ok = np.isfinite(b)
                ratio = (np.sqrt(np.mean(e[ok] ** 2) / np.mean(b[ok] ** 2)) if ok.any()
                         else math.nan)
                eff = float(np.median(b[ok] / s[ok])) if ok.any() else math.nan
                L.append(f"| {g} | {c} | {tag} | {e.size} | {_fmt(c, float(np.median(e)))} | "
                         f"{_fmt(c, _pct(e, 95))} | {_share(float(np.mean(e <= 2 * s)))} | "
                         f"{ratio:.2f} | {eff:.2f} |")
    return L


def air_truth_of(log: Path) -> dict | None:
    """The truth file's ``air_data`` block (the simulator's pitot, wind, vanes), or None: also
    when it has neither a pitot nor vanes (a multirotor's)."""
    p = log.with_name(log.stem + ".truth.json")
    if not p.is_file():
        return None
    air = json.loads(p.read_text()).get("air_data") or {}
    return air if air.get("pitot") or air.get("vanes") else None


def heading_turns(t: np.ndarray, vel_n: np.ndarray, vel_e: np.ndarray) -> float:
    """Full turns of a ground track: :func:`fprlog.wind_triangle.heading_change_deg` / 360."""
    from fprlog.wind_triangle import heading_change_deg

    return heading_change_deg(t, vel_n, vel_e) / 360.0


def track_turns(log: Path) -> float | None:
    """:func:`heading_turns` of the log's first GPS (its NED velocity, else the velocity of its
    positions), read with fprlog's reader; None when it cannot be read."""
    from fprlog.errors import FprlogError
    from fprlog.geodesy import geodetic2ned
    from fprlog.io import read_log

    try:
        gps = read_log(str(log)).gps[0]
    except (FprlogError, IndexError):
        return None
    t = gps.time
    vn, ve = (np.asarray(gps[c], float) if c in gps else np.full(t.size, np.nan)
              for c in ("vel_n", "vel_e"))
    if not (np.any(np.isfinite(vn)) and np.any(np.isfinite(ve))):
        lat, lon, h = (np.asarray(gps[c], float) for c in ("lat", "lon", "height"))
        n, e, _ = geodetic2ned(lat, lon, h, lat[0], lon[0], h[0])
        vn, ve = np.gradient(n, t), np.gradient(e, t)
    return heading_turns(t, vn, ve)


def air_errors(est: dict, truth: dict) -> dict:
    """fprlog's air-data errors against the simulator's truth block (pure).

    ``ratio_err_pct``: the ratio parameter against ``ratio_true`` in % (ArduPilot's estimate
    itself; a PX4 log's ARSPD_RATIO equivalent, the logged ratio over the pressure scale, and
    ``param_err_pct`` of its ``ASPD_SCALE`` against ``1 / airspeed_scale``), with
    ``ratio_sigma_pct`` its 1-sigma with the density's error; ``ps_err``, ``ps_z`` and
    ``ps_z_density``: the pressure scale's error and that over its two sigmas;
    ``wind_err_mps``: the horizontal wind vector's error (``wind_identifiable`` whether the fit
    determined it); ``vanes``: per vane ``bias_err`` (rad), ``gain_err`` and their z.
    """
    out: dict = {}
    pit = truth.get("pitot") or {}
    ps = est.get("pressure_scale") or {}
    if ps.get("value") is not None and pit.get("pressure_scale"):
        d = ps["value"] - pit["pressure_scale"]
        out["ps_err"] = d
        out["ps_identifiable"] = bool(ps.get("identifiable"))
        out["ps_z"] = d / ps["sigma"] if ps.get("sigma") else None
        out["ps_z_density"] = d / ps["sigma_with_density"] if ps.get("sigma_with_density") \
            else None
    r = est.get("ratio") or {}
    if r.get("estimate") is not None and pit.get("ratio_true") and ps.get("value"):
        if r.get("parameter") == "ARSPD_RATIO":
            ratio, sig = r["estimate"], r.get("sigma_with_density")
        else:
            ratio = pit["ratio_logged"] / ps["value"]
            sw = ps.get("sigma_with_density")
            sig = None if sw is None else ratio * sw / ps["value"]
            out["param_err_pct"] = 100.0 * (r["estimate"] * pit["airspeed_scale"] - 1.0)
        out["ratio_err_pct"] = 100.0 * (ratio / pit["ratio_true"] - 1.0)
        out["ratio_sigma_pct"] = None if sig is None else 100.0 * sig / pit["ratio_true"]
    # against the flight's mean wind, gusts included, where the truth has it: a wind
    # constant over the flight can be no more; the steady wind beside it
    w, tw = est.get("wind"), truth.get("wind_mean_ned_mps") or truth.get("wind_ned_mps")
    if w and tw is not None:
        out["wind_err_mps"] = math.hypot(w["n"] - float(tw[0]), w["e"] - float(tw[1]))
        out["wind_identifiable"] = bool(w.get("identifiable", True))
        ts = truth.get("wind_ned_mps")
        out["wind_err_steady_mps"] = math.hypot(w["n"] - float(ts[0]), w["e"] - float(ts[1]))
    vt = truth.get("vanes") or {}
    vanes = {}
    for ch, v in (est.get("vanes") or {}).items():
        if ch not in vt:
            continue
        db, dg = v["bias"] - vt[ch]["bias_rad"], v["gain"] - vt[ch]["scale"]
        vanes[ch] = {"bias_err": db, "gain_err": dg,
                     "bias_z": db / v["bias_sigma"] if v.get("bias_sigma") else None,
                     "gain_z": dg / v["gain_sigma"] if v.get("gain_sigma") else None}
    if vanes:
        out["vanes"] = vanes
    return out


# ---------------------------------------------------------------- scoring
def _pct(x, q):
    return float(np.percentile(x, q)) if len(x) else math.nan


#: the value a parameter the estimator reports not identifiable is held at (a user applies that)
NOMINAL = {"gyro_bias": 0.0, "gyro_gain": 1.0, "accel_bias": 0.0, "accel_gain": 1.0}


def score(rows: list[dict], est: str) -> dict:
    """Class statistics of one estimator over rows: n, median, p95, flagged share, coverage.

    ``median``, ``p95``, ``coverage`` count the parameters the estimator reports identifiable;
    ``p95_all`` (over ``n_all``) counts every parameter, a flagged one at
    ``|nominal - truth|`` (:data:`NOMINAL`: what it is held at), so that an estimator cannot
    improve its percentile by flagging what it gets wrong (issue 30). A flagged parameter of a
    row without its truth is left out of ``p95_all``."""
    out = {}
    for c in CLASSES:
        err, err_all, inside, flagged, total = [], [], [], 0, 0
        for row in rows:
            r = row.get(est)
            if not r or "errors" not in r:
                continue
            for n in (f"{c}_{a}" for a in "xyz"):
                if n not in r["errors"]:
                    continue
                total += 1
                if n in r["flagged"]:
                    flagged += 1
                    true = (row.get("truth") or {}).get(n)
                    if true is not None:
                        err_all.append(abs(NOMINAL[c] - float(true)))
                    continue
                e = abs(r["errors"][n])
                err.append(e)
                err_all.append(e)
                s = r["sigmas"].get(n)
                if s is not None and math.isfinite(s):
                    inside.append(e <= 2 * s)
        out[c] = {"n": len(err), "median": _pct(err, 50), "p95": _pct(err, 95),
                  "n_all": len(err_all), "p95_all": _pct(err_all, 95),
                  "flagged": flagged / total if total else math.nan,
                  "coverage": float(np.mean(inside)) if inside else math.nan}
    runs = [r[est] for r in rows if est in r and "errors" in r[est]]
    ratios = {}
    for o in OUTPUTS:
        v = [r["rmse"][o] / row["noise"][o] for row, r in ((row, row[est]) for row in rows
                                                            if est in row and "errors" in row[est])
             if o in r.get("rmse", {}) and o in row["noise"]]
        if v:
            ratios[o] = {"median": float(np.median(v)), "max": float(np.max(v))}
    out["rmse_ratio"] = ratios
    out["flights"] = len(runs)
    out["max_flagged"] = max((len(r["flagged"]) for r in runs), default=0)
    out["abz_identified"] = all("accel_bias_z" not in r["flagged"] for r in runs) if runs else False
    out["wall_s"] = float(np.median([r["wall_s"] for r in runs])) if runs else math.nan
    out["cpu_s"] = float(np.median([r["cpu_s"] for r in runs])) if runs else math.nan
    return out


def _fmt(c: str, v: float) -> str:
    if v is None or not math.isfinite(v):
        return "-"
    return f"{v * 100:.2f} %" if c.endswith("gain") else f"{v:.2e}" if c == "gyro_bias" else f"{v:.4f}"


def _share(v):
    return "-" if v is None or not math.isfinite(v) else f"{v * 100:.0f} %"


def groups(rows: list[dict]) -> list[tuple[str, list[dict]]]:
    """The issue 17 groups, over the flights without rest periods (those are issue 18's,
    :func:`rest_groups`)."""
    ok = [r for r in rows if r.get("status") == "ok" and not r.get("rest")]
    tg = [r for r in ok if r["target"]]
    lat = sum(r["latency"] > 0 for r in tg)
    out = [("TARGET: jsbsim fixed wing 3 min, tlog RAW_IMU 50 Hz, light turbulence"
            + (f" ({lat} of them with GPS latency)" if lat else ""), tg)]
    keys = sorted({(r["engine"], r["vehicle"]) for r in ok})
    out += [(f"{e} {v}", [r for r in ok if (r["engine"], r["vehicle"]) == (e, v)]) for e, v in keys]
    hr = [r for r in ok if r["engine"] != "shared" and (r["fmt"] != "tlog" or r["imu"] == "highres")]
    out += [("high-rate logs (HIGHRES_IMU tlog, bin, ulg; own + jsbsim)", hr),
            ("GPS latency 0.15 s (own + jsbsim)", [r for r in ok if r["latency"] > 0]),
            ("10-minute flights (own + jsbsim)", [r for r in ok if r["duration"] >= 600])]
    return [(g, rs) for g, rs in out if rs]


def rest_groups(rows: list[dict]) -> list[tuple[str, list[dict]]]:
    """The rest-period flights: all of them, then per engine and vehicle."""
    ok = [r for r in rows if r.get("status") == "ok" and r.get("rest")]
    out = [("all rest flights (60 s before and after)", ok)]
    keys = sorted({(r["engine"], r["vehicle"]) for r in ok})
    out += [(f"{e} {v}", [r for r in ok if (r["engine"], r["vehicle"]) == (e, v)]) for e, v in keys]
    return [(g, rs) for g, rs in out if rs]


def truth_with_ramp(f: Flight, log: Path, truth: dict) -> dict:
    """With a gyro-bias ramp, the true gyro bias at the middle of the flight (what a constant-bias
    fit and the rest update at the flight's middle estimate), not at its start."""
    t = json.loads(log.with_name(log.stem + ".truth.json").read_text())
    ramp = t.get("gyro_bias_ramp") or {}
    rate = ramp.get("rate")
    if not rate:
        return truth
    rest = t.get("rest") or {}
    span = rest.get("flight_window") or [t.get("boot_time_s", 0.0),
                                         t.get("boot_time_s", 0.0) + f.duration]
    t_ref = float(ramp.get("t_ref_s", span[0]))
    mid = 0.5 * (float(span[0]) + float(span[1]))
    out = dict(truth)
    for i, a in enumerate("xyz"):
        out[f"gyro_bias_{a}"] = truth[f"gyro_bias_{a}"] + float(rate[i]) * (mid - t_ref)
    return out


def render_rest(rows: list[dict]) -> list[str]:
    """Issue 18's section: rest windows in the fit against the flight alone, per class."""
    gs = rest_groups(rows)
    if not gs:
        return []
    est = ("fprlog", "fprlog_norest", "baseline")
    L = ["", "## Rest windows in the fit (issue 18)", "",
         "Flights with 60 s standing on the ground before and after (`fprlog simulate --rest-s "
         "60,60`, a 30 s unlogged gap between), calibrated by default (rest windows as zero-motion "
         "measurements of the gyro biases) and with `--no-rest-fit` (the flight alone). |error| "
         "median / p95 and 2-sigma coverage of the parameters reported identifiable; p95 all "
         "over every parameter, one not identifiable at |nominal - truth|.", "",
         "| group | class | n fl. | " + " | ".join(f"{e} median | {e} p95 | {e} p95 all | {e} cov"
                                                 for e in est)
         + " |", "|---|---|---|" + "---|" * (4 * len(est))]
    for g, rs in gs:
        sc = {e: score(rs, e) for e in est}
        for c in CLASSES:
            cells = []
            for e in est:
                s = sc[e][c]
                cells += [_fmt(c, s["median"]), _fmt(c, s["p95"]), _fmt(c, s["p95_all"]),
                          _share(s["coverage"])]
            L.append(f"| {g} | {c} | {len(rs)} | " + " | ".join(cells) + " |")
    found = [(r["flight"], r["fprlog"].get("rest_s", 0.0)) for r in gs[0][1] if "fprlog" in r]
    L += ["", "Rest time found per flight (s, of 120 simulated): "
          + ", ".join(f"{n.split('-rest')[0]} {s:.0f}" for n, s in found)]
    drift_rows = [r for r in gs[0][1] if (r.get("fprlog") or {}).get("drift")]
    if drift_rows:
        L += ["", "Gyro-bias drift with `--bias-drift` (rad/s per s; truth from the simulated ramp):",
              "", "| flight | axis | true | estimate | 1-sigma | identifiable |", "|---|---|---|---|---|---|"]
        for r in drift_rows:
            ramp = [float(v) for v in r["ramp"].split(",")]
            for i, a in enumerate("xyz"):
                d = r["fprlog"]["drift"].get(f"gyro_drift_{a}", {})
                sig = d.get("sigma")
                L.append(f"| {r['flight'].split('-rest')[0]} | {a} | {ramp[i]:.2e} | "
                         f"{d.get('value', math.nan):.2e} | "
                         f"{'-' if sig is None else f'{sig:.1e}'} | {d.get('identifiable')} |")
    return L


def _opt(v, fmt: str) -> str:
    return "-" if v is None or not math.isfinite(v) else format(v, fmt)


def air_check(rows: list[dict], key: str = "air_errors") -> list[tuple[str, str, bool | None]]:
    """(criterion, value, passed) of issue 22's air-data targets over the flights with air-data
    truth, fprlog's air-data result and at least AIR_MIN_TURNS full turns (passed None: no such
    flight); ``key`` ``air_errors`` scores fprlog, ``air_errors_baseline`` the plain wind
    triangle on the same flights."""
    counted = [r for r in rows if r.get("air_truth") and (r.get("fprlog") or {}).get("air_errors")
               and (r.get("turns") or 0.0) >= AIR_MIN_TURNS]
    out = []
    errs = [r["fprlog"].get(key) or {} for r in counted]
    ratio = [abs(e["ratio_err_pct"]) for e in errs if e.get("ratio_err_pct") is not None]
    wind = [e["wind_err_mps"] for e in errs if e.get("wind_err_mps") is not None
            and e.get("wind_identifiable", True)]
    for name, v, lim, unit, fmt in (
            (f"ratio abs(error) <= {AIR_TARGET_RATIO_PCT:g} %", ratio, AIR_TARGET_RATIO_PCT, " %",
             ".2f"),
            (f"wind error <= {AIR_TARGET_WIND_MPS:g} m/s", wind, AIR_TARGET_WIND_MPS, " m/s",
             ".2f")):
        # a flight that could not give the ratio (not identifiable) fails the ratio target
        n_missing = len(counted) - len(v)
        label = f"{name} (every flight with >= {AIR_MIN_TURNS:g} full turns)"
        if not counted:
            out.append((label, "no such flight", None))
            continue
        worst = max(v) if v else math.nan
        text = (f"worst {worst:{fmt}}{unit} of {len(v)}" if v else "none estimated") + (
            f"; {n_missing} not determined" if n_missing else "")
        out.append((label, text, bool(v) and not n_missing and worst <= lim))
    return out


def render_air(rows: list[dict]) -> list[str]:
    """Issue 22's section: air-data estimates against the simulator's truth, per flight, and
    the targets."""
    truth = [r for r in rows if r.get("air_truth")]
    L = ["", "## Air data (issue 22)", ""]
    if not truth:
        return L + ["No flight has air-data truth (its truth file has no `air_data` block): "
                    "no air-data truth, nothing scored."]
    L += ["Per flight with the simulator's air-data truth: the ratio parameter fprlog estimates "
          "(ArduPilot ARSPD_RATIO; a PX4 log's ARSPD_RATIO equivalent, its ASPD_SCALE error "
          "beside it) against the true ratio, its error in % with the 1-sigma (density's error "
          "included); the pressure scale's error over its sigma (the fit's / with the density's "
          "error); the horizontal wind error (against the flight's mean wind, gusts "
          "included); the ratio and wind errors of the plain GPS wind "
          "triangle (no IMU, `fprlog.wind_triangle`) over the same segments; the vanes' bias "
          "(deg) and scale (%) errors. "
          f"turns = cumulative GPS-track heading change / 360 deg; the targets count flights "
          f"with >= {AIR_MIN_TURNS:g}.", "",
          "| flight | turns | parameter | logged | estimate | truth | error % (1σ) "
          "| ps err / σ (fit / density) | wind err m/s | wind triangle: error %, wind err m/s "
          "| vane bias err deg | vane scale err % | status |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in truth:
        f = r.get("fprlog") or {}
        air, err, pit = f.get("air") or {}, f.get("air_errors") or {}, r["air_truth"].get("pitot") or {}
        ratio = air.get("ratio") or {}
        turns = _opt(r.get("turns"), ".1f")
        if not err:
            status = (f.get("status") or "fprlog not run")[:60].replace("|", "/") + (
                "; no air_data in the result" if f.get("status", "").startswith("ok") else "")
            L.append(f"| {r['flight']} | {turns} | - | {_opt(pit.get('ratio_logged'), '.4g')} | - "
                     f"| {_opt(pit.get('ratio_true'), '.4g')} | - | - | - | - | - | - "
                     f"| {status} |")
            continue
        par = ratio.get("parameter") or "-"
        est = ("not identifiable" if ratio and ratio.get("estimate") is None else
               _opt(ratio.get("estimate"), ".4g"))
        e = err.get("ratio_err_pct")
        etext = "-" if e is None else f"{e:+.2f} ({_opt(err.get('ratio_sigma_pct'), '.2f')})"
        if err.get("param_err_pct") is not None:
            etext += f"; {par} {err['param_err_pct']:+.2f}"
        vb = "; ".join(f"{ch} {math.degrees(v['bias_err']):+.2f}"
                       for ch, v in (err.get("vanes") or {}).items()) or "-"
        vg = "; ".join(f"{ch} {100 * v['gain_err']:+.2f}"
                       for ch, v in (err.get("vanes") or {}).items()) or "-"
        counted = (r.get("turns") or 0.0) >= AIR_MIN_TURNS
        be = f.get("air_errors_baseline") or {}
        btext = "-" if not be else (f"{_opt(be.get('ratio_err_pct'), '+.2f')}, "
                                    f"{_opt(be.get('wind_err_mps'), '.2f')}")
        L.append(f"| {r['flight']} | {turns} | {par} | {_opt(ratio.get('logged'), '.4g')} "
                 f"| {est} | {_opt(pit.get('ratio_true'), '.4g')} | {etext} "
                 f"| {_opt(err.get('ps_z'), '+.1f')} / {_opt(err.get('ps_z_density'), '+.1f')} "
                 f"| {_opt(err.get('wind_err_mps'), '.2f')}"
                 f"{'' if err.get('wind_identifiable', True) else ' (not identifiable)'} "
                 f"| {btext} | {vb} | {vg} "
                 f"| {'counted' if counted else 'fewer than 2 turns: not counted'} |")
    zs = [r["fprlog"]["air_errors"]["ps_z_density"] for r in truth
          if ((r.get("fprlog") or {}).get("air_errors") or {}).get("ps_z_density") is not None]
    L += ["", "| criterion | fprlog | pass | wind triangle | pass |", "|---|---|---|---|---|"]
    word = {True: "PASS", False: "FAIL", None: "-"}
    for (name, v, ok), (_, bv, bok) in zip(air_check(rows),
                                          air_check(rows, "air_errors_baseline")):
        L.append(f"| {name} | {v} | {word[ok]} | {bv} | {word[bok]} |")
    if zs:
        inside = float(np.mean([abs(z) <= 2 for z in zs]))
        L.append(f"| pressure scale within 2 sigma (with the density's error; all flights, "
                 f"informative) | {_share(inside)} of {len(zs)} | | | |")
    return L


def target_check(s: dict) -> list[tuple[str, str, bool]]:
    """(criterion, value, passed) for one estimator's target-group statistics (passed None: no data)."""
    out = []
    if not s["flights"]:
        return [(name, "-", None) for name, _, _ in target_check({**s, "flights": 1})]
    for c in CLASSES:
        v = s[c]["p95"]
        out.append((f"{c} p95 <= {_fmt(c, TARGET[c])}", _fmt(c, v), math.isfinite(v) and v <= TARGET[c]))
    for c in CLASSES:
        v = s[c]["p95_all"]
        out.append((f"{c} p95 over all parameters (not identifiable at nominal) <= "
                    f"{_fmt(c, TARGET[c])}", _fmt(c, v), math.isfinite(v) and v <= TARGET[c]))
    out.append((f"flagged <= {TARGET_FLAGGED} of 12 (worst flight)", str(s["max_flagged"]),
                s["max_flagged"] <= TARGET_FLAGGED))
    out.append(("accel_bias_z identified (every flight)", str(s["abz_identified"]), s["abz_identified"]))
    for c in CLASSES:
        v = s[c]["coverage"]
        out.append((f"{c} 2-sigma coverage 90-98 %", _share(v),
                    math.isfinite(v) and TARGET_COVERAGE[0] <= v <= TARGET_COVERAGE[1]))
    worst = max(((o, r["max"]) for o, r in s["rmse_ratio"].items()), key=lambda t: t[1],
                default=("-", math.nan))
    out.append((f"every output RMSE <= {TARGET_RMSE}x noise (worst flight)",
                f"{worst[0]} {worst[1]:.2f}x" if math.isfinite(worst[1]) else "-",
                math.isfinite(worst[1]) and worst[1] <= TARGET_RMSE))
    return out


def render(rows: list[dict], header: list[str]) -> str:
    L = list(header)
    L += ["", "## Accuracy by class", "",
          "|error| over the parameters each estimator reports identifiable (median, p95); "
          "p95 all = over every parameter, one reported not identifiable counted at "
          "|nominal - truth| (the value it is held at); flagged = share of the "
          "class it reports not identifiable; cov = share of identifiable ones with "
          "|error| <= 2 sigma. Gains in % (of 1), biases in rad/s and m/s^2.", "",
          "| group | class | n fl. | fprlog median | fprlog p95 | fprlog p95 all | fprlog flagged "
          "| fprlog cov | baseline median | baseline p95 | baseline p95 all | baseline flagged "
          "| baseline cov |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    rmse_lines, time_lines, stats = [], [], {}
    for g, rs in groups(rows):
        sc = {e: score(rs, e) for e in ("fprlog", "baseline")}
        stats[g] = sc
        for c in CLASSES:
            cells = []
            for e in ("fprlog", "baseline"):
                s = sc[e][c]
                cells += [_fmt(c, s["median"]), _fmt(c, s["p95"]), _fmt(c, s["p95_all"]),
                          _share(s["flagged"]), _share(s["coverage"])]
            L.append(f"| {g} | {c} | {len(rs)} | " + " | ".join(cells) + " |")
        for e in ("fprlog", "baseline"):
            rr = sc[e]["rmse_ratio"]
            rmse_lines.append(f"| {g} | {e} | " + " | ".join(
                f"{rr[o]['median']:.2f}" if o in rr else "-" for o in OUTPUTS) + " |")
            w, c = sc[e]["wall_s"], sc[e]["cpu_s"]
            time_lines.append(f"| {g} | {e} | {sc[e]['flights']} | "
                              + (f"{w:.0f} | {c:.0f} |" if sc[e]["flights"] else "- | - |"))
    L += ["", "## Fit RMSE / noise per output (median over the group's flights)", "",
          "Noise: the truth file's, white and wander together (shared flights: their README's "
          "white noise).", "", "| group | estimator | " + " | ".join(OUTPUTS) + " |",
          "|---|---|" + "---|" * len(OUTPUTS)] + rmse_lines
    L += ["", "## Time per flight (median)", "",
          "| group | estimator | flights | wall s | CPU s |", "|---|---|---|---|---|"] + time_lines
    tg = next((g for g in stats if g.startswith("TARGET")), None)
    L += ["", "## Issue 17 target: 3-min JSBSim fixed wing, 50 Hz RAW_IMU, light turbulence", ""]
    if tg is None:
        L.append("No target-group flight ran (JSBSim engine not available or its flights failed).")
    else:
        L += ["| criterion | fprlog | pass | baseline | pass |", "|---|---|---|---|---|"]
        fc, bc = target_check(stats[tg]["fprlog"]), target_check(stats[tg]["baseline"])
        word = {True: "PASS", False: "FAIL", None: "-"}
        for (name, fv, fp), (_, bv, bp) in zip(fc, bc):
            L.append(f"| {name} | {fv} | {word[fp]} | {bv} | {word[bp]} |")
        if stats[tg]["fprlog"]["flights"] and stats[tg]["baseline"]["flights"]:
            ahead = [c for c in CLASSES
                     if stats[tg]["fprlog"][c]["p95"] < stats[tg]["baseline"][c]["p95"]]
            L.append(f"| fprlog p95 ahead of the baseline on every class | "
                     f"{', '.join(ahead) or 'none'} | {'PASS' if len(ahead) == 4 else 'FAIL'} | | |")
            ahead = [c for c in CLASSES if stats[tg]["fprlog"][c]["p95_all"]
                     < stats[tg]["baseline"][c]["p95_all"]]
            L.append(f"| fprlog p95 over all parameters ahead of the baseline on every class | "
                     f"{', '.join(ahead) or 'none'} | {'PASS' if len(ahead) == 4 else 'FAIL'} | | |")
    L += render_variants(rows, sorted({k[len("fprlog_"):] for r in rows for k in r
                                       if k.startswith("fprlog_") and k != "fprlog_norest"}))
    L += render_imus(rows)
    L += render_rest(rows)
    L += render_air(rows)
    L += render_compass(rows)
    L += render_lever(rows)
    used = {}
    for r in rows:
        u = (r.get("baseline") or {}).get("used")
        if u:
            used.setdefault(json.dumps(u, sort_keys=True), set()).add(
                r["log_kind"].split(" ")[0] + (" (shared)" if r["engine"] == "shared" else ""))
    if used:
        L += ["", "## Streams the baseline used", ""]
        L += [f"- {', '.join(sorted(kinds))}: " + "; ".join(f"{k} {v}" for k, v in json.loads(u).items())
              for u, kinds in used.items()]
    L += ["", "## Flights", "", "| flight | log | status | fprlog flagged | fprlog max |err/sigma| "
          "| baseline flagged | baseline max |err/sigma| |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        cells = []
        for e in ("fprlog", "baseline"):
            x = r.get(e)
            if not x:
                cells += ["-", "-"]
            elif "errors" not in x:
                cells += [x["status"][:80], "-"]
            else:
                z = [abs(x["errors"][n]) / x["sigmas"][n] for n in x["errors"]
                     if n not in x["flagged"] and x["sigmas"].get(n)]
                cells += [f"{len(x['flagged'])}: {', '.join(n.replace('_', '') for n in x['flagged'])}",
                          f"{max(z):.1f}" if z else "-"]
        L.append(f"| {r['flight']} | {r['log_kind']} | {r['status'][:90]} | " + " | ".join(cells) + " |")
    return "\n".join(L) + "\n"


def render_imus(rows: list[dict]) -> list[str]:
    """Issue 32: the second IMU (``imu 1``) scored like the first on the flights that have
    one, and its differences to the first within 2 of their sigmas."""
    have = [r for r in rows if r.get("status") == "ok" and "fprlog_imu1" in r]
    if not have:
        return []
    L = ["", "## The second IMU (issue 32)", "",
         "Flights with a second IMU (`fprlog calibrate` calibrates every instance, `--imu all`). "
         "imu 0 / imu 1: |error| over the parameters reported identifiable (median, p95), "
         "cov = share within 2 reported sigmas. diff cov: share of the differences imu 1 - imu 0 "
         "within 2 of their sigma, correlated through the common flight / as if independent; "
         "diff RMS z: the RMS of the differences' errors in those sigmas (1 = honest); "
         "sigma ratio: the difference's sigma over the independent one's (range).",
         "", "| flights | class | n fl. | imu 0 median | imu 0 p95 | imu 0 cov | imu 1 median "
         "| imu 1 p95 | imu 1 flagged | imu 1 cov | diff cov (corr.) | diff cov (indep.) "
         "| diff RMS z (corr. / indep.) | sigma ratio |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    sets = [("all with a second IMU", have)] + [
        (r["flight"], [r]) for r in have]
    for g, rs in sets:
        s0, s1 = score(rs, "fprlog"), score(rs, "fprlog_imu1")
        for c in CLASSES:
            z = [v for r in rs for n, v in r["fprlog_imu1"]["difference_z"].items()
                 if n.startswith(c)]
            dc = _share(np.mean([abs(v["correlated"]) <= 2 for v in z])) if z else "-"
            di = _share(np.mean([abs(v["independent"]) <= 2 for v in z])) if z else "-"
            rz = (" / ".join(f"{np.sqrt(np.mean([v[k] ** 2 for v in z])):.2f}"
                             for k in ("correlated", "independent")) if z else "-")
            ratio = (f"{min(v['sigma_ratio'] for v in z):.2f}-"
                     f"{max(v['sigma_ratio'] for v in z):.2f}" if z else "-")
            L.append(f"| {g} | {c} | {len(rs)} | {_fmt(c, s0[c]['median'])} | "
                     f"{_fmt(c, s0[c]['p95'])} | {_share(s0[c]['coverage'])} | "
                     f"{_fmt(c, s1[c]['median'])} | {_fmt(c, s1[c]['p95'])} | "
                     f"{_share(s1[c]['flagged'])} | {_share(s1[c]['coverage'])} | {dc} | {di} "
                     f"| {rz} | {ratio} |")
    return L


def fprlog_commit() -> str:
    try:
        sha = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, cwd=REPO).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "fprlog"], capture_output=True,
                               text=True, cwd=REPO).stdout.strip()
        return sha + (" + uncommitted changes under fprlog/" if dirty else "")
    except OSError:
        return "unknown"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--flights", type=int, default=None, help="first N of the full list")
    ap.add_argument("--quick", action="store_true", help="two 60 s own-simulator flights (CI)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", type=Path, default=None, help="logs and per-flight results")
    ap.add_argument("--only", choices=["fprlog", "baseline"], default=None)
    ap.add_argument("--json", type=Path, default=None, help="per-flight rows, machine-readable")
    ap.add_argument("--md", type=Path, default=None,
                    help=f"results file [default: {RESULTS.relative_to(REPO)}; --quick: OUT/]")
    ap.add_argument("--no-shared", action="store_true", help="leave out the shared flights")
    ap.add_argument("--select", default=None, metavar="REGEX",
                    help="only the flights whose name matches (e.g. 'jsbsim-c172x|shared')")
    ap.add_argument("--variant", action="append", default=[], metavar="TAG=ARGS",
                    help="run fprlog once per variant with these calibrate arguments instead of "
                    "the default run, e.g. gls='--estimator gls' (repeatable; issue 33)")
    ap.add_argument("--fprlog", dest="fprlog_mode", choices=["run", "reuse", "cached"],
                    default="run", help="run fprlog calibrate always; reuse a result in OUT "
                    "when there is one; or only report cached ones (their commit is listed)")
    ap.add_argument("--from-json", type=Path, default=None, metavar="ROWS.json",
                    help="no flight run: render the results Markdown again from a recorded "
                    "--json file (its header kept, a line saying so added)")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(REPO))
    from fprlog.bench.machine import machine_line

    if args.from_json is not None:
        rec = json.loads(args.from_json.read_text())
        md = args.md or RESULTS
        header = list(rec["header"]) + [
            f"- Markdown rendered again from {os.path.relpath(args.from_json, REPO)} on "
            f"{machine_line()}, scoring code at {fprlog_commit()} (no flight re-run; the figures "
            "are those of the recorded run)"]
        text = render(rec["rows"], header)
        md.write_text(text, encoding="utf-8")
        print(text)
        return 0

    tmp = None
    if args.out is None:
        tmp = tempfile.TemporaryDirectory(prefix="bench_accuracy_")
        args.out = Path(tmp.name)
    args.out.mkdir(parents=True, exist_ok=True)
    flights = quick_flights() if args.quick else full_flights()
    if args.flights is not None:
        flights = flights[:args.flights]
    if not args.quick and not args.no_shared:
        flights += shared_flights()
    if args.select:
        flights = [f for f in flights if re.search(args.select, f.name)]
    md = args.md or (args.out / "bench_accuracy.md" if args.quick else RESULTS)
    command = "python " + " ".join(shlex.quote(a) for a in
                                   [os.path.relpath(__file__, REPO)] + (argv if argv is not None
                                                                        else sys.argv[1:]))
    header = ["# bench_accuracy: fprlog against a plain baseline on seeded flights (issue 17)", "",
              f"- date and machine: {machine_line()}",
              f"- command: `{command}`",
              f"- fprlog at run time: {fprlog_commit()}; `fprlog calibrate LOG --json J --no-ukf -q` "
              "(plus `--no-earth-rotation` on the shared flights, whose README says their generator "
              "has a flat, non-rotating Earth)",
              f"- baseline: benchmarks/baseline_estimator.py sha {_baseline_sha()} (numba RK2 "
              "strapdown, 30 s windows with free initial states, scipy least_squares; flagged = "
              "sigma > 10 % of the MEMS range or |correlation| > 0.999)",
              f"- simulator code sha {sim_code_sha()} (fprlog/sim, simulate_cmd.py; logs are "
              "regenerated when it changes)",
              "- both single-threaded (OMP/OPENBLAS/MKL/NUMBA_NUM_THREADS=1), "
              f"--jobs {args.jobs}; the machine is shared, so CPU s is the comparable time",
              f"- flights: {len(flights)}; shared flights "
              f"{'included' if any(f.engine == 'shared' for f in flights) else 'absent or left out'}"]
    t0 = time.perf_counter()
    rows: list[dict | None] = [None] * len(flights)
    with cf.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        variants = dict(v.split("=", 1) for v in args.variant)
        futs = {pool.submit(run_flight, f, args.out, args.only, args.fprlog_mode, variants): i
                for i, f in enumerate(flights)}
        for fut in cf.as_completed(futs):
            i = futs[fut]
            try:
                rows[i] = fut.result()
            except Exception as exc:          # a harness bug on one flight must not lose the rest
                f = flights[i]
                rows[i] = {"flight": f.name, **asdict(f), "log_kind": f.log_kind,
                           "target": f.is_target, "status": f"harness error: {exc!r}"}
            r = rows[i]
            print(f"[{time.perf_counter() - t0:6.0f} s] {r['flight']}: {r['status']}"
                  + "".join(f"; {e} {r[e]['status']} {r[e].get('wall_s', 0):.0f} s"
                            for e in ("fprlog", "baseline") if e in r), flush=True)
    header.append(f"- total wall time {time.perf_counter() - t0:.0f} s")
    commits = sorted({r["fprlog"]["commit"] for r in rows if r.get("fprlog", {}).get("commit")})
    if commits:
        header.append(f"- fprlog results from: {'; '.join(commits)}")
    text = render(rows, header)
    md.parent.mkdir(parents=True, exist_ok=True)
    md.write_text(text, encoding="utf-8")
    print(text)
    if args.json:
        args.json.write_text(json.dumps({"header": header, "rows": rows}, indent=1, default=str))
    if tmp is not None:
        tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
