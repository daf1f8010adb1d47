"""The one plugin mechanism behind fprlog's registries (optimizers, log readers).

A plugin is an entry point in a group (``fprlog.optimizers``, ``fprlog.readers``) whose
target is a factory: calling it gives the plugin object. :class:`PluginRegistry` does
what both registries need, the same way for both:

* **discovery**: :func:`importlib.metadata.entry_points` is read lazily, once (until
  :meth:`PluginRegistry.refresh`); nothing is imported until asked for.
  :meth:`~PluginRegistry.get` imports only the entry point it needs,
  :meth:`~PluginRegistry.loaded` and :meth:`~PluginRegistry.errors` import them all.
  The same entry point seen twice (one distribution on two paths) counts once; when
  two distributions use one name, fprlog's own wins, then the first distribution in
  alphabetical order, and the others become errors.
* **failures**: an entry point that fails to import, whose target is not callable,
  whose factory raises, or whose object breaks the kind's contract becomes one
  :class:`~fprlog.errors.PluginError` naming the plugin (entry point ``name =
  module:attr``, distribution, group, as :mod:`pluggy` names the plugin in its
  errors) and the reason. It is logged once (a warning, on the registry's logger),
  kept for :meth:`~PluginRegistry.errors`, and never stops the other plugins.
* **listing**: :meth:`~PluginRegistry.loaded` gives every plugin that loaded as a
  :class:`LoadedPlugin` (name, object, distribution, version, entry point), and
  :meth:`~PluginRegistry.errors` every one that failed; ``fprlog plugins`` prints them.

The registries keep their own public functions (:mod:`fprlog.optimizers.registry`,
:mod:`fprlog.io.registry`) as thin wrappers around one :class:`PluginRegistry` each.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import logging
import threading
from dataclasses import dataclass
from typing import Any, Callable, Generic, TypeVar

from fprlog.errors import PluginError

__all__ = ["PluginRegistry", "LoadedPlugin", "HOME_DISTRIBUTION", "distribution_of"]

T = TypeVar("T")

#: the distribution whose plugins win a name clash
HOME_DISTRIBUTION = "fprlog"


@dataclass(frozen=True)
class LoadedPlugin(Generic[T]):
    """One plugin that loaded and met its contract.

    Attributes
    ----------
    name : str
        The entry-point name.
    obj : object
        What the factory returned.
    distribution, version : str
        The distribution (package) that registered it and its version (``"?"`` unknown).
    entry_point : str
        ``name = module:attr``.
    """

    name: str
    obj: T
    distribution: str
    version: str
    entry_point: str


def distribution_of(ep: importlib.metadata.EntryPoint) -> tuple[str, str]:
    """The (name, version) of the distribution that declares ``ep``; ``("?", "?")`` unknown."""
    dist = getattr(ep, "dist", None)
    if dist is None:
        return "?", "?"
    name = dist.metadata["Name"] if dist.metadata and dist.metadata["Name"] else dist.name
    return str(name), str(dist.version)


@dataclass
class _Slot:
    """One entry point and, once loaded, its object or its error."""

    ep: Any
    distribution: str
    version: str
    group: str
    plugin: LoadedPlugin | None = None
    error: PluginError | None = None
    loaded: bool = False

    @property
    def spec(self) -> str:
        return f"{self.ep.name} = {self.ep.value}"

    def fail(self, reason: str) -> PluginError:
        return PluginError(reason, distribution=self.distribution, entry_point=self.spec,
                           group=self.group)


class PluginRegistry(Generic[T]):
    """The plugins of one entry-point group: lazy discovery, loading, errors, listing.

    Parameters
    ----------
    group : str
        The entry-point group, e.g. ``"fprlog.optimizers"``.
    kind : str
        What a plugin is, for messages: ``"optimizer"``, ``"reader"``.
    validate : callable, optional
        ``validate(obj) -> list of str``: the contract violations of a plugin object
        (empty when it conforms); such a plugin becomes an error "breaks the <kind>
        contract: ...".
    on_load : callable, optional
        ``on_load(plugin)``, called once for every plugin that loaded and conforms.
    logger : logging.Logger, optional
        Where failures are logged (a warning each, once); default this module's logger.
    """

    def __init__(self, group: str, kind: str, *,
                 validate: Callable[[Any], list[str]] | None = None,
                 on_load: Callable[[LoadedPlugin[T]], None] | None = None,
                 logger: logging.Logger | None = None) -> None:
        self.group = group
        self.kind = kind
        self._validate = validate
        self._on_load = on_load
        self._log = logger or logging.getLogger(__name__)
        self._lock = threading.RLock()
        self._slots: dict[str, _Slot] | None = None
        self._scan_errors: list[PluginError] = []
        #: incremented by :meth:`refresh`, so that what is derived from :meth:`loaded`
        #: can be cached until the plugins are discovered again
        self.generation = 0

    # -- discovery -------------------------------------------------------------------------
    def _scan(self) -> dict[str, _Slot]:
        """Read the entry points (no import); settle duplicate names."""
        with self._lock:
            if self._slots is not None:
                return self._slots
            self._scan_errors.clear()
            by_name: dict[str, list[_Slot]] = {}
            seen: set[tuple[str, str, str]] = set()
            for ep in importlib.metadata.entry_points(group=self.group):
                dist, version = distribution_of(ep)
                key = (dist, ep.name, ep.value)
                if key in seen:
                    continue
                seen.add(key)
                by_name.setdefault(ep.name, []).append(_Slot(ep, dist, version, self.group))
            slots = {}
            for name, found in by_name.items():
                found.sort(key=lambda sl: (sl.distribution != HOME_DISTRIBUTION,
                                           sl.distribution.lower()))
                slots[name] = found[0]
                for other in found[1:]:
                    err = other.fail(f"duplicate {self.kind} name {name!r}: already provided by "
                                     f"{found[0].spec!r} from distribution "
                                     f"{found[0].distribution!r}")
                    self._log.warning("%s", err)
                    self._scan_errors.append(err)
            self._slots = slots
            return slots

    def names(self) -> list[str]:
        """The entry-point names of the group, sorted (nothing is imported)."""
        return sorted(self._scan())

    # -- loading ---------------------------------------------------------------------------
    def _load(self, slot: _Slot) -> None:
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
                    problems = self._validate(obj) if self._validate is not None else []
                    if problems:
                        slot.error = slot.fail(f"breaks the {self.kind} contract: "
                                               + "; ".join(problems))
                    else:
                        slot.plugin = LoadedPlugin(slot.ep.name, obj, slot.distribution,
                                                   slot.version, slot.spec)
                        if self._on_load is not None:
                            self._on_load(slot.plugin)
        if slot.error is not None:
            self._log.warning("%s", slot.error)

    def _load_all(self) -> dict[str, _Slot]:
        with self._lock:
            slots = self._scan()
            for slot in slots.values():
                self._load(slot)
            return slots

    def get(self, name: str) -> LoadedPlugin[T]:
        """The plugin registered as ``name``, importing only that entry point.

        Raises
        ------
        PluginError
            When no entry point has that name (the message lists those that do), or when
            that plugin failed to load (the message says why).
        """
        with self._lock:
            slots = self._scan()
            slot = slots.get(name)
            if slot is None:
                known = ", ".join(sorted(slots)) or "none"
                raise PluginError(f"no {self.kind} of that name is installed (installed: {known})",
                                  distribution="-", entry_point=str(name), group=self.group)
            self._load(slot)
            if slot.error is not None:
                raise slot.error
            assert slot.plugin is not None
            return slot.plugin

    # -- listing ---------------------------------------------------------------------------
    def loaded(self) -> list[LoadedPlugin[T]]:
        """Every plugin that loaded and meets the contract, in entry-point order."""
        return [s.plugin for s in self._load_all().values() if s.plugin is not None]

    def errors(self) -> list[PluginError]:
        """Every plugin that failed (duplicate name, import, factory, contract)."""
        with self._lock:
            slots = self._load_all()
            return list(self._scan_errors) + [s.error for s in slots.values()
                                              if s.error is not None]

    def refresh(self) -> None:
        """Forget what was discovered (e.g. after installing a plugin in a running process)."""
        with self._lock:
            self._slots = None
            self._scan_errors.clear()
            self.generation += 1
            importlib.invalidate_caches()
