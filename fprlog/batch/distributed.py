"""Distributed execution on ``dask.distributed`` (extra ``fprlog[dask]``; imported only when used).

Either an existing cluster (``--scheduler tcp://host:8786``; its workers need
fprlog installed and the logs at the same paths) or a ``LocalCluster`` of
``--jobs`` single-threaded worker processes (``--dask``). Each log is one task,
:func:`fprlog.batch.jobs.run_job`; at most twice the cluster's worker threads are
submitted at a time, so an interrupt loses few logs and the client holds few
results in memory. A task whose worker is lost
(``KilledWorker``) fails its log with a non-final record, retried by the next run.
"""

from __future__ import annotations

import logging
from typing import Any, Iterable, Iterator

from fprlog.batch.adapter import THREAD_ENV
from fprlog.batch.jobs import JobSpec, failure, run_job
from fprlog.errors import ExecutorError

__all__ = ["run_dask"]

_logger = logging.getLogger(__name__)


def _import_dask():
    try:
        from dask import distributed
    except ImportError as exc:
        raise ExecutorError("--dask/--scheduler need dask.distributed: "
                            "pip install -e '.[dask]' in fprlog's folder") from exc
    return distributed


def _client(distributed, scheduler: str | None, jobs: int):
    if scheduler:
        try:
            return distributed.Client(scheduler, timeout="15s"), None
        except (OSError, TimeoutError, ValueError) as exc:
            raise ExecutorError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from exc
    if logging.getLogger().getEffectiveLevel() > logging.INFO:
        # the in-process scheduler and nannies chat at INFO; keep them quiet unless -v
        logging.getLogger("distributed").setLevel(logging.ERROR)
    cluster = distributed.LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                       dashboard_address=None, env=dict(THREAD_ENV),
                                       silence_logs=logging.ERROR)
    return distributed.Client(cluster), cluster


def run_dask(specs: Iterable[JobSpec], *, scheduler: str | None = None,
             jobs: int = 1) -> Iterator[dict[str, Any]]:
    """Run the jobs on a Dask cluster, yielding results as they complete.

    Parameters
    ----------
    specs : iterable of JobSpec
    scheduler : str, optional
        Address of a running scheduler; None starts a LocalCluster of ``jobs`` workers.
    jobs : int
        Workers of the LocalCluster.

    Raises
    ------
    ExecutorError
        dask.distributed is not installed, or the scheduler cannot be reached.
    """
    distributed = _import_dask()
    queue = list(specs)[::-1]
    client, cluster = _client(distributed, scheduler, jobs)
    try:
        width = max(1, sum(client.nthreads().values())) * 2
        running: dict[Any, JobSpec] = {}
        pending = distributed.as_completed()

        def top_up() -> None:
            while queue and len(running) < width:
                spec = queue.pop()
                fut = client.submit(run_job, spec, key=f"fprlog-{spec.key}", pure=False)
                running[fut] = spec
                pending.add(fut)

        top_up()
        for fut in pending:
            spec = running.pop(fut)
            try:
                yield fut.result()
            except Exception as exc:  # noqa: BLE001 - a lost worker fails one log only
                yield failure(spec, RuntimeError(f"dask task failed: {type(exc).__name__}: "
                                                 f"{exc}"), final=False)
            fut.release()
            top_up()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
