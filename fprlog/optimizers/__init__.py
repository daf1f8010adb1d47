"""Optimizers: the plugin contract, the registry and one ``minimize`` for them all.

>>> from fprlog.optimizers import minimize, available
>>> from fprlog.optimizers.testproblems import rosenbrock
>>> p = rosenbrock()
>>> res = minimize(p, p.x0, method="levenberg-marquardt")
>>> bool(res.success), [round(float(v), 6) for v in res.x]
(True, [1.0, 1.0])

Every optimizer, built in or not, is an entry point in group ``fprlog.optimizers``
(see ``docs/plugins.md``); the algorithm modules are imported only when used.
"""

from fprlog.optimizers.api import DEFAULT_METHOD, minimize
from fprlog.optimizers.base import Capabilities, HistoryEntry, Optimizer, OptimizeResult, Problem
from fprlog.optimizers.problems import FunctionProblem
from fprlog.optimizers.registry import GROUP, PluginInfo, available, describe, get, load_errors, refresh

__all__ = [
    "minimize", "DEFAULT_METHOD", "available", "get", "describe", "load_errors", "refresh",
    "GROUP", "PluginInfo", "Capabilities", "HistoryEntry", "Optimizer", "OptimizeResult",
    "Problem", "FunctionProblem",
]
