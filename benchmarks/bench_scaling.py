"""How ``fprlog calibrate`` scales with flight length and IMU rate (issue 21), in one command.

Run: ``.venv/bin/python benchmarks/bench_scaling.py [--quick] [--seeds N] [--cache DIR]
[--md FILE] [--json FILE]``; ``--markdown`` prints the README's scaling table from a recorded
JSON (no runs).

Flights (simulated once into ``--cache``, default /tmp/fprlog_bench_scaling, and reused while the
simulator's code is unchanged), all fixed wing, DataFlash .bin:

* flight length 3, 15 and 60 minutes at 200 Hz, ``--seeds N`` seeds from ``--seed0`` (5) each,
  on the own simulator (``fprlog simulate OUT.bin --profile plane --seed S --duration D
  --imu-rate 200``: issue 21's command, white noise 1 x the study's sigmas) and on the JSBSim
  engine (``fprlog simulate OUT.bin --engine jsbsim --aircraft c172p --seed S --duration D
  --imu-rate 200``: its defaults, MEMS noise, light turbulence, a seeded wind);
* IMU rate 50, 200 and 400 Hz at 15 minutes (``--rate-minutes``), own simulator, first seed;
* the 3-minute 50 Hz RAW_IMU tlog (``fprlog simulate X.tlog --profile plane --seed 5 --duration
  180``), calibrated by fprlog and by the plain baseline of ``benchmarks/bench_accuracy.py``
  (``benchmarks/baseline_estimator.py LOG``) alternately, ``--pair-runs`` (3) times each.

Every run is a fresh subprocess, ``fprlog calibrate LOG --json J -q`` (default options, UKF
included), after untimed warm-up runs (one .bin, one tlog, one baseline) that fill numba's
caches. Measured per run: wall time, CPU time and peak memory of the process (``ru_maxrss`` from
``wait4``; also the summed RSS of its process tree, sampled every 0.1 s, in case the work is
spread over worker processes: the larger is reported), the load average at its start, the
report's ``timing`` per stage, segments used of found, the IMU rate the fit used, gyro-bias sigma
x/y/z, error against the truth JSON and |error| / sigma.

Checked with pass / fail (issue 21): 60-minute 200 Hz calibrate <= 60 s and <= 2 GB peak (worst
run); gyro-bias sigma on 60 minutes <= 0.3 x the 3-minute one per axis, engine and seed
(white-noise ideal sqrt(3/60) = 0.22 x); 2-sigma coverage of the identifiable sensor
parameters (share of (flight, parameter) with |error| <= 2 sigma) within 90-98 % per length;
tlog: fprlog wall <= 0.5 x the baseline's (median of the per-pair ratios).

Results: benchmarks/results/bench_scaling.md and .json (``--quick``: bench_scaling_quick.md and
.json in the cache dir). ``--quick``: 3 and 6 minutes, one seed, rates at 3 minutes, one pair;
its rows are marked "quick" and the length targets, which need 3 and 60 minutes, read n/a.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import shlex
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))
from bench_accuracy import BASELINE, _baseline_sha, _exe, fprlog_commit, sim_code_sha  # noqa: E402

RESULTS = REPO / "benchmarks" / "results"
AXES = "xyz"
GYRO = [f"gyro_bias_{a}" for a in AXES]
SENSOR = [f"{c}_{a}" for c in ("gyro_bias", "gyro_gain", "accel_bias", "accel_gain") for a in AXES]
WALL_60_S, PEAK_60_MB, SIGMA_RATIO, COVERAGE, TLOG_RATIO = 60.0, 2048.0, 0.3, (0.90, 0.98), 0.5
#: issue 28: the 100 Hz JSBSim tlogs (minutes -> wall target, s), their peak memory, and the
#: identifiability stage against the fit stage in every run
TLOG100_WALL_S, TLOG100_PEAK_MB, IDENT_OVER_FIT = {20.0: 20.0, 60.0: 60.0}, 2048.0, 1.0
SIM_TIMEOUT_S = 3600


@dataclass(frozen=True)
class Case:
    engine: str          # own | jsbsim
    minutes: float
    rate: float          # IMU Hz
    seed: int
    fmt: str = "bin"     # bin | tlog (the baseline comparison)

    @property
    def name(self) -> str:
        model = "plane" if self.engine == "own" else "c172p"
        return f"{self.engine}-{model}-s{self.seed}-{self.minutes:g}min-{self.rate:g}hz.{self.fmt}"

    @property
    def label(self) -> str:
        eng = "own simulator" if self.engine == "own" else "JSBSim c172p"
        tlog = " tlog" if self.fmt == "tlog" else ""
        return f"{eng}, {self.minutes:g} min, {self.rate:g} Hz{tlog}"

    def simulate_args(self, out: Path) -> list[str]:
        if self.fmt == "tlog" and self.engine == "own":  # 50 Hz RAW_IMU, noise 1 x the study's
            return ["simulate", str(out), "--profile", "plane", "--seed", str(self.seed),
                    "--duration", f"{self.minutes * 60:g}"]
        a = ["simulate", str(out), "--seed", str(self.seed), "--duration",
             f"{self.minutes * 60:g}", "--imu-rate", f"{self.rate:g}"]
        return a + (["--profile", "plane"] if self.engine == "own"
                    else ["--engine", "jsbsim", "--aircraft", "c172p"])


def plan(lengths, rates, rate_minutes, engines, seeds, seed0,
         tlog100: tuple[float, ...] = ()) -> list[Case]:
    """The calibrated flights: the length sweep (200 Hz .bin), the rate sweep's others, then
    the 100 Hz JSBSim tlogs of issue 28 (``tlog100`` minutes, first seed)."""
    cases = [Case(e, m, 200.0, seed0 + k) for m in lengths for e in engines for k in range(seeds)]
    for r in rates:
        c = Case("own", rate_minutes, float(r), seed0)
        if c not in cases:
            cases.append(c)
    cases += [Case("jsbsim", float(m), 100.0, seed0, fmt="tlog") for m in tlog100]
    return cases


# ---------------------------------------------------------------- running
def _tree_rss_kb(pid: int) -> int:
    """Summed VmRSS of ``pid`` and its descendants, kB (0 once it is gone)."""
    total, todo, seen = 0, [pid], set()
    while todo:
        p = todo.pop()
        if p in seen:
            continue
        seen.add(p)
        try:
            with open(f"/proc/{p}/status") as fh:
                total += next((int(ln.split()[1]) for ln in fh if ln.startswith("VmRSS:")), 0)
            for task in os.listdir(f"/proc/{p}/task"):
                with open(f"/proc/{p}/task/{task}/children") as fh:
                    todo += [int(c) for c in fh.read().split()]
        except (OSError, ValueError):
            pass
    return total


def run_measured(cmd: list[str], stdout: Path, timeout: float,
                 mem_limit_mb: float = math.inf) -> dict:
    """Run ``cmd`` in a fresh process (own session); exit code, wall, CPU, peak memory, load.
    Killed after ``timeout`` s, or when its process tree's RSS passes ``mem_limit_mb`` (the
    machine is shared)."""
    load = os.getloadavg()[0]
    peak, why = [0], []
    stop = threading.Event()
    with open(stdout, "wb") as out, tempfile.TemporaryFile() as err:
        t0 = time.perf_counter()
        p = subprocess.Popen(cmd, stdout=out, stderr=err, cwd=REPO, start_new_session=True)

        def kill(reason: str) -> None:
            why.append(reason)
            try:
                os.killpg(p.pid, signal.SIGKILL)     # the session this run started, nothing else
            except ProcessLookupError:
                pass

        def sample():
            while not stop.wait(0.1):
                peak[0] = max(peak[0], _tree_rss_kb(p.pid))
                if peak[0] > mem_limit_mb * 1024 and not why:
                    kill(f"killed above {mem_limit_mb:g} MB")

        sampler = threading.Thread(target=sample, daemon=True)
        timer = threading.Timer(timeout, kill, args=(f"timed out after {timeout:g} s",))
        sampler.start()
        timer.start()
        _, status, ru = os.wait4(p.pid, 0)
        wall = time.perf_counter() - t0
        stop.set()
        timer.cancel()
        sampler.join()
        err.seek(0)
        tail = err.read().decode(errors="replace").strip().splitlines()[-3:]
    code = os.waitstatus_to_exitcode(status)
    maxrss_mb, tree_mb = ru.ru_maxrss / 1024, peak[0] / 1024
    return {"exit": code, "killed": why[0] if why else None, "wall_s": wall,
            "cpu_s": ru.ru_utime + ru.ru_stime, "maxrss_mb": maxrss_mb, "tree_peak_mb": tree_mb,
            "peak_mb": max(maxrss_mb, tree_mb), "load": load, "stderr": " | ".join(tail)}


def fprlog_code_sha() -> str:
    """Hash of fprlog/'s Python source now: shows a tree that changed during the benchmark."""
    h = hashlib.sha256()
    for p in sorted((REPO / "fprlog").rglob("*.py")):
        h.update(p.relative_to(REPO).as_posix().encode() + b"\0" + p.read_bytes())
    return h.hexdigest()[:12]


def ensure_log(c: Case, cache: Path) -> tuple[Path, str]:
    log = cache / c.name
    truth, stamp = log.with_name(log.stem + ".truth.json"), log.with_name(log.name + ".sim.sha")
    sha = sim_code_sha()
    if log.is_file() and truth.is_file() and stamp.is_file() and stamp.read_text() == sha:
        return log, "cached"
    r = run_measured([_exe(), *c.simulate_args(log)], cache / f"{c.name}.sim.txt",
                     SIM_TIMEOUT_S)
    if r["exit"] != 0 or not log.is_file() or not truth.is_file():
        raise RuntimeError(f"fprlog simulate {c.name} failed (exit {r['exit']}): {r['stderr']}")
    stamp.write_text(sha)
    return log, f"simulated in {r['wall_s']:.0f} s"


def calibrate(log: Path, out_json: Path, timeout: float, mem_limit_mb: float) -> dict:
    out_json.unlink(missing_ok=True)
    code = fprlog_code_sha()
    r = run_measured([_exe(), "calibrate", str(log), "--json", str(out_json), "-q"],
                     out_json.with_suffix(".txt"), timeout, mem_limit_mb)
    r["status"] = (r["killed"] or f"exit {r['exit']}") if r["exit"] else "ok"
    r["code_sha"] = code
    if out_json.is_file():
        r["report"] = json.loads(out_json.read_text())
    elif r["exit"] == 0:
        r["status"] = "no JSON written"
    return r


def baseline(log: Path, out: Path, timeout: float, mem_limit_mb: float) -> dict:
    r = run_measured([sys.executable, str(BASELINE), str(log)], out, timeout, mem_limit_mb)
    r["status"] = "ok" if r["exit"] == 0 else f"exit {r['exit']}: {r['stderr'][-200:]}"
    try:
        own = json.loads(out.read_text())
        r["inner_wall_s"], r["read_s"], r["nfev"] = own["wall_s"], own["read_s"], own["nfev"]
    except (OSError, ValueError, KeyError):
        pass
    return r


def score(case: Case, log: Path, run: dict) -> dict:
    """A row: the run's figures and the report's, scored against the truth JSON."""
    truth = json.loads(log.with_name(log.stem + ".truth.json").read_text())["parameters"]
    row = {"case": asdict(case), "name": case.name, "label": case.label,
           **{k: v for k, v in run.items() if k != "report"}}
    rep = run.get("report")
    if not rep:
        return row
    segs = rep.get("segments") or []
    row.update(timing=rep.get("timing") or {}, segments_found=len(segs),
               segments_used=sum(bool(s.get("used")) for s in segs),
               fit_imu_rate_hz=(rep.get("log") or {}).get("imu_rate_hz"),
               imu_decimation=(rep.get("log") or {}).get("imu_decimation"),
               warnings=rep.get("warnings") or [])
    params = {}
    for n in SENSOR:
        p = rep["parameters"].get(n)
        if p is None or n not in truth:
            continue
        err = p["value"] - truth[n]["value"]
        ident = bool(p["identifiable"]) and bool(p.get("sigma"))
        params[n] = {"value": p["value"], "truth": truth[n]["value"], "error": err,
                     "sigma": p.get("sigma") if ident else None, "identifiable": ident,
                     "z": abs(err) / p["sigma"] if ident else None}
    row["parameters"] = params
    return row


# ---------------------------------------------------------------- evaluation (pure)
def coverage(rows: list[dict], k: float = 2.0) -> tuple[int, int]:
    """(within k sigma, total) over the (flight, parameter) pairs reported identifiable."""
    zs = [p["z"] for r in rows for p in (r.get("parameters") or {}).values()
          if p.get("identifiable") and p.get("z") is not None]
    return sum(z <= k for z in zs), len(zs)


def length_rows(rows: list[dict], rate: float = 200.0) -> list[dict]:
    return [r for r in rows if r["case"]["fmt"] == "bin" and r["case"]["rate"] == rate]


def sigma_ratios(rows: list[dict], short: float, long: float) -> dict:
    """engine -> axis -> list of sigma(long) / sigma(short), one per seed with both runs
    (None where either sigma is missing: not identifiable or the run failed)."""
    by = {(r["case"]["engine"], r["case"]["seed"], r["case"]["minutes"]): r
          for r in length_rows(rows)}
    out: dict = {}
    for (eng, seed, m), r in sorted(by.items(), key=lambda kv: (kv[0][0] != "own", kv[0])):
        if m != long or (eng, seed, short) not in by:
            continue
        s0 = by[(eng, seed, short)].get("parameters") or {}
        s1 = r.get("parameters") or {}
        for n in GYRO:
            a, b = (s0.get(n) or {}).get("sigma"), (s1.get(n) or {}).get("sigma")
            out.setdefault(eng, {}).setdefault(n[-1], []).append(b / a if a and b else None)
    return out


def targets(rows: list[dict], pairs: list[dict], lengths: list[float], quick: bool) -> list[dict]:
    """Issue 21's criteria: name, measured text, target text, passed (None: not measured)."""
    out = []
    short, long = min(lengths), max(lengths)
    official = short == 3 and long == 60
    note = "" if official else f" (this run: {long:g} vs {short:g} min; target applies to 60 vs 3)"
    longs = [r for r in length_rows(rows) if r["case"]["minutes"] == 60]
    if longs:
        ok = [r for r in longs if r.get("status") == "ok"]
        worst_w = max((r["wall_s"] for r in longs), default=math.nan)
        worst_m = max((r["peak_mb"] for r in longs), default=math.nan)
        out.append({"criterion": "60-min 200 Hz calibrate wall, worst run", "measured":
                    f"{worst_w:.1f} s ({len(ok)} of {len(longs)} runs ok)",
                    "target": f"<= {WALL_60_S:g} s", "pass": len(ok) == len(longs)
                    and worst_w <= WALL_60_S})
        out.append({"criterion": "60-min 200 Hz calibrate peak memory, worst run",
                    "measured": f"{worst_m:.0f} MB", "target": f"<= {PEAK_60_MB:g} MB",
                    "pass": len(ok) == len(longs) and worst_m <= PEAK_60_MB})
    else:
        out.append({"criterion": "60-min 200 Hz calibrate wall and peak memory",
                    "measured": "not run" + (" (quick)" if quick else ""),
                    "target": f"<= {WALL_60_S:g} s, <= {PEAK_60_MB:g} MB", "pass": None})
    ideal = math.sqrt(short / long)
    for eng, axes in sigma_ratios(rows, short, long).items():
        for ax, vals in axes.items():
            got = [v for v in vals if v is not None]
            meas = (", ".join(f"{v:.2f}" if v is not None else "n/a" for v in vals)
                    + f" (ideal {ideal:.2f})")
            out.append({"criterion": f"gyro_bias_{ax} sigma {long:g} / {short:g} min, {eng}, "
                        "per seed" + note, "measured": meas, "target": f"<= {SIGMA_RATIO:g}",
                        "pass": (len(got) == len(vals) and max(got) <= SIGMA_RATIO)
                        if official else None})
    for m in lengths:
        k, n = coverage([r for r in length_rows(rows) if r["case"]["minutes"] == m])
        out.append({"criterion": f"2-sigma coverage, {m:g} min, identifiable sensor parameters",
                    "measured": f"{100 * k / n:.0f} % ({k} of {n})" if n else "no data",
                    "target": f"{100 * COVERAGE[0]:.0f}-{100 * COVERAGE[1]:.0f} %",
                    "pass": (COVERAGE[0] <= k / n <= COVERAGE[1]) if n else False})
    for m, wall in TLOG100_WALL_S.items():
        rs = [r for r in rows if r["case"]["fmt"] == "tlog" and r["case"]["rate"] == 100.0
              and r["case"]["minutes"] == m]
        if not rs:
            continue
        ok = all(r.get("status") == "ok" for r in rs)
        w, mb = max(r["wall_s"] for r in rs), max(r["peak_mb"] for r in rs)
        out.append({"criterion": f"{m:g}-min 100 Hz JSBSim tlog calibrate wall (issue 28)",
                    "measured": f"{w:.1f} s", "target": f"<= {wall:g} s",
                    "pass": ok and w <= wall})
        if m == 60.0:
            out.append({"criterion": "60-min 100 Hz JSBSim tlog peak memory (issue 28)",
                        "measured": f"{mb:.0f} MB", "target": f"<= {TLOG100_PEAK_MB:g} MB",
                        "pass": ok and mb <= TLOG100_PEAK_MB})
    over = [(r["timing"]["identifiability"] / r["timing"]["fit"], r["label"]) for r in rows
            if (r.get("timing") or {}).get("fit")]
    if over:
        worst = max(over)
        out.append({"criterion": "identifiability stage / fit stage, worst run (issue 28)",
                    "measured": f"{worst[0]:.2f} ({worst[1]})", "target": f"<= {IDENT_OVER_FIT:g}",
                    "pass": worst[0] <= IDENT_OVER_FIT})
    ratios = [p["ratio"] for p in pairs if p.get("ratio") is not None]
    if pairs:
        med = statistics.median(ratios) if ratios else None
        out.append({"criterion": "3-min 50 Hz tlog: fprlog wall / baseline wall, median of pairs",
                    "measured": (f"{med:.2f} (" + ", ".join(f"{v:.2f}" for v in ratios) + ")")
                    if ratios else "failed", "target": f"<= {TLOG_RATIO:g}",
                    "pass": med is not None and med <= TLOG_RATIO})
    return out


def by_length(rows: list[dict]) -> list[dict]:
    """Per engine and length (200 Hz runs): runs, median sigma and median |error| per gyro
    axis over the seeds, and the 2-sigma coverage."""
    groups: dict = {}
    for r in length_rows(rows):
        groups.setdefault((r["case"]["engine"] != "own", r["case"]["engine"], r["case"]["minutes"]),
                          []).append(r)
    out = []
    for (_, eng, m), rs in sorted(groups.items()):
        def med(key, n):
            v = [abs(p[key]) for r in rs if (p := (r.get("parameters") or {}).get(n))
                 and p.get(key) is not None]
            return statistics.median(v) if v else None
        out.append({"engine": eng, "minutes": m, "runs": len(rs),
                    "ok": sum(r.get("status") == "ok" for r in rs),
                    "sigma": [med("sigma", n) for n in GYRO],
                    "abs_error": [med("error", n) for n in GYRO], "coverage": coverage(rs),
                    "quick": any(r.get("quick") for r in rs)})
    return out


# ---------------------------------------------------------------- rendering (pure)
def _e(v) -> str:
    return "-" if v is None else f"{v:.2e}"


def _z(v) -> str:
    return "-" if v is None else f"{v:.1f}"


def _gyro(r: dict, key: str, fmt=_e) -> str:
    p = r.get("parameters") or {}
    return " / ".join(fmt((p.get(n) or {}).get(key)) for n in GYRO)


def _quick(r: dict) -> str:
    return " (quick)" if r.get("quick") else ""


def readme_table(rows: list[dict], seed0: int, rate_minutes: float) -> str:
    """The README's scaling table: against flight length (first seed, 200 Hz, both engines)
    and against IMU rate (own simulator); quick rows say so."""
    head = ["| flight | segments used | IMU rate in the fit (Hz) | calibrate wall (s) | "
            "peak memory (MB) | gyro-bias sigma x / y / z (rad/s) |", "|---|---|---|---|---|---|"]

    def line(r):
        segs = f"{r['segments_used']} of {r['segments_found']}" if "segments_used" in r else "-"
        hz = f"{r['fit_imu_rate_hz']:.0f}" if r.get("fit_imu_rate_hz") else "-"
        wall = f"{r['wall_s']:.1f}" + ("" if r.get("status") == "ok" else f" ({r['status']})")
        return (f"| {r['label']}{_quick(r)} | {segs} | {hz} | {wall} | {r['peak_mb']:.0f} | "
                f"{_gyro(r, 'sigma')} |")

    def key(r):
        return r["case"]["engine"] != "own", r["case"]["minutes"], r["case"]["rate"]

    by_len = sorted((r for r in length_rows(rows) if r["case"]["seed"] == seed0), key=key)
    by_rate = sorted((r for r in rows if r["case"]["fmt"] == "bin" and r["case"]["engine"] == "own"
                      and r["case"]["seed"] == seed0 and r["case"]["minutes"] == rate_minutes),
                     key=lambda r: r["case"]["rate"])
    L = ["Against flight length (200 Hz DataFlash):", "", *head, *map(line, by_len), "",
         f"Against IMU rate ({rate_minutes:g} min, own simulator):", "", *head, *map(line, by_rate)]
    return "\n".join(L) + "\n"


def render(res: dict) -> str:
    rows, pairs, h = res["rows"], res["pairs"], res["header"]
    shas = {r["code_sha"] for r in rows if r.get("code_sha")} | {
        p["fprlog"]["code_sha"] for p in pairs if p["fprlog"].get("code_sha")}
    L = [f"# bench_scaling: calibrate against flight length and IMU rate (issue 21)"
         f"{' - QUICK RUN, not the issue figures' if h['quick'] else ''}", "",
         f"- date and machine: {h['machine']}",
         f"- load average at the end: {', '.join(f'{v:.1f}' for v in h['load_end'])}",
         f"- command: `{h['command']}`",
         f"- fprlog at run time: {h['commit']}; simulator code sha {h['sim_sha']}; "
         f"baseline sha {h['baseline_sha']}",
         f"- each run a fresh process after untimed warm-ups (numba caches filled); "
         f"`fprlog calibrate LOG --json J -q`, default options (UKF included); "
         f"peak memory = max(ru_maxrss, sampled RSS sum of the process tree)",
         f"- seeds {h['seeds']} from {h['seed0']}; lengths {h['lengths']} min; rates "
         f"{h['rates']} Hz at {h['rate_minutes']:g} min; cache {h['cache']}",
         f"- total wall time {h['total_s']:.0f} s",
         f"- fprlog/ source hash per run: {', '.join(sorted(shas)) or 'not recorded'}"
         + (" (**the code changed during the run**)" if len(shas) > 1 else ""),
         "", "## Targets (issue 21)", "",
         "| criterion | measured | target | result |", "|---|---|---|---|"]
    for t in res["targets"]:
        mark = {True: "pass", False: "**fail**", None: "n/a"}[t["pass"]]
        L.append(f"| {t['criterion']} | {t['measured']} | {t['target']} | {mark} |")
    L += ["", "## By flight length (200 Hz; medians over the seeds)", "",
          "| engine | minutes | runs ok | gyro-bias sigma x / y / z "
          "| gyro-bias abs(error) x / y / z | within 2 sigma |", "|---|---|---|---|---|---|"]
    for g in by_length(rows):
        k, n = g["coverage"]
        L.append(f"| {g['engine']}{' (quick)' if g['quick'] else ''} | {g['minutes']:g} | "
                 f"{g['ok']} of {g['runs']} | {' / '.join(map(_e, g['sigma']))} | "
                 f"{' / '.join(map(_e, g['abs_error']))} | "
                 f"{f'{100 * k / n:.0f} % ({k} of {n})' if n else '-'} |")
    L += ["", "## Scaling table (README)", "", readme_table(rows, h["seed0"], h["rate_minutes"]),
          "## Every run", "",
          "| flight | seed | status | wall s | CPU s | peak MB | load | segments | fit IMU Hz | "
          "gyro-bias sigma x/y/z | error x/y/z | abs(error)/sigma x/y/z | within 2 sigma "
          "| stages (s) |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        segs = f"{r['segments_used']} of {r['segments_found']}" if "segments_used" in r else "-"
        k, n = coverage([r])
        stages = ", ".join(f"{s} {v:.1f}" for s, v in (r.get("timing") or {}).items())
        hz = r.get("fit_imu_rate_hz")
        L.append(f"| {r['label']}{_quick(r)} | {r['case']['seed']} | {r['status']} | "
                 f"{r['wall_s']:.1f} | {r['cpu_s']:.1f} | {r['peak_mb']:.0f} | {r['load']:.1f} | "
                 f"{segs} | {f'{hz:.0f}' if hz else '-'} | {_gyro(r, 'sigma')} | "
                 f"{_gyro(r, 'error')} | {_gyro(r, 'z', _z)} | {k} of {n} | {stages} |")
    if pairs:
        L += ["", "## 3-minute 50 Hz tlog: fprlog (UKF included) and the plain baseline, "
              "alternating", "", "| pair | load | fprlog wall s (CPU s) | fprlog peak MB | "
              "baseline wall s (CPU s; its own total, read) | baseline peak MB | wall ratio | "
              "CPU ratio |", "|---|---|---|---|---|---|---|---|"]
        for i, p in enumerate(pairs, 1):
            f, b = p["fprlog"], p["baseline"]
            ratio = "-" if p["ratio"] is None else f"{p['ratio']:.2f}"
            inner = (f"; {b['inner_wall_s']:.1f}, {b['read_s']:.1f}" if "inner_wall_s" in b else "")
            cpu = f"{f['cpu_s'] / b['cpu_s']:.2f}" if p["ratio"] is not None else "-"
            L.append(f"| {i}{' (quick)' if h['quick'] else ''} | {f['load']:.1f} | "
                     f"{f['wall_s']:.1f} ({f['cpu_s']:.1f}; {f['status']}) | {f['peak_mb']:.0f} | "
                     f"{b['wall_s']:.1f} ({b['cpu_s']:.1f}; {b['status']}{inner}) | "
                     f"{b['peak_mb']:.0f} | {ratio} | {cpu} |")
    return "\n".join(L) + "\n"


# ---------------------------------------------------------------- main
def _progress(t0: float, text: str) -> None:
    print(f"[{time.perf_counter() - t0:6.0f} s] {text}", flush=True)


def _run_line(r: dict) -> str:
    segs = f"{r['segments_used']} of {r['segments_found']} segments" if "segments_used" in r else ""
    return (f"{r['label']} seed {r['case']['seed']}: {r['status']}, wall {r['wall_s']:.1f} s, "
            f"peak {r['peak_mb']:.0f} MB, load {r['load']:.1f}; {segs}; gyro-bias sigma "
            f"{_gyro(r, 'sigma')}; abs(error)/sigma "
            f"{_gyro(r, 'z', _z)}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="3 and 6 minutes, one seed, rates at 3 minutes, one tlog pair")
    ap.add_argument("--seeds", type=int, default=None,
                    help="seeds per length and engine [3; quick 1]")
    ap.add_argument("--seed0", type=int, default=5, help="first seed [5, issue 21's]")
    ap.add_argument("--lengths", default=None, help="minutes, comma-separated [3,15,60; quick 3,6]")
    ap.add_argument("--rates", default="50,200,400", help="IMU rates, Hz [50,200,400]")
    ap.add_argument("--rate-minutes", type=float, default=None,
                    help="rate sweep length, min [15; quick 3]")
    ap.add_argument("--engines", default="own,jsbsim", help="own,jsbsim")
    ap.add_argument("--tlog100", default=None, help="minutes of the 100 Hz JSBSim c172p tlogs "
                    "(issue 28), comma-separated, '' for none [20,60; quick none]")
    ap.add_argument("--pair-runs", type=int, default=None,
                    help="tlog fprlog/baseline pairs [3; quick 1]")
    ap.add_argument("--cache", type=Path,
                    default=Path(tempfile.gettempdir()) / "fprlog_bench_scaling",
                    help="simulated flights (reused) and run outputs [%(default)s]")
    ap.add_argument("--timeout", type=float, default=3600, help="per calibrate run, s [3600]")
    ap.add_argument("--mem-limit", type=float, default=4096, help="kill a run whose process "
                    "tree passes this many MB (2x the target; the machine is shared) [4096]")
    ap.add_argument("--md", type=Path, default=None, help="results file [benchmarks/results/"
                    "bench_scaling.md; quick: CACHE/bench_scaling_quick.md]")
    ap.add_argument("--json", type=Path, default=None, help="machine-readable results [the .md's "
                    "name with .json]")
    ap.add_argument("--markdown", action="store_true", help="print the README table from the "
                    "recorded JSON (--json, or the default for --quick or not) and exit")
    a = ap.parse_args(argv)
    q = a.quick
    seeds = a.seeds or (1 if q else 3)
    lengths = [float(x) for x in (a.lengths or ("3,6" if q else "3,15,60")).split(",")]
    rates = [float(x) for x in a.rates.split(",")]
    rate_minutes = a.rate_minutes or (3.0 if q else 15.0)
    engines = [e.strip() for e in a.engines.split(",") if e.strip()]
    pair_runs = a.pair_runs if a.pair_runs is not None else (1 if q else 3)
    md = a.md or (a.cache / "bench_scaling_quick.md" if q else RESULTS / "bench_scaling.md")
    js = a.json or md.with_suffix(".json")
    if a.markdown:
        if not js.is_file():
            print(f"bench_scaling: no recorded results in {js} (run the benchmark first)",
                  file=sys.stderr)
            return 2
        res = json.loads(js.read_text())
        h = res["header"]
        print(readme_table(res["rows"], h["seed0"], h["rate_minutes"]), end="")
        return 0

    sys.path.insert(0, str(REPO))
    from fprlog.bench.machine import machine_line

    a.cache.mkdir(parents=True, exist_ok=True)
    runs = a.cache / "runs"
    runs.mkdir(exist_ok=True)
    command = "python " + " ".join(shlex.quote(x) for x in [os.path.relpath(__file__, REPO)]
                                   + (argv if argv is not None else sys.argv[1:]))
    header = {"machine": machine_line(), "command": command, "commit": fprlog_commit(),
              "sim_sha": sim_code_sha(), "baseline_sha": _baseline_sha(), "quick": q,
              "seeds": seeds, "seed0": a.seed0, "lengths": lengths, "rates": rates,
              "rate_minutes": rate_minutes, "cache": str(a.cache)}
    print(f"bench_scaling{' (QUICK)' if q else ''}: {header['machine']}; fprlog {header['commit']}",
          flush=True)
    t0 = time.perf_counter()
    tlog100 = tuple(float(x) for x in (a.tlog100 if a.tlog100 is not None
                                        else ("" if q else "20,60")).split(",") if x.strip())
    cases = plan(lengths, rates, rate_minutes, engines, seeds, a.seed0, tlog100)
    tlog = Case("own", 3.0, 50.0, 5, fmt="tlog")
    logs = {}
    for c in cases + ([tlog] if pair_runs else []):
        logs[c], how = ensure_log(c, a.cache)
        _progress(t0, f"{c.name}: {how}")

    warm = [c for c in cases if c.minutes == min(lengths)][:1]
    for c in warm + ([tlog] if pair_runs else []):
        w = calibrate(logs[c], runs / f"warmup-{c.name}.json", a.timeout, a.mem_limit)
        _progress(t0, f"warm-up fprlog calibrate {c.name} (untimed): {w['status']}, "
                      f"{w['wall_s']:.0f} s")
    if pair_runs:
        w = baseline(logs[tlog], runs / "warmup-baseline.json", a.timeout, a.mem_limit)
        _progress(t0, f"warm-up baseline {tlog.name} (untimed): {w['status']}, {w['wall_s']:.0f} s")

    rows = []
    for c in cases:
        r = score(c, logs[c], calibrate(logs[c], runs / f"{c.name}.json", a.timeout, a.mem_limit))
        r["quick"] = q
        rows.append(r)
        _progress(t0, _run_line(r))
    pairs = []
    for i in range(pair_runs):
        f = calibrate(logs[tlog], runs / f"pair{i + 1}-fprlog.json", a.timeout, a.mem_limit)
        f.pop("report", None)
        b = baseline(logs[tlog], runs / f"pair{i + 1}-baseline.json", a.timeout, a.mem_limit)
        ratio = f["wall_s"] / b["wall_s"] if f["status"] == b["status"] == "ok" else None
        pairs.append({"fprlog": f, "baseline": b, "ratio": ratio})
        _progress(t0, f"tlog pair {i + 1}: fprlog {f['status']} {f['wall_s']:.1f} s, baseline "
                      f"{b['status']} {b['wall_s']:.1f} s, ratio "
                      f"{'-' if ratio is None else f'{ratio:.2f}'}")
    header["load_end"] = list(os.getloadavg())
    header["total_s"] = time.perf_counter() - t0
    res = {"header": header, "rows": rows, "pairs": pairs,
           "targets": targets(rows, pairs, lengths, q)}
    text = render(res)
    md.parent.mkdir(parents=True, exist_ok=True)
    md.write_text(text, encoding="utf-8")
    js.write_text(json.dumps(res, indent=1, default=str), encoding="utf-8")
    print("\n" + text)
    print(f"results written to {md} and {js}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
