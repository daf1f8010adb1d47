"""SPEA, the Strength Pareto Evolutionary Algorithm (Zitzler & Thiele 1999; sec. 4.8.5)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fprlog.optimizers.genetic.common import GeneticAlgorithm, GeneticRun, Population
from fprlog.optimizers.genetic.options import GeneticOptions
from fprlog.optimizers.genetic.operators import merit_from_cost, select
from fprlog.optimizers.genetic.pareto import cluster_reduce

__all__ = ["SPEA", "SPEAOptions", "strength_fitness"]


@dataclass(frozen=True)
class SPEAOptions(GeneticOptions):
    """SPEA options.

    ``generations = 750``: the study's I3 for SPEA is ~75 000 (tables 6.60-6.64)
    with N = 100. ``elite_fraction`` sets N-bar = elite_fraction * N (may
    exceed 1); the default 1 gives an external set as large as the
    population (Zitzler & Thiele used N-bar = N/4; a larger set resolves the
    front better and converged more reliably on test set 4, docs/genetic.md).
    Crossover and mutation are "not indicated" by the study; the defaults follow
    its other algorithms (one cut per variable, per-individual mutation).
    """

    generations: int = 750
    selection: str = "tournament"
    crossover: str = "per_variable"
    mutation: str = "individual"
    elite_fraction: float = 1.0

    def validate(self) -> None:
        super().validate()
        if self.n_elite < 1:
            raise ValueError("SPEA needs an external set: elite_fraction * population >= 1")

    @property
    def n_elite(self) -> int:
        """N-bar, the external set's maximum size."""
        return int(round(self.elite_fraction * self.population))


def strength_fitness(F_ext: np.ndarray, F_pop: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Strengths of the external set and fitness of the population (eqs. 4.67-4.68).

    ``s_i = n_i / (N + 1)`` with n_i the population members external member i
    covers (weakly dominates); ``f_j = 1 + sum of s_i over the external members
    covering j``. Lower is better for both; external members always score < 1.
    """
    covers = (F_ext[:, None, :] <= F_pop[None, :, :]).all(-1)
    s = covers.sum(axis=1) / (F_pop.shape[0] + 1.0)
    return s, 1.0 + covers.T.astype(float) @ s


class SPEA(GeneticAlgorithm):
    """Strength Pareto Evolutionary Algorithm with an external non-dominated set.

    Follows sec. 4.8.5 of the source study and E. Zitzler & L. Thiele,
    "Multiobjective evolutionary algorithms: a comparative case study and the
    strength Pareto approach", IEEE Trans. Evol. Comput. 3(4), 1999. Each
    generation the population's non-dominated members join the external set,
    members it no longer holds as non-dominated leave, and average-linkage
    clustering (eq. 4.69) cuts it to N-bar. Strengths and fitness follow eqs.
    4.67-4.68; parents are drawn by binary tournament from population plus
    external set, then crossed and mutated.
    """

    name = "spea"
    summary = "SPEA (Zitzler & Thiele 1999): strength fitness, external set, clustering"
    options_class = SPEAOptions

    def update_external(self, ext: Population | None, pop: Population, size: int) -> Population:
        nd = (pop if ext is None else ext + pop).nondominated()
        return nd.take(cluster_reduce(nd.F, size)) if len(nd) > size else nd

    def evolve(self, run: GeneticRun, x0, state: dict) -> None:
        o = run.options
        pop = run.evaluate(run.initial_genes(x0, o.population))
        ext = self.update_external(None, pop, o.n_elite)
        state["final"] = ext + pop
        for _ in range(o.generations - 1):
            s, f = strength_fitness(ext.F, pop.F)
            pool = ext + pop
            mates = select(o.selection, merit_from_cost(np.concatenate([s, f])),
                           o.population, run.rng)
            pop = run.evaluate(run.offspring(pool, mates))
            ext = self.update_external(ext, pop, o.n_elite)
            state["final"] = ext + pop
