"""Gauss-Newton (study sec. 4.5.1): the linear least-squares step, never the normal equations.

Each iteration solves ``min ||J dz + r||`` (eq. 4.34) on the free variables by
SVD (minimum-norm when ``J`` is rank deficient, as the study prescribes) or by
pivoted QR, instead of forming ``J^T J`` (whose condition number is the square
of ``J``'s, eq. 4.33). The full step is tried first; if it does not lower the
cost it is halved up to ``max_halvings`` times (Hartley's damped Gauss-Newton,
1961); ``max_halvings=0`` gives the undamped textbook method.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fprlog.optimizers._common import lstsq_step
from fprlog.optimizers._lsq import DerivativeOptimizer, LsqState
from fprlog.optimizers.block_angular import BlockAngularJacobian

__all__ = ["GaussNewton"]


class GaussNewton(DerivativeOptimizer):
    """Gauss-Newton with an SVD/QR step and step halving.

    Options (besides ``gtol``, ``xtol``, ``ftol``, ``max_iter`` = 100, ``max_nfev``,
    ``x_scale``; see ``docs/optimizers.md``):

    solver : {"svd", "qr"}
        How the linear least-squares step is solved (default "svd"); on a problem's
        block-angular Jacobian the step is the blocks' Schur-complement solve instead
        (:mod:`fprlog.optimizers.block_angular`).
    rcond : float or None
        Singular-value cut-off relative to the largest (default machine eps * m).
    max_halvings : int
        Step halvings tried when the full step does not lower the cost (default 10).

    Budget: one Jacobian and typically one residual evaluation per iteration;
    ``max_iter`` = 100 iterations.
    """

    name = "gauss-newton"
    summary = "Gauss-Newton, SVD/QR least-squares step with step halving (study 4.5.1)"
    defaults = {"solver": "svd", "rcond": None, "max_halvings": 10}
    structured = True

    def step(self, state: LsqState, opts: dict[str, Any], memory: dict[str, Any]):
        free = state.free
        if isinstance(state.J, BlockAngularJacobian):
            dz = state.J.solve(state.r, free=free)
        else:
            dz = np.zeros_like(state.x)
            dz[free] = lstsq_step(state.J[:, free], -state.r, opts["solver"], opts["rcond"])
        if state.g @ dz >= 0:
            return False, "Gauss-Newton direction is not a descent direction"
        if state.line_search(dz, opts["max_halvings"]):
            return True, ""
        return False, "no decrease along the Gauss-Newton step after max_halvings halvings"
