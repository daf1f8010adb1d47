"""Monte Carlo check of the Cramér-Rao bound with the prewhitened estimator.

For test sets with attitude outputs (3-5) and each noise level, K independent
noise draws of the scenario (seeds 1000..1000+K-1), each estimated by
Gauss-Newton on the prewhitened objective (``fprlog.bench.whitening``) and on the
study's output error, from a starting point drawn uniformly in the box. Per
parameter it reports the empirical mean squared error over the bound's variance
(``fprlog.bench.crlb.study_bound``): ~1 for an efficient estimator, and
never clearly below 1 for an unbiased one (the bound would be wrong). Box
constraints make an estimator biased where the bound exceeds the box (gains of
set 5): there the ratio can fall below 1 and says nothing about the bound.

Usage::

    python benchmarks/bench_crlb_check.py --sets 3 4 5 --noise 1 2 --draws 30 \
        --md benchmarks/results/crlb_check.md
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from fprlog.bench.crlb import study_bound
from fprlog.bench.scenarios import study_problem
from fprlog.bench.whitening import PrewhitenedProblem
from fprlog.bench.machine import machine_line
from fprlog.threads import single_threaded
from fprlog.optimizers import minimize


def _draws(test_set: int, noise: float, k: int, method: str) -> dict[str, np.ndarray]:
    bound = study_bound(test_set, noise)
    z = {"prewhitened": [], "output-error": []}
    rng = np.random.default_rng(_seed(test_set, noise))
    for i in range(k):
        base, truth = study_problem(test_set, noise, seed=1000 + i)
        lo, hi = base.bounds
        x0 = rng.uniform(lo, hi)
        for name, prob in (("prewhitened", PrewhitenedProblem(base)), ("output-error", base)):
            res = minimize(prob, x0, method=method)
            z[name].append((res.x - truth) / bound.sigma)
    return {name: np.array(v) for name, v in z.items()}


def _seed(test_set: int, noise: float) -> int:
    return 7919 * test_set + int(round(100 * noise))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", nargs="+", type=int, default=[3, 4, 5])
    ap.add_argument("--noise", nargs="+", type=float, default=[1.0, 2.0])
    ap.add_argument("--draws", type=int, default=30)
    ap.add_argument("--method", default="gauss-newton")
    ap.add_argument("--md", type=Path, default=None)
    args = ap.parse_args(argv)
    started = machine_line()
    t0 = time.perf_counter()
    out = ["# Monte Carlo check of the Cramér-Rao bound", "",
           f"Command: `python benchmarks/bench_crlb_check.py "
           f"{' '.join(argv if argv is not None else sys.argv[1:])}`  ", f"Started: {started}  ",
           "", "Per parameter: mean over the draws of (estimate - truth)^2 / bound variance "
           f"({args.method}, {args.draws} noise draws per row, random starts in the box). 1 = "
           "efficient; an unbiased estimator cannot be clearly below 1 (90 % of a chi-square "
           f"mean with {args.draws} dof lies in [{_q(args.draws, 0.05):.2f}, "
           f"{_q(args.draws, 0.95):.2f}]). I4,% RMS: root mean square over the draws of the "
           "estimate's I4,%; bound: the bound's I4,%.", "",
           "| set | noise | objective | MSE / bound variance per parameter | mean | "
           "RMS I4,% | bound I4,% |", "|---|---|---|---|---|---|---|"]
    with single_threaded():
        for s in args.sets:
            for nz in args.noise:
                bound = study_bound(s, nz)
                problem, _ = study_problem(s, 0.0)
                lo, hi = problem.bounds
                d = bound.sigma / (hi - lo)
                for name, z in _draws(s, nz, args.draws, args.method).items():
                    ratio = np.mean(z ** 2, axis=0)
                    i4 = 100 * np.sqrt(np.mean(np.sum((z * d) ** 2, axis=1)))
                    out.append(f"| {s} | {nz:g} | {name} | "
                               + "; ".join(f"{v:.2f}" for v in ratio)
                               + f" | {ratio.mean():.2f} | {i4:.1f} | {bound.i4_pct:.1f} |")
                    print(out[-1], file=sys.stderr, flush=True)
    out += ["", f"Finished: {machine_line()}; {time.perf_counter() - t0:.0f} s."]
    text = "\n".join(out) + "\n"
    if args.md:
        tmp = args.md.with_suffix(".tmp")
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, args.md)
    else:
        print(text)
    return 0


def _q(dof: int, p: float) -> float:
    from scipy.stats import chi2

    return float(chi2.ppf(p, dof) / dof)


if __name__ == "__main__":
    raise SystemExit(main())
