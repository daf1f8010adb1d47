"""Discovery of the optimizer plugins: every entry point in group ``fprlog.optimizers``.

Built-ins are registered through the same group (in fprlog's own
``pyproject.toml``) as third-party plugins. Discovery is lazy: nothing is
imported until asked for; :func:`get` imports only the entry point it needs,
:func:`available`, :func:`describe` and :func:`load_errors` import them all.

A plugin that fails to import, whose factory raises, that breaks the contract
(a missing or mistyped attribute, a ``minimize`` that cannot be called as
``minimize(problem, x0, bounds=..., rng=..., options=..., callback=...)``), or
whose name another distribution already took, becomes a
:class:`~fprlog.errors.PluginError` naming its distribution, entry point and
reason; it is logged, kept for :func:`load_errors`, and never stops the others.
On a duplicate name the optimizer from fprlog itself wins, then the first
distribution in alphabetical order. The mechanism is :class:`fprlog.plugins.PluginRegistry`,
shared with the reader registry (:mod:`fprlog.io.registry`).
"""

from __future__ import annotations

import inspect
import logging
from dataclasses import dataclass
from typing import Any

from fprlog.errors import PluginError
from fprlog.optimizers.base import Capabilities, Optimizer
from fprlog.plugins import LoadedPlugin, PluginRegistry

__all__ = ["GROUP", "PluginInfo", "available", "get", "describe", "load_errors", "refresh",
           "validate_optimizer"]

_logger = logging.getLogger(__name__)

GROUP = "fprlog.optimizers"


@dataclass(frozen=True)
class PluginInfo:
    """One loaded optimizer and where it came from.

    Attributes
    ----------
    name : str
        The entry-point name, used as ``method=`` in :func:`fprlog.optimizers.minimize`.
    summary : str
        One line from the optimizer.
    capabilities : Capabilities
    distribution, version : str
        The distribution (package) that registered it and its version.
    entry_point : str
        ``name = module:attr``.
    """

    name: str
    summary: str
    capabilities: Capabilities
    distribution: str
    version: str
    entry_point: str

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "summary": self.summary,
                "capabilities": self.capabilities.as_dict(),
                "distribution": self.distribution, "version": self.version,
                "entry_point": self.entry_point}

    @classmethod
    def of(cls, plugin: LoadedPlugin[Optimizer]) -> PluginInfo:
        """The info of a loaded optimizer plugin."""
        return cls(plugin.name, plugin.obj.summary.strip(), plugin.obj.capabilities,
                   plugin.distribution, plugin.version, plugin.entry_point)


def validate_optimizer(obj: Any) -> list[str]:
    """Contract violations of an optimizer object (empty when it conforms).

    Checks ``name`` and ``summary`` (non-empty str), ``capabilities``
    (:class:`Capabilities`) and that ``minimize`` accepts
    ``(problem, x0, *, bounds, rng, options, callback)``.
    """
    problems = []
    for attr in ("name", "summary"):
        value = getattr(obj, attr, None)
        if not isinstance(value, str) or not value.strip():
            problems.append(f"attribute {attr!r} must be a non-empty str, got {value!r}")
    caps = getattr(obj, "capabilities", None)
    if not isinstance(caps, Capabilities):
        problems.append("attribute 'capabilities' must be a fprlog.optimizers.Capabilities, "
                        f"got {type(caps).__name__}")
    minimize = getattr(obj, "minimize", None)
    if not callable(minimize):
        problems.append("no callable 'minimize'")
        return problems
    try:
        sig = inspect.signature(minimize)
    except (TypeError, ValueError) as exc:
        problems.append(f"cannot read the signature of minimize: {exc}")
        return problems
    try:
        sig.bind(object(), object(), bounds=None, rng=None, options={}, callback=None)
    except TypeError as exc:
        problems.append(f"minimize{sig} does not accept (problem, x0, *, bounds, rng, "
                        f"options, callback): {exc}")
    return problems


def _registered(plugin: LoadedPlugin[Optimizer]) -> None:
    if plugin.obj.name != plugin.name:
        _logger.info("optimizer %r is registered under the entry-point name %r",
                 plugin.obj.name, plugin.name)


#: the optimizer plugins (the shared mechanism of :mod:`fprlog.plugins`)
OPTIMIZERS: PluginRegistry[Optimizer] = PluginRegistry(
    GROUP, "optimizer", validate=validate_optimizer, on_load=_registered, logger=_logger)


def available() -> list[str]:
    """Names of the optimizers that loaded and meet the contract, sorted."""
    return sorted(p.name for p in OPTIMIZERS.loaded())


def describe() -> list[PluginInfo]:
    """:class:`PluginInfo` of every optimizer that loaded, sorted by name."""
    return [PluginInfo.of(p) for p in sorted(OPTIMIZERS.loaded(), key=lambda p: p.name)]


def load_errors() -> list[PluginError]:
    """Every plugin that failed (import, factory, contract, duplicate name)."""
    return OPTIMIZERS.errors()


def get(name: str) -> Optimizer:
    """The optimizer registered as ``name`` (importing only that plugin).

    Raises
    ------
    PluginError
        When no entry point has that name (the message lists those that do), or
        when that plugin failed to load (the message says why).
    """
    return OPTIMIZERS.get(name).obj


def refresh() -> None:
    """Forget what was discovered (e.g. after installing a plugin in a running process)."""
    OPTIMIZERS.refresh()
