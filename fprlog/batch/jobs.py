"""One pure job per log: a path and the calibration settings in, a JSON-ready result out.

:func:`run_job` never raises for a bad log: it returns a result whose
``status`` says what happened,

* ``ok`` -- calibrated; ``report`` is the ``fprlog.calibration/1`` dictionary;
* ``skipped`` -- readable, but the log cannot give a calibration
  (:class:`~fprlog.errors.InsufficientDataError`, :class:`~fprlog.errors.MissingStreamError`:
  too short, no GPS fix, no excitation; the CLI's exit code 3);
* ``failed`` -- unreadable or corrupt (:class:`~fprlog.errors.LogFormatError`), or an
  internal error; ``error`` holds the type, the one-line message and the exit code.

The job reads nothing but its log and writes nothing: the caller stores the
result (:mod:`fprlog.batch.state`), so the same function runs in-process, in a
process pool, or on a remote Dask worker that shares only the logs' filesystem.
"""

from __future__ import annotations

import logging
import os
import socket
import time
from dataclasses import dataclass, field
from typing import Any

from fprlog.errors import FprlogError, InsufficientDataError, MissingStreamError, exit_code_for

__all__ = ["JobSpec", "run_job", "STATUSES", "failure"]

_logger = logging.getLogger(__name__)

#: the values of a result's ``status``
STATUSES = ("ok", "failed", "skipped")


@dataclass(frozen=True)
class JobSpec:
    """One log to calibrate.

    Attributes
    ----------
    path : str
        The log file (as the workers see it).
    sha256 : str
        Hex digest of its content (the cache key, with ``options_hash``).
    options_hash : str
        :func:`fprlog.batch.adapter.options_hash` of ``settings``.
    settings : dict
        :class:`fprlog.calibrate.CalibrationOptions` fields as JSON-ready values.
    html : bool
        Also render the HTML report.
    """

    path: str
    sha256: str
    options_hash: str
    settings: dict[str, Any] = field(default_factory=dict)
    html: bool = False

    @property
    def key(self) -> str:
        """``<sha256>-<options hash>``: the name of the log's record."""
        return f"{self.sha256}-{self.options_hash}"


def failure(spec: JobSpec, exc: BaseException, *, final: bool | None = None,
            elapsed_s: float = 0.0) -> dict[str, Any]:
    """The result of a job that raised ``exc`` (status ``skipped`` or ``failed``).

    ``final`` (default: ``exc`` is an :class:`FprlogError`) marks a verdict about
    the log itself, which a rerun keeps; a non-final failure (internal error,
    lost worker) is tried again by the next run.
    """
    cannot = isinstance(exc, (InsufficientDataError, MissingStreamError))
    reason = exc.reason if isinstance(exc, FprlogError) else f"{type(exc).__name__}: {exc}"
    reason = reason.removeprefix(f"{spec.path}: ")
    return _result(spec, "skipped" if cannot else "failed", elapsed_s=elapsed_s,
                   error={"type": type(exc).__name__, "message": reason,
                          "exit_code": exit_code_for(exc),
                          "final": isinstance(exc, FprlogError) if final is None else final})


def _result(spec: JobSpec, status: str, *, elapsed_s: float, report=None, ident=None,
            html=None, error=None) -> dict[str, Any]:
    return {"key": spec.key, "path": spec.path, "sha256": spec.sha256,
            "options_hash": spec.options_hash, "status": status,
            "identifiers": ident or {}, "report": report, "html": html, "error": error,
            "elapsed_s": round(elapsed_s, 4), "host": socket.gethostname(), "pid": os.getpid(),
            "finished_at": time.time()}


def run_job(spec: JobSpec) -> dict[str, Any]:
    """Calibrate one log on one thread; return its result (never raises for a bad log).

    Returns
    -------
    dict
        ``key``, ``path``, ``sha256``, ``options_hash``, ``status`` (:data:`STATUSES`),
        ``identifiers`` (:func:`fprlog.batch.adapter.identifiers`), ``report``
        (``fprlog.calibration/1`` or None), ``html`` (text or None), ``error``
        (``type``, ``message``, ``exit_code``, ``final``; or None), ``elapsed_s``
        (wall time of the job), ``host``, ``pid``, ``finished_at`` (Unix s).
    """
    from fprlog.batch.adapter import calibrate_file
    from fprlog.threads import single_threaded

    t0 = time.perf_counter()
    try:
        with single_threaded():
            report, ident, html = calibrate_file(spec.path, spec.settings, html=spec.html)
    except Exception as exc:  # noqa: BLE001 - a bad log must never stop the batch
        _logger.info("%s", exc)
        return failure(spec, exc, elapsed_s=time.perf_counter() - t0)
    return _result(spec, "ok", elapsed_s=time.perf_counter() - t0, report=report, ident=ident,
                   html=html)
