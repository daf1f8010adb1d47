"""The CMA-ES optimizer: ``cma.CMAEvolutionStrategy`` behind fprlog's optimizer contract.

CMA-ES (Hansen & Ostermeier 2001; Hansen 2016, "The CMA Evolution Strategy: A
Tutorial") samples a population from a multivariate normal distribution and
adapts its mean, step size and covariance from the ranked samples. None of
fprlog's built-ins covers it: it is stochastic like the genetic algorithms,
but continuous and invariant to rotations and scalings of the parameters.

The search runs on normalised parameters ``z = (x - lower) / (upper - lower)``
(so ``sigma0`` is a fraction of each bound width; unbounded parameters use
``max(1, |x0|)`` as their unit) and ``cma``'s ``BoundTransform`` keeps every
sampled point inside the bounds. Each generation's population is simulated in
one ``problem.residuals_batch`` call.
"""

from __future__ import annotations

import logging
from typing import Any, Callable

import cma
import numpy as np

from fprlog.optimizers import Capabilities, HistoryEntry, OptimizeResult

__all__ = ["CMAES"]

log = logging.getLogger(__name__)

_DEFAULTS: dict[str, Any] = {
    "sigma0": 0.3,          # initial step size, fraction of the bound widths
    "popsize": None,        # None: cma's default 4 + floor(3 ln n)
    "max_nfev": 3000,       # simulation budget
    "tolfun": 1e-12,        # stop when the cost range over recent generations is below this
    "tolx": 1e-12,          # stop when the search distribution's steps are below this (in z)
}
_SUCCESS_REASONS = {"tolfun", "tolx", "tolfunhist", "tolflatfitness", "tolstagnation",
                    "tolxstagnation", "ftarget"}


class CMAES:
    """CMA-ES with bound handling and batched simulations.

    Options: ``sigma0`` (0.3), ``popsize`` (cma's default), ``max_nfev`` (3000),
    ``tolfun`` (1e-12), ``tolx`` (1e-12). Budget: ``max_nfev`` simulations.
    """

    name = "cmaes"
    summary = "CMA-ES, covariance matrix adaptation (Hansen 2001), via the cma package"
    capabilities = Capabilities(batch_evaluation=True, stochastic=True)

    def minimize(self, problem, x0: np.ndarray, *, bounds=None,
                 rng: np.random.Generator | None = None, options: dict[str, Any] | None = None,
                 callback: Callable[[HistoryEntry], Any] | None = None) -> OptimizeResult:
        """Minimise ``0.5 ||problem.residuals(x)||^2`` within ``bounds``.

        Raises
        ------
        ValueError
            For an option this optimizer does not know.
        """
        unknown = sorted(set(options or {}) - set(_DEFAULTS))
        if unknown:
            raise ValueError(f"cmaes: unknown option(s) {', '.join(unknown)}; "
                             f"valid: {', '.join(sorted(_DEFAULTS))}")
        opts = {**_DEFAULTS, **(options or {})}
        rng = rng if rng is not None else np.random.default_rng()
        nfev0 = problem.nfev
        lo, hi = (np.asarray(b, float) for b in (bounds if bounds is not None else problem.bounds))
        x0 = np.asarray(x0, float)
        finite = np.isfinite(lo) & np.isfinite(hi)
        origin = np.where(finite, lo, x0)
        unit = np.where(finite, hi - lo, np.maximum(1.0, np.abs(x0)))
        z_lo = np.where(finite, 0.0, (lo - origin) / unit)
        z_hi = np.where(finite, 1.0, (hi - origin) / unit)

        def to_x(z):
            return np.clip(origin + unit * np.asarray(z, float), lo, hi)

        es = cma.CMAEvolutionStrategy(
            (x0 - origin) / unit, opts["sigma0"],
            {"bounds": [list(z_lo), list(z_hi)], "seed": int(rng.integers(1, 2**31 - 1)),
             "maxfevals": opts["max_nfev"], "tolfun": opts["tolfun"], "tolx": opts["tolx"],
             "verbose": -9, "verb_log": 0, "verb_disp": 0,
             **({"popsize": int(opts["popsize"])} if opts["popsize"] else {})})
        history: list[HistoryEntry] = []
        best_x, best_cost = x0.copy(), np.inf
        stopped = False
        while not es.stop():
            Z = es.ask()
            X = np.array([to_x(z) for z in Z])
            R = np.asarray(problem.residuals_batch(X), float)
            costs = 0.5 * np.einsum("ij,ij->i", R, R)
            costs = np.where(np.isfinite(costs), costs, np.inf)
            es.tell(Z, list(costs))
            k = int(np.argmin(costs))
            if costs[k] < best_cost:
                best_x, best_cost = X[k].copy(), float(costs[k])
            entry = HistoryEntry(best_x.copy(), best_cost, int(problem.nfev - nfev0))
            history.append(entry)
            if callback is not None and callback(entry) is True:
                stopped = True
                break
            if problem.nfev - nfev0 >= opts["max_nfev"]:
                break
        reasons = {} if stopped else dict(es.stop())
        success = bool(set(reasons) & _SUCCESS_REASONS)
        if stopped:
            message = "stopped by callback"
        elif reasons:
            message = "cma stopped: " + ", ".join(f"{k}={v}" for k, v in reasons.items())
        else:
            message = "simulation budget (max_nfev) exhausted"
        log.debug("cmaes: %s after %d generations", message, len(history))
        return OptimizeResult(x=best_x, success=success, message=message,
                              nfev=int(problem.nfev - nfev0), nit=len(history),
                              cost=best_cost, history=history,
                              nfev_per_individual=float(problem.nfev - nfev0) / es.popsize,
                              extra={"popsize": es.popsize, "sigma": float(es.sigma)})
