"""``run_batch``: hash the logs, skip the done ones, run the rest, write the summaries.

1. each log is hashed (SHA-256, cached by size and mtime) and keyed with the
   options hash; a log whose final record exists is reused, not redone
   (:mod:`fprlog.batch.state`); a second path to the same content is
   ``skipped`` as a duplicate, and a file that cannot be read ``failed``;
2. the rest run on the chosen executor -- in this process (``jobs=1``), a
   process pool (:mod:`fprlog.batch.local`) or Dask (:mod:`fprlog.batch.distributed`)
   -- and each result is stored as soon as it arrives;
3. ``summary.csv`` / ``summary.parquet`` (:mod:`fprlog.batch.summary`) and
   ``fleet.md`` / ``fleet.html`` (:mod:`fprlog.batch.fleet`) are written from all
   the records of the logs given, in the order given.

Results are a pure function of (log content, options): the executor changes
only how fast they arrive.
"""

from __future__ import annotations

import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

import pandas as pd

from fprlog.batch.adapter import options_dict, options_hash
from fprlog.batch.jobs import JobSpec
from fprlog.batch.state import BatchState, atomic_write

__all__ = ["BatchResult", "run_batch", "EXECUTORS"]

_logger = logging.getLogger(__name__)

#: executor names accepted by :func:`run_batch`
EXECUTORS = ("auto", "serial", "processes", "dask")

Progress = Callable[[Mapping[str, Any]], Any]


@dataclass
class BatchResult:
    """What a batch produced.

    Attributes
    ----------
    summary : pandas.DataFrame
        One row per log (:mod:`fprlog.batch.summary`).
    files : dict of str -> Path
        ``csv``, ``parquet`` (when written), ``fleet_md``, ``fleet_html``.
    ran : int
        Logs calibrated (or attempted) by this run.
    reused : int
        Logs whose result came from an earlier run.
    elapsed_s : float
        Wall time of the run.
    """

    summary: pd.DataFrame
    files: dict[str, Path]
    ran: int
    reused: int
    elapsed_s: float

    @property
    def counts(self) -> dict[str, int]:
        """Logs per status."""
        return {s: int((self.summary["status"] == s).sum()) for s in ("ok", "failed", "skipped")}


def _execute(specs: list[JobSpec], executor: str, jobs: int,
             scheduler: str | None) -> Iterator[dict[str, Any]]:
    if executor == "auto":
        executor = "dask" if scheduler else ("processes" if jobs > 1 else "serial")
    if executor == "dask":
        from fprlog.batch.distributed import run_dask

        return run_dask(specs, scheduler=scheduler, jobs=jobs)
    if executor == "processes":
        from fprlog.batch.local import run_processes

        return run_processes(specs, jobs)
    if executor == "serial":
        from fprlog.batch.local import run_serial

        return run_serial(specs)
    raise ValueError(f"unknown executor {executor!r}; choose from {', '.join(EXECUTORS)}")


def _unreadable(path: str, exc: OSError, ohash: str) -> dict[str, Any]:
    return {"path": path, "sha256": None, "options_hash": ohash, "status": "failed",
            "error": {"type": type(exc).__name__, "exit_code": 2, "final": False,
                      "message": f"cannot read: {exc.strerror or exc}"}}


def _plan(paths: Sequence[str], state: BatchState, settings: Mapping[str, Any], html: bool
          ) -> tuple[list[dict[str, Any] | None], list[JobSpec], dict[int, str]]:
    """(entries with the reused records, jobs to run, index -> key of each log)."""
    ohash = options_hash(settings)
    full = options_dict(settings)
    entries: list[dict[str, Any] | None] = []
    todo: list[JobSpec] = []
    keys: dict[int, str] = {}
    first: dict[str, str] = {}
    for i, path in enumerate(paths):
        try:
            sha = state.sha256(path)
        except OSError as exc:
            entries.append(_unreadable(path, exc, ohash))
            continue
        spec = JobSpec(path=str(path), sha256=sha, options_hash=ohash, settings=full, html=html)
        if spec.key in first:
            entries.append({"path": str(path), "sha256": sha, "options_hash": ohash,
                            "status": "skipped", "reused": False,
                            "error": {"type": "Duplicate", "exit_code": 0, "final": True,
                                      "message": f"same content as {first[spec.key]}"}})
            continue
        first[spec.key] = str(path)
        keys[i] = spec.key
        rec = state.load(spec.key)
        if state.is_done(rec, html=html):
            entries.append({**rec, "path": str(path), "reused": True})
        else:
            entries.append(None)
            todo.append(spec)
    return entries, todo, keys


def run_batch(paths: Iterable[str | os.PathLike], out: str | os.PathLike,
              settings: Mapping[str, Any] | None = None, *, jobs: int = 1,
              executor: str = "auto", scheduler: str | None = None, html: bool = False,
              fleet_html: bool = True, progress: Progress | None = None) -> BatchResult:
    """Calibrate many logs, resumably; write per-log reports and the summaries into ``out``.

    Parameters
    ----------
    paths : iterable of path
        The logs, in the order the summary lists them.
    out : path
        Output folder (created; its parent must exist).
    settings : mapping, optional
        :class:`fprlog.calibrate.CalibrationOptions` fields (JSON-ready values).
    jobs : int
        Worker processes (local pool or LocalCluster).
    executor : {"auto", "serial", "processes", "dask"}
        ``auto``: dask with a ``scheduler``, processes when ``jobs > 1``, else serial.
    scheduler : str, optional
        Dask scheduler address (``tcp://host:8786``).
    html : bool
        Write each log's HTML report.
    fleet_html : bool
        Write ``fleet.html`` besides ``fleet.md``.
    progress : callable, optional
        Called with each log's record as it is done (reused ones first).

    Returns
    -------
    BatchResult

    Raises
    ------
    ExecutorError
        Dask is missing or its scheduler cannot be reached.
    ValueError
        Unknown calibration options or executor.
    """
    from fprlog.batch.fleet import fleet_stats, render_fleet_html, render_fleet_markdown
    from fprlog.batch.summary import summary_frame, summary_row, write_summary

    t0 = time.perf_counter()
    paths = [str(p) for p in paths]
    state = BatchState(out)
    entries, todo, keys = _plan(paths, state, settings or {}, html)
    state.save_hashes()
    if progress is not None:
        for e in entries:
            if e is not None:
                progress(e)
    ran = 0
    if todo:
        by_key: dict[str, dict[str, Any]] = {}
        for result in _execute(todo, executor, jobs, scheduler):
            rec = state.commit(result)
            by_key[rec["key"]] = rec
            ran += 1
            if progress is not None:
                progress(rec)
        for i, key in keys.items():
            if entries[i] is None:
                entries[i] = {**by_key[key], "path": paths[i], "reused": False}
    rows = [summary_row(e, state.load_report(e) if e.get("status") == "ok" else None)
            for e in entries]
    df = summary_frame(rows)
    files = write_summary(df, state.out)
    stats = fleet_stats(df)
    files["fleet_md"] = atomic_write(state.out / "fleet.md", render_fleet_markdown(stats))
    if fleet_html:
        files["fleet_html"] = atomic_write(state.out / "fleet.html", render_fleet_html(stats))
    reused = sum(1 for e in entries if e.get("reused"))
    return BatchResult(df, files, ran, reused, time.perf_counter() - t0)
