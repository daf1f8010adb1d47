"""Options of the genetic algorithms: the study's defaults and their checks (sec. 5.4)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from fprlog.optimizers.genetic.operators import CROSSOVERS, MUTATIONS, SELECTIONS

__all__ = ["GeneticOptions", "ElitistOptions", "ESTIMATE_RULES"]

ESTIMATE_RULES = ("min_cost", "compromise", "mode")


@dataclass(frozen=True)
class GeneticOptions:
    """Options common to every genetic algorithm (the study's defaults, sec. 5.4).

    Attributes
    ----------
    population : int
        Individuals per generation, N.
    generations : int
        Evaluated generations, the random initial one included, so a run costs
        ``population * generations`` simulations plus the final estimate's (the
        non-dominated candidates for ``min_cost``, one for the other rules). The
        original states neither N nor the generation count; each algorithm's
        default reproduces the study's I3 with N = 100 (see its docstring).
    n_bits : int
        Bits per variable (12).
    selection : {"proportional", "tournament", "ranking", "sus"}
    crossover : {"one_point", "two_point", "per_variable", "uniform"}
    crossover_probability : float
        0.9.
    mutation : {"bit", "variable", "individual"}
    mutation_probability : float
        0.01.
    estimate : {"min_cost", "compromise", "mode"}
        Rule choosing ``x`` from the final set. ``min_cost`` (default): the
        non-dominated individual with the least total cost ``0.5 ||r||^2``,
        from one ``residuals_batch`` over the set (counted in ``nfev``): the
        weighted least-squares (maximum-likelihood) criterion the other
        optimizers minimise, so estimates compare across methods, while the
        non-dominated set stays in the result for trade-off analysis.
        ``compromise``: the non-dominated individual with the smallest sum of
        objectives normalised to [0, 1] over the set (no extra simulation; it
        depends on the set's extremes). ``mode``: the study's index I1, the mean
        of the final population's most populated cell of a 20-per-axis grid of
        the bounds (sec. 3.3).
    max_nfev : int or None
        Stop before a generation that would exceed this many simulations.
    include_x0 : bool
        Put ``x0`` into the initial population (default: all random, as the study).
    """

    population: int = 100
    generations: int = 150
    n_bits: int = 12
    selection: str = "tournament"
    crossover: str = "uniform"
    crossover_probability: float = 0.9
    mutation: str = "individual"
    mutation_probability: float = 0.01
    estimate: str = "min_cost"
    max_nfev: int | None = None
    include_x0: bool = False

    @classmethod
    def from_dict(cls, options: dict[str, Any] | None) -> "GeneticOptions":
        """Defaults overridden by ``options``; unknown names raise ValueError."""
        options = dict(options or {})
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(options) - names)
        if unknown:
            raise ValueError(f"unknown option(s) {unknown}; valid: {sorted(names)}")
        opts = cls(**options)
        opts.validate()
        return opts

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def validate(self) -> None:
        """Raise ValueError for an option outside its domain."""
        checks = [
            (self.population >= 2, "population must be >= 2"),
            (self.generations >= 1, "generations must be >= 1"),
            (self.selection in SELECTIONS, f"selection must be one of {SELECTIONS}"),
            (self.crossover in CROSSOVERS, f"crossover must be one of {CROSSOVERS}"),
            (self.mutation in MUTATIONS, f"mutation must be one of {MUTATIONS}"),
            (0.0 <= self.crossover_probability <= 1.0, "crossover_probability must be in [0, 1]"),
            (0.0 <= self.mutation_probability <= 1.0, "mutation_probability must be in [0, 1]"),
            (self.estimate in ESTIMATE_RULES, f"estimate must be one of {ESTIMATE_RULES}"),
            (self.max_nfev is None or self.max_nfev >= 1, "max_nfev must be >= 1"),
        ]
        for ok, message in checks:
            if not ok:
                raise ValueError(message)


@dataclass(frozen=True)
class ElitistOptions(GeneticOptions):
    """Options of the generational algorithms with elitism (sec. 4.8, "Operador de Elitismo").

    Attributes
    ----------
    elitism : {"external", "global"}
        ``external``: an elite of at most ``elite_fraction * N`` non-dominated
        individuals (clustered when more) joins each mating pool, the study's
        ~10 % elite that takes part in the genetic operations. ``global``: each
        generation the N best of parents and offspring (2N) by the algorithm's
        own merit survive, the study's "procedimento global" (faster search,
        less diversity).
    elite_fraction : float
        Size of the external elite as a fraction of N (~10 %); may exceed 1.
    """

    elitism: str = "external"
    elite_fraction: float = 0.1

    def validate(self) -> None:
        super().validate()
        if self.elitism not in ("external", "global"):
            raise ValueError("elitism must be 'external' or 'global'")
        if not self.elite_fraction >= 0.0:
            raise ValueError("elite_fraction must be >= 0")

    @property
    def n_elite(self) -> int:
        return int(round(self.elite_fraction * self.population))
