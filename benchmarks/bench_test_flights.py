"""The errors of the flights the accuracy tests run, recorded: what their bounds are set from.

Run: ``python benchmarks/bench_test_flights.py [--only calibrate,faults,ukf,real,coverage]
[--out FILE.md]`` (default ``benchmarks/results/bench_test_flights.md``).

Issue 30: each accuracy test bounds its errors at no more than twice the figure recorded
here (beside its sigma check), so that a several-fold loss of accuracy fails CI. The flights
are the tests' own, built by the same helpers (``tests/calibrate_cases.py``,
``tests/fault_flights.py``, ``tests/ukf/ukf_flights.py``):

* ``calibrate``: issue 8's acceptance flights (3-minute ``plane`` tlog, ``copter_cal`` and
  ``copter`` .bin), every IMU parameter: estimate - truth, 1-sigma, held or not;
* ``faults``: the 150 s plane flight clean, with GPS glitches and a yaw reset, with a wrong
  yaw reset, and with the IMU faults (clipping, a dropout, a dead IMU), gyro biases;
* ``ukf``: the UKF's synthetic 60 s windows and the simulator's one-minute windows, biases;
* ``real``: the real logs' gyro biases against the onboard EKF and the rest windows (deg/s);
* ``independent``: tests/test_calibrate_independent.py's flights: the two shared flights of
  another generator (flat Earth) and the 150 s JSBSim c172p flight as tlog, .bin and .ulg,
  every IMU parameter;
* ``coverage``: the quick sigma-coverage study of tests/model/test_model_sigma_coverage.py
  (8 flights, 40 IMU replays).

The results file records date, commit, machine and load.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
for p in (REPO, REPO / "benchmarks", REPO / "tests", REPO / "tests" / "ukf"):
    sys.path.insert(0, str(p))

from bench_accuracy import fprlog_commit  # noqa: E402
from fprlog.bench.machine import machine_line  # noqa: E402

RESULTS = REPO / "benchmarks" / "results" / "bench_test_flights.md"
GROUPS = ("calibrate", "faults", "ukf", "real", "independent", "coverage")
GYRO = ("gyro_bias_x", "gyro_bias_y", "gyro_bias_z")


def _rows(flight: str, params: dict, truth: dict, names) -> list[str]:
    """Markdown rows: parameter, estimate - truth, 1-sigma, |error|/sigma, held."""
    out = []
    for n in names:
        p = params[n]
        if not p.get("identifiable", True):
            out.append(f"| {flight} | {n} | held at {p['value']:g} (truth "
                       f"{truth[n]:+.4g}) | - | - | held |")
            continue
        e, s = p["value"] - truth[n], p.get("sigma")
        out.append(f"| {flight} | {n} | {e:+.2e} | {s:.2e} | {abs(e) / s:.2f} | |"
                   if s else f"| {flight} | {n} | {e:+.2e} | - | - | |")
    return out


HEAD = ["| flight | parameter | error | 1-sigma | abs(error)/sigma | held |",
        "|---|---|---|---|---|---|"]


def calibrate_group() -> list[str]:
    from calibrate_cases import simulated_log
    from fprlog.calibrate import CalibrationOptions, calibrate
    from fprlog.model.parameters import IMU_PARAMS

    out = ["## Issue 8's acceptance flights (tests/test_calibrate.py)", "",
           "`calibrate(LOG, CalibrationOptions(ukf=False))` (the UKF does not change the "
           "estimates).", "", *HEAD]
    notes = []
    for name in ("plane", "copter_cal", "copter"):
        path, truth = simulated_log(name)
        rep = calibrate(str(path), CalibrationOptions(ukf=False)).report
        t = {k: v["value"] for k, v in truth["parameters"].items()}
        out += _rows(name, rep["parameters"], t, IMU_PARAMS)
        air, pitot = rep.get("air_data") or {}, (truth.get("air_data") or {}).get("pitot")
        ratio = ((air.get("airspeed") or {}).get("ratio") or {})
        if pitot and ratio.get("estimate") is not None:
            tw = truth["air_data"]["wind_ned_mps"]
            w = air["wind"]
            werr = math.hypot(w["wind_n"]["value"] - tw[0], w["wind_e"]["value"] - tw[1])
            notes.append(f"- {name}: {ratio['parameter']} error "
                         f"{100 * (ratio['estimate'] / pitot['ratio_true'] - 1):+.2f} % "
                         f"(1-sigma {100 * ratio['sigma'] / pitot['ratio_true']:.2f} %), "
                         f"wind error {werr:.2f} m/s against the steady wind")
    return out + (["", *notes] if notes else [])


def faults_group() -> list[str]:
    from fault_flights import gps_and_yaw_faults, imu_faults, plane_150s, wrong_reset
    from fprlog.calibrate import CalibrationOptions, calibrate_log

    opts = CalibrationOptions(ukf=False)
    f = plane_150s()
    truth = {k: v["value"] for k, v in f.truth["parameters"].items()}
    runs = {"clean": f.log, "GPS glitches + yaw reset": gps_and_yaw_faults(f),
            "wrong yaw reset": wrong_reset(plane_150s())}
    runs.update({f"IMU faults: {k}": v for k, v in imu_faults(plane_150s()).items()})
    out = ["## The 150 s plane flight with faults (tests/test_calibrate_faults*.py)", "",
           "Gyro biases, default options; the clean flight's values beside (difference).", "",
           "| flight | parameter | error | 1-sigma | abs(error)/sigma | minus clean |",
           "|---|---|---|---|---|---|"]
    clean = None
    for name, log in runs.items():
        rep = calibrate_log(log, opts).report
        if clean is None:
            clean = rep
        for n in GYRO:
            p = rep["parameters"][n]
            e = p["value"] - truth[n]
            d = p["value"] - clean["parameters"][n]["value"]
            out.append(f"| {name} | {n} | {e:+.2e} | {p['sigma']:.2e} | "
                       f"{abs(e) / p['sigma']:.2f} | {d:+.2e} |")
    return out


def ukf_group() -> list[str]:
    from ukf_flights import SIM_MINUTES, WINDOWS, sim_minute, window
    from fprlog.ukf import DEFAULT_PARAMS, run_ukf

    biases = tuple(p for p in DEFAULT_PARAMS if "_bias_" in p)
    out = ["## The UKF's windows (tests/ukf/test_ukf_flights.py, test_ukf_simulated.py)", "",
           "Synthetic 60 s windows, six biases estimated; the simulator's one-minute windows, "
           "all twelve parameters.", "", *HEAD]
    for name in WINDOWS:
        prepared, truth, segs = window(name)
        r = run_ukf(prepared, segments=segs, params=biases)
        out += _rows(f"synthetic {name}", r.parameters, truth, biases)
    held = []
    for name in SIM_MINUTES:
        prepared, truth, segs = sim_minute(name)
        r = run_ukf(prepared, segments=segs)
        out += _rows(f"simulator {name}", r.parameters, truth, biases)
        held.append(f"- simulator {name}: held (not identifiable) "
                    + (", ".join(n for n, p in r.parameters.items() if not p["identifiable"])
                       or "none"))
    return out + ["", *held]


def real_group() -> list[str]:
    from calibrate_cases import real_calibration
    from conftest import REAL_LOGS

    out = ["## Real logs (tests/test_calibrate.py, test_calibrate_rest.py)", "",
           "Gyro biases, deg/s, default options: the reported estimate minus the onboard EKF's; "
           "where there is a rest window, the reported estimate and the flight's own one minus "
           "the rest reading.", "",
           "| log | axis | fprlog - onboard | fprlog - rest | flight alone - rest |",
           "|---|---|---|---|---|"]
    for name in ("uob_2023-07-06_10-12-18.bin", "dkla_log171.bin",
                 "auterion_corrupt_unregistered_msg_id.ulg"):
        path = REAL_LOGS / name
        if not path.is_file():
            out.append(f"| {name} | - | absent from {REAL_LOGS} | | |")
            continue
        rep = real_calibration(str(path)).report
        onb = rep["onboard"]["parameters"]
        rest = (rep.get("references") or {}).get("rest")
        for n in GYRO:
            v = rep["parameters"][n]["value"]
            cells = [f"{math.degrees(v - onb[n]['value']):+.4f}"]
            if rest:
                r = rest["parameters"][n]["value"]
                cells += [f"{math.degrees(v - r):+.4f}",
                          f"{math.degrees(rest['flight_only'][n]['value'] - r):+.4f}"]
            else:
                cells += ["-", "-"]
            out.append(f"| {name} | {n[-1]} | " + " | ".join(cells) + " |")
    return out


def independent_group() -> list[str]:
    from test_calibrate_independent import _errors, _independent, _jsbsim_calibration

    from fprlog.model.parameters import IMU_PARAMS

    out = ["## Flights fprlog's simulator did not make (tests/test_calibrate_independent.py)",
           "", "`calibrate(LOG, CalibrationOptions(ukf=False))`; the shared flights with "
           "`earth_rotation=False`.", "", *HEAD]
    runs = [(n, lambda n=n: _independent(n)) for n in ("fixedwing_raw50",
                                                        "multirotor_highres100")]
    runs += [(f"jsbsim c172p 150 s {fmt}", lambda fmt=fmt: _jsbsim_calibration(fmt))
             for fmt in ("tlog", "bin", "ulg")]
    for name, fn in runs:
        cal, truth = fn()
        err = _errors(cal, truth)
        for n in IMU_PARAMS:
            e, sg, ok = err[n]
            out.append(f"| {name} | {n} | held | - | - | held |" if not ok else
                       f"| {name} | {n} | {e:+.2e} | {sg:.2e} | {abs(e) / sg:.2f} | |")
    return out


def coverage_group() -> list[str]:
    import numpy as np

    from fprlog.sim.simdata import ACCEL_BIASES, GYRO_BIASES, sigma_trial

    z = [sigma_trial("m3", 1000 + k, n_segments=2, names=GYRO_BIASES + ACCEL_BIASES,
                     replays=40) for k in range(8)]
    out = ["## The quick sigma-coverage study (tests/model/test_model_sigma_coverage.py)", "",
           "8 own-simulator flights (seeds 1000-1007), 40 IMU replays: |error| / sigma.", "",
           "| sigmas | gyro biases within 2 sigma | accel biases within 2 sigma | median gyro "
           "abs(z) |", "|---|---|---|---|"]
    for key in ("z_colored", "z_residual", "z_white"):
        a = np.abs([o[key] for o in z])
        out.append(f"| {key} | {int(np.sum(a[:, :3] <= 2))} of {a[:, :3].size} | "
                   f"{int(np.sum(a[:, 3:] <= 2))} of {a[:, 3:].size} | "
                   f"{np.median(a[:, :3]):.2f} |")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default=",".join(GROUPS), help="comma-separated: " + ", ".join(GROUPS))
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    groups = [g.strip() for g in args.only.split(",") if g.strip()]
    bad = [g for g in groups if g not in GROUPS]
    if bad:
        print(f"bench_test_flights: unknown group {bad[0]!r}", file=sys.stderr)
        return 2
    run_line = (f"- {machine_line()}; fprlog {fprlog_commit()}; `python "
                f"benchmarks/bench_test_flights.py"
                + (f" --only {','.join(groups)}" if groups != list(GROUPS) else "") + "`")
    fns = {"calibrate": calibrate_group, "faults": faults_group, "ukf": ukf_group,
           "real": real_group, "independent": independent_group,
           "coverage": coverage_group}
    blocks = sections(args.out.read_text()) if args.out.exists() else {}
    for g in groups:
        t0 = time.perf_counter()
        print(f"bench_test_flights: {g} ...", file=sys.stderr, flush=True)
        body = fns[g]()
        blocks[g] = [f"<!-- group: {g} -->", body[0], "", run_line, *body[1:], "",
                     f"({g}: {time.perf_counter() - t0:.0f} s)", f"<!-- end: {g} -->"]
    lines = ["# The accuracy tests' flights: errors against the truth", "",
             "Each section names the run that wrote it (`--only` re-runs some and keeps "
             "the others)."]
    for g in GROUPS:
        if g in blocks:
            lines += ["", *blocks[g]]
    text = "\n".join(lines) + "\n"
    args.out.write_text(text, encoding="utf-8")
    print(text)
    return 0


def sections(text: str) -> dict[str, list[str]]:
    """The group blocks of a results file written by :func:`main` (pure): name -> lines,
    markers included; a file without markers has none."""
    out, cur = {}, None
    for ln in text.splitlines():
        if ln.startswith("<!-- group: "):
            cur = ln[len("<!-- group: "):-len(" -->")]
            out[cur] = []
        if cur is not None:
            out[cur].append(ln)
        if ln.startswith("<!-- end: "):
            cur = None
    return out


if __name__ == "__main__":
    sys.exit(main())
