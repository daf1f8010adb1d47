"""One entry point to every optimizer, like ``scipy.optimize.minimize``."""

from __future__ import annotations

import logging
import time
from typing import Any, Callable

import numpy as np

from fprlog.optimizers import registry
from fprlog.optimizers._common import check_x0, resolve_bounds
from fprlog.optimizers.base import HistoryEntry, OptimizeResult, Problem

__all__ = ["minimize", "DEFAULT_METHOD"]

_logger = logging.getLogger(__name__)

#: The method ``fprlog calibrate`` uses unless told otherwise. Chosen on the
#: evidence of ``benchmarks/bench_optimizers.py`` (see docs/optimizers.md).
DEFAULT_METHOD = "levenberg-marquardt"


def minimize(problem: Problem, x0, method: str = DEFAULT_METHOD, bounds=None,
             rng: np.random.Generator | int | None = None,
             options: dict[str, Any] | None = None,
             callback: Callable[[HistoryEntry], Any] | None = None) -> OptimizeResult:
    """Minimise a problem with the optimizer registered as ``method``.

    Parameters
    ----------
    problem : Problem
        See :class:`fprlog.optimizers.base.Problem`.
    x0 : array_like, shape (n_params,)
        Starting point, inside the bounds.
    method : str
        An entry-point name from :func:`fprlog.optimizers.available`.
    bounds : (lower, upper), optional
        Arrays of shape (n_params,); default ``problem.bounds``.
    rng : numpy.random.Generator, int or None
        Seed or generator for stochastic methods (a fresh unseeded generator when None).
    options : dict, optional
        Method options (each method documents its own and rejects unknown ones).
    callback : callable, optional
        Called once per iteration with a :class:`HistoryEntry`; returning True stops.

    Returns
    -------
    OptimizeResult
        With ``nfev`` = model simulations counted by ``problem.nfev`` during the
        call and ``elapsed_s`` the wall time of the call.

    Raises
    ------
    fprlog.errors.PluginError
        ``method`` is not installed or failed to load.
    ValueError
        Malformed ``x0``, ``bounds`` or ``options``.
    """
    optimizer = registry.get(method)
    lo, hi = resolve_bounds(problem, bounds)
    x = check_x0(x0, lo, hi)
    if not isinstance(rng, np.random.Generator):
        rng = np.random.default_rng(rng)
    nfev0 = int(problem.nfev)
    t0 = time.perf_counter()
    result = optimizer.minimize(problem, x, bounds=(lo, hi), rng=rng,
                                options=dict(options or {}), callback=callback)
    elapsed = time.perf_counter() - t0
    if not isinstance(result, OptimizeResult):
        raise registry.PluginError(
            f"minimize returned {type(result).__name__}, not OptimizeResult",
            distribution=_dist(method), entry_point=method, group=registry.GROUP)
    counted = int(problem.nfev) - nfev0
    if result.nfev != counted:
        _logger.debug("%s reported nfev=%d; the problem counted %d", method, result.nfev, counted)
        result.extra.setdefault("nfev_reported", result.nfev)
    result.nfev = counted
    result.elapsed_s = elapsed
    return result


def _dist(method: str) -> str:
    info = {i.name: i for i in registry.describe()}.get(method)
    return info.distribution if info else "?"
