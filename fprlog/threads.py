"""Thread limits for numba's parallel loops and for BLAS/OpenMP (bottom layer).

Two helpers, for the two cases the code has:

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
from typing import Iterator

__all__ = ["single_threaded", "single_blas_thread"]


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
