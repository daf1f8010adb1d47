"""Whole-process start-up of the CLI against issue 21's targets, side by side in one run.

Run: ``python benchmarks/bench_startup.py [--repeats 5] [--out FILE.md] [LOG]``

Times, each in a fresh process (process start, imports and numba's loading of its
cached scanners included: what a user waits for), the median of ``--repeats`` runs of

* ``fprlog --help`` (target: under 0.3 s);
* ``fprlog --version``;
* ``fprlog inspect LOG --json`` with the fast decoder, against the same command with
  ``FPRLOG_DECODER=pymavlink`` (the pymavlink script of ``bench_inspect.py``; target:
  the fast one at least 10x faster).

The commands run in alternating order (forward on even repeats, backward on odd ones)
so that all see the same machine load, after one untimed run of each (file cache,
numba's kernel cache). Both inspect runs must print the same JSON but for the
``decoder`` key. LOG defaults to a 38 MB simulated tlog (a 55-minute plane flight,
200 Hz IMU: ``fprlog simulate X.tlog --profile plane --seed 5 --duration 3300
--imu-rate 200``), written once to ``$FPRLOG_BENCH_DIR`` (default the system's temp
directory). ``--write-bytecode`` lets the timed processes keep .pyc files, as a
pip-installed fprlog has them, when ``PYTHONDONTWRITEBYTECODE`` is set. The table
and the machine line (date, CPU, load before and after) are
printed and written to ``benchmarks/results/bench_startup.md``; the exit code is 1
when the two inspect reports differ, else 0 (a missed target is printed as FAIL).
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

from fprlog.bench.machine import machine_line  # noqa: E402

OUT = REPO / "benchmarks" / "results" / "bench_startup.md"
#: the default log: what ``fprlog simulate`` is asked for, and its name
SIM_ARGS = ["--profile", "plane", "--seed", "5", "--duration", "3300", "--imu-rate", "200"]
SIM_NAME = "bench_startup_plane_3300s_200hz.tlog"
HELP_TARGET_S = 0.3
INSPECT_TARGET_X = 10.0


def _fprlog() -> list[str]:
    """The installed console script next to this Python, else ``python -m fprlog``."""
    script = Path(sys.executable).with_name("fprlog")
    return [str(script)] if script.exists() else [sys.executable, "-m", "fprlog"]


def default_log() -> Path:
    """The 38 MB simulated tlog, made on first use."""
    where = Path(os.environ.get("FPRLOG_BENCH_DIR", tempfile.gettempdir()))
    log = where / SIM_NAME
    if not log.exists():
        print(f"writing {log} (once) ...", file=sys.stderr)
        subprocess.run(_fprlog() + ["simulate", str(log)] + SIM_ARGS, check=True,
                       stdout=subprocess.DEVNULL)
    return log


def commands(log: Path) -> dict[str, tuple[list[str], dict[str, str]]]:
    """label -> (argv, extra environment)."""
    cli = _fprlog()
    out = {"fprlog --help": (cli + ["--help"], {}),
           "fprlog --version": (cli + ["--version"], {})}
    out["fprlog inspect LOG --json (fast)"] = (cli + ["inspect", str(log), "--json"],
                                               {"FPRLOG_DECODER": "fast"})
    out["pymavlink script (FPRLOG_DECODER=pymavlink)"] = (
        cli + ["inspect", str(log), "--json"], {"FPRLOG_DECODER": "pymavlink"})
    return out


#: --write-bytecode: let the timed processes cache their bytecode, as an installed package does
WRITE_BYTECODE = False


def _run(argv: list[str], env: dict[str, str]) -> tuple[float, str]:
    full = dict(os.environ, **env)
    if WRITE_BYTECODE:
        full.pop("PYTHONDONTWRITEBYTECODE", None)
    t0 = time.perf_counter()
    done = subprocess.run(argv, env=full, capture_output=True, text=True, check=True)
    return time.perf_counter() - t0, done.stdout


def _strip(report: object) -> object:
    """The report without the keys that name the decoder."""
    if isinstance(report, dict):
        return {k: _strip(v) for k, v in report.items() if k != "decoder"}
    if isinstance(report, list):
        return [_strip(v) for v in report]
    return report


def measure(log: Path, repeats: int) -> tuple[dict[str, list[float]], bool]:
    """Wall times (s) of every command over ``repeats`` alternating rounds; same reports?"""
    cmds = commands(log)
    outputs = {}
    for label, (argv, env) in cmds.items():    # untimed: file cache, numba's kernel cache
        outputs[label] = _run(argv, env)[1]
    times: dict[str, list[float]] = {label: [] for label in cmds}
    labels = list(cmds)
    for r in range(repeats):
        for label in (labels if r % 2 == 0 else labels[::-1]):
            dt, outputs[label] = _run(*cmds[label])
            times[label].append(dt)
    fast, slow = (json.loads(outputs[k]) for k in labels[2:4])
    return times, _strip(fast) == _strip(slow)


def _no_pyc() -> bool:
    return bool(os.environ.get("PYTHONDONTWRITEBYTECODE")) and not WRITE_BYTECODE


def table(log: Path, times: dict[str, list[float]], same: bool, repeats: int,
          before: str, after: str) -> tuple[str, bool]:
    """The markdown result and whether every target was met."""
    med = {k: statistics.median(v) for k, v in times.items()}
    labels = list(times)
    speedup = med[labels[3]] / med[labels[2]]
    help_ok = med[labels[0]] < HELP_TARGET_S
    insp_ok = speedup >= INSPECT_TARGET_X
    verdict = {True: "pass", False: "FAIL"}
    pyc = ("off (PYTHONDONTWRITEBYTECODE is set: every module is compiled from source "
           "in every run)" if _no_pyc() else "on")
    rows = [
        (labels[0], f"under {HELP_TARGET_S:g} s", verdict[help_ok]),
        (labels[1], "-", "-"),
        (labels[2], f"at least {INSPECT_TARGET_X:g}x faster than the pymavlink script: "
                    f"{speedup:.1f}x", verdict[insp_ok]),
        (labels[3], "(the reference)", "-"),
    ]
    lines = [f"Whole-process wall time, median of {repeats} fresh processes each, in alternating "
             f"order; `LOG` = {log.name} ({log.stat().st_size / 1e6:.2f} MB); "
             f"inspect reports identical but for `decoder`: {'yes' if same else 'NO'}; "
             f"bytecode cache (.pyc) {pyc}.",
             "", f"- start: {before}", f"- end: {after}", "",
             "| command | median (s) | range (s) | target | result |", "|---|---:|---:|---|---|"]
    for label, target, result in rows:
        v = times[label]
        lines.append(f"| `{label}` | {med[label]:.3f} | {min(v):.3f}-{max(v):.3f} | "
                     f"{target} | {result} |")
    return "\n".join(lines) + "\n", help_ok and insp_ok


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log", nargs="?", type=Path,
                    help="the tlog to inspect [default: a 38 MB simulated one]")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--write-bytecode", action="store_true",
                    help="drop PYTHONDONTWRITEBYTECODE for the timed processes (the untimed "
                         "first run writes the .pyc files an installed package has)")
    args = ap.parse_args(argv)
    global WRITE_BYTECODE
    WRITE_BYTECODE = args.write_bytecode
    if shutil.which(_fprlog()[0]) is None and not Path(_fprlog()[0]).exists():
        print("fprlog is not installed in this Python", file=sys.stderr)
        return 2
    log = args.log or default_log()
    before = machine_line()
    times, same = measure(log, args.repeats)
    text, _ = table(log, times, same, args.repeats, before, machine_line())
    print(text, end="")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
