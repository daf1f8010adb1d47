"""NSGA-II, the elitist Non-dominated Sorting Genetic Algorithm (Deb et al. 2002; sec. 4.8.4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fprlog.optimizers.genetic.common import GeneticAlgorithm, GeneticRun, Population
from fprlog.optimizers.genetic.options import GeneticOptions
from fprlog.optimizers.genetic.operators import select
from fprlog.optimizers.genetic.pareto import (crowding_distance, front_numbers, niche_count,
                                              pairwise_distance)

__all__ = ["NSGA2", "NSGA2Options", "shared_front_fitness", "crowded_fitness"]

DIVERSITY = ("sharing", "crowding")


@dataclass(frozen=True)
class NSGA2Options(GeneticOptions):
    """NSGA-II options.

    ``generations = 180``: the study's I3 for NSGA-II is 18 000 (tables 6.55-6.59)
    with N = 100. The study leaves crossover and mutation "not indicated"; the
    defaults follow its other algorithms (one cut per variable, one random number
    per individual for mutation). ``diversity = "crowding"`` (Deb et al. 2002)
    rather than the study's sharing: on ZDT1/2 and on test set 4 the sharing
    variant converges less reliably (docs/genetic.md, benchmarks/bench_genetic.py).

    Attributes
    ----------
    diversity : {"sharing", "crowding"}
        ``crowding`` (default): Deb et al.'s crowding distance, crowded
        tournament and truncation; ``sharing`` (the study, sec. 4.8.4):
        front-by-front dummy fitness 2N degraded by niche counts.
    sigma_share, alpha : float
        Sharing radius and exponent (alpha = 2, eq. 4.59) for ``sharing``.
    sharing_space : {"variables", "objectives"}
        Space of the sharing distances, normalised by the bounds (eq. 4.66, the
        study) or by the objectives' observed range.
    """

    generations: int = 180
    selection: str = "tournament"
    crossover: str = "per_variable"
    mutation: str = "individual"
    diversity: str = "crowding"
    sigma_share: float = 0.5
    alpha: float = 2.0
    sharing_space: str = "variables"

    def validate(self) -> None:
        super().validate()
        if self.diversity not in DIVERSITY:
            raise ValueError(f"diversity must be one of {DIVERSITY}")
        if self.sharing_space not in ("variables", "objectives"):
            raise ValueError("sharing_space must be 'variables' or 'objectives'")
        if self.sigma_share <= 0:
            raise ValueError("sigma_share must be > 0")


def shared_front_fitness(front: np.ndarray, d: np.ndarray, sigma_share: float,
                         alpha: float) -> np.ndarray:
    """The study's NSGA-II merit (eqs. 4.65-4.66, 4.59-4.60).

    Front 1 members get dummy fitness 2N (here: the merged population's size),
    divided by their niche count within the front; each following front starts
    just below the smallest shared value of the one before.
    """
    nc = niche_count(d, sigma_share, alpha, groups=front)
    merit = np.empty(front.size)
    dummy = float(front.size)
    for k in range(front.max() + 1):
        members = front == k
        merit[members] = dummy / nc[members]
        dummy = 0.99 * merit[members].min()
    return merit


def crowded_fitness(front: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Merit ordering by (front ascending, crowding distance descending), Deb et al. 2002."""
    crowd = crowding_distance(F, front)
    order = np.lexsort((-crowd, front))
    merit = np.empty(front.size)
    merit[order] = np.arange(front.size, 0, -1, dtype=float)
    return merit


class NSGA2(GeneticAlgorithm):
    """Elitist non-dominated sorting GA with the 2N merge.

    Follows sec. 4.8.4 of the source study and K. Deb, A. Pratap, S. Agarwal &
    T. Meyarivan, "A fast and elitist multiobjective genetic algorithm: NSGA-II",
    IEEE Trans. Evol. Comput. 6(2), 2002. Each generation N offspring Q are bred
    from the parents P' by tournament selection, crossover and mutation; P' and Q
    are merged (2N), sorted into non-dominated fronts (eq. 4.64) and given a merit
    (front-wise shared fitness as the study, or crowding distance as Deb et al.);
    the N best form the next P'.
    """

    name = "nsga2"
    summary = "NSGA-II (Deb et al. 2002): elitist non-dominated sorting, 2N merge"
    options_class = NSGA2Options

    def merit(self, pop: Population, run: GeneticRun) -> np.ndarray:
        o = run.options
        front = front_numbers(pop.F)
        if o.diversity == "crowding":
            return crowded_fitness(front, pop.F)
        if o.sharing_space == "variables":
            d = pairwise_distance(pop.X, run.coding.lower[:pop.X.shape[1]],
                                  run.coding.upper[:pop.X.shape[1]])
        else:
            d = pairwise_distance(pop.F)
        return shared_front_fitness(front, d, o.sigma_share, o.alpha)

    def evolve(self, run: GeneticRun, x0, state: dict) -> None:
        n = run.options.population
        parents = run.evaluate(run.initial_genes(x0, n))
        merit = self.merit(parents, run)
        state["final"] = parents
        for _ in range(run.options.generations - 1):
            mates = select(run.options.selection, merit, n, run.rng)
            merged = parents + run.evaluate(run.offspring(parents, mates))
            merged_merit = self.merit(merged, run)
            keep = np.argsort(-merged_merit, kind="stable")[:n]
            parents, merit = merged.take(keep), merged_merit[keep]
            state["final"] = parents
