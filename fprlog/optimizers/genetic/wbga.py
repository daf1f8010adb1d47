"""WBGA, the Weight-Based Genetic Algorithm (Hajela & Lin 1992; study sec. 4.8.2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fprlog.optimizers.genetic.common import GenerationalGA, GeneticRun, Population
from fprlog.optimizers.genetic.options import ElitistOptions
from fprlog.optimizers.genetic.operators import BinaryCoding
from fprlog.optimizers.genetic.pareto import niche_count, normalise

__all__ = ["WBGA", "WBGAOptions", "weight_vectors"]


@dataclass(frozen=True)
class WBGAOptions(ElitistOptions):
    """WBGA options; defaults from the study's ``pwbga`` (sec. 5.4).

    Uniform crossover and per-individual mutation (the study's WBGA defaults).
    ``generations = 199``: the study's I3 for WBGA is 19 900 (tables 6.45-6.47)
    with N = 100.

    Attributes
    ----------
    n_weights : int
        K, the number of weight vectors (``npesos``), each coded by an integer
        gene in [0, K - 1] carried on the chromosome.
    sigma_share, alpha : float
        Sharing on the weight-index distance ``|x^i - x^j|`` (eqs. 4.58-4.59);
        sigma_share = 1 shares only among individuals with the same weight vector.
    """

    generations: int = 199
    crossover: str = "uniform"
    mutation: str = "individual"
    n_weights: int = 10
    sigma_share: float = 1.0
    alpha: float = 1.0

    def validate(self) -> None:
        super().validate()
        if self.n_weights < 1 or self.sigma_share <= 0:
            raise ValueError("n_weights must be >= 1 and sigma_share > 0")


def weight_vectors(m: int, k: int, rng: np.random.Generator) -> np.ndarray:
    """K weight vectors of m elements summing to 1, shape (k, m).

    Two objectives: evenly spaced ``[i/(K+1), 1 - i/(K+1)]`` as table 4.2 of the
    study; more: uniform random values normalised by eq. 4.56.
    """
    if m == 2:
        w1 = np.arange(1, k + 1) / (k + 1)
        return np.column_stack([w1, 1.0 - w1])
    w = rng.random((k, m)) + 1e-12
    return w / w.sum(axis=1, keepdims=True)


class WBGA(GenerationalGA):
    """Weight-Based Genetic Algorithm with sharing on the weight genes.

    Follows sec. 4.8.2 of the source study ("estrategia via funcao de partilha")
    and P. Hajela & C.-Y. Lin, "Genetic search strategies in multicriterion
    optimal design", Structural Optimization 4, 1992. Every individual carries,
    besides the n parameters, an integer gene x selecting one of K weight vectors
    (eq. 4.56). Its merit is ``1 - r`` with r the weighted sum of objectives
    normalised over the mating pool (eq. 4.57), divided by the niche count over
    the weight-gene distance (eqs. 4.58-4.60) so that every weight vector keeps
    its share of the population. (The study writes ``r' = r / nc`` with r a cost;
    dividing a merit is what favours sparse niches, as Hajela & Lin intend.)
    """

    name = "wbga"
    summary = "Weight-Based GA (Hajela & Lin 1992): a weight vector gene per individual"
    options_class = WBGAOptions

    def make_coding(self, lower, upper, options) -> BinaryCoding:
        base = BinaryCoding.uniform(lower, upper, options.n_bits)
        bits = max(1, int(np.ceil(np.log2(options.n_weights))))
        return BinaryCoding(np.append(base.lower, 0.0), np.append(base.upper, 2.0 ** bits - 1),
                            np.append(base.n_bits, bits))

    def weight_index(self, coding: BinaryCoding, genes: np.ndarray, k: int) -> np.ndarray:
        """Weight-vector index in [0, K - 1] of each individual."""
        bits = int(coding.n_bits[-1])
        v = genes[:, coding.segments[-2]:] @ (2 ** np.arange(bits - 1, -1, -1))
        return (v * k) // 2 ** bits

    def merit(self, pool: Population, run: GeneticRun) -> np.ndarray:
        o = run.options
        m = pool.F.shape[1]
        if "weights" not in run.scratch:
            run.scratch["weights"] = weight_vectors(m, o.n_weights, run.rng)
        w = run.scratch["weights"]
        idx = self.weight_index(run.coding, pool.genes, o.n_weights)
        r = np.sum(w[idx] * normalise(pool.F), axis=1)
        d = np.abs(idx[:, None] - idx[None, :]).astype(float)
        return (1.0 - r) / niche_count(d, o.sigma_share, o.alpha)
