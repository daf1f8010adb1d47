"""A generic problem built from plain functions, satisfying the optimizer contract.

Used for the standard test problems (Rosenbrock, Powell singular, ZDT...) and by
plugin authors who want to try an optimizer without a flight log.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

__all__ = ["FunctionProblem"]

ArrayFn = Callable[[np.ndarray], np.ndarray]


class FunctionProblem:
    """A least-squares and/or multi-objective problem from callables.

    Parameters
    ----------
    residuals : callable
        ``theta (n,) -> r (m,)``; cost = 0.5 * ||r||^2.
    n_params : int
        Number of parameters.
    bounds : (lower, upper), optional
        Arrays of shape (n,); default unbounded.
    jacobian : callable, optional
        ``theta -> J (m, n)``; when absent, central differences (costing 2n
        evaluations) are used.
    objectives : callable, optional
        ``theta -> f (k,)`` for multi-objective methods; by default one RMSE per
        slice in ``output_slices`` (or the single RMSE of all residuals).
    output_slices : list of slice, optional
        Groups of residuals forming one objective each.
    residuals_batch : callable, optional
        Vectorised ``Theta (B, n) -> R (B, m)``; by default a loop.
    objectives_batch : callable, optional
        Vectorised ``Theta (B, n) -> F (B, k)``; by default a loop.
    x_true : array, optional
        The known minimiser, for tests.
    name : str
        Label for reports.

    Attributes
    ----------
    nfev : int
        Function evaluations so far (a Jacobian call counts what it costs: 1 for an
        analytic one, 2n for the central-difference fallback).
    """

    def __init__(self, residuals: ArrayFn, n_params: int, bounds=None, *,
                 jacobian: ArrayFn | None = None, objectives: ArrayFn | None = None,
                 output_slices: list[slice] | None = None,
                 residuals_batch: ArrayFn | None = None,
                 objectives_batch: ArrayFn | None = None,
                 x_true=None, name: str = "problem") -> None:
        self._res = residuals
        self._jac = jacobian
        self._obj = objectives
        self._res_batch = residuals_batch
        self._obj_batch = objectives_batch
        self.output_slices = output_slices
        self.n_params = int(n_params)
        if bounds is None:
            bounds = (np.full(n_params, -np.inf), np.full(n_params, np.inf))
        self.bounds = (np.asarray(bounds[0], float), np.asarray(bounds[1], float))
        self.x_true = None if x_true is None else np.asarray(x_true, float)
        self.name = name
        self.nfev = 0
        self.njev = 0

    @property
    def n_objectives(self) -> int:
        """Number of objectives returned by :meth:`objectives`."""
        if self._obj is not None:
            return len(self._obj(self.bounds_center()))
        return len(self.output_slices) if self.output_slices else 1

    def bounds_center(self) -> np.ndarray:
        lo, hi = self.bounds
        c = np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi), 0.0)
        return np.where(np.isfinite(lo) & ~np.isfinite(hi), lo, c)

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        self.nfev += 1
        return np.asarray(self._res(np.asarray(theta, float)), float)

    def residuals_batch(self, thetas: np.ndarray) -> np.ndarray:
        thetas = np.atleast_2d(np.asarray(thetas, float))
        self.nfev += thetas.shape[0]
        if self._res_batch is not None:
            return np.asarray(self._res_batch(thetas), float)
        return np.array([self._res(t) for t in thetas])

    def cost(self, theta: np.ndarray) -> float:
        r = self.residuals(theta)
        return 0.5 * float(r @ r)

    def _rmse(self, r: np.ndarray) -> np.ndarray:
        if not self.output_slices:
            return np.array([np.sqrt(np.mean(r * r))])
        return np.array([np.sqrt(np.mean(r[s] ** 2)) for s in self.output_slices])

    def objectives(self, theta: np.ndarray) -> np.ndarray:
        if self._obj is not None:
            self.nfev += 1
            return np.asarray(self._obj(np.asarray(theta, float)), float)
        return self._rmse(self.residuals(theta))

    def objectives_batch(self, thetas: np.ndarray) -> np.ndarray:
        thetas = np.atleast_2d(np.asarray(thetas, float))
        if self._obj_batch is not None:
            self.nfev += thetas.shape[0]
            return np.asarray(self._obj_batch(thetas), float)
        if self._obj is not None:
            self.nfev += thetas.shape[0]
            return np.array([self._obj(t) for t in thetas])
        return np.array([self._rmse(r) for r in self.residuals_batch(thetas)])

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        theta = np.asarray(theta, float)
        self.njev += 1
        if self._jac is not None:
            self.nfev += 1
            return np.asarray(self._jac(theta), float)
        n = theta.size
        cols = []
        for k in range(n):
            h = 1e-6 * max(1.0, abs(theta[k]))
            e = np.zeros(n)
            e[k] = h
            cols.append((self._res(theta + e) - self._res(theta - e)) / (2 * h))
        self.nfev += 2 * n
        return np.column_stack(cols)
