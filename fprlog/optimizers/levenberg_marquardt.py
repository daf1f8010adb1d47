"""Levenberg-Marquardt with Marquardt's lambda / nu schedule (study sec. 4.6.1).

The step solves ``(J^T J + lambda D^T D) dz = -J^T r`` (eq. 4.45) as the
augmented least-squares problem ``min ||[J; sqrt(lambda) D] dz + [r; 0]||`` (SVD),
so ``J^T J`` is never formed; on a block-angular Jacobian (a multi-segment problem's
blocks, :mod:`fprlog.optimizers.block_angular`) the same step comes from the normal
equations' Schur complement, formed once per iteration, in time linear in the segments. ``D = I`` in the scaled variables (``damping =
"identity"``, eq. 4.45 as the study writes it) or ``D^2 = diag(J^T J)``
(``damping = "marquardt"``, the scale-invariant form of Marquardt 1963).

Marquardt's schedule (Marquardt 1963; study sec. 4.6.1), from the same point:
try ``lambda / nu``; if the cost drops keep it; otherwise try ``lambda``; if the
cost drops keep it; otherwise multiply ``lambda`` by ``nu`` until it drops (at
most ``max_increases`` times). Each trial is one model simulation.

Why not MINPACK: ``scipy.optimize.least_squares(method="lm")`` is Moré's
trust-region variant, not Marquardt's schedule, and ignores bounds; here the
schedule is the study's and bounds are handled by the shared projected
active-set rule (``fprlog.optimizers._common``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fprlog.optimizers._common import lstsq_step
from fprlog.optimizers._lsq import DerivativeOptimizer, LsqState
from fprlog.optimizers.block_angular import BlockAngularJacobian

__all__ = ["LevenbergMarquardt"]


class LevenbergMarquardt(DerivativeOptimizer):
    """Levenberg-Marquardt, Marquardt's lambda/nu schedule, projected onto the bounds.

    Options (besides ``gtol``, ``xtol``, ``ftol``, ``max_iter`` = 100, ``max_nfev``,
    ``x_scale``):

    lambda0 : float
        Initial damping (default 1e-2, Marquardt's value).
    nu : float
        Damping factor > 1 (default 10, Marquardt's value).
    damping : {"marquardt", "identity"}
        ``D^2 = diag(J^T J)`` (default) or ``D = I``.
    max_increases : int
        Successive multiplications of lambda by nu before giving up (default 30).

    Budget: one Jacobian and one to ``2 + max_increases`` residual evaluations per
    iteration (usually one); ``max_iter`` = 100.
    """

    name = "levenberg-marquardt"
    summary = "Levenberg-Marquardt, Marquardt's lambda/nu schedule (study 4.6.1)"
    defaults = {"lambda0": 1e-2, "nu": 10.0, "damping": "marquardt", "max_increases": 30}
    structured = True

    def start(self, state: LsqState, opts: dict[str, Any]) -> dict[str, Any]:
        if not opts["nu"] > 1.0:
            raise ValueError(f"{self.name}: nu must be > 1, not {opts['nu']}")
        if opts["damping"] not in ("marquardt", "identity"):
            raise ValueError(f"{self.name}: damping must be 'marquardt' or 'identity'")
        return {"lambda": float(opts["lambda0"]), "trials": 0}

    def finish(self, memory: dict[str, Any]) -> dict[str, Any]:
        return {"lambda": memory["lambda"], "trials": memory["trials"]}

    def _trial(self, state: LsqState, opts, lam: float, memory):
        free = state.free
        if isinstance(state.J, BlockAngularJacobian):
            d2 = (np.maximum(state.J.column_norms() ** 2, np.finfo(float).tiny)
                  if opts["damping"] == "marquardt" else np.ones(state.x.size))
            dz = state.J.solve(state.r, damping=lam * d2, free=free)
        else:
            Jf = state.J[:, free]
            if opts["damping"] == "marquardt":
                dvec = np.sqrt(np.maximum(np.einsum("ij,ij->j", Jf, Jf), np.finfo(float).tiny))
            else:
                dvec = np.ones(Jf.shape[1])
            A = np.vstack([Jf, np.diag(np.sqrt(lam) * dvec)])
            b = np.concatenate([-state.r, np.zeros(Jf.shape[1])])
            dz = np.zeros_like(state.x)
            dz[free] = lstsq_step(A, b)
        if state.tiny(dz):
            state.stalled = True
            return None
        memory["trials"] += 1
        return state.trial(dz)

    def step(self, state: LsqState, opts: dict[str, Any], memory: dict[str, Any]):
        lam, nu = memory["lambda"], opts["nu"]
        for candidate in (lam / nu, lam):
            trial = self._trial(state, opts, candidate, memory)
            if trial is None:
                return False, "converged: step below xtol"
            x_new, r_new, c_new = trial
            if c_new < state.cost:
                memory["lambda"] = candidate
                state.accept(x_new, r_new, c_new)
                return True, ""
        for _ in range(opts["max_increases"]):
            lam *= nu
            trial = self._trial(state, opts, lam, memory)
            if trial is None:
                memory["lambda"] = lam
                return False, "converged: step below xtol"
            x_new, r_new, c_new = trial
            if c_new < state.cost:
                memory["lambda"] = lam
                state.accept(x_new, r_new, c_new)
                return True, ""
        memory["lambda"] = lam
        return False, "no decrease after max_increases increases of lambda"
