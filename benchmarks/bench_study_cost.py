"""Where the full study's time goes, and the CPU time it will take (a projection).

For every scenario of the full study (13 algorithms x 5 sets x 4 noise levels, and
the ``gauss-newton/prewhitened`` rows of sets 3-5) this runs a sample of its
realizations exactly as the study runs them (``fprlog.bench.runner.run_realizations``,
one BLAS and one numba thread per process) and measures, per realization, the
process CPU time (``time.process_time``: the other users of a shared machine
matter less than for wall time), the model simulations, and the CPU spent in the
problem's simulations (``residuals_batch``) and complex-step Jacobians
(``residuals_and_jacobian``); the rest is optimizer overhead. Scaled by the
scenario's realizations (50 / 1) it projects the full run's CPU time, and
divided by the worker count its wall time on an otherwise idle machine.

Usage (from the repository root)::

    python benchmarks/bench_study_cost.py --jobs 2 --md benchmarks/results/study_cost.md
    python benchmarks/bench_study_cost.py --algorithms pcg --sets 5 --sample 10
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from fprlog.bench.runner import STUDY_ORDER, _worker_init, run_realizations, scenarios
from fprlog.bench.machine import machine_line
from fprlog.threads import single_threaded

_TIMED = ("residuals_batch", "residuals_and_jacobian")
_spent: dict[str, float] = defaultdict(float)


def _instrument() -> None:
    """Time the problem's simulations and Jacobians (CPU) in this process (once)."""
    from fprlog.model.problem import OutputErrorProblem as P

    if getattr(P, "_bench_timed", False):
        return
    for name in _TIMED:
        fn = getattr(P, name)

        def timed(self, *a, _fn=fn, _name=name, **k):
            c = time.process_time()
            try:
                return _fn(self, *a, **k)
            finally:
                _spent[_name] += time.process_time() - c

        setattr(P, name, timed)
    P._bench_timed = True


def _measure(sc, k: int) -> dict:
    _instrument()
    before = dict(_spent)
    with single_threaded():
        part = run_realizations(sc, k, k + 1)
    jac = _spent["residuals_and_jacobian"] - before.get("residuals_and_jacobian", 0.0)
    sim = _spent["residuals_batch"] - before.get("residuals_batch", 0.0)
    return {"cpu": part["cpu_s"], "wall": part["wall_s"], "nfev": part["nfev"][0],
            "jac": jac, "sim": sim}


def _sample(realizations: int, m: int) -> list[int]:
    return sorted(set(np.linspace(0, realizations - 1, min(m, realizations)).round().astype(int)
                      .tolist()))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--algorithms", nargs="+",
                    default=list(STUDY_ORDER) + ["gauss-newton/prewhitened"])
    ap.add_argument("--sets", nargs="+", type=int, default=[1, 2, 3, 4, 5])
    ap.add_argument("--noise", nargs="+", type=float, default=[0.0, 1.0, 2.0, 4.0])
    ap.add_argument("--sample", type=int, default=3,
                    help="realizations measured per scenario (evenly spaced among its 50)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--md", type=Path, default=None, help="write the Markdown table here")
    args = ap.parse_args(argv)
    plan = []
    for name in args.algorithms:
        sets = [s for s in args.sets if "/prewhitened" not in name or s >= 3]
        plan += scenarios([name], sets, args.noise)
    work = [(i, k) for i, sc in enumerate(plan) for k in _sample(sc.realizations, args.sample)]
    started = machine_line()
    t0 = time.perf_counter()
    got: dict[int, list[dict]] = defaultdict(list)
    if args.jobs <= 1:
        _instrument()
        for i, k in work:
            got[i].append(_measure(plan[i], k))
    else:
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(args.jobs, mp_context=ctx, initializer=_worker_init) as pool:
            futs = {pool.submit(_measure, plan[i], k): i for i, k in work}
            for f in as_completed(futs):
                got[futs[f]].append(f.result())
    wall = time.perf_counter() - t0
    per_alg: dict[str, dict[str, float]] = defaultdict(lambda: defaultdict(float))
    lines = []
    for i, sc in enumerate(plan):
        ms = got[i]
        scale = sc.realizations
        mean = {key: float(np.mean([m[key] for m in ms])) for key in ms[0]}
        a = per_alg[sc.label]
        for key in ("cpu", "jac", "sim", "nfev"):
            a[key] += mean[key] * scale
        a["scenarios"] += 1
        lines.append(f"| {sc.label} | {sc.test_set} | {sc.noise:g} | {len(ms)} | "
                     f"{1e3 * mean['cpu']:.0f} | {mean['nfev']:.0f} | "
                     f"{1e6 * mean['cpu'] / max(mean['nfev'], 1):.0f} | "
                     f"{mean['cpu'] * scale:.1f} |")
    total = sum(a["cpu"] for a in per_alg.values())
    out = [f"# Full-study cost, projected from sampled realizations", "",
           f"Command: `python benchmarks/bench_study_cost.py "
           f"{' '.join(argv if argv is not None else sys.argv[1:])}`  ",
           f"Started: {started}  ", f"Finished: {machine_line()}  ",
           f"Measured {len(work)} realizations of {len(plan)} scenarios in {wall:.0f} s "
           f"with {args.jobs} process(es). CPU = process CPU time (`time.process_time`), "
           "one BLAS and one numba thread per process.", "",
           "## Per algorithm (projected over all its scenarios x realizations)", "",
           "| algorithm | scenarios | CPU s | simulations | sim CPU s | Jacobian CPU s | "
           "optimizer overhead s | us CPU / simulation |", "|---|---|---|---|---|---|---|---|"]
    for name, a in sorted(per_alg.items(), key=lambda kv: -kv[1]["cpu"]):
        over = a["cpu"] - a["jac"] - a["sim"]
        out.append(f"| {name} | {a['scenarios']:.0f} | {a['cpu']:.0f} | {a['nfev']:.3g} | "
                   f"{a['sim']:.0f} | {a['jac']:.0f} | {over:.0f} | "
                   f"{1e6 * a['cpu'] / max(a['nfev'], 1):.0f} |")
    jobs_note = ("Projected wall time of the full run with `--jobs 2` on an idle 2-core "
                 f"machine: CPU / 2 + ~5 s of worker start-up = **{total / 2 / 60 + 5 / 60:.1f} "
                 f"min** (total projected CPU {total:.0f} s = {total / 60:.1f} min).")
    out += ["", jobs_note, "", "## Per scenario", "",
            "| algorithm | set | noise | sampled | CPU ms / realization | simulations / "
            "realization | us CPU / simulation | projected CPU s |",
            "|---|---|---|---|---|---|---|---|"] + lines
    text = "\n".join(out) + "\n"
    if args.md:
        args.md.parent.mkdir(parents=True, exist_ok=True)
        tmp = args.md.with_suffix(".tmp")
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, args.md)
    print(jobs_note, file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
