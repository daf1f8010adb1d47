"""Threads: limits for numba and BLAS/OpenMP, and the pool that runs GIL-free kernels (bottom layer).

:func:`run_parallel` runs independent jobs that release the GIL (the model kernel of
:mod:`fprlog.model.kernels` is compiled ``nogil``) on ``numba.get_num_threads()`` threads,
so the limits below apply to it too. Two limits, for the two cases the code has:

* :func:`single_threaded`: one numba thread and one thread in every
  threadpoolctl pool (BLAS and OpenMP) while a block runs. For work that
  gets its parallelism from worker processes instead (batch jobs, benchmark
  workers): a thread per core in every process oversubscribes the machine.
* :func:`single_blas_thread`: one BLAS thread, numba left alone. For the
  small dense least-squares steps next to numba's parallel kernels: a
  multithreaded BLAS busy-waits against numba's threads (a 5x slowdown
  measured on 2 cores) and gains nothing on matrices that small.

Both are context managers and, being :func:`contextlib.contextmanager`
objects, decorators too (``@single_blas_thread()``). Neither touches the
environment: numba refuses a changed ``NUMBA_NUM_THREADS`` once its threads
run, so processes that must start single-threaded get
:data:`fprlog.batch.adapter.THREAD_ENV` when they start.
"""

from __future__ import annotations

import contextlib
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Callable, Iterator, Sequence

__all__ = ["single_threaded", "single_blas_thread", "run_parallel", "thread_count"]

_pool: list[ThreadPoolExecutor] = []
_pool_lock = threading.Lock()


@contextlib.contextmanager
def single_threaded() -> Iterator[None]:
    """One numba thread and one BLAS/OpenMP thread while the block runs; restored after.

    Numba's thread count is an optimisation only: when numba cannot set it, the
    BLAS/OpenMP limit still applies.
    """
    from threadpoolctl import threadpool_limits

    try:
        import numba

        before = numba.get_num_threads()
        numba.set_num_threads(1)
    except Exception:  # noqa: BLE001 - numba threading is an optimisation only
        numba, before = None, None
    try:
        with threadpool_limits(1):
            yield
    finally:
        if numba is not None:
            numba.set_num_threads(before)


@contextlib.contextmanager
def single_blas_thread() -> Iterator[None]:
    """One BLAS thread while the block runs (numba and OpenMP untouched); restored after."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1, user_api="blas"):
        yield


def thread_count() -> int:
    """Threads :func:`run_parallel` uses: numba's current thread count (1 without numba)."""
    try:
        import numba

        return max(1, int(numba.get_num_threads()))
    except Exception:  # noqa: BLE001 - numba threading is an optimisation only
        return 1


def run_parallel(jobs: Sequence[Callable[[], None]], costs: Sequence[float]) -> None:
    """Run ``jobs`` (no arguments, no result) on :func:`thread_count` threads.

    The jobs are dealt to the threads longest first, each to the least loaded one
    (LPT scheduling, Graham 1969), and every thread runs its share in order; the
    calling thread takes one share. Only jobs that release the GIL gain. An exception
    in a job is raised here once all shares have finished.

    Parameters
    ----------
    jobs : sequence of callables
    costs : sequence of float
        Relative cost of each job (e.g. IMU samples x trajectories).
    """
    n = min(thread_count(), len(jobs))
    if n <= 1:
        for job in jobs:
            job()
        return
    shares: list[list[Callable[[], None]]] = [[] for _ in range(n)]
    load = [0.0] * n
    for k in sorted(range(len(jobs)), key=lambda i: -costs[i]):
        i = load.index(min(load))
        shares[i].append(jobs[k])
        load[i] += float(costs[k])

    def run(share: list[Callable[[], None]]) -> None:
        for job in share:
            job()

    with _pool_lock:
        if not _pool:
            import numba

            # as many workers as numba may ever be allowed threads, less the caller
            _pool.append(ThreadPoolExecutor(max_workers=max(numba.config.NUMBA_NUM_THREADS - 1, 1),
                                            thread_name_prefix="fprlog-kernel"))
        pool = _pool[0]
    futures = [pool.submit(run, share) for share in shares[1:]]
    try:
        run(shares[0])
    finally:
        errors = [f.exception() for f in futures]
    for e in errors:
        if e is not None:
            raise e
