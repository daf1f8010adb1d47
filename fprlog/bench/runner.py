"""Run the source study's comparison: algorithms x test sets x noise levels.

Each scenario (algorithm, test set, noise) uses one seeded noise draw of the
test set (the same data for every algorithm), and R realizations of the
algorithm from starting points drawn uniformly in truth +- instrument range
(the problem's bounds; sec. 3.3, footnote 7): R = 50 for the non-genetic
algorithms, 1 for the multi-objective (genetic) ones, as the study did. Every
draw is seeded from ``seed``, the scenario and the realization, so a scenario
gives the same result alone, in a full run, or in another process.

Optimizers come from the registry (:func:`fprlog.optimizers.available`):
plugins take part like built-ins, with their own defaults unless
:data:`BUDGETS` or ``options`` say otherwise. ``jobs > 1`` runs scenarios in
worker processes (:class:`concurrent.futures.ProcessPoolExecutor`).
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import time
import zlib
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable

import numpy as np

from fprlog.bench.crlb import study_bound
from fprlog.bench.indices import i2_study_grid, study_indices
from fprlog.bench.published import published
from fprlog.bench.scenarios import NOISE_LEVELS, TEST_SETS, study_problem

__all__ = ["Scenario", "BUDGETS", "QUICK_BUDGETS", "STUDY_ORDER", "scenarios", "run_scenario",
           "run_study", "default_realizations"]

log = logging.getLogger(__name__)

#: the study's order of the algorithms (ch. 6)
STUDY_ORDER = ("nelder-mead", "dogleg", "annealing", "gradient", "cg", "pcg", "gauss-newton",
               "levenberg-marquardt", "vega", "wbga", "moga", "nsga2", "spea")

_GA = {"population": 100, "generations": 100}
#: per-algorithm options of the full study. Steepest descent and Nelder-Mead need
#: ~1 300-1 500 simulations to reach I4,% < 5 % on set 4 (docs/optimizers.md) and
#: up to ~10 000 to converge fully: they are capped at 1 000, CG at 650 (the
#: study's own I3 was 170-650 for NM, GR and GC); the genetic runs get 10 000
#: simulations (N = 100, 100 generations; the study used 1 900-128 000).
BUDGETS: dict[str, dict[str, Any]] = {
    "nelder-mead": {"max_nfev": 1000},
    "gradient": {"max_nfev": 1000},
    "cg": {"max_nfev": 650},
    "vega": dict(_GA), "wbga": dict(_GA), "moga": dict(_GA), "nsga2": dict(_GA),
    "spea": dict(_GA),
}
_QGA = {"population": 16, "generations": 6}
#: ``--quick``: small budgets that still exercise every algorithm
QUICK_BUDGETS: dict[str, dict[str, Any]] = {
    "nelder-mead": {"max_nfev": 60}, "gradient": {"max_nfev": 40}, "cg": {"max_nfev": 40},
    "pcg": {"max_iter": 6}, "dogleg": {"max_iter": 6}, "gauss-newton": {"max_iter": 6},
    "levenberg-marquardt": {"max_iter": 6}, "annealing": {"max_cycles": 4},
    "vega": dict(_QGA), "wbga": dict(_QGA), "moga": dict(_QGA), "nsga2": dict(_QGA),
    "spea": dict(_QGA),
}


@dataclass(frozen=True)
class Scenario:
    """One (algorithm, test set, noise) cell of the study."""

    algorithm: str
    test_set: int
    noise: float
    realizations: int
    seed: int = 2007
    options: dict[str, Any] = field(default_factory=dict, hash=False, compare=False)


def _stable(*parts) -> int:
    return zlib.crc32("|".join(map(str, parts)).encode())


def default_realizations(algorithm: str) -> int:
    """50 for single-objective algorithms, 1 for multi-objective (genetic) ones."""
    from fprlog.optimizers import get

    return 1 if get(algorithm).capabilities.multi_objective else 50


def scenarios(algorithms: Iterable[str], sets: Iterable[int] = TEST_SETS,
              noise: Iterable[float] = NOISE_LEVELS, realizations: int | None = None,
              *, quick: bool = False, seed: int = 2007,
              options: dict[str, dict[str, Any]] | None = None) -> list[Scenario]:
    """The scenarios of a run, algorithm-major in the given order.

    ``realizations`` overrides the study's 50 / 1 for every algorithm; ``quick``
    uses :data:`QUICK_BUDGETS` and 2 / 1 realizations; ``options`` (algorithm ->
    dict) override the budgets.
    """
    out = []
    budgets = QUICK_BUDGETS if quick else BUDGETS
    for alg in algorithms:
        r = realizations or (min(2, default_realizations(alg)) if quick
                             else default_realizations(alg))
        opts = {**budgets.get(alg, {}), **(options or {}).get(alg, {})}
        for s in sets:
            if s not in TEST_SETS:
                raise ValueError(f"test set must be one of {sorted(TEST_SETS)}, got {s!r}")
            for nz in noise:
                out.append(Scenario(alg, int(s), float(nz), int(r), seed, opts))
    return out


def run_scenario(sc: Scenario) -> dict[str, Any]:
    """Run one scenario's realizations and compute its indices.

    Returns
    -------
    dict
        One CSV row: algorithm, set, noise, I1, I1_pct, I2, I2_grid, I3,
        I3_per_individual, I4, I4_pct, crlb_I4_pct, crlb_ratio, the study's
        published I2 / I3 / I4,% (NaN where it published none), realizations,
        converged, seconds, options.
    """
    from fprlog.optimizers import minimize

    t0 = time.perf_counter()
    problem, truth = study_problem(sc.test_set, sc.noise, seed=_stable(sc.seed, sc.test_set,
                                                                          sc.noise) % 2**31)
    lo, hi = problem.bounds
    rng = np.random.default_rng(_stable(sc.seed, sc.algorithm, sc.test_set, sc.noise))
    starts = rng.uniform(lo, hi, size=(sc.realizations, lo.size))
    est, nfev, per_ind, ok = [], [], [], 0
    for k, x0 in enumerate(starts):
        res = minimize(problem, x0, method=sc.algorithm, rng=_stable(sc.seed, sc.algorithm, k),
                       options=dict(sc.options))
        est.append(np.asarray(res.x, float))
        nfev.append(res.nfev)
        per_ind.append(res.nfev_per_individual)
        ok += bool(res.success)
    ix = study_indices(np.array(est), truth, lo, hi, nfev,
                       per_ind if any(v is not None for v in per_ind) else None)
    bound = study_bound(sc.test_set, sc.noise)
    pub = published(sc.algorithm, sc.test_set, sc.noise)
    nan = float("nan")
    return {
        "algorithm": sc.algorithm, "set": sc.test_set, "noise": sc.noise,
        "I1": ix.I1.tolist(), "I1_pct": ix.I1_pct.tolist(), "I2": ix.I2,
        "I2_grid": i2_study_grid(ix.I2), "I3": ix.I3,
        "I3_per_individual": ix.I3_per_individual if ix.I3_per_individual is not None else nan,
        "I4": ix.I4, "I4_pct": ix.I4_pct, "crlb_I4_pct": bound.i4_pct,
        "crlb_ratio": ix.I4_pct / bound.i4_pct if bound.i4_pct > 0 else nan,
        "study_I2": pub.I2 if pub else nan, "study_I3": pub.I3 if pub else nan,
        "study_I4_pct": pub.I4_pct if pub else nan, "study_table": pub.table if pub else "",
        "mode_count": ix.mode_count, "realizations": sc.realizations, "converged": ok,
        "seconds": time.perf_counter() - t0, "options": dict(sc.options),
    }


@contextlib.contextmanager
def _one_numba_thread():
    """Serial simulations are ~50x faster on a loaded 2-core machine with one numba
    thread (0.4 ms against ~23 ms per 1101-sample simulation, measured here)."""
    try:
        import numba

        before = numba.get_num_threads()
        numba.set_num_threads(1)
    except Exception:  # noqa: BLE001 - numba threading is an optimisation only
        yield
        return
    try:
        yield
    finally:
        numba.set_num_threads(before)


def _worker_init() -> None:
    # one numba thread per worker process: the workers already share the cores
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    try:
        import numba

        numba.set_num_threads(1)
    except Exception:  # noqa: BLE001 - numba threading is an optimisation only
        pass


def run_study(plan: list[Scenario], *, jobs: int = 1,
              on_row: Callable[[dict[str, Any]], None] | None = None) -> list[dict[str, Any]]:
    """Run scenarios (in ``jobs`` processes when > 1); rows come back in plan order.

    ``on_row`` is called with each row as soon as it is done (completion order),
    e.g. to write progress.
    """
    rows: dict[int, dict[str, Any]] = {}
    if jobs <= 1:
        with _one_numba_thread():
            for i, sc in enumerate(plan):
                rows[i] = run_scenario(sc)
                if on_row:
                    on_row(rows[i])
    else:
        # costliest first (most realizations) so that the pool drains evenly
        order = sorted(range(len(plan)), key=lambda i: -plan[i].realizations)
        # spawn, not fork: a parent that already ran numba's OpenMP threads cannot fork
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx,
                                 initializer=_worker_init) as pool:
            futures = {pool.submit(run_scenario, plan[i]): i for i in order}
            for fut in as_completed(futures):
                i = futures[fut]
                rows[i] = fut.result()
                if on_row:
                    on_row(rows[i])
    return [rows[i] for i in range(len(plan))]
