"""Dominance, fronts, sharing, crowding and clustering for the genetic algorithms.

Objective arrays ``F`` have shape (N, m), one row per individual, all objectives
minimised. Everything is vectorised over the population (pairwise matrices of
N x N are cheap for the population sizes used here, N <= a few hundred).
"""

from __future__ import annotations

import numpy as np
from scipy.cluster.hierarchy import fcluster, linkage
from scipy.spatial.distance import cdist, pdist

__all__ = [
    "dominance_matrix", "nondominated_mask", "front_numbers", "pareto_rank",
    "normalise", "pairwise_distance", "sharing", "niche_count", "crowding_distance",
    "cluster_reduce", "compromise_index", "mode_estimate",
]


def dominance_matrix(F: np.ndarray) -> np.ndarray:
    """``D[i, j]`` is True when individual i Pareto-dominates j (all <=, one <)."""
    F = np.asarray(F, float)
    le = np.ones((F.shape[0], F.shape[0]), bool)
    lt = np.zeros_like(le)
    for f in F.T:
        le &= f[:, None] <= f[None, :]
        lt |= f[:, None] < f[None, :]
    return le & lt


def nondominated_mask(F: np.ndarray) -> np.ndarray:
    """True for the individuals no other individual dominates."""
    return ~dominance_matrix(F).any(axis=0)


def front_numbers(F: np.ndarray) -> np.ndarray:
    """Non-dominated sorting (eq. 4.64): front index 0, 1, ... of each individual.

    Front 0 is the non-dominated set; front k is non-dominated once fronts < k
    are removed (Deb et al. 2002, fast non-dominated sort, by peeling counts).
    """
    D = dominance_matrix(F).astype(np.float32)
    count = D.sum(axis=0)
    front = np.full(count.size, -1)
    remaining = np.ones(count.size, bool)
    k = 0
    while remaining.any():
        current = remaining & (count == 0)
        front[current] = k
        count -= current.astype(np.float32) @ D
        remaining &= ~current
        k += 1
    return front


def pareto_rank(F: np.ndarray) -> np.ndarray:
    """Fonseca-Fleming rank, eq. 4.61: 1 + number of individuals dominating each."""
    return 1 + dominance_matrix(F).sum(axis=0)


def normalise(A: np.ndarray, lower=None, upper=None) -> np.ndarray:
    """Scale columns to [0, 1] by the given (or observed) min and max; zero spans -> 0."""
    A = np.asarray(A, float)
    lo = A.min(axis=0) if lower is None else np.asarray(lower, float)
    hi = A.max(axis=0) if upper is None else np.asarray(upper, float)
    span = hi - lo
    return np.where(span > 0, (A - lo) / np.where(span > 0, span, 1.0), 0.0)


def pairwise_distance(A: np.ndarray, lower=None, upper=None) -> np.ndarray:
    """Euclidean distances between rows after :func:`normalise` (eqs. 4.63, 4.66)."""
    Z = normalise(A, lower, upper)
    return cdist(Z, Z)


def sharing(d: np.ndarray, sigma_share: float, alpha: float) -> np.ndarray:
    """Sharing function, eq. 4.59: ``1 - (d / sigma)**alpha`` for d <= sigma, else 0."""
    d = np.asarray(d, float)
    return np.where(d <= sigma_share, 1.0 - (d / sigma_share) ** alpha, 0.0)


def niche_count(d: np.ndarray, sigma_share: float, alpha: float,
                groups: np.ndarray | None = None) -> np.ndarray:
    """Niche count, eq. 4.60: sum of sharing over the members of the same group.

    Parameters
    ----------
    d : ndarray, shape (N, N)
        Pairwise distances.
    groups : ndarray, shape (N,), optional
        Only individuals with equal labels (same rank or front) share; default all.
    """
    sh = sharing(d, sigma_share, alpha)
    if groups is not None:
        sh = sh * (groups[:, None] == groups[None, :])
    return sh.sum(axis=1)


def crowding_distance(F: np.ndarray, front: np.ndarray) -> np.ndarray:
    """Crowding distance within each front (Deb et al. 2002, sec. III-B).

    Boundary points of each front get ``inf``; the others the sum over objectives
    of the normalised gap between their neighbours.
    """
    F = np.asarray(F, float)
    dist = np.zeros(F.shape[0])
    for k in np.unique(front):
        idx = np.nonzero(front == k)[0]
        if idx.size <= 2:
            dist[idx] = np.inf
            continue
        f = F[idx]
        order = np.argsort(f, axis=0, kind="stable")
        fs = np.take_along_axis(f, order, axis=0)
        span = fs[-1] - fs[0]
        gap = (fs[2:] - fs[:-2]) / np.where(span > 0, span, 1.0)
        contrib = np.zeros_like(f)
        np.put_along_axis(contrib, order[1:-1], gap, axis=0)
        np.put_along_axis(contrib, order[[0, -1]], np.inf, axis=0)
        dist[idx] = contrib.sum(axis=1)
    return dist


def cluster_reduce(points: np.ndarray, k: int) -> np.ndarray:
    """Indices of ``k`` representatives by average-linkage clustering (eq. 4.69).

    The SPEA reduction of Zitzler & Thiele (1999): start with one cluster per
    point, repeatedly join the two clusters with the smallest average pairwise
    distance until ``k`` remain, and keep from each the member nearest its
    centroid. Points are normalised per column first.
    """
    points = np.asarray(points, float)
    n = points.shape[0]
    if n <= k:
        return np.arange(n)
    Z = normalise(points)
    labels = fcluster(linkage(pdist(Z), method="average"), t=k, criterion="maxclust") - 1
    n_lab = labels.max() + 1
    counts = np.bincount(labels, minlength=n_lab)
    centroids = np.stack([np.bincount(labels, weights=Z[:, j], minlength=n_lab)
                          for j in range(Z.shape[1])], axis=1) / counts[:, None]
    d = np.linalg.norm(Z - centroids[labels], axis=1)
    order = np.lexsort((d, labels))
    first = np.ones(order.size, bool)
    first[1:] = labels[order][1:] != labels[order][:-1]
    return np.sort(order[first])


def compromise_index(F: np.ndarray) -> int:
    """Index of the row minimising the sum of objectives normalised over ``F``.

    Each objective is scaled to [0, 1] between its best and worst value in ``F``
    (the ideal and nadir of the set), so every output counts equally whatever its
    units; ties go to the lowest sum of raw objectives.
    """
    F = np.asarray(F, float)
    score = normalise(F).sum(axis=1)
    return int(np.lexsort((F.sum(axis=1), score))[0])


def mode_estimate(X: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                  cells: int = 20, tie_break: np.ndarray | None = None) -> np.ndarray:
    """The study's index I1: mean of the points in the most populated grid cell.

    The box ``[lower, upper]`` is split into ``cells**n`` cells (5 % per axis for
    20 cells, sec. 3.3); the mean of the members of the fullest cell is returned.
    Among equally full cells the one holding the point with the lowest
    ``tie_break`` value wins (the first such cell when ``tie_break`` is None).
    """
    X = np.asarray(X, float)
    cell = np.clip(np.floor(normalise(X, lower, upper) * cells), 0, cells - 1).astype(np.int64)
    _, inverse, counts = np.unique(cell, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    full = np.nonzero(counts[inverse] == counts.max())[0]
    key = np.arange(X.shape[0]) if tie_break is None else np.asarray(tie_break, float)
    best = full[np.argmin(key[full])]
    return X[inverse == inverse[best]].mean(axis=0)
