"""The optimizer conformance check for plugin authors (and fprlog's own tests).

Plugin authors call :func:`check_optimizer` in their own test suites::

    from fprlog.testing import check_optimizer
    from my_plugin import MyOptimizer

    def test_conforms():
        check_optimizer(MyOptimizer, options={"max_nfev": 2000})

It runs the optimizer on a small bounded problem (``bounded_exponential_fit``
from :mod:`fprlog.optimizers.testproblems`) and checks the contract of
``docs/plugins.md``; every failure is listed in one ``AssertionError``.
"""

from __future__ import annotations

from typing import Any, Callable, Iterable

import numpy as np

from fprlog.optimizers.base import HistoryEntry, OptimizeResult
from fprlog.optimizers.registry import validate_optimizer
from fprlog.optimizers.testproblems import bounded_exponential_fit

__all__ = ["check_optimizer", "CHECKS", "RecordingProblem", "i4_percent"]

#: The checks :func:`check_optimizer` runs, in order.
CHECKS = ("contract", "result_type", "nfev_counted", "bounds_respected", "x0_untouched",
          "progress", "history", "callback_stops", "unknown_option_rejected",
          "reproducible", "pareto_set")


class RecordingProblem:
    """Wraps a problem and records every parameter vector it is asked to simulate."""

    def __init__(self, inner) -> None:
        self._inner = inner
        self.evaluated: list[np.ndarray] = []

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)

    @property
    def nfev(self) -> int:
        return self._inner.nfev

    @property
    def n_params(self) -> int:
        return self._inner.n_params

    @property
    def bounds(self):
        return self._inner.bounds

    def _log(self, thetas) -> None:
        self.evaluated.extend(np.atleast_2d(np.array(thetas, float)))

    def residuals(self, theta):
        self._log(theta)
        return self._inner.residuals(theta)

    def residuals_batch(self, thetas):
        self._log(thetas)
        return self._inner.residuals_batch(thetas)

    def cost(self, theta):
        self._log(theta)
        return self._inner.cost(theta)

    def objectives(self, theta):
        self._log(theta)
        return self._inner.objectives(theta)

    def objectives_batch(self, thetas):
        self._log(thetas)
        return self._inner.objectives_batch(thetas)

    def jacobian(self, theta):
        self._log(theta)
        return self._inner.jacobian(theta)


def _instantiate(factory_or_obj):
    if isinstance(factory_or_obj, type) or (callable(factory_or_obj)
                                           and not hasattr(factory_or_obj, "minimize")):
        return factory_or_obj()
    return factory_or_obj


def check_optimizer(factory_or_obj, *, problem: Callable[[], Any] | None = None,
                    options: dict[str, Any] | None = None, seed: int = 12345,
                    skip: Iterable[str] = ()) -> list[str]:
    """Check an optimizer against the fprlog plugin contract.

    Parameters
    ----------
    factory_or_obj : class, callable or optimizer object
        What the entry point names (a factory) or the object it returns.
    problem : callable, optional
        Zero-argument factory of a fresh bounded problem with ``x0`` and
        ``x_true`` attributes; default :func:`bounded_exponential_fit` (with two
        objectives, so multi-objective methods can run on it).
    options : dict, optional
        Options for every run (e.g. a small budget).
    seed : int
        Seed of the reproducibility check.
    skip : iterable of str
        Names from :data:`CHECKS` not to run.

    Returns
    -------
    list of str
        The checks that passed.

    Raises
    ------
    AssertionError
        Listing every failed check and why.
    """
    make = problem or (lambda: bounded_exponential_fit(n_objectives=2))
    opts = dict(options or {})
    skip = set(skip)
    unknown = skip - set(CHECKS)
    if unknown:
        raise ValueError(f"unknown checks to skip: {sorted(unknown)}")
    failures: list[str] = []
    passed: list[str] = []

    def record(name: str, problems: list[str]) -> None:
        if problems:
            failures.append(f"{name}: " + "; ".join(problems))
        else:
            passed.append(name)

    opt = _instantiate(factory_or_obj)
    contract = validate_optimizer(opt)
    record("contract", contract)
    if contract:
        raise AssertionError("optimizer does not conform:\n  " + "\n  ".join(failures))

    def run(rng_seed, callback=None, extra_options=None):
        p = RecordingProblem(make())
        x0 = np.array(p.x0, float)
        x0_copy = x0.copy()
        n0 = p.nfev
        res = opt.minimize(p, x0, bounds=p.bounds, rng=np.random.default_rng(rng_seed),
                           options={**opts, **(extra_options or {})}, callback=callback)
        return p, x0, x0_copy, n0, res

    p, x0, x0_copy, n0, res = run(seed)
    lo, hi = (np.asarray(b, float) for b in p.bounds)
    checks: dict[str, Callable[[], list[str]]] = {
        "result_type": lambda: _result_problems(res, p.n_params),
        "nfev_counted": lambda: _nfev_problems(res, p.nfev - n0),
        "bounds_respected": lambda: _bounds_problems(res, p.evaluated, lo, hi),
        "x0_untouched": lambda: [] if np.array_equal(x0, x0_copy) else ["x0 was modified"],
        "progress": lambda: _progress_problems(res, make),
        "history": lambda: _history_problems(res),
        "callback_stops": lambda: _callback_problems(run, seed),
        "unknown_option_rejected": lambda: _unknown_option_problems(run, seed),
        "reproducible": lambda: _reproducible_problems(opt, res, run, seed),
        "pareto_set": lambda: _pareto_problems(opt, res, p),
    }
    for name in CHECKS[1:]:
        if name in skip:
            continue
        try:
            record(name, checks[name]())
        except Exception as exc:  # noqa: BLE001 - a check that crashes is a failed check
            record(name, [f"raised {type(exc).__name__}: {exc}"])
    if failures:
        raise AssertionError(f"optimizer {opt.name!r} fails {len(failures)} check(s):\n  "
                             + "\n  ".join(failures))
    return passed


def _result_problems(res, n: int) -> list[str]:
    if not isinstance(res, OptimizeResult):
        return [f"minimize returned {type(res).__name__}, not OptimizeResult"]
    out = []
    x = np.asarray(res.x)
    if x.shape != (n,) or not np.isfinite(x).all():
        out.append(f"x must be a finite array of shape ({n},), got {x!r}")
    if not isinstance(res.success, (bool, np.bool_)):
        out.append("success must be a bool")
    if not isinstance(res.message, str) or not res.message:
        out.append("message must be a non-empty str")
    if not isinstance(res.nit, (int, np.integer)) or res.nit < 0:
        out.append("nit must be a non-negative int")
    return out


def _nfev_problems(res, counted: int) -> list[str]:
    if counted <= 0:
        return ["the problem counted no simulations"]
    if res.nfev != counted:
        return [f"result.nfev = {res.nfev} but the problem counted {counted} simulations "
                "(report problem.nfev deltas, see docs/plugins.md)"]
    return []


def _bounds_problems(res, evaluated, lo, hi) -> list[str]:
    out = []
    pts = np.array(evaluated)
    if pts.size:
        bad = (pts < lo - 1e-12) | (pts > hi + 1e-12)
        if bad.any():
            out.append(f"{int(bad.any(axis=1).sum())} of {len(pts)} simulated points lie "
                       "outside the bounds")
    x = np.asarray(res.x)
    if ((x < lo) | (x > hi)).any():
        out.append(f"result x = {x} lies outside the bounds")
    return out


def _progress_problems(res, make) -> list[str]:
    q = make()
    c0, c1 = q.cost(q.x0), q.cost(np.asarray(res.x))
    return [] if c1 < c0 else [f"cost at the result ({c1:.6g}) is not below the cost at x0 "
                               f"({c0:.6g})"]


def _history_problems(res) -> list[str]:
    h = res.history
    if not isinstance(h, list) or not h:
        return ["history must be a non-empty list"]
    if not all(isinstance(e, HistoryEntry) for e in h):
        return ["history entries must be HistoryEntry"]
    nf = [e.nfev for e in h]
    if any(b < a for a, b in zip(nf, nf[1:])):
        return ["history nfev must not decrease"]
    return []


def _callback_problems(run, seed) -> list[str]:
    seen: list[Any] = []

    def stop_now(entry):
        seen.append(entry)
        return True

    _, _, _, _, res = run(seed, callback=stop_now)
    out = []
    if not seen:
        out.append("callback never called")
    elif not all(isinstance(e, HistoryEntry) for e in seen):
        out.append("callback must receive HistoryEntry objects")
    if len(seen) > 1:
        out.append(f"callback returned True but was called {len(seen)} times (must stop)")
    if res.success:
        out.append("a run stopped by the callback must report success=False")
    return out


def _unknown_option_problems(run, seed) -> list[str]:
    try:
        run(seed, extra_options={"no_such_option_for_conformance": 1})
    except ValueError:
        return []
    return ["an unknown option must raise ValueError"]


def _reproducible_problems(opt, res, run, seed) -> list[str]:
    if opt.capabilities.stochastic:
        again = run(seed)[-1]
        if not np.array_equal(again.x, res.x):
            return ["two runs with the same seed gave different x"]
        return []
    other = run(seed + 1)[-1]
    if not np.array_equal(other.x, res.x):
        return ["capabilities.stochastic is False but another seed gave another x"]
    return []


def _pareto_problems(opt, res, p) -> list[str]:
    if not opt.capabilities.multi_objective:
        return []
    if res.pareto_x is None or res.pareto_f is None:
        return ["a multi-objective method must return pareto_x and pareto_f"]
    px, pf = np.asarray(res.pareto_x), np.asarray(res.pareto_f)
    if px.ndim != 2 or px.shape[1] != p.n_params or pf.ndim != 2 or len(pf) != len(px):
        return [f"pareto_x {px.shape} / pareto_f {pf.shape} have inconsistent shapes"]
    return []


def i4_percent(estimate: np.ndarray, truth: np.ndarray, half_range: np.ndarray) -> float:
    """One estimate's I4,%: the Euclidean norm of its errors in percent of the full widths.

    A convenience over :func:`fprlog.bench.indices.percent_error` for the box
    ``truth +- half_range`` (the study's tables divide by ``2 * half_range``);
    :func:`fprlog.bench.indices.study_indices` gives all of sec. 3.3's indices.
    """
    from fprlog.bench.indices import percent_error

    truth = np.asarray(truth, float)
    half = np.asarray(half_range, float)
    return float(np.linalg.norm(percent_error(estimate, truth, truth - half, truth + half)))
