"""What levels off bench_scaling's JSBSim gyro-z error (issue 30): the same flight with one
thing changed.

Run: ``python benchmarks/bench_gyro_z_levelling.py [--minutes 15] [--variants LIST]
[--out FILE.md]`` (default ``benchmarks/results/bench_gyro_z_levelling.md``; ``--append``
adds the rows to it, for a second length).

The flight is bench_scaling's: JSBSim c172p, seed 5, 200 Hz DataFlash, light turbulence,
the engine's defaults (:func:`fprlog.sim.jsbsim_engine.simulate_jsbsim_flight`), written
with the simulator's writer and calibrated by ``fprlog calibrate LOG --json J --no-ukf -q``
in a fresh process. Variants:

* ``default``: as bench_scaling flies it;
* ``perfect_attitude``: the logged attitude without the engine's EKF-like error (Gauss-Markov
  0.2 / 0.2 / 1.0 deg, 30 s, plus 0.02 deg white noise; a 1e-6 rad white floor is kept);
* ``yaw_0.3``: that error at 0.3 deg on every axis (what the independent JSBSim flights of
  ``../shared/independent_flights`` write);
* ``attitude_seed_K``: the default error with its own random stream (seed 1000 + K), the
  rest of the flight unchanged: the spread of the error over realisations of the attitude
  error, against the reported sigma;
* ``calm``: no turbulence.

For each: the gyro-bias errors against the truth, their reported 1-sigma and |error|/sigma.
``--frame-check`` instead compares the engine's truth gyro (JSBSim's inertial rates
``velocities/{pi,qi,ri}-rad_sec``) over a flight of ``--minutes`` with what the truth
trajectory implies: the body rate relative to the local-level frame (from the logged truth
attitude, differentiated) plus ``C_bn^T (omega_ie^n + omega_en^n)``, the Earth rate and the
transport rate at the aircraft's position (Titterton & Weston 2004, eq. 3.51); the mean
difference per axis says whether the gyro's frame or Earth-rate terms are off.
The results file records date, commit, machine and load.
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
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

RESULTS = REPO / "benchmarks" / "results" / "bench_gyro_z_levelling.md"
SEED, RATE = 5, 200.0
DEFAULT_VARIANTS = "default,perfect_attitude,yaw_0.3,attitude_seed_1,attitude_seed_2," \
                   "attitude_seed_3,attitude_seed_4"


def variant_kwargs(name: str) -> dict:
    """simulate_jsbsim_flight keywords of a variant."""
    from fprlog.sim.aiding import AttitudeNoise

    if name == "default":
        return {}
    if name == "perfect_attitude":
        return {"attitude_noise": AttitudeNoise(gm_roll_pitch=0.0, gm_yaw=0.0, white=1e-6,
                                                rate_white=0.0)}
    if name == "yaw_0.3":
        return {"attitude_noise": AttitudeNoise(gm_roll_pitch=float(np.radians(0.3)),
                                                gm_yaw=float(np.radians(0.3)))}
    if name == "calm":
        return {"turbulence": "none"}
    if name.startswith("attitude_seed_"):
        k = int(name.rsplit("_", 1)[1])

        class OwnStream(AttitudeNoise):
            def sample(self, rng, time, euler, scale=1.0):
                return super().sample(np.random.default_rng(1000 + k), time, euler, scale)

        return {"attitude_noise": OwnStream()}
    raise SystemExit(f"bench_gyro_z_levelling: unknown variant {name!r}")


def run(name: str, minutes: float, folder: Path) -> dict:
    """Simulate, write, calibrate one variant: errors, sigmas, times."""
    from fprlog.sim.jsbsim_engine import simulate_jsbsim_flight
    from fprlog.sim.writers import write_log

    t0 = time.perf_counter()
    flight = simulate_jsbsim_flight("c172p", seed=SEED, duration_s=minutes * 60.0,
                                    imu_rate=RATE, **variant_kwargs(name))
    path, tpath = write_log(flight, folder / f"{name}.bin")
    t1 = time.perf_counter()
    out = folder / f"{name}.json"
    proc = subprocess.run([sys.executable, "-m", "fprlog", "calibrate", str(path), "--json",
                           str(out), "--no-ukf", "-q"], capture_output=True, text=True,
                          cwd=str(REPO))
    if not out.exists():
        return {"variant": name, "error": (proc.stderr.strip().splitlines() or ["?"])[-1]}
    rep, truth = json.loads(out.read_text()), json.loads(tpath.read_text())["parameters"]
    res = {"variant": name, "sim_s": t1 - t0, "calibrate_s": time.perf_counter() - t1,
           "error": None, "axes": {}}
    for a in "xyz":
        n = f"gyro_bias_{a}"
        p = rep["parameters"][n]
        res["axes"][a] = (p["value"] - truth[n]["value"], p["sigma"])
    return res


def frame_check(minutes: float) -> list[str]:
    """Markdown rows: truth gyro minus the rate the trajectory implies, mean and sd per axis,
    with and without the Earth and transport rates."""
    from fprlog.geodesy import ned2geodetic
    from fprlog.rotations import euler2dcm
    from fprlog.sim.jsbsim_engine import simulate_jsbsim_flight

    fl = simulate_jsbsim_flight("c172p", seed=SEED, duration_s=minutes * 60.0, imu_rate=RATE)
    tr = fl.trajectory
    t, dcm = tr.time, euler2dcm(tr.euler)                     # body -> local NED
    lat, _, h = ned2geodetic(tr.pos_ned[:, 0], tr.pos_ned[:, 1], tr.pos_ned[:, 2], *tr.ref)
    la = np.radians(np.asarray(lat))
    omega, a, e2 = 7.292115e-5, 6378137.0, 6.69437999014e-3
    rn = a / np.sqrt(1 - e2 * np.sin(la) ** 2)
    rm = rn * (1 - e2) / (1 - e2 * np.sin(la) ** 2)
    vn, ve = tr.vel_ned[:, 0], tr.vel_ned[:, 1]
    w_ie = np.column_stack([omega * np.cos(la), np.zeros_like(la), -omega * np.sin(la)])
    w_en = np.column_stack([ve / (rn + h), -vn / (rm + h), -ve * np.tan(la) / (rn + h)])
    skew = np.einsum("kji,kjl->kil", dcm, np.gradient(dcm, t, axis=0))   # C^T dC/dt
    w_nb = np.column_stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]])
    body = lambda w: np.einsum("kji,kj->ki", dcm, w)              # noqa: E731
    inner = slice(5, -5)                                          # the gradient's ends
    out = [f"Truth gyro minus the implied rate, {minutes:g} min, mean (sd) per axis, rad/s "
           f"(latitude {tr.ref[0]:.2f} deg):", "",
           "| implied rate | x | y | z |", "|---|---|---|---|"]
    for label, w in (("w_nb + C^T (w_ie + w_en)", w_nb + body(w_ie + w_en)),
                     ("w_nb + C^T w_ie (no transport rate)", w_nb + body(w_ie)),
                     ("w_nb (no Earth rate)", w_nb)):
        d = (tr.gyro - w)[inner]
        out.append(f"| {label} | " + " | ".join(
            f"{m:+.2e} ({sd:.1e})" for m, sd in zip(d.mean(0), d.std(0))) + " |")
    return out


def rows(results: list[dict], minutes: float) -> list[str]:
    out = []
    for r in results:
        if r["error"]:
            out.append(f"| {minutes:g} | {r['variant']} | failed: {r['error']} | | | |")
            continue
        cells = [f"{e:+.2e} ({s:.1e}, {abs(e) / s:.1f})" for e, s in r["axes"].values()]
        out.append(f"| {minutes:g} | {r['variant']} | " + " | ".join(cells)
                   + f" | {r['sim_s']:.0f} + {r['calibrate_s']:.0f} |")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=15.0)
    ap.add_argument("--variants", default=DEFAULT_VARIANTS)
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--append", action="store_true", help="add the rows to --out")
    ap.add_argument("--frame-check", action="store_true",
                    help="the truth gyro against the trajectory's rates instead of calibrations")
    args = ap.parse_args(argv)
    if args.frame_check:
        cmd = "python benchmarks/bench_gyro_z_levelling.py " + " ".join(
            map(shlex.quote, sys.argv[1:] if argv is None else argv))
        body = ["", f"- {machine_line()}; fprlog {fprlog_commit()}; `{cmd.strip()}`", "",
                *frame_check(args.minutes)]
        old = args.out.read_text().rstrip("\n") + "\n" if args.append and args.out.exists() \
            else "# The JSBSim c172p gyro-z error against what the simulator writes (issue 30)\n"
        args.out.write_text(old + "\n".join(body) + "\n", encoding="utf-8")
        print("\n".join(body))
        return 0
    names = [v.strip() for v in args.variants.split(",") if v.strip()]
    for n in names:
        variant_kwargs(n)                  # unknown names fail before any flight
    results = []
    with tempfile.TemporaryDirectory(prefix="gyro_z_") as tmp:
        for n in names:
            print(f"bench_gyro_z_levelling: {args.minutes:g} min {n} ...", file=sys.stderr,
                  flush=True)
            results.append(run(n, args.minutes, Path(tmp)))
    cmd = "python benchmarks/bench_gyro_z_levelling.py " + " ".join(
        map(shlex.quote, sys.argv[1:] if argv is None else argv))
    block = ["", f"- {machine_line()}; fprlog {fprlog_commit()}; `{cmd.strip()}`", ""]
    if args.append and args.out.exists():
        text = args.out.read_text().rstrip("\n") + "\n" + "\n".join(block + [
            "| minutes | variant | error x (1-sigma, abs/sigma) rad/s | y | z | simulate + "
            "calibrate s |", "|---|---|---|---|---|---|"] + rows(results, args.minutes)) + "\n"
    else:
        text = "\n".join(["# The JSBSim c172p gyro-z error against what the simulator writes "
                          "(issue 30)", "",
                          "bench_scaling's flight (JSBSim c172p, seed 5, 200 Hz .bin, light "
                          "turbulence) with one thing changed; gyro-bias error = estimate - "
                          "truth.", *block,
                          "| minutes | variant | error x (1-sigma, abs/sigma) rad/s | y | z | "
                          "simulate + calibrate s |", "|---|---|---|---|---|---|",
                          *rows(results, args.minutes)]) + "\n"
    args.out.write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
