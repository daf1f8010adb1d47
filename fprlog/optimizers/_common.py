"""Helpers the built-in optimizers share: options, bounds, scaling, stopping, run records.

Bounds are handled the same way by every built-in derivative method (projected
active-set, Bertsekas 1982): a variable sitting on a bound whose gradient
component pushes it outside is held fixed for the iteration ("active"); the step
is computed on the free variables and the trial point is projected back onto
the box. The first-order optimality measure is the infinity norm of the
projected gradient, the study's stopping test ``norm(g, inf) <= tol`` (sec. 5.3).

Derivative methods work in scaled variables ``z = x / s``. By default
(``x_scale="jac"``) ``s_i = 1 / ||dr/dx_i||`` at the start, so the columns of the
scaled Jacobian have unit norm (Jacobi scaling; MINPACK's ``diag``): the
steepest-descent and trust-region metrics become ``P = diag(J^T J)`` of eq. 4.14.
On the study's set 4 this lowers cond(J^T J) from 1.1e5 (bound-width scaling) to
57, which is what lets steepest descent and CG converge at all
(docs/optimizers.md). ``x_scale="bounds"`` uses the bound widths (the study's
normalised space), ``"none"`` the raw parameters (the study's literal Euclidean
metric). Gauss-Newton and Levenberg-Marquardt with Marquardt damping are
invariant to this scaling.
"""

from __future__ import annotations

import time
from typing import Any, Callable, Mapping

import numpy as np

from fprlog.optimizers.base import HistoryEntry, OptimizeResult, Problem

__all__ = [
    "merge_options",
    "resolve_bounds",
    "check_x0",
    "variable_scale",
    "project",
    "active_mask",
    "projected_gradient",
    "lstsq_step",
    "RunRecorder",
    "cost_of",
    "COMMON_DEFAULTS",
]

#: Stopping options every built-in derivative method accepts (see each class).
COMMON_DEFAULTS: dict[str, Any] = {
    "gtol": 1e-10,      # ||projected scaled gradient||_inf, the study's tol (sec. 5.3)
    "xtol": 1e-10,      # ||dz|| <= xtol * (1 + ||z||), z the scaled variables
    "ftol": 1e-14,      # (c_old - c_new) <= ftol * c_old
    "max_iter": 100,    # the study's maxit
    "max_nfev": None,   # model simulations, checked once per iteration
    "x_scale": "jac",   # "jac" | "bounds" | "none" | array, see variable_scale / jacobian_scale
}


def merge_options(method: str, defaults: Mapping[str, Any],
                  options: Mapping[str, Any] | None) -> dict[str, Any]:
    """Return ``defaults`` updated by ``options``; unknown keys raise.

    Raises
    ------
    ValueError
        When ``options`` holds a key the method does not know; the message lists
        the valid ones.
    """
    merged = dict(defaults)
    unknown = sorted(set(options or {}) - set(defaults))
    if unknown:
        raise ValueError(f"{method}: unknown option(s) {', '.join(unknown)}; "
                         f"valid: {', '.join(sorted(defaults))}")
    merged.update(options or {})
    return merged


def resolve_bounds(problem: Problem, bounds) -> tuple[np.ndarray, np.ndarray]:
    """The ``(lower, upper)`` arrays to use: ``bounds`` if given, else ``problem.bounds``.

    Raises
    ------
    ValueError
        Wrong shapes, NaN, or a lower bound above its upper bound.
    """
    n = int(problem.n_params)
    if bounds is None:
        bounds = getattr(problem, "bounds", None)
    if bounds is None:
        return np.full(n, -np.inf), np.full(n, np.inf)
    lo = np.broadcast_to(np.asarray(bounds[0], float), (n,)).copy()
    hi = np.broadcast_to(np.asarray(bounds[1], float), (n,)).copy()
    if np.isnan(lo).any() or np.isnan(hi).any():
        raise ValueError("bounds contain NaN")
    if (lo > hi).any():
        k = int(np.argmax(lo > hi))
        raise ValueError(f"lower bound above upper bound for parameter {k}: {lo[k]} > {hi[k]}")
    return lo, hi


def check_x0(x0, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """A float copy of ``x0`` after checking shape, finiteness and feasibility."""
    x = np.array(x0, dtype=float).reshape(-1)
    if x.shape != lo.shape:
        raise ValueError(f"x0 has {x.size} elements, the problem has {lo.size} parameters")
    if not np.isfinite(x).all():
        raise ValueError("x0 is not finite")
    if (x < lo).any() or (x > hi).any():
        k = int(np.argmax((x < lo) | (x > hi)))
        raise ValueError(f"x0[{k}] = {x[k]} is outside its bounds [{lo[k]}, {hi[k]}]")
    return x


def variable_scale(spec, lo: np.ndarray, hi: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """Per-parameter scale ``s`` (> 0) so the methods work on ``z = x / s``.

    Parameters
    ----------
    spec : "bounds", "none" or array_like
        ``"bounds"``: the bound width ``hi - lo`` where both are finite, else
        ``max(1, |x0|)``; ``"none"``: ones (the study's plain Euclidean metric);
        an array: used as given. (``"jac"`` is resolved by the derivative methods,
        which have a Jacobian: :func:`fprlog.optimizers._lsq.jacobian_scale`.)
    """
    if isinstance(spec, str):
        if spec == "none":
            return np.ones_like(lo)
        if spec != "bounds":
            raise ValueError(f"x_scale must be 'bounds', 'none' or an array, not {spec!r}")
        width = hi - lo
        fallback = np.maximum(1.0, np.abs(x0))
        ok = np.isfinite(width) & (width > 0)
        return np.where(ok, np.nan_to_num(width, posinf=1.0), fallback)
    s = np.broadcast_to(np.asarray(spec, float), lo.shape).copy()
    if not (np.isfinite(s).all() and (s > 0).all()):
        raise ValueError("x_scale must be positive and finite")
    return s


def project(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Euclidean projection onto the box ``[lo, hi]``."""
    return np.minimum(np.maximum(x, lo), hi)


def active_mask(x: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Variables on a bound whose descent direction ``-g`` points out of the box."""
    return ((x <= lo) & (g > 0)) | ((x >= hi) & (g < 0))


def projected_gradient(x, g, lo, hi) -> np.ndarray:
    """``g`` with its active components (see :func:`active_mask`) set to zero."""
    return np.where(active_mask(x, g, lo, hi), 0.0, g)


def lstsq_step(A: np.ndarray, b: np.ndarray, solver: str = "svd",
               rcond: float | None = None) -> np.ndarray:
    """Solve ``min ||A d - b||`` without forming the normal equations.

    Parameters
    ----------
    solver : {"svd", "qr"}
        ``"svd"``: LAPACK gelsd, the minimum-norm solution when ``A`` is rank
        deficient (study sec. 4.5.1); ``"qr"``: Householder QR with column
        pivoting, a basic solution on the numerically independent columns.
    rcond : float, optional
        Relative singular-value (or R-diagonal) cut-off; default ``eps * max(A.shape)``.
    """
    if A.shape[1] == 0:
        return np.zeros(0)
    if rcond is None:
        rcond = np.finfo(float).eps * max(A.shape)
    if solver == "svd":
        return np.linalg.lstsq(A, b, rcond=rcond)[0]
    if solver != "qr":
        raise ValueError(f"solver must be 'svd' or 'qr', not {solver!r}")
    from scipy.linalg import qr, solve_triangular

    q, r, perm = qr(A, mode="economic", pivoting=True)
    diag = np.abs(np.diag(r))
    rank = int(np.sum(diag > rcond * (diag[0] if diag.size else 0.0)))
    d = np.zeros(A.shape[1])
    if rank:
        d[perm[:rank]] = solve_triangular(r[:rank, :rank], (q.T @ b)[:rank])
    return d


class RunRecorder:
    """Counts simulations, keeps the per-iteration history and calls the callback.

    The callback receives each iteration's :class:`HistoryEntry` (after it is
    appended to the history); returning ``True`` asks the method to stop.

    Parameters
    ----------
    problem : Problem
        Its ``nfev`` counter is read at start and on every query.
    callback : callable, optional
        ``callback(entry) -> bool | None``.
    max_nfev : int, optional
        Simulation budget, checked by :meth:`budget_exhausted`.
    """

    def __init__(self, problem: Problem, callback: Callable[[HistoryEntry], Any] | None,
                 max_nfev: int | None = None) -> None:
        self.problem = problem
        self.callback = callback
        self.max_nfev = max_nfev
        self.history: list[HistoryEntry] = []
        self.stopped_by_callback = False
        self._nfev0 = int(problem.nfev)
        self._t0 = time.perf_counter()
        self.best_x: np.ndarray | None = None
        self.best_cost = np.inf

    @property
    def nfev(self) -> int:
        """Simulations since the recorder was created."""
        return int(self.problem.nfev) - self._nfev0

    def budget_exhausted(self) -> bool:
        return self.max_nfev is not None and self.nfev >= self.max_nfev

    def offer(self, x: np.ndarray, cost: float) -> None:
        """Remember ``x`` if it is the best point seen."""
        if cost < self.best_cost:
            self.best_cost = float(cost)
            self.best_x = np.array(x, float)

    def iteration(self, x: np.ndarray, cost: float) -> bool:
        """Record one iteration's best point; return True when the callback asks to stop."""
        self.offer(x, cost)
        entry = HistoryEntry(x=self.best_x.copy(), cost=self.best_cost, nfev=self.nfev)
        self.history.append(entry)
        if self.callback is not None and _is_true(self.callback(entry)):
            self.stopped_by_callback = True
        return self.stopped_by_callback

    def result(self, x: np.ndarray, cost: float, success: bool, message: str, nit: int,
               restarts: int = 0, extra: dict[str, Any] | None = None) -> OptimizeResult:
        """The :class:`OptimizeResult` of the run (``x`` is the best point seen)."""
        self.offer(x, cost)
        if self.stopped_by_callback:
            success, message = False, "stopped by callback"
        return OptimizeResult(x=self.best_x.copy(), success=bool(success), message=message,
                              nfev=self.nfev, nit=int(nit), restarts=int(restarts),
                              elapsed_s=time.perf_counter() - self._t0,
                              cost=self.best_cost, history=self.history,
                              extra=dict(extra or {}))


def _is_true(value: Any) -> bool:
    """``True`` or ``numpy.True_`` (a callback's stop request); anything else is not."""
    return value is True or (isinstance(value, np.bool_) and bool(value))


def cost_of(r: np.ndarray) -> float:
    """``0.5 * ||r||^2`` (the study's least-squares cost, eq. 4.35); inf if not finite."""
    c = 0.5 * float(r @ r)
    return c if np.isfinite(c) else np.inf
