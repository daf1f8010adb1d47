"""Steepest descent with the exact step of the quadratic model (study sec. 4.4.1).

Direction ``d = -g`` (eq. 4.15) in the scaled variables ``z = x / s``, i.e. the
steepest-descent direction ``-P^-1 g`` of eq. 4.14 for ``P = diag(s)^-2``. The
default ``x_scale="jac"`` gives ``P = diag(J0^T J0)`` (unit-norm Jacobian
columns at the start); ``x_scale="none"`` is the study's literal Euclidean
metric, with which set 4 needs some 1e5 iterations (cond(J^T J) ~ 1e5). The step is the exact minimiser of the Gauss-Newton
quadratic model along ``d`` (eq. 4.17 with ``G = J^T J``):
``alpha = g^T g / ||J g||^2``. If that step does not lower the cost it is halved
up to ``max_halvings`` times.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fprlog.optimizers._lsq import DerivativeOptimizer, LsqState

__all__ = ["SteepestDescent", "exact_step"]


def exact_step(state: LsqState, d: np.ndarray) -> float:
    """Minimiser of the quadratic model along ``d``: ``-g^T d / ||J d||^2`` (eqs. 4.17, 4.21)."""
    jd = state.J @ d
    curvature = float(jd @ jd)
    if curvature <= 0.0:
        return 0.0
    return float(-(state.g @ d) / curvature)


class SteepestDescent(DerivativeOptimizer):
    """Steepest descent with the quadratic-model step.

    Options (besides ``gtol``, ``xtol``, ``ftol``, ``max_nfev``, ``x_scale``):

    max_iter : int
        Default 2000 (linear convergence needs many iterations).
    max_halvings : int
        Step halvings when the model step does not lower the cost (default 10).

    Budget: one Jacobian and one residual evaluation per iteration.
    """

    name = "gradient"
    summary = "Steepest descent with the exact quadratic-model step (study 4.4.1)"
    defaults = {"max_iter": 2000, "max_halvings": 10}

    def step(self, state: LsqState, opts: dict[str, Any], memory: dict[str, Any]):
        d = -state.pg
        alpha = exact_step(state, d)
        if alpha <= 0.0:
            return False, "zero curvature along the gradient"
        if state.line_search(alpha * d, opts["max_halvings"]):
            return True, ""
        return False, "no decrease along the gradient after max_halvings halvings"
