"""MOGA, the Multiple Objective Genetic Algorithm (Fonseca & Fleming 1993; sec. 4.8.3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fprlog.optimizers.genetic.common import GenerationalGA, GeneticRun, Population
from fprlog.optimizers.genetic.options import ElitistOptions
from fprlog.optimizers.genetic.pareto import niche_count, pairwise_distance, pareto_rank

__all__ = ["MOGA", "MOGAOptions", "averaged_rank_fitness"]


@dataclass(frozen=True)
class MOGAOptions(ElitistOptions):
    """MOGA options; defaults from the study's ``pmoga`` (sec. 5.4).

    Point-per-variable crossover and per-individual mutation (the study's MOGA
    defaults), stochastic universal sampling (Fonseca & Fleming's selection).
    ``generations = 150``: the study's I3 for MOGA is 15 000 (tables 6.50-6.54)
    with N = 100. ``pmoga`` has no external population, so the default elitism
    is the study's other kind, "global" (the N best of parents and offspring
    by MOGA's own fitness survive, sec. 4.8).

    Attributes
    ----------
    sigma_share : float
        Niche radius in the objective space normalised to [0, 1] (eq. 4.63); 0.5.
    alpha : float
        Sharing exponent; the study uses 1 for MOGA.
    rescale : bool
        Scale the shared fitness of each rank so that the rank keeps its total
        averaged fitness (Fonseca & Fleming 1993). The study's text (``r' =
        r_avg / nc``) omits this; without it an isolated poor individual can
        outscore a crowd of non-dominated ones (False gives the literal text).
    """

    generations: int = 150
    selection: str = "sus"
    crossover: str = "per_variable"
    mutation: str = "individual"
    elitism: str = "global"
    sigma_share: float = 0.5
    alpha: float = 1.0
    rescale: bool = True

    def validate(self) -> None:
        super().validate()
        if self.sigma_share <= 0:
            raise ValueError("sigma_share must be > 0")


def averaged_rank_fitness(rank: np.ndarray) -> np.ndarray:
    """Eq. 4.62: fitness N (best) .. 1 (worst) averaged over individuals of equal rank.

    ``r_avg = N - sum_{k < r} mu(k) - 0.5 (mu(r) - 1)``, mu(k) the number of
    individuals of rank k.
    """
    rank = np.asarray(rank)
    n = rank.size
    values, inverse, counts = np.unique(rank, return_inverse=True, return_counts=True)
    before = np.concatenate([[0], np.cumsum(counts)[:-1]])
    return (n - before - 0.5 * (counts - 1))[inverse.ravel()]


class MOGA(GenerationalGA):
    """Multiple Objective Genetic Algorithm: Pareto ranking with fitness sharing.

    Follows sec. 4.8.3 of the source study and C. M. Fonseca & P. J. Fleming,
    "Genetic algorithms for multiobjective optimization: formulation, discussion
    and generalization", Proc. 5th ICGA, 1993. Rank = 1 + number of dominating
    individuals (eq. 4.61); averaged rank fitness (eq. 4.62); the fitness of each
    individual is divided by its niche count among individuals of the same rank,
    with distances in the normalised objective space (eq. 4.63), sharing (4.59)
    with sigma_share = 0.5, and rescaled so each rank keeps its total fitness.
    """

    name = "moga"
    summary = "Multiple Objective GA (Fonseca & Fleming 1993): Pareto ranking and niches"
    options_class = MOGAOptions

    def merit(self, pool: Population, run: GeneticRun) -> np.ndarray:
        o = run.options
        rank = pareto_rank(pool.F)
        nc = niche_count(pairwise_distance(pool.F), o.sigma_share, o.alpha, groups=rank)
        r_avg = averaged_rank_fitness(rank)
        shared = r_avg / nc
        if not o.rescale:
            return shared
        _, group = np.unique(rank, return_inverse=True)
        group = group.ravel()
        total = np.bincount(group, weights=r_avg)
        return shared * (total / np.bincount(group, weights=shared))[group]
