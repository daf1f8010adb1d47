"""Nelder-Mead simplex search with restarts (Nelder & Mead 1965; study sec. 4.3.1).

Coefficients: reflection ``rho`` = 1, expansion ``chi`` = 2, contraction
``gamma`` = 1/2, shrink ``sigma`` = 1/2 (eq. 4.5). The iteration follows the
study's steps 1-5 (eqs. 4.6-4.10) with the tie rules of Lagarias et al. (1998),
the same as ``scipy.optimize.minimize(method="Nelder-Mead")``, whose coefficients
are fixed; this module exists because the study's options (its coefficients,
its stopping test and restarts) are not scipy's. The simplex lives in the
scaled variables ``z = x / s`` (``x_scale``, default the bound widths) and trial
points are projected onto the bounds, as scipy does.

Stopping test (study, sec. 5.3): the Euclidean distance between the best and
the worst vertex (in ``z``) is at most ``xtol``. After convergence the search
restarts from the best vertex with a fresh simplex of the initial size (at most
``max_restarts`` times) and stops restarting once a restart no longer lowers
the best cost.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from fprlog.optimizers._common import (
    RunRecorder,
    check_x0,
    merge_options,
    project,
    resolve_bounds,
    variable_scale,
)
from fprlog.optimizers.base import Capabilities, HistoryEntry, OptimizeResult, Problem

__all__ = ["NelderMead", "initial_simplex"]


def initial_simplex(x0: np.ndarray, step: np.ndarray, lo: np.ndarray,
                    hi: np.ndarray) -> np.ndarray:
    """``x0`` and ``x0 + step_i e_i`` (or ``- step_i`` where that leaves the box), shape (n+1, n)."""
    n = x0.size
    sim = np.tile(x0, (n + 1, 1))
    for i in range(n):
        up = x0[i] + step[i]
        sim[i + 1, i] = up if up <= hi[i] else max(x0[i] - step[i], lo[i])
    return sim


class NelderMead:
    """Nelder-Mead with the study's coefficients, stopping test and restarts.

    Options:

    rho, chi, gamma, sigma : float
        Reflection (1), expansion (2), contraction (0.5), shrink (0.5); eq. 4.4
        requires rho > 0, chi > 1, chi > rho, 0 < gamma < 1, 0 < sigma < 1.
    xtol : float
        Best-to-worst vertex distance in scaled variables (default 1e-8).
    max_iter : int
        Simplex iterations over all restarts (default 3000).
    max_restarts : int
        Restarts after convergence (default 5).
    initial_step : float
        Edge of the initial (and restart) simplex as a fraction of ``x_scale``
        (default 0.1).
    initial_simplex : array (n+1, n) or None
        Explicit first simplex (overrides ``initial_step`` for the first run).
    max_nfev : int or None
        Simulation budget.
    x_scale : "bounds", "none" or array
        See ``docs/optimizers.md``.

    Budget: ``n + 1`` simulations per (re)start, then one or two per iteration,
    ``n + 2`` on a shrink; ``max_iter`` = 3000 iterations.
    """

    name = "nelder-mead"
    summary = "Nelder-Mead simplex with restarts, rho=1 chi=2 gamma=sigma=1/2 (study 4.3.1)"
    capabilities = Capabilities()
    defaults: dict[str, Any] = {"rho": 1.0, "chi": 2.0, "gamma": 0.5, "sigma": 0.5,
                                "xtol": 1e-8, "max_iter": 3000, "max_restarts": 5,
                                "initial_step": 0.1, "initial_simplex": None,
                                "max_nfev": None, "x_scale": "bounds"}

    def options(self) -> dict[str, Any]:
        """All options with their defaults."""
        return dict(self.defaults)

    def minimize(self, problem: Problem, x0: np.ndarray, *,
                 bounds: tuple[np.ndarray, np.ndarray] | None = None,
                 rng: np.random.Generator | None = None,
                 options: dict[str, Any] | None = None,
                 callback: Callable[[HistoryEntry], Any] | None = None) -> OptimizeResult:
        """Minimise ``problem.cost`` from ``x0`` within ``bounds`` (``rng`` unused)."""
        opts = merge_options(self.name, self.defaults, options)
        _check_coefficients(opts)
        lo, hi = resolve_bounds(problem, bounds)
        x = check_x0(x0, lo, hi)
        s = variable_scale(opts["x_scale"], lo, hi, x)
        run = RunRecorder(problem, callback, opts["max_nfev"])

        def f(v: np.ndarray) -> float:
            c = float(problem.cost(v))
            return c if np.isfinite(c) else np.inf

        if opts["initial_simplex"] is not None:
            sim = project(np.array(opts["initial_simplex"], float), lo, hi)
            if sim.shape != (x.size + 1, x.size):
                raise ValueError(f"initial_simplex must have shape {(x.size + 1, x.size)}")
        else:
            sim = initial_simplex(x, opts["initial_step"] * s, lo, hi)
        nit, restarts, best_before = 0, 0, np.inf
        while True:
            fsim = np.array([f(v) for v in sim])
            sim, fsim, nit, why = self._run(sim, fsim, f, lo, hi, s, opts, run, nit)
            if why != "converged" or restarts >= opts["max_restarts"] \
                    or not fsim[0] < best_before:
                break
            best_before = fsim[0]
            restarts += 1
            sim = initial_simplex(sim[0], opts["initial_step"] * s, lo, hi)
        messages = {"converged": "best-to-worst vertex distance below xtol",
                    "max_iter": "iteration limit (max_iter) reached",
                    "max_nfev": "simulation budget (max_nfev) exhausted",
                    "callback": "stopped by callback"}
        return run.result(sim[0], fsim[0], why == "converged", messages[why], nit, restarts)

    @staticmethod
    def _run(sim, fsim, f, lo, hi, s, opts, run: RunRecorder, nit: int):
        rho, chi, gamma, sigma = opts["rho"], opts["chi"], opts["gamma"], opts["sigma"]
        while True:
            order = np.argsort(fsim, kind="stable")
            sim, fsim = sim[order], fsim[order]
            if np.linalg.norm((sim[-1] - sim[0]) / s) <= opts["xtol"]:
                return sim, fsim, nit, "converged"
            if nit >= opts["max_iter"]:
                return sim, fsim, nit, "max_iter"
            if run.budget_exhausted():
                return sim, fsim, nit, "max_nfev"
            xbar = np.add.reduce(sim[:-1], 0) / (len(sim) - 1)
            worst = sim[-1]
            xr = project((1 + rho) * xbar - rho * worst, lo, hi)
            fr = f(xr)
            shrink = False
            if fr < fsim[0]:
                xe = project((1 + rho * chi) * xbar - rho * chi * worst, lo, hi)
                fe = f(xe)
                sim[-1], fsim[-1] = (xe, fe) if fe < fr else (xr, fr)
            elif fr < fsim[-2]:
                sim[-1], fsim[-1] = xr, fr
            elif fr < fsim[-1]:
                xc = project((1 + gamma * rho) * xbar - gamma * rho * worst, lo, hi)
                fc = f(xc)
                if fc <= fr:
                    sim[-1], fsim[-1] = xc, fc
                else:
                    shrink = True
            else:
                xcc = project((1 - gamma) * xbar + gamma * worst, lo, hi)
                fcc = f(xcc)
                if fcc < fsim[-1]:
                    sim[-1], fsim[-1] = xcc, fcc
                else:
                    shrink = True
            if shrink:
                sim[1:] = project(sim[0] + sigma * (sim[1:] - sim[0]), lo, hi)
                fsim[1:] = [f(v) for v in sim[1:]]
            nit += 1
            k = int(np.argmin(fsim))
            if run.iteration(sim[k], fsim[k]):
                return sim[np.argsort(fsim, kind="stable")], np.sort(fsim), nit, "callback"


def _check_coefficients(o: dict[str, Any]) -> None:
    rho, chi, gamma, sigma = o["rho"], o["chi"], o["gamma"], o["sigma"]
    if not (rho > 0 and chi > 1 and chi > rho and 0 < gamma < 1 and 0 < sigma < 1):
        raise ValueError("nelder-mead: coefficients must satisfy rho > 0, chi > 1, chi > rho, "
                         f"0 < gamma < 1, 0 < sigma < 1 (eq. 4.4); got rho={rho}, chi={chi}, "
                         f"gamma={gamma}, sigma={sigma}")
