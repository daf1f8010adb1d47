"""Genetic operators shared by the five multi-objective genetic algorithms.

Binary coding (eq. 4.50-4.51 of the source study), the reproduction operators
(proportional, tournament, ranking and stochastic universal sampling), the four
crossovers (1-point, 2-point, point-per-variable, uniform) and the three mutations
(per bit, per variable, per individual) of sec. 4.8, all vectorised over the
population: a population is a ``(N, L)`` array of ``uint8`` genes, one row per
individual, variable ``k`` occupying the bits ``segments[k]:segments[k+1]``, most
significant bit first.

Selection operators take a *merit* (higher is better, as the study's "funcao de
merito") and return indices into the population, so they work unchanged on any
population layout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import rankdata

__all__ = [
    "BinaryCoding", "random_genes",
    "SELECTIONS", "CROSSOVERS", "MUTATIONS",
    "select", "select_proportional", "select_sus", "select_tournament", "select_ranking",
    "merit_from_cost", "crossover", "mutate",
]

SELECTIONS = ("proportional", "tournament", "ranking", "sus")
CROSSOVERS = ("one_point", "two_point", "per_variable", "uniform")
MUTATIONS = ("bit", "variable", "individual")


@dataclass(frozen=True)
class BinaryCoding:
    """Fixed-point binary coding of bounded variables (eq. 4.51).

    ``theta_k = lo_k + (hi_k - lo_k) / (2**l_k - 1) * v_d(s_k)`` where ``v_d`` is the
    decoded integer of the ``l_k`` bits of variable ``k``.

    Parameters
    ----------
    lower, upper : ndarray, shape (n,)
        Finite bounds of each variable (the problem's bounds, e.g. instrument ranges).
    n_bits : ndarray of int, shape (n,)
        Bits per variable (the study: 12 for every variable).
    """

    lower: np.ndarray
    upper: np.ndarray
    n_bits: np.ndarray

    @classmethod
    def uniform(cls, lower, upper, n_bits: int = 12) -> "BinaryCoding":
        """Coding with the same number of bits for every variable."""
        lower = np.asarray(lower, float)
        upper = np.asarray(upper, float)
        if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
            raise ValueError("binary coding needs finite bounds for every variable")
        if np.any(upper < lower):
            raise ValueError("every upper bound must be >= its lower bound")
        if not 1 <= int(n_bits) <= 48:
            raise ValueError(f"n_bits must be in 1..48, got {n_bits}")
        return cls(lower, upper, np.full(lower.size, int(n_bits)))

    @property
    def n_vars(self) -> int:
        return int(self.n_bits.size)

    @property
    def length(self) -> int:
        """Chromosome length L (bits)."""
        return int(self.n_bits.sum())

    @property
    def segments(self) -> np.ndarray:
        """Start of each variable's bits, and the end: shape (n + 1,)."""
        return np.concatenate([[0], np.cumsum(self.n_bits)])

    def _place_values(self) -> np.ndarray:
        """Place value of every bit within its variable, shape (L,)."""
        return np.concatenate([2 ** np.arange(b - 1, -1, -1, dtype=np.int64)
                               for b in self.n_bits])

    def decode_int(self, genes: np.ndarray) -> np.ndarray:
        """Decoded integers v_d, shape (N, n)."""
        genes = np.atleast_2d(genes)
        return np.add.reduceat(genes * self._place_values(), self.segments[:-1], axis=1)

    def decode(self, genes: np.ndarray) -> np.ndarray:
        """Phenotypes theta, shape (N, n), from genes of shape (N, L) (eq. 4.51)."""
        step = (self.upper - self.lower) / (2.0 ** self.n_bits - 1)
        return self.lower + step * self.decode_int(genes)

    def encode(self, x: np.ndarray) -> np.ndarray:
        """Genes of the grid points nearest to ``x`` (shape (N, n)), shape (N, L)."""
        x = np.atleast_2d(np.asarray(x, float))
        span = np.where(self.upper > self.lower, self.upper - self.lower, 1.0)
        top = 2.0 ** self.n_bits - 1
        v = np.rint(np.clip((x - self.lower) / span, 0.0, 1.0) * top).astype(np.int64)
        seg = self.segments
        genes = np.empty((x.shape[0], self.length), np.uint8)
        for k in range(self.n_vars):
            shifts = np.arange(self.n_bits[k] - 1, -1, -1)
            genes[:, seg[k]:seg[k + 1]] = (v[:, k:k + 1] >> shifts) & 1
        return genes


def random_genes(n: int, length: int, rng: np.random.Generator) -> np.ndarray:
    """A random initial population (generation 0): shape (n, length), uint8."""
    return rng.integers(0, 2, size=(n, length), dtype=np.uint8)


# --------------------------------------------------------------------- selection

def merit_from_cost(cost: np.ndarray) -> np.ndarray:
    """Merit (higher is better, >= 0) from a cost to minimise: ``max(cost) - cost``.

    The worst individual gets merit 0; when all costs are equal every merit is 1.
    """
    cost = np.asarray(cost, float)
    merit = cost.max() - cost
    return merit if merit.max() > 0 else np.ones_like(cost)


def _roulette(merit: np.ndarray, pointers: np.ndarray) -> np.ndarray:
    merit = np.clip(np.asarray(merit, float), 0.0, None)
    total = merit.sum()
    if not np.isfinite(total) or total <= 0:
        merit = np.ones_like(merit)
        total = merit.size
    cum = np.cumsum(merit) / total
    return np.minimum(np.searchsorted(cum, pointers, side="right"), merit.size - 1)


def select_proportional(merit: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Roulette-wheel (proportional) selection of ``k`` indices (sec. 4.8, fig. 4.19)."""
    return _roulette(merit, rng.random(k))


def select_sus(merit: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Stochastic universal sampling (Baker 1987): ``k`` equally spaced pointers.

    Returned in random order so that adjacent mates are not copies of one parent.
    """
    pointers = (rng.random() + np.arange(k)) / k
    return rng.permutation(_roulette(merit, pointers))


def select_tournament(merit: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Binary tournament without replacement (sec. 4.8, fig. 4.20).

    The population is shuffled and paired; each pair's fitter member wins. Repeated
    until ``k`` winners (twice for ``k = N``, so the best individual gets two copies
    and the worst none). Ties go to the first of the pair.
    """
    merit = np.asarray(merit, float)
    n = merit.size
    if n == 1:
        return np.zeros(k, dtype=np.intp)
    pairs_per_pass = n // 2
    passes = -(-k // pairs_per_pass)
    order = np.concatenate([rng.permutation(n)[:2 * pairs_per_pass] for _ in range(passes)])
    a, b = order[0::2], order[1::2]
    winners = np.where(merit[b] > merit[a], b, a)
    return winners[:k]


def select_ranking(merit: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Ranking selection: proportional selection on ranks 1 (worst) .. N (best).

    Ties share the average rank (fig. 4.22).
    """
    return select_proportional(rankdata(merit), k, rng)


_SELECT = {"proportional": select_proportional, "tournament": select_tournament,
           "ranking": select_ranking, "sus": select_sus}


def select(kind: str, merit: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Dispatch to one of :data:`SELECTIONS`; returns ``k`` indices."""
    try:
        return _SELECT[kind](merit, k, rng)
    except KeyError:
        raise ValueError(f"unknown selection {kind!r}; choose one of {SELECTIONS}") from None


# --------------------------------------------------------------------- crossover

def _swap_mask(kind: str, n_pairs: int, segments: np.ndarray,
               rng: np.random.Generator) -> np.ndarray:
    """(n_pairs, L) boolean: bits the two children take from the other parent."""
    length = int(segments[-1])
    pos = np.arange(length)
    if kind == "uniform":
        return rng.random((n_pairs, length)) < 0.5
    if kind == "one_point":
        cut = rng.integers(1, max(length, 2), n_pairs)
        return pos >= cut[:, None]
    if kind == "two_point":
        if length < 3:
            return _swap_mask("one_point", n_pairs, segments, rng)
        c1 = rng.integers(1, length, n_pairs)
        c2 = rng.integers(1, length - 1, n_pairs)
        c2 = c2 + (c2 >= c1)
        lo, hi = np.minimum(c1, c2), np.maximum(c1, c2)
        return (pos >= lo[:, None]) & (pos < hi[:, None])
    if kind == "per_variable":
        seg_len = np.diff(segments)
        seg_id = np.repeat(np.arange(seg_len.size), seg_len)
        pos_in_seg = pos - segments[seg_id]
        cuts = 1 + np.floor(rng.random((n_pairs, seg_len.size))
                            * np.maximum(seg_len - 1, 1)).astype(np.intp)
        return pos_in_seg >= cuts[:, seg_id]
    raise ValueError(f"unknown crossover {kind!r}; choose one of {CROSSOVERS}")


def crossover(genes: np.ndarray, rng: np.random.Generator, *, kind: str = "uniform",
              probability: float = 0.9, segments: np.ndarray | None = None) -> np.ndarray:
    """Cross consecutive pairs (0, 1), (2, 3), ... with the given probability.

    Parameters
    ----------
    genes : ndarray, shape (N, L)
        Mating pool (already selected and in random order).
    kind : {"one_point", "two_point", "per_variable", "uniform"}
        1-point, 2-point, one cut inside every variable ("ponto/variavel"), or a
        fair coin per bit.
    probability : float
        Probability that a pair is crossed (the study: 0.9).
    segments : ndarray, optional
        Variable boundaries (``BinaryCoding.segments``); needed for ``per_variable``.

    Returns
    -------
    ndarray, shape (N, L)
        The children; an odd last individual is copied unchanged.
    """
    genes = np.asarray(genes)
    n, length = genes.shape
    if segments is None:
        segments = np.array([0, length])
    n_pairs = n // 2
    a, b = genes[0:2 * n_pairs:2], genes[1:2 * n_pairs:2]
    mask = _swap_mask(kind, n_pairs, np.asarray(segments), rng)
    mask &= (rng.random(n_pairs) < probability)[:, None]
    out = genes.copy()
    out[0:2 * n_pairs:2] = np.where(mask, b, a)
    out[1:2 * n_pairs:2] = np.where(mask, a, b)
    return out


# --------------------------------------------------------------------- mutation

def mutate(genes: np.ndarray, rng: np.random.Generator, *, kind: str = "bit",
           probability: float = 0.01, segments: np.ndarray | None = None) -> np.ndarray:
    """Flip bits (eq. 4.55).

    Parameters
    ----------
    genes : ndarray, shape (N, L)
    kind : {"bit", "variable", "individual"}
        ``bit``: every bit flips with ``probability`` (one random number per bit).
        ``variable``: one random number per variable; a variable of ``l`` bits has
        one random bit flipped with probability ``min(1, probability * l)``.
        ``individual``: one random number per individual; one random bit of the
        chromosome flips with probability ``min(1, probability * L)``. The last two
        are the cheaper schemes the study mentions (after Deb & Agrawal 1999) and
        keep the expected number of flips per bit near ``probability``.
    probability : float
        The study: 0.01.
    segments : ndarray, optional
        Variable boundaries; needed for ``variable``.
    """
    genes = np.asarray(genes)
    n, length = genes.shape
    flips = np.zeros((n, length), bool)
    if kind == "bit":
        flips = rng.random((n, length)) < probability
    elif kind == "variable":
        seg = np.array([0, length]) if segments is None else np.asarray(segments)
        seg_len = np.diff(seg)
        hit = rng.random((n, seg_len.size)) < np.minimum(1.0, probability * seg_len)
        bit = seg[:-1] + np.floor(rng.random((n, seg_len.size)) * seg_len).astype(np.intp)
        rows, cols = np.nonzero(hit)
        flips[rows, bit[rows, cols]] = True
    elif kind == "individual":
        hit = rng.random(n) < min(1.0, probability * length)
        bit = rng.integers(0, length, n)
        flips[np.nonzero(hit)[0], bit[hit]] = True
    else:
        raise ValueError(f"unknown mutation {kind!r}; choose one of {MUTATIONS}")
    return genes ^ flips.astype(genes.dtype)
