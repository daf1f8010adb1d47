"""VEGA, the Vector Evaluated Genetic Algorithm (Schaffer 1985; study sec. 4.8.1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fprlog.optimizers.genetic.common import GenerationalGA, GeneticRun, Population
from fprlog.optimizers.genetic.options import ElitistOptions
from fprlog.optimizers.genetic.operators import merit_from_cost, select

__all__ = ["VEGA", "VEGAOptions"]


@dataclass(frozen=True)
class VEGAOptions(ElitistOptions):
    """VEGA options; defaults from the study's ``pvega`` (sec. 5.4).

    Proportional selection (Schaffer's, sec. 4.8.1 note 34), uniform crossover,
    per-individual mutation. ``generations = 290``: the study's I3 for VEGA is
    ~29 000 simulations (tables 6.40-6.42) with N = 100.
    """

    generations: int = 290
    selection: str = "proportional"
    crossover: str = "uniform"
    mutation: str = "individual"


class VEGA(GenerationalGA):
    """Vector Evaluated Genetic Algorithm.

    Follows sec. 4.8.1 of the source study and J. D. Schaffer, "Multiple objective
    optimization with vector evaluated genetic algorithms", Proc. 1st ICGA, 1985:
    the mating pool (population plus elite) is split at random into m
    sub-populations, one per objective; each reproduces separately by selection on
    its own objective alone; the selected parents are shuffled together, crossed
    and mutated as one population (fig. 4.23).
    """

    name = "vega"
    summary = "Vector Evaluated GA (Schaffer 1985): one sub-population per objective"
    options_class = VEGAOptions

    def merit(self, pool: Population, run: GeneticRun) -> np.ndarray:
        """Survival merit for global elitism, in VEGA's per-objective spirit.

        Individuals are ranked on each objective separately; the best rank an
        individual holds on any objective orders them (ties: the sum of ranks).
        """
        ranks = np.argsort(np.argsort(pool.F, axis=0, kind="stable"), axis=0)
        order = np.lexsort((ranks.sum(axis=1), ranks.min(axis=1)))
        merit = np.empty(len(pool))
        merit[order] = np.arange(len(pool), 0, -1, dtype=float)
        return merit

    def parents(self, pool: Population, run: GeneticRun) -> np.ndarray:
        n, m = run.options.population, pool.F.shape[1]
        groups = np.array_split(run.rng.permutation(len(pool)), m)
        quotas = [q.size for q in np.array_split(np.arange(n), m)]
        chosen = []
        for j, (members, quota) in enumerate(zip(groups, quotas)):
            if members.size == 0 or quota == 0:
                continue
            merit = merit_from_cost(pool.F[members, j])
            chosen.append(members[select(run.options.selection, merit, quota, run.rng)])
        parents = np.concatenate(chosen)
        if parents.size < n:
            parents = np.concatenate([parents, run.rng.choice(parents, n - parents.size)])
        return run.rng.permutation(parents)
