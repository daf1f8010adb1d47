"""Accuracy and cost of the optimizers on the study's test sets and standard problems.

For each method and scenario: starting points drawn as the study drew them
(uniform in truth +- instrument range, seeded), one run per start, then the
study's indices (sec. 3.3): I4,% of the mode estimate I1 (percent of the full
width 2 x range, as the original's tables), I2 (smallest infinity-norm distance
of any run from truth, %), I3 (mean model simulations per run); plus the worst
single run's I4,%, the most simulations any run needed before its best point
was within 5 % and 1 % (I4,%), the success rate and the mean wall time per run.

Usage (from the repository root)::

    python benchmarks/bench_optimizers.py                       # set 4, noise 0, 20 starts
    python benchmarks/bench_optimizers.py --sets 4 5 --noise 0 1 --starts 20 \
        --out benchmarks/results/optimizers_sets45.md
    python benchmarks/bench_optimizers.py --testproblems --methods gauss-newton cg
    python benchmarks/bench_optimizers.py --conditioning --methods gradient cg --starts 5 \
        --options '{"x_scale": "bounds", "max_iter": 300}'

The table is printed and, with ``--out``, written as Markdown (with the command).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

import fprlog.optimizers as opt
from fprlog.optimizers.testproblems import TEST_PROBLEMS
from fprlog.bench.indices import percent_error, study_indices

DETERMINISTIC = ["gauss-newton", "levenberg-marquardt", "dogleg", "pcg", "cg", "gradient",
                 "nelder-mead"]


def study_starts(lo: np.ndarray, hi: np.ndarray, n: int, seed: int) -> np.ndarray:
    """The study's starting points: uniform in truth +- range (the bounds)."""
    return np.random.default_rng(seed).uniform(lo, hi, size=(n, lo.size))


def run_study(method: str, test_set: int, noise: float, starts: int, seed: int,
              options: dict) -> dict:
    from fprlog.bench.scenarios import study_problem

    problem, x_true = study_problem(test_set=test_set, noise=noise, seed=seed)
    lo, hi = problem.bounds
    est, nfev, ok, secs = [], [], 0, []
    reach = {5.0: [], 1.0: []}
    for k, x0 in enumerate(study_starts(lo, hi, starts, seed)):
        res = opt.minimize(problem, x0, method=method, rng=seed + k, options=options)
        est.append(res.x)
        nfev.append(res.nfev)
        ok += bool(res.success)
        secs.append(res.elapsed_s)
        for level, found in reach.items():
            found.append(_first_below(res.history, x_true, lo, hi, level))
    est = np.array(est)
    ind = study_indices(est, x_true, lo, hi, nfev)
    runs = [_i4_pct(e, x_true, lo, hi) for e in est]
    return {"scenario": f"set {test_set}, noise {noise:g}x", "method": method,
            "I4_pct": ind.I4_pct, "worst_run_I4_pct": max(runs),
            "I2_pct": ind.I2, "I3_nfev_mean": ind.I3, "nfev_max": int(max(nfev)),
            "nfev_to_5pct_max": _worst(reach[5.0]), "nfev_to_1pct_max": _worst(reach[1.0]),
            "success": f"{ok}/{starts}", "s_per_run": float(np.mean(secs))}


def _i4_pct(x, x_true, lo, hi) -> float:
    """One estimate's I4,%: Euclidean norm of its percent errors (of the full widths)."""
    return float(np.linalg.norm(percent_error(x, x_true, lo, hi)))


def _first_below(history, x_true, lo, hi, level: float) -> int | None:
    """Simulations after which the run's best point first had I4,% < level (None: never)."""
    for entry in history:
        if _i4_pct(entry.x, x_true, lo, hi) < level:
            return entry.nfev
    return None


def _worst(counts: list[int | None]) -> int | str:
    return "never" if None in counts else int(max(counts))


def conditioning(test_set: int) -> list[dict]:
    """cond(J^T J) at the truth under each scaling the derivative methods offer."""
    from fprlog.bench.scenarios import study_problem
    from fprlog.optimizers._lsq import jacobian_scale

    problem, x_true = study_problem(test_set=test_set, noise=0.0)
    lo, hi = problem.bounds
    J = problem.jacobian(x_true)
    scales = {"none": np.ones_like(lo), "bounds": hi - lo, "jac": jacobian_scale(J, hi - lo)}
    return [{"scenario": f"set {test_set}", "x_scale": name,
             "cond_JtJ": float(np.linalg.cond(J * sc) ** 2)} for name, sc in scales.items()]


def run_testproblem(method: str, name: str, options: dict) -> dict:
    p = TEST_PROBLEMS[name]()
    res = opt.minimize(p, p.x0, method=method, options=options)
    return {"scenario": name, "method": method,
            "error": float(np.linalg.norm(res.x - p.x_true)), "cost": res.cost,
            "I3_nfev_mean": float(res.nfev), "nit": res.nit,
            "success": "1/1" if res.success else "0/1", "s_per_run": res.elapsed_s}


def markdown(rows: list[dict]) -> str:
    """One Markdown table per kind of row (study scenarios, standard problems)."""
    fmt = lambda v: f"{v:.3g}" if isinstance(v, float) else str(v)  # noqa: E731
    tables = []
    for kind in dict.fromkeys(tuple(r) for r in rows):
        same = [r for r in rows if tuple(r) == kind]
        lines = ["| " + " | ".join(kind) + " |", "|" + "---|" * len(kind)]
        lines += ["| " + " | ".join(fmt(r[k]) for k in kind) + " |" for r in same]
        tables.append("\n".join(lines))
    return "\n\n".join(tables)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--methods", nargs="+", default=DETERMINISTIC)
    ap.add_argument("--sets", nargs="*", type=int, default=[4])
    ap.add_argument("--noise", nargs="+", type=float, default=[0.0])
    ap.add_argument("--starts", type=int, default=20)
    ap.add_argument("--seed", type=int, default=2007)
    ap.add_argument("--testproblems", action="store_true", help="also the standard problems")
    ap.add_argument("--options", default="{}", help="JSON options for every method")
    ap.add_argument("--conditioning", action="store_true",
                    help="also cond(J^T J) at the truth for each x_scale")
    ap.add_argument("--out", type=Path, help="write the Markdown table here")
    args = ap.parse_args(argv)
    options = json.loads(args.options)
    rows: list[dict] = []
    t0 = time.perf_counter()
    if args.conditioning:
        for test_set in args.sets:
            rows += conditioning(test_set)
    for method in args.methods:
        if args.testproblems:
            rows += [run_testproblem(method, name, options) for name in TEST_PROBLEMS]
        for test_set in args.sets:
            for noise in args.noise:
                rows.append(run_study(method, test_set, noise, args.starts, args.seed, options))
                print(markdown(rows[-1:]).splitlines()[-1], file=sys.stderr, flush=True)
    table = markdown(rows)
    print(table)
    if args.out:
        cmd = "python benchmarks/bench_optimizers.py " + " ".join(argv or sys.argv[1:])
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(f"Command: `{cmd}`  \nTotal wall time: {time.perf_counter() - t0:.0f} s "
                            "on the 2-core development machine.\n\n" + table + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
