"""``fprlog inspect`` wall time per log: the fast decoder vs pymavlink, side by side.

Run: ``/tmp/venv/bin/python benchmarks/bench_inspect.py [--repeats 5] [--out FILE.md] [LOG ...]``

Each repeat runs ``python -m fprlog inspect LOG --json`` once with
``FPRLOG_DECODER=pymavlink`` and once with ``FPRLOG_DECODER=fast`` (alternating which
goes first), each in a fresh process, so both see the same machine load; the table
gives the median wall time of each (process start, imports and numba's loading of
its cached scanners included: what a user waits for) and checks that both printed
the same JSON but for the ``decoder`` key. Logs: the tlog and ``.bin`` files in
``../shared/real_logs`` unless given.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
REAL_LOGS = Path(os.environ.get("FPRLOG_REAL_LOGS", REPO.parent / "shared" / "real_logs"))
DECODERS = ("pymavlink", "fast")


def _run(log: Path, decoder: str) -> tuple[float, dict]:
    env = dict(os.environ, FPRLOG_DECODER=decoder)
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "fprlog", "inspect", str(log), "--json"],
                         env=env, capture_output=True, text=True, check=True)
    return time.perf_counter() - t0, json.loads(out.stdout)


def _strip(report) -> object:
    """The report without the keys that name the decoder."""
    if isinstance(report, dict):
        return {k: _strip(v) for k, v in report.items() if k != "decoder"}
    if isinstance(report, list):
        return [_strip(v) for v in report]
    return report


def measure(log: Path, repeats: int) -> dict:
    """Median wall times (s) of both decoders over ``repeats`` alternating pairs of runs."""
    times = {d: [] for d in DECODERS}
    reports = {}
    for r in range(repeats):
        for d in (DECODERS if r % 2 == 0 else DECODERS[::-1]):
            dt, reports[d] = _run(log, d)
            times[d].append(dt)
    same = _strip(reports["fast"]) == _strip(reports["pymavlink"])
    med = {d: statistics.median(v) for d, v in times.items()}
    return {"log": log.name, "size_mb": log.stat().st_size / 1e6, "median": med,
            "speedup": med["pymavlink"] / med["fast"], "same_report": same}


def table(rows: list[dict], repeats: int) -> str:
    lines = [f"`fprlog inspect LOG --json`, median wall time of {repeats} runs each, "
             f"{os.cpu_count()} cores shared, Python {platform.python_version()}",
             "", "| log | MB | pymavlink (s) | fast (s) | speed-up | same report |",
             "|---|---:|---:|---:|---:|---|"]
    for r in rows:
        m = r["median"]
        lines.append(f"| {r['log']} | {r['size_mb']:.2f} | {m['pymavlink']:.2f} | "
                     f"{m['fast']:.2f} | {r['speedup']:.1f}x | {'yes' if r['same_report'] else 'NO'} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("logs", nargs="*", type=Path)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args(argv)
    logs = args.logs or sorted(p for p in REAL_LOGS.glob("*") if p.suffix in (".tlog", ".bin"))
    if not logs:
        print(f"no logs given and none in {REAL_LOGS}", file=sys.stderr)
        return 2
    rows = [measure(p, args.repeats) for p in logs]
    text = table(rows, args.repeats)
    print(text, end="")
    if args.out:
        args.out.write_text(text)
    return 0 if all(r["same_report"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
