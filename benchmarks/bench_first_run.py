"""The README's main command on a fresh install against the same command warm (issue 28).

Run: ``python benchmarks/bench_first_run.py [--pairs 3] [--md FILE]``

Each pair runs, in fresh processes, the ``fprlog calibrate`` of the README's main command
(``sample_logs/m3_plane.tlog --json ... --html ...``):

* **first run**: an empty kernel cache (``FPRLOG_CACHE_DIR`` a new folder) and no
  bytecode of fprlog's own modules (its ``__pycache__`` folders removed, as after a
  fresh ``pip install -e .``; the dependencies keep theirs, as pip compiles them on
  install), so every kernel compiles;
* **warm**: the same command right after, on the cache the first run filled.

Measured per run: wall time, CPU time (the child's user + system), peak memory, the
JSON report's stage times (``timing``: read ... onboard and ``outputs``, the HTML
report's building) and what the process spent outside them (wall - sum of the stages:
start-up, imports, printing). Also ``fprlog --help``, the median of 5.

Targets (issue 28): first run - warm <= 10 s (median of the pairs); warm time outside
the stages <= 2 s; ``fprlog --help`` < 0.3 s. The results, with the date, commit,
machine and load, go to ``benchmarks/results/bench_first_run.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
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

OUT = REPO / "benchmarks" / "results" / "bench_first_run.md"
SAMPLE = REPO / "sample_logs" / "m3_plane.tlog"
FIRST_RUN_EXTRA_S = 10.0
OUTSIDE_S = 2.0
HELP_S = 0.3


def _fprlog() -> list[str]:
    script = Path(sys.executable).with_name("fprlog")
    return [str(script)] if script.exists() else [sys.executable, "-m", "fprlog"]


def _drop_bytecode() -> None:
    for d in (REPO / "fprlog").rglob("__pycache__"):
        shutil.rmtree(d, ignore_errors=True)


def _timed(cmd: list[str], env: dict[str, str]) -> dict[str, float]:
    """Wall, CPU (s) and peak RSS (MB) of one child process (``wait4``)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, ru = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
    code = os.waitstatus_to_exitcode(status)
    if code != 0:
        raise SystemExit(f"{' '.join(cmd)} exited {code}: {err.strip()[-400:]}")
    return {"wall": wall, "cpu": ru.ru_utime + ru.ru_stime, "peak_mb": ru.ru_maxrss / 1024}


def _calibrate(out: Path, cache: Path) -> dict:
    env = {**os.environ, "FPRLOG_CACHE_DIR": str(cache)}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    js, html = out / "m3_plane.json", out / "m3_plane.html"
    cmd = _fprlog() + ["calibrate", str(SAMPLE), "--json", str(js), "--html", str(html)]
    run = _timed(cmd, env)
    timing = json.loads(js.read_text())["timing"]
    stages = {k: v for k, v in timing.items() if k != "total"}
    run.update(stages=stages, outside=run["wall"] - sum(stages.values()),
               load=os.getloadavg()[0])
    return run


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--md", type=Path, default=OUT)
    args = ap.parse_args(argv)
    start = machine_line()
    pairs = []
    with tempfile.TemporaryDirectory(prefix="fprlog_first_run_") as tmp:
        tmp = Path(tmp)
        for k in range(args.pairs):
            cache = tmp / f"cache{k}"
            _drop_bytecode()
            cold = _calibrate(tmp, cache)
            warm = _calibrate(tmp, cache)
            pairs.append((cold, warm))
            print(f"pair {k + 1}: first run {cold['wall']:.1f} s, warm {warm['wall']:.1f} s "
                  f"(outside the stages {warm['outside']:.2f} s), load {cold['load']:.1f}",
                  flush=True)
        env = dict(os.environ)
        helps = sorted(_timed(_fprlog() + ["--help"], env)["wall"] for _ in range(5))
    end = machine_line()
    extra = statistics.median(c["wall"] - w["wall"] for c, w in pairs)
    outside = statistics.median(w["outside"] for _, w in pairs)
    help_s = statistics.median(helps)
    verdict = lambda ok: "met" if ok else "NOT met"  # noqa: E731
    rows = []
    for k, (c, w) in enumerate(pairs, 1):
        for name, r in (("first run", c), ("warm", w)):
            st = ", ".join(f"{s} {v:.2f}" for s, v in r["stages"].items())
            rows.append(f"| {k} | {name} | {r['wall']:.1f} | {r['cpu']:.1f} | {r['peak_mb']:.0f} | "
                        f"{r['outside']:.2f} | {r['load']:.1f} | {st} |")
    md = "\n".join([
        "# First run against warm: the README's main command",
        "",
        f"Command: `python benchmarks/bench_first_run.py --pairs {args.pairs}` at "
        f"{fprlog_commit()}: `fprlog calibrate sample_logs/m3_plane.tlog --json ... --html ...`, "
        "each run a fresh process; first run with an empty kernel cache and no bytecode of "
        "fprlog's modules, warm right after on the filled cache.",
        "",
        f"- start: {start}",
        f"- end: {end}",
        "",
        "| target | measured | result |",
        "|---|---|---|",
        f"| first run - warm <= {FIRST_RUN_EXTRA_S:.0f} s (median of pairs) | {extra:.1f} s | "
        f"{verdict(extra <= FIRST_RUN_EXTRA_S)} |",
        f"| warm: time outside the stages <= {OUTSIDE_S:.0f} s (median) | {outside:.2f} s | "
        f"{verdict(outside <= OUTSIDE_S)} |",
        f"| `fprlog --help` < {HELP_S} s (median of 5) | {help_s:.3f} s | "
        f"{verdict(help_s < HELP_S)} |",
        "",
        "| pair | run | wall s | CPU s | peak MB | outside stages s | load | stages (s) |",
        "|---|---|---|---|---|---|---|---|",
        *rows,
        "",
    ])
    args.md.write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
