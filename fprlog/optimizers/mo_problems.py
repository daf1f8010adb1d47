"""Standard multi-objective test problems (ZDT1, ZDT2) and the IGD metric.

E. Zitzler, K. Deb & L. Thiele, "Comparison of multiobjective evolutionary
algorithms: empirical results", Evolutionary Computation 8(2), 2000. Both have
30 variables in [0, 1]; the Pareto-optimal set is x_2..x_n = 0 (g = 1).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.distance import cdist

from fprlog.optimizers.problems import FunctionProblem

__all__ = ["zdt1", "zdt2", "zdt_front", "igd"]


def _zdt_objectives(X: np.ndarray, kind: str) -> np.ndarray:
    X = np.atleast_2d(np.asarray(X, float))
    f1 = X[:, 0]
    g = 1.0 + 9.0 * X[:, 1:].mean(axis=1)
    ratio = f1 / g
    h = 1.0 - (np.sqrt(ratio) if kind == "zdt1" else ratio ** 2)
    return np.column_stack([f1, g * h])


def _zdt_problem(kind: str, n_params: int) -> FunctionProblem:
    def objectives(theta):
        return _zdt_objectives(theta[None, :], kind)[0]

    return FunctionProblem(
        objectives, n_params, (np.zeros(n_params), np.ones(n_params)),
        objectives=objectives,
        objectives_batch=lambda X: _zdt_objectives(X, kind),
        residuals_batch=lambda X: _zdt_objectives(X, kind),
        x_true=np.zeros(n_params), name=kind.upper())


def zdt1(n_params: int = 30) -> FunctionProblem:
    """ZDT1: f1 = x1, f2 = g (1 - sqrt(f1/g)), g = 1 + 9 mean(x2..xn); convex front.

    The problem's residuals are its two objectives (so ``cost`` is defined).
    """
    return _zdt_problem("zdt1", n_params)


def zdt2(n_params: int = 30) -> FunctionProblem:
    """ZDT2: as ZDT1 with f2 = g (1 - (f1/g)**2); non-convex front."""
    return _zdt_problem("zdt2", n_params)


def zdt_front(kind: str, n_points: int = 1000) -> np.ndarray:
    """The true Pareto front, ``n_points`` evenly spaced in f1 over [0, 1], shape (k, 2)."""
    f1 = np.linspace(0.0, 1.0, n_points)
    f2 = 1.0 - (np.sqrt(f1) if kind.lower() == "zdt1" else f1 ** 2)
    return np.column_stack([f1, f2])


def igd(front: np.ndarray, reference: np.ndarray) -> float:
    """Inverted generational distance: mean over the reference points of the
    Euclidean distance to the nearest point of ``front`` (Coello & Cortes 2005).

    Small only when the front is both close to and spread along the reference.
    """
    front = np.atleast_2d(np.asarray(front, float))
    return float(cdist(np.asarray(reference, float), front).min(axis=1).mean())
