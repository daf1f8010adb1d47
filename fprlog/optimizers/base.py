"""The optimizer plugin contract: the problem protocol, capabilities and one result type.

Every optimizer, built in or third-party, is an object with ``name``, ``summary``,
``capabilities`` and ``minimize(problem, x0, *, bounds, rng, options, callback=None)``
returning an :class:`OptimizeResult` (one type for every method, as
``scipy.optimize`` does). See ``docs/plugins.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Protocol, runtime_checkable

import numpy as np

__all__ = ["Capabilities", "OptimizeResult", "Problem", "Optimizer", "HistoryEntry"]


@dataclass(frozen=True)
class Capabilities:
    """What an optimizer needs from the problem and how it behaves.

    Attributes
    ----------
    needs_jacobian : bool
        Calls ``problem.jacobian``.
    multi_objective : bool
        Works on ``problem.objectives`` (one RMSE per observed output) and returns a
        non-dominated set.
    batch_evaluation : bool
        Evaluates many parameter vectors at once through ``residuals_batch`` /
        ``objectives_batch``.
    stochastic : bool
        Uses ``rng``; results depend on the seed.
    """

    needs_jacobian: bool = False
    multi_objective: bool = False
    batch_evaluation: bool = False
    stochastic: bool = False

    def as_dict(self) -> dict[str, bool]:
        return {"needs_jacobian": self.needs_jacobian, "multi_objective": self.multi_objective,
                "batch_evaluation": self.batch_evaluation, "stochastic": self.stochastic}


@dataclass
class HistoryEntry:
    """One iteration: best parameter vector so far, its cost, simulations so far."""

    x: np.ndarray
    cost: float
    nfev: int


@dataclass
class OptimizeResult:
    """The result of every optimizer.

    Attributes
    ----------
    x : ndarray, shape (n,)
        The estimate (for multi-objective methods, the one chosen from ``pareto_x``
        by the method's documented rule).
    success : bool
        The method's stopping test was met (not merely the budget exhausted).
    message : str
        Why it stopped.
    nfev : int
        Model simulations used, the source study's index I3 (a Jacobian by finite
        differences or sensitivities counts as the simulations it costs; see
        docs/plugins.md).
    nit : int
        Iterations (generations for genetic methods).
    restarts : int
        Restarts performed.
    elapsed_s : float
        Wall time (s).
    cost : float
        Final cost, 0.5 * sum of squared weighted residuals.
    history : list of HistoryEntry
        Per-iteration best.
    pareto_x : ndarray, shape (k, n), optional
        Final non-dominated set (multi-objective methods).
    pareto_f : ndarray, shape (k, m), optional
        Their objective values.
    nfev_per_individual : float, optional
        For population methods, simulations per individual (the study's I3 for GAs).
    extra : dict
        Method-specific facts.
    """

    x: np.ndarray
    success: bool
    message: str
    nfev: int
    nit: int
    restarts: int = 0
    elapsed_s: float = 0.0
    cost: float = float("nan")
    history: list[HistoryEntry] = field(default_factory=list)
    pareto_x: np.ndarray | None = None
    pareto_f: np.ndarray | None = None
    nfev_per_individual: float | None = None
    extra: dict[str, Any] = field(default_factory=dict)


@runtime_checkable
class Problem(Protocol):
    """What every optimizer may ask of a problem (the OutputErrorProblem satisfies it).

    Residuals are weighted (dimensionless); cost = 0.5 * ||residuals||^2.

    A problem whose Jacobian is block angular (sensor parameters shared by segments,
    initial states per segment) may also offer ``jacobian_blocks(theta)``, returning a
    :class:`fprlog.optimizers.block_angular.BlockAngularJacobian`; the built-in
    Levenberg-Marquardt, Gauss-Newton and dogleg methods then solve their steps on the
    blocks (O(segments) time and memory) instead of the dense ``jacobian``.
    """

    n_params: int
    bounds: tuple[np.ndarray, np.ndarray]
    nfev: int

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        """Weighted residuals, shape (m,); counts one simulation."""

    def residuals_batch(self, thetas: np.ndarray) -> np.ndarray:
        """Residuals for many vectors, shape (B, m); counts B simulations."""

    def cost(self, theta: np.ndarray) -> float:
        """0.5 * sum of squared weighted residuals; counts one simulation."""

    def objectives(self, theta: np.ndarray) -> np.ndarray:
        """One RMSE per observed output, shape (n_objectives,); counts one simulation."""

    def objectives_batch(self, thetas: np.ndarray) -> np.ndarray:
        """Objectives for many vectors, shape (B, n_objectives); counts B simulations."""

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        """d residuals / d theta, shape (m, n); counts the simulations it costs."""


@runtime_checkable
class Optimizer(Protocol):
    """The object an ``fprlog.optimizers`` entry point's factory returns."""

    name: str
    summary: str
    capabilities: Capabilities

    def minimize(self, problem: Problem, x0: np.ndarray, *,
                 bounds: tuple[np.ndarray, np.ndarray] | None,
                 rng: np.random.Generator, options: dict[str, Any],
                 callback: Callable[[HistoryEntry], Any] | None = None) -> OptimizeResult:
        """Minimise the problem's cost (or objectives) from ``x0`` within ``bounds``."""
