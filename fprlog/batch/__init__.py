"""Fleet-scale calibration: ``fprlog batch`` over many logs, locally or on a Dask cluster.

* :mod:`fprlog.batch.adapter` -- the one place that calls :func:`fprlog.calibrate.calibrate`
  (options to and from plain JSON, the vehicle identifiers of a log);
* :mod:`fprlog.batch.jobs` -- :func:`run_job`: one pure job per log, path -> JSON-ready
  result or a failure record; never raises for a bad log;
* :mod:`fprlog.batch.local` -- in-process (``--jobs 1``) and ``concurrent.futures``
  process-pool execution;
* :mod:`fprlog.batch.distributed` -- ``dask.distributed`` execution (a scheduler address
  or a ``LocalCluster``), imported only when used (extra ``fprlog[dask]``);
* :mod:`fprlog.batch.state` -- resumability: one record per (file sha256, options hash),
  written atomically after the log's outputs;
* :mod:`fprlog.batch.summary` -- ``summary.csv`` / ``summary.parquet``, one row per log;
* :mod:`fprlog.batch.fleet` -- the fleet report (Markdown, HTML): distributions,
  per-vehicle trends, robust-z outliers;
* :mod:`fprlog.batch.runner` -- :func:`run_batch`, which ties them together.
"""

from fprlog.batch.jobs import JobSpec, run_job
from fprlog.batch.runner import BatchResult, run_batch

__all__ = ["JobSpec", "run_job", "run_batch", "BatchResult"]
