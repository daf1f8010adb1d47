"""Powell's dogleg trust-region method (Powell 1970; study sec. 4.7.1).

Per Jacobian, two points of the Gauss-Newton model: the Cauchy point (the
model's minimiser along the gradient, eq. 4.47, ``-g^T g / ||J g||^2 * g``) and
the Gauss-Newton point (eq. 4.33, by SVD). The step is the Gauss-Newton point
if it lies inside the trust region, else the Cauchy point cut at the boundary
if that lies outside (eq. 4.48), else the point where the segment from the
Cauchy to the Gauss-Newton point crosses the boundary (eq. 4.49). The radius
starts at ``delta0 = 1e-5 (1 + ||z0||)`` (the study's suggestion, sec. 5.3, in
the scaled variables) and is updated from the gain ratio ``rho`` = actual /
predicted decrease (Madsen, Nielsen & Tingleff 2004): ``rho > 0.75``: ``Delta =
max(Delta, 3 ||step||)``; ``rho < 0.25``: ``Delta / 2``; the step is accepted
when ``rho > 0``. Rejected steps re-use the same Jacobian.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fprlog.optimizers._common import lstsq_step
from fprlog.optimizers.block_angular import BlockAngularJacobian
from fprlog.optimizers._lsq import DerivativeOptimizer, LsqState

__all__ = ["Dogleg", "dogleg_step"]


def dogleg_step(cauchy: np.ndarray, gn: np.ndarray, delta: float) -> np.ndarray:
    """The dogleg point for trust radius ``delta`` (eqs. 4.48, 4.49)."""
    if np.linalg.norm(gn) <= delta:
        return gn
    nc = np.linalg.norm(cauchy)
    if nc >= delta:
        return (delta / nc) * cauchy
    diff = gn - cauchy
    a, b, c = diff @ diff, 2.0 * cauchy @ diff, cauchy @ cauchy - delta * delta
    beta = (-b + np.sqrt(b * b - 4.0 * a * c)) / (2.0 * a)
    return cauchy + beta * diff


class Dogleg(DerivativeOptimizer):
    """Powell's dogleg trust region.

    Options (besides ``gtol``, ``xtol``, ``ftol``, ``max_iter`` = 100, ``max_nfev``,
    ``x_scale``):

    delta0 : float or None
        Initial trust radius in scaled variables; None = ``1e-5 (1 + ||z0||)``.
    max_rejections : int
        Consecutive rejected steps (radius halvings) per Jacobian before giving
        up (default 40).

    Budget: one Jacobian per accepted step and one residual evaluation per trial
    step; ``max_iter`` = 100 accepted or rejected Jacobian iterations.
    """

    name = "dogleg"
    summary = "Powell's dogleg trust region, Cauchy + Gauss-Newton points (study 4.7.1)"
    defaults = {"delta0": None, "max_rejections": 40}
    structured = True

    def start(self, state: LsqState, opts: dict[str, Any]) -> dict[str, Any]:
        delta = opts["delta0"]
        if delta is None:
            delta = 1e-5 * (1.0 + np.linalg.norm(state.z))
        return {"delta": float(delta), "rejected": 0}

    def finish(self, memory: dict[str, Any]) -> dict[str, Any]:
        return {"delta": memory["delta"], "rejected_steps": memory["rejected"]}

    def step(self, state: LsqState, opts: dict[str, Any], memory: dict[str, Any]):
        free = state.free
        g = state.pg
        jg = state.J @ g
        cauchy = -(g @ g) / (jg @ jg) * g if jg @ jg > 0 else np.zeros_like(g)
        if isinstance(state.J, BlockAngularJacobian):
            gn = state.J.solve(state.r, free=free)
        else:
            gn = np.zeros_like(g)
            gn[free] = lstsq_step(state.J[:, free], -state.r)
        for _ in range(opts["max_rejections"]):
            dz = dogleg_step(cauchy, gn, memory["delta"])
            if state.tiny(dz):
                state.stalled = True
                return False, "converged: trust radius below xtol"
            x_new, r_new, c_new = state.trial(dz)
            h = (x_new - state.x) / state.s
            predicted = state.model_decrease(h)
            actual = state.cost - c_new
            rho = actual / predicted if predicted > 0 else -1.0
            if rho > 0.75:
                memory["delta"] = max(memory["delta"], 3.0 * np.linalg.norm(h))
            elif rho < 0.25:
                memory["delta"] *= 0.5
            if rho > 0 and actual > 0:
                state.accept(x_new, r_new, c_new)
                return True, ""
            memory["rejected"] += 1
        return False, "max_rejections consecutive steps rejected"
