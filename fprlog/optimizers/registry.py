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
distribution in alphabetical order.
"""

from __future__ import annotations

import importlib.metadata
import inspect
import logging
import threading
from dataclasses import dataclass
from typing import Any

from fprlog.errors import PluginError
from fprlog.optimizers.base import Capabilities, Optimizer

__all__ = ["GROUP", "PluginInfo", "available", "get", "describe", "load_errors", "refresh",
           "validate_optimizer"]

log = logging.getLogger(__name__)

GROUP = "fprlog.optimizers"
_HOME = "fprlog"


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


@dataclass
class _Slot:
    ep: Any
    distribution: str
    version: str
    optimizer: Any = None
    info: PluginInfo | None = None
    error: PluginError | None = None
    loaded: bool = False

    @property
    def spec(self) -> str:
        return f"{self.ep.name} = {self.ep.value}"

    def fail(self, reason: str) -> PluginError:
        return PluginError(reason, distribution=self.distribution, entry_point=self.spec,
                           group=GROUP)


_lock = threading.RLock()
_slots: dict[str, _Slot] | None = None
_scan_errors: list[PluginError] = []


def _dist_of(ep) -> tuple[str, str]:
    dist = getattr(ep, "dist", None)
    if dist is None:
        return "?", "?"
    name = dist.metadata["Name"] if dist.metadata and dist.metadata["Name"] else dist.name
    return str(name), str(dist.version)


def _scan() -> dict[str, _Slot]:
    """Read the entry points (no import); settle duplicate names."""
    global _slots
    with _lock:
        if _slots is not None:
            return _slots
        _scan_errors.clear()
        by_name: dict[str, list[_Slot]] = {}
        seen: set[tuple[str, str, str]] = set()
        for ep in importlib.metadata.entry_points(group=GROUP):
            dist, version = _dist_of(ep)
            key = (dist, ep.name, ep.value)
            if key in seen:
                continue
            seen.add(key)
            by_name.setdefault(ep.name, []).append(_Slot(ep, dist, version))
        slots = {}
        for name, found in by_name.items():
            found.sort(key=lambda sl: (sl.distribution != _HOME, sl.distribution.lower()))
            slots[name] = found[0]
            for other in found[1:]:
                err = other.fail(f"duplicate optimizer name {name!r}: already provided by "
                                 f"{found[0].spec!r} from distribution {found[0].distribution!r}")
                log.warning("%s", err)
                _scan_errors.append(err)
        _slots = slots
        return slots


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


def _load(slot: _Slot) -> None:
    if slot.loaded:
        return
    slot.loaded = True
    try:
        factory = slot.ep.load()
    except Exception as exc:  # noqa: BLE001 - a broken plugin must not stop the others
        slot.error = slot.fail(f"import failed: {type(exc).__name__}: {exc}")
    else:
        if not callable(factory):
            slot.error = slot.fail(f"{slot.ep.value} is not callable (a factory is expected)")
        else:
            try:
                obj = factory()
            except Exception as exc:  # noqa: BLE001
                slot.error = slot.fail(f"factory raised {type(exc).__name__}: {exc}")
            else:
                problems = validate_optimizer(obj)
                if problems:
                    slot.error = slot.fail("breaks the optimizer contract: " + "; ".join(problems))
                else:
                    slot.optimizer = obj
                    slot.info = PluginInfo(slot.ep.name, obj.summary.strip(), obj.capabilities,
                                           slot.distribution, slot.version, slot.spec)
                    if obj.name != slot.ep.name:
                        log.info("optimizer %r is registered under the entry-point name %r",
                                 obj.name, slot.ep.name)
    if slot.error is not None:
        log.warning("%s", slot.error)


def _load_all() -> dict[str, _Slot]:
    with _lock:
        slots = _scan()
        for slot in slots.values():
            _load(slot)
        return slots


def available() -> list[str]:
    """Names of the optimizers that loaded and meet the contract, sorted."""
    return sorted(name for name, slot in _load_all().items() if slot.optimizer is not None)


def describe() -> list[PluginInfo]:
    """:class:`PluginInfo` of every optimizer that loaded, sorted by name."""
    slots = _load_all()
    return [slots[name].info for name in available()]


def load_errors() -> list[PluginError]:
    """Every plugin that failed (import, factory, contract, duplicate name)."""
    slots = _load_all()
    return list(_scan_errors) + [s.error for s in slots.values() if s.error is not None]


def get(name: str) -> Optimizer:
    """The optimizer registered as ``name`` (importing only that plugin).

    Raises
    ------
    PluginError
        When no entry point has that name (the message lists those that do), or
        when that plugin failed to load (the message says why).
    """
    with _lock:
        slots = _scan()
        slot = slots.get(name)
        if slot is None:
            known = ", ".join(sorted(slots)) or "none"
            raise PluginError(f"no optimizer of that name is installed (installed: {known})",
                              distribution="-", entry_point=str(name), group=GROUP)
        _load(slot)
        if slot.error is not None:
            raise slot.error
        return slot.optimizer


def refresh() -> None:
    """Forget what was discovered (e.g. after installing a plugin in a running process)."""
    global _slots
    with _lock:
        _slots = None
        _scan_errors.clear()
        importlib.invalidate_caches()
