"""numba compilation of fprlog's kernels and the on-disk cache that keeps them (bottom layer).

Compiling the model kernels costs seconds; loading them from the cache, milliseconds.
:func:`njit` is numba's ``njit`` with fprlog's own cache:

* **where**: ``$FPRLOG_CACHE_DIR``, else ``$XDG_CACHE_HOME/fprlog``, else
  ``~/.cache/fprlog`` (:func:`cache_dir`), in a folder per numba and Python version,
  never beside the package (which may be read-only, e.g. a system-wide install);
* **when it is stale**: every entry is stamped with the SHA-256 of the source file that
  defines the function, so a changed source (whatever its modification time, e.g.
  after a ``git checkout``) compiles anew; numba's own index key adds the function's
  bytecode, the CPU and the numba version;
* **several processes at once**: numba writes each file to a temporary name and renames
  it, so two processes compiling together leave one complete entry (the last one);
* **when the cache fails** (a folder that cannot be created or written, an unreadable
  or corrupt file): the kernel is compiled in memory for this process and one warning
  per process says where and why (logger ``fprlog.jit``); nothing is raised.

Clearing the cache is deleting :func:`cache_dir` (``fprlog cache --clear``).
"""

from __future__ import annotations

import hashlib
import logging
import os
import sys
import tempfile
import threading
from pathlib import Path
from typing import Any, Callable

__all__ = ["CACHE_ENV", "cache_dir", "njit", "compile_stats", "is_cached",
           "compile_elsewhere", "wait_until"]

_logger = logging.getLogger(__name__)

#: environment variable naming the cache folder
CACHE_ENV = "FPRLOG_CACHE_DIR"

_warned = threading.Event()
_dispatchers: list[Any] = []


def cache_dir() -> Path:
    """The folder fprlog's compiled kernels are kept in (see the module docstring).

    Returns
    -------
    Path
        ``<base>/numba-<numba version>-py<major><minor>``; it need not exist yet.
    """
    import numba

    env = os.environ.get(CACHE_ENV)
    if env:
        base = Path(env).expanduser()
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = (Path(xdg) if xdg else Path.home() / ".cache") / "fprlog"
    return base / f"numba-{numba.__version__}-py{sys.version_info[0]}{sys.version_info[1]}"


def _warn_once(what: str, exc: BaseException) -> None:
    if not _warned.is_set():
        _warned.set()
        _logger.warning("kernel cache %s cannot be used (%s: %s): compiling in memory for "
                        "this run", what, type(exc).__name__, exc)


def _source_hash(path: str) -> str:
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def _cache_classes():
    """numba's cache machinery with fprlog's locator and error handling (built on first
    use, so that importing this module does not import numba)."""
    from numba.core import caching

    class Locator(caching._CacheLocator):
        """Cache path :func:`cache_dir` / module; stamp: the source file's SHA-256."""

        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            module = getattr(py_func, "__module__", None) or Path(py_file).stem
            self._path = str(cache_dir() / module)
            self._stamp = _source_hash(py_file)

        def ensure_cache_path(self):
            os.makedirs(self._path, exist_ok=True)
            tempfile.TemporaryFile(dir=self._path).close()

        def get_cache_path(self):
            return self._path

        def get_source_stamp(self):
            return self._stamp

        def get_disambiguator(self):
            return str(self._lineno)

        @classmethod
        def from_function(cls, py_func, py_file):
            if not os.path.exists(py_file):
                return None
            return cls(py_func, py_file)

    class Impl(caching.CompileResultCacheImpl):
        _locator_classes = [Locator]

    class Cache(caching.FunctionCache):
        """numba's per-function cache; a failure disables it with one warning."""

        _impl_class = Impl

        def load_overload(self, sig, target_context):
            try:
                return super().load_overload(sig, target_context)
            except Exception as exc:  # noqa: BLE001 - corrupt or unreadable: compile instead
                self.disable()
                _warn_once(f"at {self.cache_path}", exc)
                return None

        def save_overload(self, sig, data):
            try:
                self._impl.locator.ensure_cache_path()
                super().save_overload(sig, data)
            except Exception as exc:  # noqa: BLE001 - read-only, full disk...
                self.disable()
                _warn_once(f"at {self.cache_path}", exc)

    return Cache


_CACHE_CLASS: list[Any] = []


def njit(**options: Any) -> Callable[[Callable], Any]:
    """numba's ``njit`` (keyword options only) with fprlog's on-disk cache.

    Parameters
    ----------
    **options
        Passed to :func:`numba.njit` (``cache`` is fprlog's and may not be given).

    Returns
    -------
    callable
        A decorator returning the numba dispatcher.
    """
    import numba

    if "cache" in options:
        raise TypeError("fprlog.jit.njit keeps its own cache; do not pass cache=")

    def wrap(fn: Callable) -> Any:
        disp = numba.njit(**options)(fn)
        if not _CACHE_CLASS:
            _CACHE_CLASS.append(_cache_classes())
        try:
            disp._cache = _CACHE_CLASS[0](disp.py_func)
        except Exception as exc:  # noqa: BLE001 - no usable cache: numba's NullCache stays
            _warn_once(f"for {fn.__qualname__}", exc)
        _dispatchers.append(disp)
        return disp

    return wrap


def compile_stats() -> dict[str, dict[str, int]]:
    """Per kernel made by :func:`njit`: compiled signatures, cache hits and misses.

    Returns
    -------
    dict
        qualified name -> ``{"signatures", "cache_hits", "cache_misses"}`` (counts in
        this process).
    """
    out = {}
    for d in _dispatchers:
        st = d.stats
        out[f"{d.py_func.__module__}.{d.py_func.__qualname__}"] = {
            "signatures": len(d.signatures),
            "cache_hits": int(sum(st.cache_hits.values())),
            "cache_misses": int(sum(st.cache_misses.values())),
        }
    return out


def is_cached(dispatcher: Any) -> bool:
    """Whether the on-disk cache holds a current compiled copy of ``dispatcher`` (made by
    :func:`njit`): an index stamped with the source as it is now, listing at least one
    signature. Reads the index only; False when the cache cannot be read."""
    try:
        return bool(dispatcher._cache._cache_file._load_index())
    except Exception:  # noqa: BLE001 - a hint only: no cache, or an unreadable one
        return False


def compile_elsewhere(calls: "list[str]") -> "list[subprocess.Popen]":
    """Run each ``"module:function"`` call, which compiles kernels into the on-disk cache,
    in a child process of its own; the children started (none where there are no calls or
    a process cannot start).

    A first run compiles there, on the other core, while this process goes on (numba
    compiles one function at a time per process, under one lock); :func:`wait_until`
    then waits for the kernel it needs and it is loaded from the cache. Output is
    discarded: where a child fails, the kernel is compiled here as it would have been.
    """
    import subprocess

    jobs = []
    for call in calls:
        module, function = call.split(":")
        try:
            jobs.append(subprocess.Popen(
                [sys.executable, "-c", f"import {module} as m; m.{function}()"],
                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        except OSError:
            pass
    return jobs


def wait_until(jobs: "list[subprocess.Popen] | None", ready: Callable[[], bool],
               poll_s: float = 0.05) -> None:
    """Wait until ``ready()`` (a kernel is in the cache) or every child in ``jobs`` has
    ended."""
    import time

    while jobs and any(j.poll() is None for j in jobs) and not ready():
        time.sleep(poll_s)
