"""Are the reported sigmas honest? Coverage of 2-sigma intervals over simulated flights.

Run: ``python benchmarks/bench_sigma_coverage.py [--flights 50] [--profile m3]
[--segments 2] [--rate 50] [--replays 100] [--only imu|attitude|gps|white]
[--models prior,gm,walk] [--shared] [--shared-pattern GLOB] [--calibrate-args ARGS]
[--quick] [--json FILE] [--out FILE.md]``. Each flight has random MEMS-range sensor errors, MEMS IMU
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

Noise the estimator did not assume (issue 30): ``--models prior,gm,walk`` runs the flights
under each error model of the attitude estimate and the GPS wander, drawn per flight
independently of the error model's priors (0.2 / 0.2 / 1.0 deg, 30 s; the GPS wander's
1 / 1.5 m, 120 s) and left unknown to it:

* ``prior``: the simulator's defaults, which are the priors (the circular case);
* ``gm``: Gauss-Markov, each axis' level the default times a factor drawn log-uniformly in
  0.3-3, one time constant drawn log-uniformly in 10-100 s (attitude and GPS each);
* ``walk``: a random walk instead (starting at N(0, level^2), growing by ``level`` every
  ``tau`` seconds), levels and time constants drawn as for ``gm``.

``--shared`` adds the JSBSim flights of ``../shared/independent_flights`` (another hand's
generator: 0.3 deg Gauss-Markov attitude error on every axis, random-walk GPS wander),
calibrated by ``fprlog calibrate --json`` and scored on the parameters it reports
identifiable. Coverage is reported per parameter class (all 12 IMU parameters are
fitted) and per error model. ``--quick`` (8 flights per model, 40 IMU replays, the shared
flights) is the CI-sized run; ``--json`` writes the per-flight z values.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import shlex
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

from fprlog.bench.machine import cpu_name, machine_line  # noqa: E402
from fprlog.sim.aiding import AttitudeNoise, GpsNoise, gauss_markov  # noqa: E402

SHARED = Path(os.environ.get("FPRLOG_SHARED", REPO.parent / "shared")) / "independent_flights"
CLASSES = ("gyro_bias", "gyro_gain", "accel_bias", "accel_gain")
MODELS = ("prior", "gm", "walk")
#: the ranges the drawn error processes come from (issue 30): level factor, time constant (s)
LEVEL_FACTOR = (0.3, 3.0)
TAU_S = (10.0, 100.0)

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


def random_walk(rng: np.random.Generator, time: np.ndarray, level: np.ndarray,
                tau: float) -> np.ndarray:
    """A random walk (n, len(level)) at ``time`` (s): N(0, level^2) at the start, then
    independent increments of variance ``level^2 dt / tau`` (it grows by ``level`` in rms
    every ``tau`` seconds)."""
    level = np.asarray(level, dtype=np.float64)
    n = time.shape[0]
    w = rng.standard_normal((n, level.size))
    if n == 0:
        return w
    steps = np.sqrt(np.diff(time) / tau)[:, None] * w[1:]
    return np.vstack([w[:1], w[:1] + np.cumsum(steps, axis=0)]) * level


@dataclass
class DrawnAttitudeNoise(AttitudeNoise):
    """The attitude error with its own level per axis (rad) and kind: ``gm`` (Gauss-Markov,
    time constant ``tau``) or ``walk`` (:func:`random_walk`), plus the white noise."""

    level: tuple = (0.0, 0.0, 0.0)
    kind: str = "gm"

    def sample(self, rng, time, euler, scale=1.0):
        lv = np.asarray(self.level)
        slow = (gauss_markov(rng, time, lv, self.tau) if self.kind == "gm"
                else random_walk(rng, time, lv, self.tau))
        e = euler + scale * (slow + self.white * rng.standard_normal(euler.shape))
        e[:, 2] = (e[:, 2] + np.pi) % (2 * np.pi) - np.pi
        return e


@dataclass
class DrawnGpsNoise(GpsNoise):
    """GPS with the wander a Gauss-Markov (``gm``) or a random walk (``walk``) of level
    ``wander_h`` / ``wander_v`` (m) and time constant ``wander_tau`` (s)."""

    kind: str = "gm"

    def accuracy(self, scale: float = 1.0) -> tuple[float, float, float]:
        """What the receiver reports: the default model's accuracy, whatever the wander (the
        estimator is not told the drawn level)."""
        return GpsNoise().accuracy(scale)

    def sample(self, rng, time, pos, vel, scale=1.0):
        if self.kind == "gm":
            return super().sample(rng, time, pos, vel, scale)
        white = GpsNoise(pos_white_h=self.pos_white_h, pos_white_v=self.pos_white_v,
                         wander_h=0.0, wander_v=0.0, vel_white_h=self.vel_white_h,
                         vel_white_v=self.vel_white_v, latency=self.latency)
        p, v = white.sample(rng, time, pos, vel, scale)
        lv = np.array([self.wander_h, self.wander_h, self.wander_v])
        return p + scale * random_walk(rng, time, lv, self.wander_tau), v


def _log_uniform(rng: np.random.Generator, lo: float, hi: float, size=None):
    return np.exp(rng.uniform(math.log(lo), math.log(hi), size))


def drawn_noise(model: str, seed: int) -> dict:
    """simulate_flight keywords (``attitude_noise``, ``gps``) of error model ``model`` for
    the flight of ``seed``, drawn from their own stream (not the flight's): the levels are
    the defaults times log-uniform factors in :data:`LEVEL_FACTOR`, the time constants
    log-uniform in :data:`TAU_S`. ``prior``: the defaults (no keywords)."""
    if model == "prior":
        return {}
    if model not in MODELS:
        raise SystemExit(f"--models: unknown error model {model!r} (known: {', '.join(MODELS)})")
    rng = np.random.default_rng([seed, 30])
    a, g = AttitudeNoise(), GpsNoise()
    att = np.array([a.gm_roll_pitch, a.gm_roll_pitch, a.gm_yaw]) * _log_uniform(
        rng, *LEVEL_FACTOR, 3)
    fh, fv = _log_uniform(rng, *LEVEL_FACTOR, 2)
    tau_att, tau_gps = _log_uniform(rng, *TAU_S, 2)
    return {"attitude_noise": DrawnAttitudeNoise(
                gm_roll_pitch=float(att[0]), gm_yaw=float(att[2]), tau=float(tau_att),
                level=tuple(float(v) for v in att), kind=model),
            "gps": DrawnGpsNoise(wander_h=float(g.wander_h * fh), wander_v=float(g.wander_v * fv),
                                 wander_tau=float(tau_gps), kind=model)}


def class_coverage(z: np.ndarray, names) -> dict[str, dict]:
    """Per parameter class: n, share of finite |z| <= 2, median |z| (pure)."""
    z = np.abs(np.asarray(z, dtype=np.float64))
    out = {}
    for c in CLASSES:
        cols = [i for i, n in enumerate(names) if n.startswith(c)]
        v = z[..., cols].ravel() if cols else np.zeros(0)
        v = v[np.isfinite(v)]
        out[c] = {"n": int(v.size), "coverage": float(np.mean(v <= 2)) if v.size else math.nan,
                  "median": float(np.median(v)) if v.size else math.nan}
    return out


def shared_z(log: Path, extra: tuple[str, ...] = ()) -> dict:
    """One shared flight through ``fprlog calibrate --json --no-ukf``: (estimate - truth) /
    sigma per parameter reported identifiable, NaN for a held one. A generator whose truth
    names JSBSim flies a rotating Earth; the others a flat, non-rotating one (their
    README), calibrated with ``--no-earth-rotation``."""
    t = json.loads(log.with_name(log.stem + ".truth.json").read_text())
    flat = "jsbsim" not in str(t.get("generator", "")).lower()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "r.json"
        cmd = [sys.executable, "-m", "fprlog", "calibrate", str(log), "--json", str(out),
               "--no-ukf", "-q", *extra] + (["--no-earth-rotation"] if flat else [])
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=str(REPO))
        if not out.exists():
            return {"flight": log.stem, "error": (proc.stderr.strip().splitlines() or ["?"])[-1]}
        rep = json.loads(out.read_text())
    from fprlog.model.parameters import IMU_PARAMS

    z = []
    for n in IMU_PARAMS:
        c, a = n.rsplit("_", 1)
        p = rep["parameters"][n]
        true = float(t[c]["xyz".index(a)])
        z.append((p["value"] - true) / p["sigma"] if p["identifiable"] and p["sigma"] else math.nan)
    return {"flight": log.stem, "z": z, "names": list(IMU_PARAMS), "earth": not flat}


def _class_cells(cc: dict) -> str:
    return " | ".join("-" if not cc[c]["n"] else
                      f"{cc[c]['coverage']:.0%} of {cc[c]['n']} ({cc[c]['median']:.2f})"
                      for c in CLASSES)


def _row(label: str, z: np.ndarray) -> str:
    gyro, acc = z[:, :3], z[:, 3:]
    axes = " / ".join(f"{np.mean(gyro[:, j] <= 2):.0%}" for j in range(3))
    return (f"| {label} | {np.mean(gyro <= 2):.1%} | {axes} | {np.median(gyro):.2f} "
            f"| {np.mean(acc <= 2):.1%} | {np.median(acc):.2f} |")


def independence(args) -> str:
    """The coverage study on error processes the estimator did not assume (``--models``,
    ``--shared``, ``--quick``): the Markdown results."""
    from bench_accuracy import fprlog_commit
    from fprlog.model.parameters import IMU_PARAMS
    from fprlog.sim.simdata import sigma_trial

    models = [m.strip() for m in (args.models or ",".join(MODELS)).split(",") if m.strip()]
    flights = args.flights if args.flights is not None else (8 if args.quick else 50)
    replays = args.replays if args.replays is not None else (40 if args.quick else None)
    t0 = time.perf_counter()
    rows, record = [], {"own": {}, "shared": []}
    for model in models if flights else ():
        zs, drawn = [], []
        for k in range(flights):
            seed = args.seed0 + k
            kw = drawn_noise(model, seed)
            out = sigma_trial(args.profile, seed, n_segments=args.segments, imu_rate=args.rate,
                              names=IMU_PARAMS, replays=replays, **kw)
            zs.append(out["z_colored"])
            drawn.append({k2: v.as_dict() for k2, v in kw.items()})
        z = np.array(zs)
        record["own"][model] = {"z": z.tolist(), "drawn": drawn}
        rows.append((f"own simulator {args.profile}, {model}", flights,
                     class_coverage(z, IMU_PARAMS)))
        print(f"bench_sigma_coverage: {model} done ({time.perf_counter() - t0:.0f} s)",
              file=sys.stderr, flush=True)
    if args.shared or args.quick:
        pattern = args.shared_pattern or ("jsbsim_*.tlog" if args.quick else "*.tlog")
        extra = tuple(args.calibrate_args.split())
        runs = [shared_z(p, extra) for p in sorted(SHARED.glob(pattern))
                if p.with_name(p.stem + ".truth.json").is_file()]
        record["shared"] = runs
        for r in runs:
            if "error" in r:
                rows.append((f"shared {r['flight']}: {r['error']}", 1, None))
            else:
                rows.append((f"shared {r['flight']} ({'rotating' if r['earth'] else 'flat'} "
                             "Earth; identifiable only"
                             + (f"; `{args.calibrate_args}`" if extra else "") + ")", 1,
                             class_coverage(np.array([r["z"]]), r["names"])))
        ok = [r for r in runs if "error" not in r]
        if len(ok) > 1:
            rows.append(("shared, all", len(ok), class_coverage(
                np.array([r["z"] for r in ok]), IMU_PARAMS)))
    elapsed = time.perf_counter() - t0
    cmd = "python benchmarks/bench_sigma_coverage.py " + " ".join(map(shlex.quote, sys.argv[1:]))
    lines = [f"# Sigma coverage on noise the estimator did not assume{' (QUICK)' if args.quick else ''}",
             "", f"- {machine_line()}; fprlog {fprlog_commit()}", f"- command: `{cmd.strip()}`",
             (f"- own simulator: profile {args.profile}, {args.segments} segment(s), IMU "
              f"{args.rate:g} Hz, seeds {args.seed0}-{args.seed0 + flights - 1}, "
              f"{replays or 'default'} IMU replays, all 12 IMU parameters fitted; the error "
              "model keeps its default priors (attitude 0.2 / 0.2 / 1.0 deg, 30 s; GPS wander "
              "1 / 1.5 m, 120 s) and estimates the levels from the residuals" if flights
              else "- own simulator: no flights (--flights 0)"),
             f"- error models: prior = the simulator's defaults (the priors); gm = Gauss-Markov "
             f"with levels x{LEVEL_FACTOR[0]:g}-{LEVEL_FACTOR[1]:g} the defaults per axis and "
             f"tau {TAU_S[0]:g}-{TAU_S[1]:g} s (log-uniform, per flight); walk = random walks "
             "of the same drawn levels and time constants (attitude and GPS wander)",
             f"- {elapsed:.0f} s", "",
             "Share of |estimate - truth| <= 2 reported sigmas, n, and (median |z|); honest "
             "Gaussian sigmas: 95 %, 0.67.", "",
             "| flights | n | " + " | ".join(c.replace("_", " ") for c in CLASSES) + " |",
             "|---|---|" + "---|" * len(CLASSES)]
    for label, n, cc in rows:
        lines.append(f"| {label} | {n} | " + (_class_cells(cc) if cc else " | ".join(
            "-" for _ in CLASSES)) + " |")
    if args.json:
        Path(args.json).write_text(json.dumps(record, default=float))
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flights", type=int, default=None, help="50; --quick: 8")
    ap.add_argument("--profile", default="m3")
    ap.add_argument("--segments", type=int, default=2)
    ap.add_argument("--rate", type=float, default=50.0)
    ap.add_argument("--seed0", type=int, default=1000)
    ap.add_argument("--replays", type=int, default=None, help="IMU noise replays per flight")
    ap.add_argument("--only", default=None, help="keep one noise source: imu, attitude, gps, white")
    ap.add_argument("--out", default=None, help="also write the table to this markdown file")
    ap.add_argument("--models", default=None,
                    help="error models of the attitude and GPS wander: " + ",".join(MODELS))
    ap.add_argument("--shared", action="store_true",
                    help="add the shared independent flights (fprlog calibrate on each)")
    ap.add_argument("--quick", action="store_true",
                    help="every model, 8 flights each, 40 replays, the shared JSBSim flights")
    ap.add_argument("--json", default=None, help="per-flight z values (with --models)")
    ap.add_argument("--shared-pattern", default=None,
                    help="which shared flights [*.tlog; --quick: jsbsim_*.tlog]")
    ap.add_argument("--calibrate-args", default="",
                    help="extra fprlog calibrate arguments for the shared flights (a diagnosis: "
                    "e.g. '--outputs position,velocity')")
    args = ap.parse_args()
    if args.models or args.shared or args.quick:
        text = independence(args)
        print(text)
        if args.out:
            Path(args.out).write_text(text + "\n")
        return
    args.flights = 50 if args.flights is None else args.flights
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
