"""What the five genetic algorithms share: the evaluated population, the run, the loop.

A run evaluates each generation with ONE ``problem.objectives_batch`` call (one
RMSE per observed output, the study's truly multi-objective formulation, sec. 4.2),
counts model simulations, keeps the per-generation history and builds the
:class:`~fprlog.optimizers.base.OptimizeResult`: the final non-dominated set and
one chosen estimate (rule ``estimate``, see
:class:`~fprlog.optimizers.genetic.options.GeneticOptions`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import logging
import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from fprlog.optimizers.base import Capabilities, HistoryEntry, OptimizeResult
from fprlog.optimizers.genetic.operators import (BinaryCoding, crossover, mutate,
                                                 random_genes, select)
from fprlog.optimizers.genetic.options import GeneticOptions
from fprlog.optimizers.genetic.pareto import (cluster_reduce, compromise_index,
                                              mode_estimate, nondominated_mask)

__all__ = ["Population", "GeneticRun", "GeneticAlgorithm", "GenerationalGA", "update_elite",
           "resolve_bounds", "sanitize_objectives"]

_logger = logging.getLogger(__name__)

@dataclass
class Population:
    """Evaluated individuals: genes (N, L), phenotypes X (N, n), objectives F (N, m)."""

    genes: np.ndarray
    X: np.ndarray
    F: np.ndarray

    def __len__(self) -> int:
        return int(self.genes.shape[0])

    def take(self, idx) -> "Population":
        return Population(self.genes[idx], self.X[idx], self.F[idx])

    def __add__(self, other: "Population") -> "Population":
        return Population(np.concatenate([self.genes, other.genes]),
                          np.concatenate([self.X, other.X]),
                          np.concatenate([self.F, other.F]))

    def unique(self) -> "Population":
        """Drop repeated chromosomes (first occurrence kept, order preserved)."""
        packed = np.ascontiguousarray(np.packbits(self.genes, axis=1))
        keys = packed.view(f"V{packed.shape[1]}").ravel()
        _, first = np.unique(keys, return_index=True)
        return self.take(np.sort(first))

    def nondominated(self) -> "Population":
        """The distinct non-dominated members."""
        u = self.unique()
        return u.take(np.nonzero(nondominated_mask(u.F))[0])


def sanitize_objectives(F: np.ndarray) -> np.ndarray:
    """Replace non-finite objectives (a diverged simulation) by a large finite value."""
    F = np.array(F, float, copy=True)
    bad = ~np.isfinite(F)
    if bad.any():
        finite_max = np.where(np.isfinite(F), np.abs(F), 0.0).max(axis=0)
        F[bad] = np.broadcast_to(10.0 * finite_max + 1.0, F.shape)[bad]
        _logger.warning("%d non-finite objective values replaced by a large penalty", int(bad.sum()))
    return F


class StopRun(Exception):
    """Raised inside a run when the budget or the callback ends it early."""


class GeneticRun:
    """One optimisation run: evaluation, budget, history, callback.

    Parameters
    ----------
    problem : Problem
        Provides ``objectives_batch`` and ``cost``.
    coding : BinaryCoding
        Chromosome layout.
    phenotype : callable
        ``genes (N, L) -> X (N, n)``: the parameter vectors the genes stand for.
    options : GeneticOptions
    rng : numpy.random.Generator
    callback : callable, optional
        Called with a :class:`HistoryEntry` after each generation; a True return
        stops the run.
    """

    def __init__(self, problem, coding: BinaryCoding, phenotype: Callable, options: GeneticOptions,
                 rng: np.random.Generator, callback: Callable | None = None) -> None:
        self.problem = problem
        self.coding = coding
        self.phenotype = phenotype
        self.options = options
        self.rng = rng
        self.callback = callback
        self.start_nfev = int(problem.nfev)
        self.t0 = time.perf_counter()
        self.generation = 0
        self.history: list[HistoryEntry] = []
        self.stop_reason: str | None = None
        self._best_x: np.ndarray | None = None
        self._best_cost = np.inf
        self.scratch: dict[str, Any] = {}

    @property
    def nfev(self) -> int:
        return int(self.problem.nfev) - self.start_nfev

    def check_budget(self, n: int) -> None:
        """Raise StopRun when the callback asked to stop or ``n`` more simulations
        (+1 for the final estimate) would exceed max_nfev."""
        if self.stop_reason is not None:
            raise StopRun
        limit = self.options.max_nfev
        if limit is not None and self.nfev + n + 1 > limit:
            self.stop_reason = f"simulation budget max_nfev={limit} reached"
            raise StopRun

    def evaluate(self, genes: np.ndarray) -> Population:
        """Evaluate a generation with one ``objectives_batch`` call."""
        self.check_budget(genes.shape[0])
        X = self.phenotype(genes)
        F = sanitize_objectives(self.problem.objectives_batch(X))
        if F.ndim != 2 or F.shape[0] != X.shape[0]:
            raise ValueError(f"objectives_batch returned shape {F.shape} for {X.shape[0]} vectors")
        self.generation += 1
        self._record(X, F)
        return Population(genes, X, F)

    def _record(self, X: np.ndarray, F: np.ndarray) -> None:
        proxy = 0.5 * np.sum(F * F, axis=1)
        i = int(np.argmin(proxy))
        if proxy[i] < self._best_cost or self._best_x is None:
            self._best_cost = float(proxy[i])
            self._best_x = X[i].copy()
        entry = HistoryEntry(x=self._best_x.copy(), cost=self._best_cost, nfev=self.nfev)
        self.history.append(entry)
        if self.callback is not None and self.callback(entry) is True:
            self.stop_reason = "stopped by callback"

    def initial_genes(self, x0: np.ndarray | None, n: int) -> np.ndarray:
        """Random generation 0, with ``x0`` as its first member when asked."""
        genes = random_genes(n, self.coding.length, self.rng)
        if self.options.include_x0 and x0 is not None:
            x0 = np.asarray(x0, float).ravel()
            full = self.coding.decode(genes[:1])[0]
            full[:x0.size] = x0
            genes[0, :self.coding.segments[x0.size]] = \
                self.coding.encode(full[None, :])[0, :self.coding.segments[x0.size]]
        return genes

    def offspring(self, pool: Population, parents: np.ndarray) -> np.ndarray:
        """Crossover then mutation of the selected parents (in the given order)."""
        o = self.options
        genes = crossover(pool.genes[parents], self.rng, kind=o.crossover,
                          probability=o.crossover_probability, segments=self.coding.segments)
        return mutate(genes, self.rng, kind=o.mutation, probability=o.mutation_probability,
                      segments=self.coding.segments)

    def choose(self, final: Population, front: Population, lower,
               upper) -> tuple[np.ndarray, float]:
        """The estimate and its cost ``0.5 ||r||^2`` by the ``estimate`` rule."""
        rule = self.options.estimate
        if rule == "min_cost":
            proxy = np.sum(front.F * front.F, axis=1)
            room = np.inf if self.options.max_nfev is None else self.options.max_nfev - self.nfev
            order = np.argsort(proxy, kind="stable")[:max(1, int(min(len(front), room)))]
            R = np.atleast_2d(self.problem.residuals_batch(front.X[order]))
            cost = 0.5 * np.sum(R * R, axis=1)
            cost = np.where(np.isfinite(cost), cost, np.inf)
            k = int(np.argmin(cost))
            return front.X[order[k]].copy(), float(cost[k])
        if rule == "mode":
            score = np.sum(final.F / np.maximum(final.F.max(axis=0), 1e-300), axis=1)
            x = mode_estimate(final.X, lower, upper, tie_break=score)
        else:
            x = front.X[compromise_index(front.F)].copy()
        return np.asarray(x, float), float(self.problem.cost(x))

    def result(self, final: Population, *, lower, upper,
               extra: dict | None = None) -> OptimizeResult:
        """Build the result from the final set (population plus elite)."""
        front = final.nondominated()
        _, first = np.unique(front.X, axis=0, return_index=True)     # distinct parameter vectors
        front = front.take(np.sort(first))
        x, cost = self.choose(final, front, lower, upper)
        completed = self.stop_reason is None
        message = (f"completed {self.generation} generations" if completed
                   else f"{self.stop_reason} after {self.generation} generations")
        info = {"population": self.options.population, "generations": self.generation,
                "estimate_rule": self.options.estimate, "n_pareto": len(front),
                "options": self.options.as_dict()}
        info.update(extra or {})
        return OptimizeResult(
            x=x, success=completed, message=message, nfev=self.nfev,
            nit=self.generation, elapsed_s=time.perf_counter() - self.t0, cost=cost,
            history=self.history, pareto_x=front.X.copy(), pareto_f=front.F.copy(),
            nfev_per_individual=self.nfev / self.options.population, extra=info)


def update_elite(elite: Population | None, pop: Population, size: int) -> Population | None:
    """External elite: non-dominated members of elite + population, at most ``size``.

    When more are non-dominated, average-linkage clustering in objective space keeps
    ``size`` spread-out representatives (the study's pclusterlim / pelitismo).
    """
    if size <= 0:
        return None
    union = pop if elite is None else elite + pop
    nd = union.nondominated()
    if len(nd) > size:
        nd = nd.take(cluster_reduce(nd.F, size))
    return nd


def resolve_bounds(problem, bounds) -> tuple[np.ndarray, np.ndarray]:
    """The bounds to use (given ones, else the problem's); they must be finite."""
    lo, hi = problem.bounds if bounds is None else bounds
    lo, hi = np.asarray(lo, float).ravel(), np.asarray(hi, float).ravel()
    if lo.size != problem.n_params or hi.size != problem.n_params:
        raise ValueError(f"bounds must have {problem.n_params} entries each")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise ValueError("genetic algorithms need finite bounds for every parameter")
    return lo, hi


class GeneticAlgorithm(ABC):
    """Base of the five genetic algorithms: the plugin-contract ``minimize``.

    Subclasses set ``name``, ``summary``, ``options_class`` and implement
    :meth:`evolve`, which runs generations through a :class:`GeneticRun` and
    returns the final population (elite included).
    """

    name = "genetic"
    summary = ""
    capabilities = Capabilities(needs_jacobian=False, multi_objective=True,
                                batch_evaluation=True, stochastic=True)
    options_class: type[GeneticOptions] = GeneticOptions

    @property
    def defaults(self) -> dict[str, Any]:
        """The defaults of every option (as the other built-ins expose them)."""
        return self.options_class().as_dict()

    def default_options(self) -> dict[str, Any]:
        """The defaults of every option."""
        return self.defaults

    def make_coding(self, lower: np.ndarray, upper: np.ndarray,
                    options: GeneticOptions) -> BinaryCoding:
        return BinaryCoding.uniform(lower, upper, options.n_bits)

    def phenotype(self, coding: BinaryCoding, n_params: int) -> Callable:
        """``genes -> X``; by default the decoded first ``n_params`` variables."""
        return lambda genes: coding.decode(genes)[:, :n_params]

    def minimize(self, problem, x0, *, bounds=None, rng: np.random.Generator,
                 options: dict[str, Any] | None = None,
                 callback: Callable[[HistoryEntry], Any] | None = None) -> OptimizeResult:
        """Run the algorithm on ``problem`` within ``bounds`` (default: the problem's).

        ``x0`` is used only with ``include_x0=True``; genetic algorithms start
        from a random population.
        """
        opts = self.options_class.from_dict(options)
        lower, upper = resolve_bounds(problem, bounds)
        coding = self.make_coding(lower, upper, opts)
        run = GeneticRun(problem, coding, self.phenotype(coding, problem.n_params), opts, rng,
                         callback)
        state: dict[str, Population | None] = {"final": None}
        try:
            self.evolve(run, None if x0 is None else np.asarray(x0, float), state)
        except StopRun:
            _logger.info("%s: %s", self.name, run.stop_reason)
        if state["final"] is None:
            raise ValueError(f"{self.name}: max_nfev={opts.max_nfev} leaves no room for "
                             f"one generation of {opts.population}")
        return run.result(state["final"], lower=lower, upper=upper, extra=self.extra_info())

    def extra_info(self) -> dict[str, Any]:
        return {}

    @abstractmethod
    def evolve(self, run: GeneticRun, x0: np.ndarray | None, state: dict) -> None:
        """Run the generations, keeping ``state["final"]`` (population + elite) current."""
        ...


class GenerationalGA(GeneticAlgorithm):
    """The study's generational loop (fig. 4.18) with its two kinds of elitism.

    ``elitism="external"``: the elite (non-dominated, at most ``elite_fraction * N``)
    joins the population as the mating pool; :meth:`parents` picks N parents from
    it by the algorithm's merit; crossover and mutation make the next N
    individuals. ``elitism="global"``: the N best of parents plus offspring by
    :meth:`merit` form the next population. Used by VEGA, WBGA and MOGA.
    """

    @abstractmethod
    def merit(self, pool: Population, run: GeneticRun) -> np.ndarray:
        """The algorithm's merit of every member of ``pool`` (higher is better)."""
        ...

    def parents(self, pool: Population, run: GeneticRun) -> np.ndarray:
        """N indices into ``pool``: selection on :meth:`merit`."""
        return select(run.options.selection, self.merit(pool, run), run.options.population,
                      run.rng)

    def evolve(self, run: GeneticRun, x0, state: dict) -> None:
        o = run.options
        pop = run.evaluate(run.initial_genes(x0, o.population))
        elite = None if o.elitism == "global" else update_elite(None, pop, o.n_elite)
        state["final"] = pop if elite is None else pop + elite
        for _ in range(o.generations - 1):
            pool = state["final"]
            children = run.evaluate(run.offspring(pool, self.parents(pool, run)))
            if o.elitism == "global":
                merged = pool + children
                keep = np.argsort(-self.merit(merged, run), kind="stable")[:o.population]
                state["final"] = merged.take(keep)
            else:
                elite = update_elite(elite, children, o.n_elite)
                state["final"] = children if elite is None else children + elite
