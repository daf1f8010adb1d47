"""Conjugate gradient and preconditioned conjugate gradient (study secs. 4.4.2, 4.4.3).

Nonlinear conjugate gradient on ``c = 0.5 ||r||^2`` in the scaled variables:
directions ``d_k = -y_k + beta_k d_{k-1}`` with ``y = M^-1 g`` (``M = I`` for plain
CG), Polak-Ribiere+ (default) or Fletcher-Reeves ``beta``, a restart along
``-y`` every ``restart_every`` iterations (default: the number of parameters,
after which a quadratic is solved exactly), whenever the active set changes or
``d`` stops being a descent direction. The step along ``d`` is the exact
minimiser of the Gauss-Newton quadratic model, ``alpha = -g^T d / ||J d||^2``
(sec. 4.4.2 with ``A = J^T J``), halved when it does not lower the cost.

The preconditioner ``M`` approximates ``A = J^T J`` (eq. 4.23): its diagonal
(eq. 4.26, Jacobi) or an incomplete Cholesky factor ``L L^T`` on the pattern of
the entries of the Jacobi-scaled ``A`` not smaller than ``drop_tol`` (IC(0) on
that pattern, Wang et al. 1993; a diagonal shift is added on breakdown,
Manteuffel 1980). With ``drop_tol = 0`` and a dense ``A`` the factor is the
complete Cholesky factor and PCG takes Gauss-Newton directions.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
from scipy.linalg import solve_triangular

from fprlog.optimizers.gradient import exact_step
from fprlog.optimizers._lsq import DerivativeOptimizer, LsqState

__all__ = ["ConjugateGradient", "PreconditionedConjugateGradient", "incomplete_cholesky"]


def incomplete_cholesky(a: np.ndarray, pattern: np.ndarray) -> np.ndarray:
    """IC(0): lower-triangular ``L`` with ``L L^T ~ a``, nonzero only where ``pattern`` is.

    Raises
    ------
    np.linalg.LinAlgError
        On a non-positive pivot (breakdown).
    """
    n = a.shape[0]
    keep = np.tril(pattern | np.eye(n, dtype=bool))
    L = np.where(keep, np.tril(a), 0.0)
    for k in range(n):
        if L[k, k] <= 0.0:
            raise np.linalg.LinAlgError(f"incomplete Cholesky breakdown at pivot {k}")
        L[k, k] = np.sqrt(L[k, k])
        L[k + 1:, k] /= L[k, k]
        update = np.outer(L[k + 1:, k], L[k + 1:, k])
        L[k + 1:, k + 1:] -= np.where(keep[k + 1:, k + 1:], update, 0.0)
    return L


def _jacobi(A: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    diag = np.diag(A).copy()
    diag[diag <= 0.0] = 1.0
    return lambda g: g / diag


def _ichol(A: np.ndarray, drop_tol: float) -> Callable[[np.ndarray], np.ndarray]:
    diag = np.diag(A).copy()
    diag[diag <= 0.0] = 1.0
    d = 1.0 / np.sqrt(diag)
    a = A * np.outer(d, d)
    pattern = np.abs(a) >= drop_tol if drop_tol > 0 else a != 0.0
    shift = 0.0
    while True:
        try:
            L = incomplete_cholesky(a + shift * np.eye(len(a)), pattern)
            break
        except np.linalg.LinAlgError:
            shift = 1e-3 if shift == 0.0 else 10.0 * shift
    def apply(g: np.ndarray) -> np.ndarray:
        w = solve_triangular(L, d * g, lower=True)
        return d * solve_triangular(L, w, lower=True, trans="T")
    return apply


class ConjugateGradient(DerivativeOptimizer):
    """Nonlinear conjugate gradient with the quadratic-model step.

    Options (besides ``gtol``, ``xtol``, ``ftol``, ``max_nfev``, ``x_scale``):

    max_iter : int
        Default 1000.
    beta : {"polak-ribiere", "fletcher-reeves"}
        Conjugacy formula (Polak-Ribiere clipped at zero, "PR+", by default).
    restart_every : int or None
        Restart along the (preconditioned) gradient every so many iterations;
        None = number of free parameters.
    max_halvings : int
        Step halvings when the model step does not lower the cost (default 10).

    Budget: one Jacobian and one residual evaluation per iteration.
    """

    name = "cg"
    summary = "Nonlinear conjugate gradient (PR+) with the quadratic-model step (study 4.4.2)"
    defaults = {"max_iter": 1000, "beta": "polak-ribiere", "restart_every": None,
                "max_halvings": 10}

    def preconditioner(self, state: LsqState, opts: dict[str, Any]):
        """``g -> M^-1 g`` on the free variables (identity for plain CG)."""
        return lambda g: g

    def start(self, state: LsqState, opts: dict[str, Any]) -> dict[str, Any]:
        if opts["beta"] not in ("polak-ribiere", "fletcher-reeves"):
            raise ValueError(f"{self.name}: beta must be 'polak-ribiere' or 'fletcher-reeves'")
        return {"d": None, "g": None, "y": None, "active": None, "since": 0, "restarts": 0}

    def finish(self, memory: dict[str, Any]) -> dict[str, Any]:
        return {"direction_restarts": memory["restarts"]}

    def _direction(self, state, opts, mem, g, y) -> tuple[np.ndarray, bool]:
        period = opts["restart_every"] or max(1, int(state.free.sum()))
        fresh = (mem["d"] is None or mem["since"] >= period
                 or not np.array_equal(mem["active"], state.active))
        if not fresh:
            num = g @ y if opts["beta"] == "fletcher-reeves" else g @ (y - mem["y"])
            beta = max(0.0, num / (mem["g"] @ mem["y"]))
            d = np.where(state.active, 0.0, -y + beta * mem["d"])
            if g @ d < 0:
                return d, False
        return -y, True

    def step(self, state: LsqState, opts: dict[str, Any], memory: dict[str, Any]):
        g = state.pg
        y = np.zeros_like(g)
        free = state.free
        y[free] = self.preconditioner(state, opts)(g[free])
        d, fresh = self._direction(state, opts, memory, g, y)
        moved = self._search(state, opts, d)
        if not moved and not fresh:
            d, fresh = -y, True
            moved = self._search(state, opts, d)
        memory["restarts"] += int(fresh)
        memory.update(d=d, g=g, y=y, active=state.active.copy(),
                      since=1 if fresh else memory["since"] + 1)
        if moved:
            return True, ""
        return False, "no decrease along the search direction after max_halvings halvings"

    @staticmethod
    def _search(state: LsqState, opts: dict[str, Any], d: np.ndarray) -> bool:
        alpha = exact_step(state, d)
        return alpha > 0.0 and state.line_search(alpha * d, opts["max_halvings"])


class PreconditionedConjugateGradient(ConjugateGradient):
    """Preconditioned nonlinear conjugate gradient.

    Options: those of :class:`ConjugateGradient`, and

    preconditioner : {"ichol", "diagonal"}
        Incomplete Cholesky of the Jacobi-scaled ``J^T J`` (default) or its
        diagonal (eq. 4.26).
    drop_tol : float
        Entries of the Jacobi-scaled ``J^T J`` below this (in absolute value) are
        left out of the incomplete factor's pattern (default 0.1).

    Budget: one Jacobian and one residual evaluation per iteration; ``max_iter`` = 1000.
    """

    name = "pcg"
    summary = "Preconditioned nonlinear CG, incomplete-Cholesky or diagonal (study 4.4.3)"
    defaults = {**ConjugateGradient.defaults, "preconditioner": "ichol", "drop_tol": 0.1}

    def preconditioner(self, state: LsqState, opts: dict[str, Any]):
        Jf = state.J[:, state.free]
        A = Jf.T @ Jf
        if opts["preconditioner"] == "diagonal":
            return _jacobi(A)
        if opts["preconditioner"] == "ichol":
            return _ichol(A, float(opts["drop_tol"]))
        raise ValueError(f"{self.name}: preconditioner must be 'ichol' or 'diagonal', "
                         f"not {opts['preconditioner']!r}")
