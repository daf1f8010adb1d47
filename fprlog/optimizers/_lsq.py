"""The loop the six derivative-based built-ins share (study ch. 4.4-4.7).

Each method supplies one ``step``: from the linearisation at the current point
(residuals ``r``, scaled Jacobian ``J_z = J * s``, gradient ``g = J_z^T r`` of the
cost ``c = 0.5 ||r||^2``, eqs. 4.35-4.37) it moves the point or says why it
cannot. The loop around it applies the study's stopping tests (projected
gradient ``||g||_inf <= gtol`` and ``maxit``, sec. 5.3) plus a step test
(``||dz|| <= xtol (1 + ||z||)`` in scaled variables: an absolute test near zero, a
relative one far from it) and a cost-change test (``ftol``), keeps the history and calls the
callback once per iteration.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

from typing import Any, Callable, ClassVar

import numpy as np

from fprlog.optimizers._common import (
    COMMON_DEFAULTS,
    RunRecorder,
    active_mask,
    check_x0,
    cost_of,
    merge_options,
    project,
    resolve_bounds,
    variable_scale,
)
from fprlog.optimizers.base import Capabilities, HistoryEntry, OptimizeResult, Problem
from fprlog.optimizers.block_angular import BlockAngularJacobian

__all__ = ["LsqState", "DerivativeOptimizer", "jacobian_scale", "problem_jacobian"]


def problem_jacobian(problem: Problem, x: np.ndarray, structured: bool
                     ) -> np.ndarray | BlockAngularJacobian:
    """The problem's Jacobian at ``x``: its blocks when ``structured`` and it has them
    (``jacobian_blocks``, see :class:`fprlog.optimizers.base.Problem`), else dense."""
    blocks = getattr(problem, "jacobian_blocks", None) if structured else None
    if blocks is not None:
        return blocks(x)
    return np.asarray(problem.jacobian(x), float)


class LsqState:
    """The current point of a least-squares run and its linearisation.

    Attributes
    ----------
    x, r, cost : current point, its residuals and cost (0.5 ||r||^2)
    J : ndarray (m, n) or BlockAngularJacobian
        Jacobian in scaled variables, ``dr/dz = dr/dx * s`` (its blocks with
        ``structured`` and a problem that has them, :func:`problem_jacobian`).
    g : ndarray (n,)
        Gradient in scaled variables, ``J^T r`` (eq. 4.37).
    active : ndarray of bool
        Variables held on their bound this iteration.
    """

    def __init__(self, problem: Problem, x: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                 s: np.ndarray, jacobian: np.ndarray | BlockAngularJacobian | None = None,
                 structured: bool = False) -> None:
        self.problem, self.lo, self.hi, self.s = problem, lo, hi, s
        self.structured = structured
        self.x = x
        self.r = np.asarray(problem.residuals(x), float)
        self.cost = cost_of(self.r)
        if not np.isfinite(self.cost):
            raise ValueError("the residuals are not finite at x0")
        self.J = self.g = self.active = None
        self._pending_jacobian = jacobian
        self.xtol = 0.0
        self.stalled = False

    def tiny(self, dz: np.ndarray) -> bool:
        """Is ``dz`` below the step tolerance, ``||dz|| <= xtol (1 + ||z||)``?"""
        return bool(np.linalg.norm(dz) <= self.xtol * (1.0 + np.linalg.norm(self.z)))

    @property
    def z(self) -> np.ndarray:
        return self.x / self.s

    @property
    def free(self) -> np.ndarray:
        return ~self.active

    def linearise(self) -> None:
        """Evaluate the Jacobian at ``x`` (costing what the problem says it costs)."""
        J, self._pending_jacobian = self._pending_jacobian, None
        if J is None:
            J = problem_jacobian(self.problem, self.x, self.structured)
        self.J = J * self.s
        self.g = self.J.T @ self.r
        self.active = active_mask(self.x, self.g, self.lo, self.hi)

    @property
    def pg(self) -> np.ndarray:
        """Projected gradient (zero on active variables)."""
        return np.where(self.active, 0.0, self.g)

    def trial(self, dz: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """Project ``x + s * dz`` onto the box and simulate it: (x_new, r_new, cost_new)."""
        x_new = project(self.x + self.s * dz, self.lo, self.hi)
        r_new = np.asarray(self.problem.residuals(x_new), float)
        return x_new, r_new, cost_of(r_new)

    def accept(self, x_new: np.ndarray, r_new: np.ndarray, cost_new: float) -> None:
        self.x, self.r, self.cost = x_new, r_new, cost_new

    def model_decrease(self, dz: np.ndarray) -> float:
        """Decrease of the Gauss-Newton model, ``-(g^T dz + 0.5 ||J dz||^2)`` (eq. 4.34)."""
        jd = self.J @ dz
        return -(self.g @ dz + 0.5 * jd @ jd)

    def line_search(self, dz: np.ndarray, max_halvings: int) -> bool:
        """Try ``dz``, halving it until the cost drops (at most ``max_halvings`` times).

        Returns True and moves the point when a decrease was found; sets
        ``stalled`` when the step fell below the step tolerance first.
        """
        t = 1.0
        for _ in range(max_halvings + 1):
            x_new = project(self.x + self.s * t * dz, self.lo, self.hi)
            if self.tiny((x_new - self.x) / self.s):
                self.stalled = True
                return False
            x_new, r_new, c_new = self.trial(t * dz)
            if c_new < self.cost:
                self.accept(x_new, r_new, c_new)
                return True
            t *= 0.5
        return False


def jacobian_scale(J: np.ndarray | BlockAngularJacobian, fallback: np.ndarray) -> np.ndarray:
    """``s_i = 1 / ||J[:, i]||`` (unit-norm columns, Jacobi scaling); ``fallback`` for zero columns.

    With ``z = x / s`` the Gauss-Newton matrix ``J_z^T J_z`` has a unit diagonal,
    i.e. the metric ``P = diag(J^T J)`` of eq. 4.14 (MINPACK's ``diag``, Moré 1978).
    """
    norms = J.column_norms() if isinstance(J, BlockAngularJacobian) else np.linalg.norm(J, axis=0)
    ok = np.isfinite(norms) & (norms > 0)
    return np.where(ok, 1.0 / np.where(ok, norms, 1.0), fallback)


def _at_roundoff(state: LsqState, x_old: np.ndarray, c_old: float) -> bool:
    """True when even the Cauchy decrease ``(g^T g)^2 / (2 ||J g||^2)`` is below rounding."""
    if not np.array_equal(state.x, x_old):
        return False
    g = state.pg
    jg = state.J @ g
    curvature = float(jg @ jg)
    if curvature <= 0.0:
        return True
    return (g @ g) ** 2 / (2.0 * curvature) <= 64 * np.finfo(float).eps * max(c_old, 1e-300)


class DerivativeOptimizer(ABC):
    """Base of the built-in derivative methods: options, bounds, scaling, the loop.

    Subclasses set ``name``, ``summary``, ``defaults`` (added to
    :data:`COMMON_DEFAULTS`) and implement :meth:`step`.
    """

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    capabilities: ClassVar[Capabilities] = Capabilities(needs_jacobian=True)
    defaults: ClassVar[dict[str, Any]] = {}
    #: the method's step works on a :class:`BlockAngularJacobian` (``J.solve``, ``J @``,
    #: ``J.T @``, ``J * s``), so it takes the problem's blocks when it has them
    structured: ClassVar[bool] = False

    def options(self) -> dict[str, Any]:
        """All options with their defaults."""
        return {**COMMON_DEFAULTS, **self.defaults}

    def minimize(self, problem: Problem, x0: np.ndarray, *,
                 bounds: tuple[np.ndarray, np.ndarray] | None = None,
                 rng: np.random.Generator | None = None,
                 options: dict[str, Any] | None = None,
                 callback: Callable[[HistoryEntry], Any] | None = None) -> OptimizeResult:
        """Minimise ``0.5 ||problem.residuals(x)||^2`` from ``x0`` within ``bounds``.

        ``rng`` is accepted for the common signature and not used (deterministic).
        """
        opts = merge_options(self.name, self.options(), options)
        lo, hi = resolve_bounds(problem, bounds)
        x = check_x0(x0, lo, hi)
        run = RunRecorder(problem, callback, opts["max_nfev"])
        J0 = None
        if isinstance(opts["x_scale"], str) and opts["x_scale"] == "jac":
            J0 = problem_jacobian(problem, x, self.structured)
            s = jacobian_scale(J0, variable_scale("bounds", lo, hi, x))
        else:
            s = variable_scale(opts["x_scale"], lo, hi, x)
        state = LsqState(problem, x, lo, hi, s, jacobian=J0, structured=self.structured)
        state.xtol = float(opts["xtol"])
        memory: dict[str, Any] = self.start(state, opts)
        success, message, nit = False, "iteration limit (max_iter) reached", 0
        while nit < opts["max_iter"]:
            if run.budget_exhausted():
                message = "simulation budget (max_nfev) exhausted"
                break
            state.linearise()
            pg_norm = float(np.max(np.abs(state.pg))) if state.pg.size else 0.0
            if pg_norm <= opts["gtol"]:
                success, message = True, f"projected gradient below gtol ({pg_norm:.3g})"
                break
            x_old, c_old = state.x, state.cost
            state.stalled = False
            moved, why = self.step(state, opts, memory)
            nit += 1
            if run.iteration(state.x, state.cost):
                break
            if not moved:
                if state.stalled:
                    why = "converged: the step fell below xtol before the cost dropped"
                elif not why.startswith("converged") and _at_roundoff(state, x_old, c_old):
                    why = f"converged: {why}, the model predicts no decrease above rounding"
                success, message = why.startswith("converged"), why
                break
            if state.tiny((state.x - x_old) / s):
                success, message = True, "step below xtol"
                break
            if c_old - state.cost <= opts["ftol"] * c_old:
                success, message = True, "relative cost change below ftol"
                break
        return run.result(state.x, state.cost, success, message, nit,
                          extra=self.finish(memory))

    def start(self, state: LsqState, opts: dict[str, Any]) -> dict[str, Any]:
        """Method memory carried between iterations (trust radius, CG direction...)."""
        return {}

    def finish(self, memory: dict[str, Any]) -> dict[str, Any]:
        """Facts for ``OptimizeResult.extra``."""
        return {}

    @abstractmethod
    def step(self, state: LsqState, opts: dict[str, Any],
             memory: dict[str, Any]) -> tuple[bool, str]:
        """Move ``state`` to a better point; return (moved, reason when not)."""
        ...
