"""Local execution: in this process (``--jobs 1``) or a ``concurrent.futures`` process pool.

Workers are *spawned* (fresh interpreters, not forks of a process that may
already run numba's thread pool) and limited to one thread each
(:data:`fprlog.batch.adapter.THREAD_ENV`, and :func:`~fprlog.threads.single_threaded`
inside every job), so ``N`` workers use ``N`` cores and no more.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Iterable, Iterator

from fprlog.batch.jobs import JobSpec, failure, run_job

__all__ = ["run_serial", "run_processes"]

_logger = logging.getLogger(__name__)


def run_serial(specs: Iterable[JobSpec]) -> Iterator[dict[str, Any]]:
    """Run the jobs one after the other in this process, yielding each result."""
    for spec in specs:
        yield run_job(spec)


def _init_worker() -> None:
    """Before numba or a BLAS starts its threads in the fresh worker, cap them at one."""
    import sys

    from fprlog.batch.adapter import THREAD_ENV

    if "numba" not in sys.modules:
        os.environ.update(THREAD_ENV)


def _pool(jobs: int) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_init_worker)


def run_processes(specs: Iterable[JobSpec], jobs: int) -> Iterator[dict[str, Any]]:
    """Run the jobs on ``jobs`` worker processes, yielding results as they complete.

    At most ``jobs`` logs are in flight at a time (the rest wait here, not in the
    pool's queue), so an interrupt loses at most ``jobs`` logs. A worker that dies
    (killed, out of memory) fails its log with a non-final record, which the next
    run retries; the pool is rebuilt and the batch goes on.
    """
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    queue = list(specs)[::-1]
    pool = _pool(jobs)
    running: dict[Any, JobSpec] = {}
    try:
        while queue or running:
            while queue and len(running) < jobs:
                spec = queue.pop()
                running[pool.submit(run_job, spec)] = spec
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            broken = False
            for fut in done:
                spec = running.pop(fut)
                try:
                    yield fut.result()
                except BrokenProcessPool as exc:
                    broken = True
                    yield failure(spec, RuntimeError(f"worker process died ({exc})"), final=False)
            if broken:
                for fut, spec in running.items():
                    yield failure(spec, RuntimeError("worker pool broke while this log ran"),
                                  final=False)
                running.clear()
                pool.shutdown(wait=False, cancel_futures=True)
                _logger.warning("a worker process died; starting a new pool")
                pool = _pool(jobs)
    finally:
        pool.shutdown(wait=not running, cancel_futures=True)
