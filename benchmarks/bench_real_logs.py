"""The real-log scoreboard: fprlog's gyro biases beside the UKF, the onboard EKF and the rest windows.

Run: ``python benchmarks/bench_real_logs.py [DIR] [--out FILE.md] [--json FILE]``

For every log in DIR (default ``../shared/real_logs``: ``*.tlog``, ``*.bin``, ``*.log``,
``*.ulg``) this runs ``python -m fprlog calibrate LOG --json TMP -q`` in a fresh process
(what a user runs) and prints, per log and gyro axis (deg/s):

* ``fprlog``: the reported estimate (with the rest windows in the fit, the default);
* ``flight``: the flight's own estimate before the rest windows' update
  (``references.rest.flight_only``), the independent check of the rest reading;
* ``UKF``, ``onboard`` (the autopilot's EKF over the used segments) and ``rest`` (the
  windows' mean gyro minus the Earth rate, :mod:`fprlog.rest`);
* the differences from ``rest``.

A log the tool refuses (exit 3: too slow an IMU, no GPS fix, too short) gets its one-line
reason; an unreadable one (exit 2) too.

Target (issue 18), for every log with a rest window of at least 15 s and at least 30 s
of flight used, checked on ``flight``, the estimate that holds no rest information (issue 30:
the reported estimate has the rest windows in it as measurements, so its agreement with the
rest reading is no check): on every gyro axis ``|flight - rest| <= max(0.05 deg/s, 2 sigma)``,
with sigma the combined 1-sigma of the flight's estimate and the rest reading, and
``|flight - rest| <= |onboard - rest|``. ``fprlog - rest`` is printed as the result beside it
(near zero by construction where the rest windows are in the fit).

Air data (issue 22): every log with an airspeed sensor (a fixed wing's or VTOL's: the reader
finds an airspeed stream) gets a row: the ratio parameter the log is configured with
(ArduPilot ``ARSPD_RATIO``, PX4 ``ASPD_SCALE_1`` / older ``ASPD_SCALE``, from the log's
parameters as fprlog's reader gives them), fprlog's estimate with its 1-sigma (the air density's
error included), the autopilot's own in-flight estimate where logged (MAVLink
``AIRSPEED_AUTOCAL.ratio``, PX4 ``airspeed_wind.tas_scale``), and the fitted wind beside the
autopilot's (its median over the used segments; over the whole log when the calibration
refused the log, whose row then gives the refusal's reason), and the plain GPS wind triangle's
ratio and wind (``air_data.airspeed.baseline``, :mod:`fprlog.wind_triangle`: no IMU, so a
refused log whose IMU is too slow still gets it, over its whole flight).

Compass (issue 31): every compass fprlog calibrated (the ``magnetometer`` block; a refused
log has none, the fit needs the reconstruction) gets a row: the reference field (WMM, its
date), the field intensity as logged (with the calibration in effect) and after fprlog's
correction, mean and spread (standard deviation over the samples, mGauss), beside the
spread after the sphere fit, the bounded ellipsoid fit and the linear fit with the logged
attitude. Targets: the spread after fprlog's correction below the sphere fit's, and its
mean within 2 % of the WMM intensity.

The results file records date, machine and load.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

from bench_accuracy import fprlog_commit  # noqa: E402
from fprlog.bench.machine import machine_line  # noqa: E402

REAL_LOGS = Path(os.environ.get("FPRLOG_REAL_LOGS", REPO.parent / "shared" / "real_logs"))
SUFFIXES = (".tlog", ".bin", ".log", ".ulg")
AXES = ("gyro_bias_x", "gyro_bias_y", "gyro_bias_z")
#: the issue's limits: a rest window this long (s) and this much flight (s) make a log count
MIN_REST_S = 15.0
MIN_FLIGHT_S = 30.0
#: |fprlog - rest| passes below this (deg/s) whatever the sigmas
ABS_LIMIT_DEG_S = 0.05
#: the compass's corrected intensity within this fraction of the WMM's
COMPASS_MEAN_TOL = 0.02


def calibrate(log: Path, extra: list[str]) -> dict:
    """One ``fprlog calibrate`` process: exit code, wall time, the JSON or the error line."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "result.json"
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "fprlog", "calibrate", str(log), "--json",
                               str(out), "-q", *extra], capture_output=True, text=True,
                              cwd=str(REPO), stdin=subprocess.DEVNULL)
        wall = time.perf_counter() - t0
        report = json.loads(out.read_text()) if proc.returncode in (0, 4) and out.exists() \
            else None
    err = (proc.stderr.strip().splitlines() or [""])[-1]
    return {"log": log.name, "path": str(log), "exit": proc.returncode, "wall_s": wall,
            "report": report, "error": err if report is None else ""}


def rest_only(path: str) -> str:
    """The rest windows of a log the calibration refused (the reference needs no fast IMU)."""
    from fprlog.errors import FprlogError
    from fprlog.io import read_log
    from fprlog.rest import rest_reference

    try:
        ref = rest_reference(read_log(path))
    except FprlogError as exc:
        return f"unreadable ({exc})"
    if ref is None:
        return "none found"
    return ", ".join(f"{w.t_start:.0f}-{w.t_end:.0f} s (gyro bias " + "/".join(
        f"{math.degrees(v):+.3f}" for v in w.gyro_bias) + " deg/s)" for w in ref.windows)


def log_air(path: str) -> dict | None:
    """What the log itself says about its airspeed sensor, read with fprlog's reader: vehicle,
    autopilot, the airspeed stream's source and kind, the configured ratio parameter, the
    autopilot's own ratio estimate and wind (medians over the log) and the plain wind
    triangle over the whole flight (``baseline``, None where it cannot run); None without an
    airspeed sensor or when the log cannot be read."""
    import numpy as np

    from fprlog.calibrate.air_data import AIR_DATA_PARAMS, PX4_SCALE_NAMES, baseline_block
    from fprlog.errors import FprlogError
    from fprlog.io import read_log
    from fprlog.prepare import prepare

    try:
        flog = read_log(path)
    except FprlogError:
        return None
    if flog.airspeed is None or len(flog.airspeed) == 0:
        return None
    autopilot = "px4" if flog.format == "ulog" else "ardupilot"
    names = PX4_SCALE_NAMES if autopilot == "px4" else (AIR_DATA_PARAMS["ardupilot"],)
    name = next((n for n in names if n in flog.params), names[0])
    out = {"vehicle": flog.meta.get("vehicle_type"), "autopilot": autopilot,
           "source": flog.airspeed.source, "kind": flog.airspeed.notes.get("airspeed_kind"),
           "parameter": name, "configured": flog.params.get(name), "onboard": None,
           "onboard_wind": None, "baseline": None}
    try:
        out["baseline"] = baseline_block(prepare(flog), None, autopilot, flog.params)
    except FprlogError:
        pass

    def median(stream, col):
        x = np.asarray(stream[col], float) if col in stream else np.zeros(0)
        x = x[np.isfinite(x)]
        return float(np.median(x)) if x.size else None

    est = flog.extra.get("onboard_airspeed_scale")
    if est is not None and len(est):
        col = "ratio" if "ratio" in est else "tas_scale"
        v = median(est, col)
        if v is not None:
            out["onboard"] = {"value": v, "what": col, "source": est.source,
                              "enabled": est.notes.get("autocal_enabled")}
    w = flog.extra.get("onboard_wind")
    if w is not None and len(w):
        n, e = median(w, "wind_n"), median(w, "wind_e")
        if n is not None and e is not None:
            out["onboard_wind"] = {"wind_n": n, "wind_e": e, "source": w.source}
    return out


def air_row(report: dict | None, air: dict | None, error: str = "") -> dict | None:
    """A log's air-data row (pure): the configured ratio parameter, fprlog's estimate and
    1-sigma (or why there is none), the autopilot's estimate, the wind beside the autopilot's.
    ``air`` is :func:`log_air`'s (None: no airspeed sensor, no row); ``report`` the
    calibration's JSON, None when it refused the log (``error`` its reason)."""
    if air is None:
        return None
    row = {"parameter": air["parameter"], "configured": air["configured"],
           "kind": air["kind"], "source": air["source"], "vehicle": air["vehicle"],
           "estimate": None, "sigma": None, "onboard": air["onboard"], "wind": None,
           "onboard_wind": air["onboard_wind"], "over": "log", "note": "",
           "baseline": air.get("baseline"), "baseline_over": "flight"}
    if report is None:
        # the error line is "fprlog: error: PATH: reason"
        why = error.split(": ", 3)[-1] if error.startswith("fprlog: error: ") else error
        row["note"] = f"refused: {why}" if why else "refused"
        return row
    block = report.get("air_data") or {}
    asp = block.get("airspeed") or {}
    if asp.get("baseline"):
        row["baseline"], row["baseline_over"] = asp["baseline"], "used segments"
    r = asp.get("ratio")
    if r:
        row["parameter"] = r["parameter"]
        row["configured"] = r.get("logged", row["configured"])
        row["estimate"], row["sigma"] = r.get("estimate"), r.get("sigma_with_density")
        if r.get("estimate") is None:
            row["note"] = f"not identifiable: {r.get('reason')}"
        if r.get("onboard"):
            row["onboard"] = {**r["onboard"], "enabled": (air["onboard"] or {}).get("enabled")}
    elif asp:
        row["note"] = asp.get("note") or "no ratio parameter"
    else:
        row["note"] = "airspeed not in the fit"
    w = block.get("wind")
    if w:
        row["wind"] = {k: {"value": w[k]["value"], "sigma": w[k].get("sigma")}
                       for k in ("wind_n", "wind_e")}
        if w.get("onboard"):
            row["onboard_wind"] = w["onboard"]
        row["over"] = "used segments"
    return row


def air_table(scores: list[dict]) -> list[str]:
    """The Markdown air-data rows, one per log with an airspeed sensor."""
    rows = [(s["log"], s["air"]) for s in scores if s.get("air")]
    if not rows:
        return ["No log has an airspeed sensor."]
    out = ["| log | sensor | parameter | configured | fprlog ± 1σ | autopilot's estimate "
           "| wind N, E (m/s) | autopilot's wind N, E | wind triangle: ratio ± 1σ; wind N, E "
           "| note |", "|---|---|---|---|---|---|---|---|---|---|"]
    for name, a in rows:
        est = "-" if a["estimate"] is None else (
            f"{a['estimate']:.4g}" + ("" if a["sigma"] is None else f" ± {a['sigma']:.2g}"))
        o = a["onboard"]
        onb = "-" if not o else f"{o['value']:.4g} ({o['source']}" + (
            ", autocal off)" if o.get("enabled") is False else ")")
        w = a["wind"]
        wind = "-" if not w else ", ".join(
            f"{w[k]['value']:+.2f}" + ("" if w[k]["sigma"] is None else f" ± {w[k]['sigma']:.2f}")
            for k in ("wind_n", "wind_e"))
        ow = a["onboard_wind"]
        owind = "-" if not ow else (f"{ow['wind_n']:+.2f}, {ow['wind_e']:+.2f} ({ow['source']}, "
                                    f"median over the {a['over']})")
        conf = "-" if a["configured"] is None else f"{a['configured']:.4g}"
        b = a.get("baseline") or {}
        br = b.get("ratio") or {}
        tri = "-" if not b else (
            ("not determined" if br.get("estimate") is None else
             f"{br['estimate']:.4g}" + ("" if br.get("sigma_with_density") is None else
                                        f" ± {br['sigma_with_density']:.2g}"))
            + f"; {b['wind_n']:+.2f}, {b['wind_e']:+.2f} (over the {a['baseline_over']}, "
            f"{b.get('heading_change_deg', 0):.0f} deg of turns)")
        out.append(f"| {name} | {a['source']} ({a['kind']}) | {a['parameter']} | {conf} | {est} "
                   f"| {onb} | {wind} | {owind} | {tri} | {a['note'].replace('|', '/')} |")
    return out


def _deg(v) -> float | None:
    return None if v is None else math.degrees(float(v))


def score(run: dict) -> dict:
    """Per axis values, differences from rest and the target's verdict for one log."""
    r = run["report"]
    out = {"log": run["log"], "exit": run["exit"], "wall_s": run["wall_s"],
           "error": run["error"], "axes": {}, "counts": False, "rest_s": 0.0, "flight_s": 0.0,
           "air": air_row(r, log_air(run["path"]), run["error"]),
           "compass": compass_rows(r)}
    if r is None:
        out["rest_only"] = rest_only(run["path"])
        return out
    rest = (r.get("references") or {}).get("rest")
    used = [s for s in r.get("segments") or [] if s.get("used")]
    out["flight_s"] = sum(s["t_end"] - s["t_start"] for s in used)
    if rest:
        out["rest_s"] = max(w["duration_s"] for w in rest["windows"])
        out["windows"] = [(w["t_start"], w["t_end"], w["kind"]) for w in rest["windows"]]
        out["temperature"] = rest.get("temperature")
        out["drift"] = rest.get("drift")
    out["counts"] = bool(rest) and out["rest_s"] >= MIN_REST_S and \
        out["flight_s"] >= MIN_FLIGHT_S
    onb = (r.get("onboard") or {}).get("parameters") or {}
    ukf = (r.get("ukf") or {}).get("parameters") or {}
    for n in AXES:
        p = r["parameters"].get(n) or {}
        a = {"fprlog": _deg(p.get("value")) if p.get("identifiable") else None,
             "sigma": _deg(p.get("sigma")), "from": p.get("from", "flight"),
             "ukf": _deg((ukf.get(n) or {}).get("value")),
             "onboard": _deg((onb.get(n) or {}).get("value"))}
        if rest and n in rest["parameters"]:
            ref = rest["parameters"][n]
            a["rest"], a["rest_sigma"] = _deg(ref["value"]), _deg(ref["sigma"])
            fo = (rest.get("flight_only") or {}).get(n)
            if fo:
                a["flight"], a["flight_sigma"] = _deg(fo["value"]), _deg(fo["sigma"])
            for k in ("fprlog", "flight", "onboard", "ukf"):
                if a.get(k) is not None:
                    a[f"{k}-rest"] = a[k] - a["rest"]
            if a.get("flight") is not None:
                # the check: the flight's own estimate, which holds no rest information
                comb = math.hypot(a["flight_sigma"], a["rest_sigma"])
                a["limit"] = max(ABS_LIMIT_DEG_S, 2.0 * comb)
                a["within"] = abs(a["flight-rest"]) <= a["limit"]
                a["not_worse_than_onboard"] = (a.get("onboard-rest") is None
                                               or abs(a["flight-rest"])
                                               <= abs(a["onboard-rest"]))
        out["axes"][n] = a
    return out


def compass_rows(report: dict | None) -> list[dict]:
    """Per compass of a result's ``magnetometer`` block: the intensities and the targets."""
    out = []
    for m in (report or {}).get("magnetometer") or []:
        ref = m.get("reference_field") or {}
        total = float(ref.get("total_mgauss") or float("nan"))
        after, before = m.get("after") or {}, m.get("before") or {}
        base = m.get("baselines") or {}
        row = {"compass": f"{m.get('instance')} ({m.get('source')})",
               "reference": f"{ref.get('model')} {ref.get('date')}: {total:.1f}",
               "before": (before.get("magnitude_mean_mgauss"), before.get("magnitude_std_mgauss")),
               "after": (after.get("magnitude_mean_mgauss"), after.get("magnitude_std_mgauss")),
               "spread": {k: (base.get(k) or {}).get("magnitude_std_mgauss")
                          for k in ("sphere", "ellipsoid", "logged_attitude")},
               "heading_rms": (before.get("heading_error_rms_deg"),
                               after.get("heading_error_rms_deg")),
               "held": [n for n, p in (m.get("parameters") or {}).items()
                        if p.get("held", not p.get("identifiable"))]}
        sph = row["spread"]["sphere"]
        row["below_sphere"] = sph is not None and after.get("magnitude_std_mgauss") is not None \
            and after["magnitude_std_mgauss"] < sph
        row["mean_within"] = after.get("magnitude_mean_mgauss") is not None and \
            abs(after["magnitude_mean_mgauss"] / total - 1.0) <= COMPASS_MEAN_TOL
        out.append(row)
    return out


def compass_table(scores: list[dict]) -> list[str]:
    """The compass rows (see the module)."""
    def ms(v) -> str:
        return "–" if v[0] is None else f"{v[0]:.1f} ± {v[1]:.2f}"

    lines = ["| log | compass | reference (mGauss) | as logged | fprlog | sphere spread | "
             "ellipsoid spread | logged-attitude fit spread | heading error RMS deg "
             "(logged → fprlog) | held | target |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in scores:
        if not s.get("compass"):
            why = (f"refused (exit {s['exit']}): no reconstruction, no compass fit"
                   if s["error"] else "no compass in the log")
            lines.append(f"| {s['log']} | – | {why} | | | | | | | | |")
            continue
        for c in s["compass"]:
            sp = c["spread"]
            ok = c["below_sphere"] and c["mean_within"]
            verdict = "pass" if ok else "**miss**: " + ", ".join(
                w for w, bad in (("spread not below the sphere fit's", not c["below_sphere"]),
                                 (f"mean off the WMM by > {100 * COMPASS_MEAN_TOL:.0f} %",
                                  not c["mean_within"])) if bad)
            hb, ha = c["heading_rms"]
            lines.append(f"| {s['log']} | {c['compass']} | {c['reference']} | {ms(c['before'])} "
                         f"| {ms(c['after'])} | " + " | ".join(
                             "–" if sp[k] is None else f"{sp[k]:.2f}"
                             for k in ("sphere", "ellipsoid", "logged_attitude"))
                         + f" | {hb or 0:.2f} → {ha or 0:.2f} | {', '.join(c['held']) or '–'} "
                         f"| {verdict} |")
    return lines


def _f(v, w: int = 8, d: int = 4) -> str:
    return "-".rjust(w) if v is None else f"{v:{w}.{d}f}"


def table(scores: list[dict]) -> list[str]:
    """The Markdown scoreboard, one row per log and axis; the target column judges the
    flight's own estimate (``flight``), the independent one."""
    lines = ["| log | axis | fprlog (result) | 1σ | flight (the check) | 1σ | UKF | onboard "
             "| rest ± 1σ | fprlog−rest | flight−rest | onboard−rest | target (flight alone) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in scores:
        if s["error"]:
            lines.append(f"| {s['log']} | – | refused (exit {s['exit']}): {s['error']} "
                         "| | | | | | | | | | |")
            continue
        for n, a in s["axes"].items():
            verdict = "–"
            if s["counts"] and "within" in a:
                ok = a["within"] and a["not_worse_than_onboard"]
                verdict = ("pass" if ok else "**miss**: " + ", ".join(
                    w for w, c in ((f"> {a['limit']:.3f}", not a["within"]),
                                   ("further than onboard", not a["not_worse_than_onboard"]))
                    if c))
            elif "rest" in a:
                verdict = (f"n/a (rest {s['rest_s']:.0f} s, flight {s['flight_s']:.0f} s)")
            rest = f"{a['rest']:.4f} ± {a['rest_sigma']:.4f}" if "rest" in a else "–"
            lines.append(f"| {s['log']} | {n[-1]} | {_f(a['fprlog'])} | {_f(a['sigma'])} | "
                         f"{_f(a.get('flight'))} | {_f(a.get('flight_sigma'))} | {_f(a['ukf'])} | "
                         f"{_f(a['onboard'])} | {rest} | {_f(a.get('fprlog-rest'))} | "
                         f"{_f(a.get('flight-rest'))} | {_f(a.get('onboard-rest'))} | "
                         f"{verdict} |")
    return lines


def verdicts(scores: list[dict]) -> dict:
    """The target's count over the logs that count (pure): logs met, and per part the axes
    that pass it. A counted log without the flight's own estimate on every axis is not met."""
    counted = [s for s in scores if s["counts"]]
    axes = [a for s in counted for a in s["axes"].values()]
    judged = [a for a in axes if "within" in a]
    met = [s for s in counted if s["axes"] and all(
        "within" in a and a["within"] and a["not_worse_than_onboard"]
        for a in s["axes"].values())]
    return {"counted": len(counted), "met": len(met), "axes": len(axes),
            "within": sum(bool(a["within"]) for a in judged),
            "not_worse_than_onboard": sum(bool(a["not_worse_than_onboard"]) for a in judged)}


def notes(scores: list[dict]) -> list[str]:
    """Per log: its rest windows, temperature change and drift, run time."""
    out = []
    for s in scores:
        if s["error"]:
            out.append(f"- {s['log']}: refused; rest windows {s.get('rest_only')}")
            continue
        wins = ", ".join(f"{a:.0f}-{b:.0f} s ({k})" for a, b, k in s.get("windows", [])) \
            or "none found"
        extra = ""
        t = s.get("temperature")
        if t:
            extra += f"; IMU {t['rest_c']:.1f} C at rest, {t['flight_c']:.1f} C in flight"
        d = s.get("drift")
        if d:
            extra += "; drift " + "/".join(f"{math.degrees(v) * 60:+.4f}" for v in d["rate"]) \
                     + " deg/s per min"
        out.append(f"- {s['log']}: rest windows {wins}; flight used {s['flight_s']:.0f} s; "
                   f"calibrate {s['wall_s']:.1f} s{extra}")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", nargs="?", default=str(REAL_LOGS), help="folder of logs")
    ap.add_argument("--out", help="write the Markdown results here")
    ap.add_argument("--json", dest="json_out", help="write the scores as JSON here")
    ap.add_argument("--calibrate-args", default="",
                    help="extra arguments for fprlog calibrate, e.g. '--no-ukf'")
    args = ap.parse_args(argv)
    folder = Path(args.dir)
    if not folder.is_dir():
        print(f"bench_real_logs: {folder} is not a folder", file=sys.stderr)
        return 2
    logs = sorted(p for p in folder.iterdir() if p.suffix.lower() in SUFFIXES)
    if not logs:
        print(f"bench_real_logs: no logs ({', '.join(SUFFIXES)}) in {folder}", file=sys.stderr)
        return 2
    scores = []
    for log in logs:
        print(f"calibrating {log.name} ...", file=sys.stderr, flush=True)
        scores.append(score(calibrate(log, args.calibrate_args.split())))
    v = verdicts(scores)
    lines = [f"# Real-log scoreboard (`python benchmarks/bench_real_logs.py {args.dir}`)", "",
             f"{machine_line()}; fprlog {fprlog_commit()}", "",
             "Gyro biases in deg/s. fprlog = the reported estimate, the result (the rest "
             "windows are in its fit as zero-motion measurements, so fprlog−rest is near zero "
             "by construction and checks nothing); flight = the flight's own estimate before "
             "the rest update, which holds no rest information: the check; rest = mean gyro "
             "over the rest windows minus the Earth rate. Target (logs with a rest window >= "
             f"{MIN_REST_S:g} s and >= {MIN_FLIGHT_S:g} s of flight), on the flight's own "
             f"estimate: |flight - rest| <= max({ABS_LIMIT_DEG_S} deg/s, 2 combined sigmas) "
             "and no further from rest than the onboard EKF (which ran through the rest "
             "windows).", "", *table(scores), "", *notes(scores), "",
             f"Target (the flight alone against rest) met on {v['met']} of {v['counted']} "
             f"logs that count: within max({ABS_LIMIT_DEG_S} deg/s, 2 combined sigmas) on "
             f"{v['within']} of {v['axes']} axes, no further from rest than the onboard EKF "
             f"on {v['not_worse_than_onboard']} of {v['axes']}.", "",
             "## Air data", "",
             "Every log with an airspeed sensor: the ratio parameter it is configured with, "
             "fprlog's estimate (1σ with the air density's error), the autopilot's own "
             "in-flight estimate, the fitted wind (NED, toward) beside the autopilot's, the "
             "plain GPS wind triangle (no IMU).", "",
             *air_table(scores), "", "## Compass", "",
             "Every compass fprlog calibrated: the field intensity (mGauss) as logged (with the "
             "calibration in effect) and after fprlog's correction, mean ± spread over the "
             "samples, beside the spread after the baselines' corrections. Target: the spread "
             "after fprlog's below the sphere fit's, the mean within "
             f"{100 * COMPASS_MEAN_TOL:.0f} % of the WMM intensity.", "",
             *compass_table(scores)]
    text = "\n".join(lines)
    print(text)
    if args.out:
        Path(args.out).write_text(text + "\n")
    if args.json_out:
        Path(args.json_out).write_text(json.dumps(scores, indent=1, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
