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
:data:`BUDGETS` or ``options`` say otherwise. An algorithm named
``"<name>/prewhitened"`` runs on the prewhitened (generalised least squares)
objective of :mod:`fprlog.bench.whitening` instead of the study's output error.
Scenarios are split into chunks of realizations run costliest first, serially
or in ``jobs`` worker processes (:class:`concurrent.futures.ProcessPoolExecutor`)
with one BLAS and one numba thread each.
"""

from __future__ import annotations

import functools
import logging
import multiprocessing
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
from fprlog.threads import single_threaded

__all__ = ["Scenario", "BUDGETS", "QUICK_BUDGETS", "STUDY_ORDER", "OBJECTIVES", "CHUNK",
           "scenarios", "split_name", "run_realizations", "scenario_row", "run_scenario",
           "run_study", "default_realizations", "load_kernels"]

_logger = logging.getLogger(__name__)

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


#: objectives a scenario can use: the study's output error (weighted least squares of
#: the output residuals) or its prewhitened form (:mod:`fprlog.bench.whitening`)
OBJECTIVES = ("output-error", "prewhitened")


@dataclass(frozen=True)
class Scenario:
    """One (algorithm, test set, noise) cell of the study, on one objective."""

    algorithm: str
    test_set: int
    noise: float
    realizations: int
    seed: int = 2007
    options: dict[str, Any] = field(default_factory=dict, hash=False, compare=False)
    objective: str = "output-error"

    @property
    def label(self) -> str:
        """The row's algorithm name: ``algorithm`` or ``algorithm/objective``."""
        return self.algorithm if self.objective == "output-error" else \
            f"{self.algorithm}/{self.objective}"


def split_name(name: str, default: str = "output-error") -> tuple[str, str]:
    """``"gauss-newton/prewhitened"`` -> ("gauss-newton", "prewhitened"); no suffix ->
    ``default``.

    Raises
    ------
    ValueError
        An unknown objective.
    """
    alg, _, obj = name.partition("/")
    obj = obj or default
    if obj not in OBJECTIVES:
        raise ValueError(f"objective must be one of {', '.join(OBJECTIVES)}, got {obj!r} "
                         f"(in {name!r})")
    return alg, obj


def _stable(*parts) -> int:
    return zlib.crc32("|".join(map(str, parts)).encode())


def default_realizations(algorithm: str) -> int:
    """50 for single-objective algorithms, 1 for multi-objective (genetic) ones."""
    from fprlog.optimizers import get

    return 1 if get(algorithm).capabilities.multi_objective else 50


def scenarios(algorithms: Iterable[str], sets: Iterable[int] = TEST_SETS,
              noise: Iterable[float] = NOISE_LEVELS, realizations: int | None = None,
              *, quick: bool = False, seed: int = 2007,
              options: dict[str, dict[str, Any]] | None = None,
              objective: str = "output-error") -> list[Scenario]:
    """The scenarios of a run, algorithm-major in the given order.

    ``realizations`` overrides the study's 50 / 1 for every algorithm; ``quick``
    uses :data:`QUICK_BUDGETS` and 2 / 1 realizations; ``options`` (algorithm ->
    dict) override the budgets. An algorithm given as ``"name/objective"`` uses that
    objective (:data:`OBJECTIVES`), the others ``objective``.

    Raises
    ------
    ValueError
        A test set outside 1-5, an unknown objective, or the prewhitened objective
        on a test set without attitude outputs (sets 1-2 observe y1).
    """
    from fprlog.bench.whitening import supports

    out = []
    budgets = QUICK_BUDGETS if quick else BUDGETS
    for name in algorithms:
        alg, obj = split_name(name, objective)
        r = realizations or (min(2, default_realizations(alg)) if quick
                             else default_realizations(alg))
        opts = {**budgets.get(alg, {}), **(options or {}).get(alg, {})}
        for s in sets:
            if s not in TEST_SETS:
                raise ValueError(f"test set must be one of {sorted(TEST_SETS)}, got {s!r}")
            if obj == "prewhitened" and not supports(TEST_SETS[s][2]):
                raise ValueError(f"the prewhitened objective needs attitude outputs (y2, test "
                                 f"sets 3-5); test set {s} observes y1")
            for nz in noise:
                out.append(Scenario(alg, int(s), float(nz), int(r), seed, opts, obj))
    return out


#: chunk of realizations one worker task runs (so that a costly scenario spreads over
#: the workers and the pool drains evenly)
CHUNK = 5
#: CPU seconds per realization, only to order the tasks costliest first (longest
#: processing time first); measured with benchmarks/bench_study_cost.py on this
#: machine, one BLAS and one numba thread: (sets 1-4, set 5)
_COST_HINT = {"nelder-mead": (0.18, 0.2), "gradient": (0.3, 0.48), "cg": (0.08, 0.33),
              "pcg": (0.05, 1.5), "dogleg": (0.09, 0.18), "gauss-newton": (0.05, 0.1),
              "levenberg-marquardt": (0.05, 0.11), "annealing": (0.08, 0.08)}
_GA_HINT = 2.0


@dataclass(frozen=True)
class _Task:
    """Realizations ``start:stop`` of scenario ``index`` of a plan."""

    index: int
    start: int
    stop: int


@functools.lru_cache(maxsize=8)
def _problem(test_set: int, noise: float, seed: int, objective: str):
    """The scenario's problem, built once per process and reused by its realizations
    (and by the other algorithms' scenarios on the same data)."""
    problem, truth = study_problem(test_set, noise, seed=seed)
    if objective == "prewhitened":
        from fprlog.bench.whitening import PrewhitenedProblem

        problem = PrewhitenedProblem(problem)
    elif objective != "output-error":
        raise ValueError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
    return problem, truth


@functools.lru_cache(maxsize=64)
def _bound(test_set: int, noise: float):
    return study_bound(test_set, noise)


def _data_seed(sc: Scenario) -> int:
    return _stable(sc.seed, sc.test_set, sc.noise) % 2**31


def _starts(sc: Scenario, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    rng = np.random.default_rng(_stable(sc.seed, sc.algorithm, sc.test_set, sc.noise))
    return rng.uniform(lo, hi, size=(sc.realizations, lo.size))


def run_realizations(sc: Scenario, start: int = 0, stop: int | None = None) -> dict[str, Any]:
    """Run realizations ``start:stop`` of a scenario (all by default).

    Realization k starts from the k-th of the scenario's seeded starting points and
    seeds the optimizer with (seed, algorithm, k), so any split of a scenario into
    chunks gives the same estimates.

    Returns
    -------
    dict
        ``x`` (list of estimates), ``nfev``, ``per_individual``, ``success`` (lists),
        ``cpu_s`` (process CPU seconds) and ``wall_s``.
    """
    from fprlog.optimizers import minimize

    t0, c0 = time.perf_counter(), time.process_time()
    problem, _ = _problem(sc.test_set, sc.noise, _data_seed(sc), sc.objective)
    lo, hi = problem.bounds
    starts = _starts(sc, lo, hi)
    stop = sc.realizations if stop is None else stop
    out: dict[str, Any] = {"x": [], "nfev": [], "per_individual": [], "success": []}
    for k in range(start, stop):
        res = minimize(problem, starts[k], method=sc.algorithm,
                       rng=_stable(sc.seed, sc.algorithm, k), options=dict(sc.options))
        out["x"].append(np.asarray(res.x, float))
        out["nfev"].append(int(res.nfev))
        out["per_individual"].append(res.nfev_per_individual)
        out["success"].append(bool(res.success))
    out["cpu_s"] = time.process_time() - c0
    out["wall_s"] = time.perf_counter() - t0
    return out


def scenario_row(sc: Scenario, parts: list[dict[str, Any]]) -> dict[str, Any]:
    """The CSV row of a scenario from its realizations (:func:`run_realizations` parts,
    in realization order).

    Returns
    -------
    dict
        algorithm (with ``/<objective>`` for a non-default objective), objective, set,
        noise, I1, I1_pct, I2, I2_grid, I3, I3_per_individual, I4, I4_pct,
        crlb_I4_pct, crlb_ratio, the study's published I2 / I3 / I4,% (NaN where it
        published none), realizations, converged, seconds (worker CPU seconds),
        wall_seconds, options.
    """
    problem, truth = _problem(sc.test_set, sc.noise, _data_seed(sc), "output-error")
    lo, hi = problem.bounds
    est = [x for p in parts for x in p["x"]]
    nfev = [v for p in parts for v in p["nfev"]]
    per_ind = [v for p in parts for v in p["per_individual"]]
    ok = sum(v for p in parts for v in p["success"])
    ix = study_indices(np.array(est), truth, lo, hi, nfev,
                       per_ind if any(v is not None for v in per_ind) else None)
    bound = _bound(sc.test_set, sc.noise)
    pub = published(sc.algorithm, sc.test_set, sc.noise)
    nan = float("nan")
    return {
        "algorithm": sc.label, "objective": sc.objective, "set": sc.test_set,
        "noise": sc.noise,
        "I1": ix.I1.tolist(), "I1_pct": ix.I1_pct.tolist(), "I2": ix.I2,
        "I2_grid": i2_study_grid(ix.I2), "I3": ix.I3,
        "I3_per_individual": ix.I3_per_individual if ix.I3_per_individual is not None else nan,
        "I4": ix.I4, "I4_pct": ix.I4_pct, "crlb_I4_pct": bound.i4_pct,
        "crlb_ratio": ix.I4_pct / bound.i4_pct if bound.i4_pct > 0 else nan,
        "study_I2": pub.I2 if pub else nan, "study_I3": pub.I3 if pub else nan,
        "study_I4_pct": pub.I4_pct if pub else nan, "study_table": pub.table if pub else "",
        "mode_count": ix.mode_count, "realizations": sc.realizations, "converged": ok,
        "seconds": sum(p["cpu_s"] for p in parts),
        "wall_seconds": sum(p["wall_s"] for p in parts), "options": dict(sc.options),
    }


def run_scenario(sc: Scenario) -> dict[str, Any]:
    """Run one scenario's realizations and compute its indices (:func:`scenario_row`)."""
    with single_threaded():
        return scenario_row(sc, [run_realizations(sc)])


def load_kernels() -> None:
    """Load every model kernel a scenario runs (one simulation, a batch, a Jacobian) from
    fprlog's kernel cache (:mod:`fprlog.jit`), compiling and caching it when absent (a
    first run after installing: seconds).

    Called before the scenarios, in the parent and again in each worker (which then only
    loads), so that compilation is neither counted in a scenario's CPU seconds nor done
    by every worker at once.
    """
    problem, truth = study_problem(4, 0.0)
    problem.residuals(truth)
    problem.residuals_batch(np.tile(truth, (2, 1)))
    problem.jacobian(truth)


def _worker_init() -> None:
    """Pin a worker to one BLAS and one numba thread and load the compiled kernels
    once (from numba's cache), before the first task."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    try:
        import numba

        numba.set_num_threads(1)
    except Exception:  # noqa: BLE001 - numba threading is an optimisation only
        pass
    load_kernels()


def _task_cost(sc: Scenario, t: _Task) -> float:
    if sc.realizations == 1 and sc.algorithm not in _COST_HINT:
        return _GA_HINT
    low, high = _COST_HINT.get(sc.algorithm, (0.2, 0.4))
    return (t.stop - t.start) * (high if sc.test_set == 5 else low)


def _tasks(plan: list[Scenario], chunk: int) -> list[_Task]:
    """Chunks of realizations, costliest first (longest-processing-time order)."""
    tasks = [_Task(i, a, min(a + chunk, sc.realizations))
             for i, sc in enumerate(plan) for a in range(0, sc.realizations, chunk)]
    return sorted(tasks, key=lambda t: -_task_cost(plan[t.index], t))


def _run_task(sc: Scenario, start: int, stop: int) -> dict[str, Any]:
    return run_realizations(sc, start, stop)


def run_study(plan: list[Scenario], *, jobs: int = 1, chunk: int = CHUNK,
              on_row: Callable[[dict[str, Any]], None] | None = None) -> list[dict[str, Any]]:
    """Run scenarios (in ``jobs`` processes when > 1); rows come back in plan order.

    Each scenario is split into chunks of ``chunk`` realizations; the chunks run
    costliest first on a pool of ``jobs`` worker processes that each load the
    compiled model once and reuse each scenario's problem across its chunks.
    ``on_row`` is called with each scenario's row as soon as its last chunk is done
    (completion order), e.g. to write progress.
    """
    tasks = _tasks(plan, max(1, int(chunk)))
    parts: dict[int, dict[int, dict[str, Any]]] = {i: {} for i in range(len(plan))}
    need = {i: sum(1 for t in tasks if t.index == i) for i in range(len(plan))}
    rows: dict[int, dict[str, Any]] = {}

    def collect(t: _Task, part: dict[str, Any]) -> None:
        parts[t.index][t.start] = part
        if len(parts[t.index]) == need[t.index]:
            got = parts.pop(t.index)
            rows[t.index] = scenario_row(plan[t.index], [got[k] for k in sorted(got)])
            if on_row:
                on_row(rows[t.index])

    with single_threaded():
        if jobs <= 1:
            for t in tasks:
                collect(t, run_realizations(plan[t.index], t.start, t.stop))
        else:
            # spawn, not fork: a parent that already ran numba's OpenMP threads cannot fork
            ctx = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx,
                                     initializer=_worker_init) as pool:
                futures = {pool.submit(_run_task, plan[t.index], t.start, t.stop): t
                           for t in tasks}
                for fut in as_completed(futures):
                    collect(futures[fut], fut.result())
    return [rows[i] for i in range(len(plan))]
