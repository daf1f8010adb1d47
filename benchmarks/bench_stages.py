"""Per-stage time of ``fprlog calibrate`` for two checkouts side by side (issue 28).

Run: ``.venv/bin/python benchmarks/bench_stages.py --base REV LOG [LOG ...] [--repeats N]
[--md FILE]``.

``REV`` (a commit, default ``main``) is exported with ``git archive`` into a temporary
folder; this checkout's ``fprlog`` is the other side. Each log is calibrated
``fprlog calibrate LOG --json J -q`` (default options, UKF included) in fresh processes,
the two sides alternating (base, this, this, base, ...), after one untimed warm-up each.
Each side has its own kernel cache (``FPRLOG_CACHE_DIR`` in the temporary folder), so
that neither recompiles the other's changed kernels. On a shared machine the absolute
seconds move with the load; the ratios within one pair (this / base, identifiability /
fit) are the figures to read. Measured per run: wall and CPU time, peak RSS
(``ru_maxrss`` of the child), the report's ``timing`` per stage, and whether the two
sides' reports agree (every number except the timings, with the largest relative
difference).

Results: benchmarks/results/bench_stages.md (``--md``).
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
RESULTS = HERE / "results"
#: report keys that hold times, left out of the comparison
_TIMES = {"timing", "elapsed_s"}


def _export(rev: str, into: Path) -> str:
    """``git archive`` of ``rev``'s fprlog/ into ``into``; its short commit."""
    commit = subprocess.run(["git", "rev-parse", "--short", rev], cwd=REPO, check=True,
                            capture_output=True, text=True).stdout.strip()
    archive = subprocess.run(["git", "archive", commit, "fprlog"], cwd=REPO, check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    return commit


def _run(code: Path, cache: Path, log: Path, out: Path) -> dict:
    """One ``fprlog calibrate`` of ``log`` with the package in ``code``."""
    env = {**os.environ, "PYTHONPATH": str(code), "FPRLOG_CACHE_DIR": str(cache)}
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    out.unlink(missing_ok=True)
    with open(out.with_suffix(".err"), "w") as err:
        # run from the side's folder: ``python -m`` puts the working folder first on the path
        proc = subprocess.Popen([sys.executable, "-m", "fprlog", "calibrate", str(log),
                                 "--json", str(out), "-q"], env=env, cwd=code,
                                stdout=subprocess.DEVNULL, stderr=err)
        _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    ok = os.waitstatus_to_exitcode(status) == 0 and out.is_file()
    report = json.loads(out.read_text()) if ok else {}
    return {"ok": ok, "wall_s": wall, "cpu_s": usage.ru_utime + usage.ru_stime,
            "peak_mb": usage.ru_maxrss / 1024, "load": load,
            "timing": report.get("timing", {}), "report": report}


def _numbers(a, b, path: str = "") -> tuple[float, list[str]]:
    """Largest relative difference of two reports' numbers, and the paths that differ in
    kind (timings left out)."""
    worst, other = 0.0, []
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k in _TIMES:
                continue
            if k not in a or k not in b:
                other.append(f"{path}/{k}")
                continue
            w, o = _numbers(a[k], b[k], f"{path}/{k}")
            worst, other = max(worst, w), other + o
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            w, o = _numbers(x, y, f"{path}[{i}]")
            worst, other = max(worst, w), other + o
    elif (isinstance(a, (int, float)) and isinstance(b, (int, float))
          and not isinstance(a, bool) and not isinstance(b, bool)):
        if a != b:
            worst = abs(a - b) / max(abs(a), abs(b))
    elif a != b:
        other.append(path)
    return worst, other


def _stages(t: dict) -> str:
    return ", ".join(f"{k} {v:.2f}" for k, v in t.items() if k != "total")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("logs", nargs="+", type=Path)
    ap.add_argument("--base", default="main", help="the other side's commit [main]")
    ap.add_argument("--repeats", type=int, default=2, help="pairs per log [2]")
    ap.add_argument("--md", type=Path, default=RESULTS / "bench_stages.md")
    ap.add_argument("--caches", type=Path, default=None,
                    help="keep the two kernel caches in DIR/base and DIR/this, reused by "
                    "later runs [new ones in the temporary folder]")
    a = ap.parse_args(argv)
    logs = [p.resolve() for p in a.logs]
    sys.path.insert(0, str(REPO))
    from fprlog.bench.machine import machine_line

    sys.path.insert(0, str(HERE))
    from bench_accuracy import fprlog_commit

    tmp = Path(tempfile.mkdtemp(prefix="fprlog_bench_stages_"))
    (tmp / "base").mkdir()
    base_commit = _export(a.base, tmp / "base")
    caches = a.caches.resolve() if a.caches else tmp
    sides = {"base": (tmp / "base", caches / "base"), "this": (REPO, caches / "this")}
    command = "python " + " ".join(shlex.quote(x) for x in [os.path.relpath(__file__, REPO)]
                                   + (argv if argv is not None else sys.argv[1:]))
    lines = ["# bench_stages: calibrate's stages, two checkouts side by side", "",
             f"- command: `{command}`",
             f"- start: {machine_line()}",
             f"- base: {base_commit} (`git archive`); this: {fprlog_commit()}",
             "- fresh process per run, sides alternating after one untimed warm-up each, "
             "each side with its own kernel cache; `fprlog calibrate LOG --json J -q`", ""]
    print(lines[3], flush=True)
    summary = ["| log | this / base wall (median) | identifiability / fit, base | "
               "identifiability / fit, this | peak MB base / this | reports agree |",
               "|---|---|---|---|---|---|"]
    runs = ["| log | pair | side | load | wall s | CPU s | peak MB | stages (s) |",
            "|---|---|---|---|---|---|---|---|"]
    for log in logs:
        for side, (code, cache) in sides.items():
            w = _run(code, cache, log, tmp / f"warm-{side}.json")
            print(f"{log.name}: warm-up {side} {'ok' if w['ok'] else 'FAILED'} "
                  f"{w['wall_s']:.1f} s", flush=True)
        got = {"base": [], "this": []}
        for i in range(a.repeats):
            order = ["base", "this"] if i % 2 == 0 else ["this", "base"]
            for side in order:
                code, cache = sides[side]
                r = _run(code, cache, log, tmp / f"{side}.json")
                got[side].append(r)
                t = r["timing"]
                runs.append(f"| {log.name} | {i + 1} | {side} | {r['load']:.1f} | "
                            f"{r['wall_s']:.1f} | {r['cpu_s']:.1f} | {r['peak_mb']:.0f} | "
                            f"{_stages(t)} |")
                print(runs[-1], flush=True)
        ok = all(r["ok"] for s in got.values() for r in s)
        if not ok:
            summary.append(f"| {log.name} | failed | | | | |")
            continue
        ratio = statistics.median(t["wall_s"] / b["wall_s"]
                                  for t, b in zip(got["this"], got["base"]))

        def ident(rs: list[dict]) -> str:
            v = [r["timing"]["identifiability"] / r["timing"]["fit"] for r in rs]
            return f"{statistics.median(v):.2f} ({', '.join(f'{x:.2f}' for x in v)})"

        worst, other = _numbers(got["base"][0]["report"], got["this"][0]["report"])
        agree = ("bit-identical" if worst == 0 and not other else
                 f"max relative difference {worst:.2g}" + (f"; differ: {', '.join(other[:5])}"
                                                           if other else ""))
        peak = (f"{max(r['peak_mb'] for r in got['base']):.0f} / "
                f"{max(r['peak_mb'] for r in got['this']):.0f}")
        summary.append(f"| {log.name} | {ratio:.2f} | {ident(got['base'])} | "
                       f"{ident(got['this'])} | {peak} | {agree} |")
    lines += summary + ["", "## Every run", ""] + runs + [
        "", f"- end: {time.strftime('%Y-%m-%dT%H:%M:%S')}; load average "
            f"{', '.join(f'{x:.1f}' for x in os.getloadavg())}"]
    a.md.parent.mkdir(parents=True, exist_ok=True)
    a.md.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(summary))
    print(f"results written to {a.md}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
