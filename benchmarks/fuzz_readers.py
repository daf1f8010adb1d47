"""Long fuzzing run of the log readers: mutated copies of simulated and real logs.

Each case takes one seed log (short simulated plane/copter flights written as tlog,
DataFlash and CSV by ``fprlog.sim``; the first 96-256 kB of every real log in
``../shared/real_logs``, copied, never written back), applies one mutation from
``tests/fuzz_support.py`` (bit flips, truncation, duplicated / reordered /
zero-filled chunks, garbage, duplicated / reordered records, huge length fields,
non-UTF-8 strings, NaN/inf floats, time stamps jumping) and reads it with
``fprlog.io.read_log`` and ``fprlog.prepare.prepare``. A case passes when it ends
in a read that keeps the FlightLog invariants or in an ``FprlogError`` with a
one-line message naming the file.

Bounds: cases run in worker processes, each with an address-space limit
(``RLIMIT_AS``, ``--memory-mb``) so that unbounded allocation becomes a
``MemoryError`` (counted as a ``memory`` failure) instead of swapping the machine,
and each case with a time limit: ``SIGALRM`` inside the worker after
``--timeout`` s, and the parent kills a worker that has not answered
``--timeout`` + 10 s after the case was sent (a ``hang``) and starts a new one.
Peak memory is the workers' maximum resident set size (``ru_maxrss``).

Usage::

    python benchmarks/fuzz_readers.py --cases 20000 --workers 2
    python benchmarks/fuzz_readers.py --cases 200 --json out.json   # quick check

The case list is a pure function of ``--cases`` and ``--seed``, so a failure can be
replayed with ``--replay CASE_ID``.
"""

from __future__ import annotations

import argparse
import collections
import datetime
import json
import multiprocessing as mp
import os
import pathlib
import platform
import re
import resource
import sys
import tempfile
import time
import traceback

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))

import fuzz_support as fs  # noqa: E402

REAL_LOGS = pathlib.Path(os.environ.get("FPRLOG_REAL_LOGS", REPO.parent / "shared" / "real_logs"))


def seed_files(workdir: pathlib.Path) -> list[tuple[str, str, pathlib.Path]]:
    """(name, format, path of the seed bytes) for every simulated and real seed."""
    seeds = [(p.name, fs.format_of(p), p) for p in fs.simulated_seeds(workdir / "sim")]
    if REAL_LOGS.is_dir():
        for p in sorted(REAL_LOGS.iterdir()):
            if p.suffix.lower() in (".tlog", ".bin", ".ulg"):
                copy = workdir / "real" / p.name
                copy.parent.mkdir(parents=True, exist_ok=True)
                copy.write_bytes(fs.real_seed_bytes(p))
                seeds.append((p.name, fs.format_of(p), copy))
    return seeds


def case_plan(n_cases: int, n_seeds: int, seed: int) -> list[tuple[int, int, str, int]]:
    """(case id, seed index, mutation, mutation seed): every seed meets every mutation in turn."""
    names = list(fs.MUTATIONS)
    return [(i, i % n_seeds, names[(i // n_seeds) % len(names)], seed * 1_000_003 + i)
            for i in range(n_cases)]


def _worker(conn, seeds, memory_mb: int, timeout: float, tmp: str) -> None:
    limit = memory_mb * 1024 * 1024
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    import logging

    logging.disable(logging.CRITICAL)
    import warnings

    warnings.simplefilter("ignore")
    data = {i: p.read_bytes() for i, (_, _, p) in enumerate(seeds)}
    base_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    conn.send(("ready", base_rss))
    while True:
        try:
            job = conn.recv()
        except EOFError:   # the parent is gone
            return
        if job is None:
            return
        case, si, mutation, mseed = job
        name, fmt, _ = seeds[si]
        t0 = time.perf_counter()
        try:
            blob = fs.mutate(data[si], mutation, mseed, fmt)
            path = pathlib.Path(tmp) / f"case{pathlib.Path(name).suffix}"
            path.write_bytes(blob)
            with fs.time_limit(timeout):
                out = fs.check_case(path)
        except fs.CaseTimeout:
            out = fs.Outcome("hang", f"over {timeout} s (alarm)")
        except MemoryError:
            out = fs.Outcome("memory", "MemoryError outside the reader")
        except Exception as exc:  # noqa: BLE001 - a harness error is reported, not hidden
            out = fs.Outcome("crash", "harness: " + traceback.format_exc(limit=3)[-300:], repr(exc))
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        conn.send((case, out.kind, out.detail, out.error[:300], out.repairs,
                   time.perf_counter() - t0, rss))


class Pool:
    """Worker processes fed one case at a time; a silent worker is killed and replaced."""

    def __init__(self, n: int, seeds, memory_mb: int, timeout: float, tmp: pathlib.Path) -> None:
        self.args = (seeds, memory_mb, timeout)
        self.tmp = tmp
        self.timeout = timeout
        self.ctx = mp.get_context("fork")
        self.slots = [self._start(k) for k in range(n)]
        self.base_rss = []
        for s in self.slots:
            self.base_rss.append(s["conn"].recv()[1])

    def _start(self, k: int) -> dict:
        parent, child = self.ctx.Pipe()
        d = self.tmp / f"w{k}"
        d.mkdir(exist_ok=True)
        p = self.ctx.Process(target=_worker, args=(child, *self.args, str(d)), daemon=True)
        p.start()
        return {"proc": p, "conn": parent, "job": None, "sent": 0.0, "k": k}

    def restart(self, slot: dict) -> None:
        slot["proc"].kill()
        slot["proc"].join()
        new = self._start(slot["k"])
        new["conn"].recv()
        slot.update(new)


def run(n_cases: int, *, workers: int = 2, memory_mb: int = 1536, timeout: float = 10.0,
        seed: int = 0, progress: bool = False, only: list[int] | None = None) -> dict:
    """Run the cases and return the summary (see :func:`report`)."""
    t_start = time.time()
    with tempfile.TemporaryDirectory(prefix="fprlog-fuzz-") as tmp:
        tmp = pathlib.Path(tmp)
        seeds = seed_files(tmp)
        plan = case_plan(n_cases, len(seeds), seed)
        if only is not None:
            plan = [c for c in plan if c[0] in set(only)]
        pool = Pool(workers, seeds, memory_mb, timeout, tmp)
        todo = collections.deque(plan)
        results, peak_rss, slowest = [], max(pool.base_rss), (0.0, None)
        hard = timeout + 10.0
        while todo or any(s["job"] for s in pool.slots):
            for s in pool.slots:
                if s["job"] is None and todo:
                    s["job"] = todo.popleft()
                    s["sent"] = time.time()
                    s["conn"].send(s["job"])
            ready = mp.connection.wait([s["conn"] for s in pool.slots if s["job"]], timeout=1.0)
            for s in pool.slots:
                if s["job"] is None:
                    continue
                if s["conn"] in ready:
                    try:
                        case, kind, detail, error, repairs, dt, rss = s["conn"].recv()
                    except EOFError:   # the worker died (e.g. killed by the OOM killer)
                        case, kind, detail, error, repairs, dt, rss = (
                            s["job"][0], "crash", "worker process died", "", 0,
                            time.time() - s["sent"], 0)
                        pool.restart(s)
                    results.append((s["job"], kind, detail, error, repairs, dt))
                    peak_rss = max(peak_rss, rss)
                    slowest = max(slowest, (dt, s["job"][0]), key=lambda x: x[0])
                    s["job"] = None
                elif time.time() - s["sent"] > hard:
                    results.append((s["job"], "hang", f"no answer after {hard} s; killed", "",
                                    0, hard))
                    s["job"] = None
                    pool.restart(s)
            if progress and results and len(results) % 500 == 0:
                print(f"  {len(results)}/{len(plan)} cases, {time.time() - t_start:.0f} s",
                      file=sys.stderr, flush=True)
        for s in pool.slots:
            s["conn"].send(None)
            s["proc"].join(5)
        return summarize(results, seeds, time.time() - t_start, peak_rss, pool.base_rss,
                         slowest, workers, memory_mb, timeout)


def summarize(results, seeds, wall, peak_rss, base_rss, slowest, workers, memory_mb, timeout):
    by_format = collections.defaultdict(collections.Counter)
    by_mutation = collections.defaultdict(collections.Counter)
    failures = []
    reasons = collections.Counter()
    times = []
    repaired = 0
    for (case, si, mutation, mseed), kind, detail, error, repairs, dt in results:
        fmt = seeds[si][1]
        by_format[fmt][kind] += 1
        by_mutation[mutation][kind] += 1
        times.append(dt)
        repaired += kind == "read" and repairs > 0
        if kind == "refused":
            reasons[_reason(error)] += 1
        if kind not in ("read", "refused"):
            failures.append({"case": case, "seed": seeds[si][0], "mutation": mutation,
                             "kind": kind, "detail": detail, "error": error})
    times.sort()
    return {
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "machine": f"{platform.node()} {platform.machine()} {os.cpu_count()} cpu "
                   f"{platform.system()} {platform.release()}, Python {platform.python_version()}",
        "cases": len(results), "wall_s": round(wall, 1), "workers": workers,
        "memory_limit_mb": memory_mb, "timeout_s": timeout,
        "seeds": [f"{n} ({f})" for n, f, _ in seeds],
        "by_format": {k: dict(v) for k, v in sorted(by_format.items())},
        "by_mutation": {k: dict(v) for k, v in sorted(by_mutation.items())},
        "failures": failures,
        "refusal_reasons": dict(reasons.most_common(25)),
        "reads_with_repairs_counted": repaired,
        "case_time_s": {"median": round(times[len(times) // 2], 3) if times else 0,
                        "p99": round(times[int(len(times) * 0.99)], 3) if times else 0,
                        "max": round(slowest[0], 3), "slowest_case": slowest[1]},
        "peak_rss_mb": round(peak_rss / 1024, 1),
        "worker_rss_after_import_mb": round(max(base_rss) / 1024, 1),
    }


def _reason(error: str) -> str:
    """An error message without the temporary path and with numbers collapsed."""
    text = re.sub(r"\S*case\.\w+: ", "", error)
    text = re.sub(r"b'.*?'|'.*?'", "'...'", text)
    return re.sub(r"\d+(\.\d+)?", "N", text)[:140]


def report(summary: dict) -> str:
    """The summary as the markdown kept in ``benchmarks/results/fuzz_readers.md``."""
    kinds = ["read", "refused", "crash", "internal", "invalid", "unclear", "hang", "memory"]
    lines = [f"- date: {summary['date']}", f"- machine: {summary['machine']}",
             f"- cases: {summary['cases']} in {summary['wall_s']} s wall "
             f"({summary['workers']} workers, limit {summary['timeout_s']} s per case and "
             f"{summary['memory_limit_mb']} MB address space per worker)",
             f"- failures (crash, internal, invalid, unclear, hang, memory): "
             f"{len(summary['failures'])}",
             f"- reads with repairs counted: {summary['reads_with_repairs_counted']}",
             f"- time per case: median {summary['case_time_s']['median']} s, p99 "
             f"{summary['case_time_s']['p99']} s, max {summary['case_time_s']['max']} s",
             f"- peak resident memory of a worker: {summary['peak_rss_mb']} MB "
             f"({summary['worker_rss_after_import_mb']} MB after imports)", "",
             "| format | cases | " + " | ".join(kinds) + " |",
             "|---|---:|" + "---:|" * len(kinds)]
    for title, table in (("format", summary["by_format"]), ("mutation", summary["by_mutation"])):
        if title == "mutation":
            lines += ["", "| mutation | cases | " + " | ".join(kinds) + " |",
                      "|---|---:|" + "---:|" * len(kinds)]
        for name, c in table.items():
            lines.append(f"| {name} | {sum(c.values())} | "
                         + " | ".join(str(c.get(k, 0)) for k in kinds) + " |")
    lines += ["", "Most frequent refusals (FprlogError messages, numbers as N):", ""]
    lines += [f"- {n} x {r}" for r, n in summary["refusal_reasons"].items()]
    if summary["failures"]:
        lines += ["", "Failures:", ""]
    for f in summary["failures"][:30]:
        lines.append(f"- case {f['case']} {f['seed']} {f['mutation']}: {f['kind']} "
                     f"{f['detail']} {f['error']}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=20000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--memory-mb", type=int, default=1536)
    ap.add_argument("--timeout", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--replay", type=int, nargs="*", help="run only these case ids")
    ap.add_argument("--json", type=pathlib.Path, help="also write the summary as JSON")
    args = ap.parse_args(argv)
    summary = run(args.cases, workers=args.workers, memory_mb=args.memory_mb,
                  timeout=args.timeout, seed=args.seed, progress=True, only=args.replay)
    print(report(summary))
    if args.json:
        args.json.write_text(json.dumps(summary, indent=1))
    return 0 if not summary["failures"] else 1


if __name__ == "__main__":
    sys.exit(main())
