"""The batch summary table: one row per log, as ``summary.csv`` and ``summary.parquet``.

Columns (SI units, as the JSON report):

=========================  ===========================================================
``path``                   the log as given
``sha256``                 its content hash (empty when it could not be read)
``vehicle``, ``vehicle_class``, ``autopilot``, ``firmware``, ``system_id``,
``vehicle_id``, ``flight_time``
                           :func:`fprlog.batch.adapter.identifiers` (``ok`` rows)
``format``, ``duration_s`` from the report's ``log`` block
``status``                 ``ok`` | ``failed`` | ``skipped`` (:mod:`fprlog.batch.jobs`)
``reused``                 True when the result comes from an earlier run
``error_type``, ``error``, ``exit_code``
                           why a log failed or was skipped
``method``, ``nfev``       the optimizer and its model simulations
``<param>``, ``<param>_sigma``, ``<param>_identifiable``
                           every estimated parameter (value, 1-sigma, flag)
``rmse_<channel>``         fit quality per observed output (channel unit)
``n_warnings``             warnings in the report
``time_<stage>``, ``time_total``
                           seconds per calibration stage (``time_total``: the job)
``report``, ``html``       the per-log files, relative to the output folder
``options_hash``           the calibration options the row was computed with
=========================  ===========================================================

Parquet needs pyarrow (extra ``fprlog[parquet]``); without it only the CSV is written.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, Iterable, Mapping

import pandas as pd

from fprlog.batch.state import atomic_target

__all__ = ["IDENT_COLUMNS", "summary_row", "summary_frame", "write_summary", "parameter_names"]

_logger = logging.getLogger(__name__)

IDENT_COLUMNS = ("vehicle", "vehicle_class", "autopilot", "firmware", "system_id", "vehicle_id",
                 "flight_time")
_HEAD = ("path", "sha256", *IDENT_COLUMNS, "format", "duration_s", "status", "reused",
         "error_type", "error", "exit_code", "method", "nfev")
_TAIL = ("n_warnings", "report", "html", "options_hash")


def summary_row(entry: Mapping[str, Any], report: Mapping[str, Any] | None) -> dict[str, Any]:
    """One row from a log's record (``entry``) and its calibration report (or None)."""
    err = entry.get("error") or {}
    row: dict[str, Any] = {"path": entry.get("path"), "sha256": entry.get("sha256") or ""}
    ident = entry.get("identifiers") or {}
    row.update({k: ident.get(k) for k in IDENT_COLUMNS})
    row.update(status=entry.get("status"), reused=bool(entry.get("reused", False)),
               error_type=err.get("type"), error=err.get("message"),
               exit_code=err.get("exit_code"), report=entry.get("report_file"),
               html=entry.get("html_file"), options_hash=entry.get("options_hash"))
    if report:
        lg = report.get("log") or {}
        row.update(format=lg.get("format"), duration_s=lg.get("duration_s"))
        row["vehicle"] = row["vehicle"] or lg.get("vehicle")
        row["firmware"] = row["firmware"] or lg.get("firmware")
        meth = report.get("method") or {}
        row.update(method=meth.get("name"), nfev=meth.get("nfev"))
        for name, p in (report.get("parameters") or {}).items():
            row[name] = p.get("value")
            row[f"{name}_sigma"] = p.get("sigma")
            row[f"{name}_identifiable"] = bool(p.get("identifiable"))
        for ch, f in (report.get("fit") or {}).items():
            row[f"rmse_{ch}"] = f.get("rmse")
        row["n_warnings"] = len(report.get("warnings") or [])
        for stage, secs in (report.get("timing") or {}).items():
            row[f"time_{stage}"] = secs
    row["time_total"] = entry.get("elapsed_s")
    return row


def parameter_names(columns: Iterable[str]) -> list[str]:
    """The parameter names among summary columns (those with a ``_sigma`` partner)."""
    cols = list(columns)
    return [c for c in cols if f"{c}_sigma" in cols and f"{c}_identifiable" in cols]


#: sensor parameters in the order the per-log reports show them
_ORDER = tuple(f"{k}_{a}" for k in ("gyro_bias", "accel_bias", "gyro_gain", "accel_gain")
               for a in "xyz")


def _param_order(names: list[str]) -> list[str]:
    rank = {n: i for i, n in enumerate(_ORDER)}
    return sorted(names, key=lambda n: (rank.get(n, len(rank)), n))


def summary_frame(rows: list[Mapping[str, Any]]) -> pd.DataFrame:
    """The rows as a DataFrame with the documented column order."""
    df = pd.DataFrame(list(rows))
    for c in (*_HEAD, *_TAIL, "time_total"):
        if c not in df.columns:
            df[c] = None
    params = _param_order(parameter_names(df.columns))
    pcols = [c for n in params for c in (n, f"{n}_sigma", f"{n}_identifiable")]
    rmse = sorted(c for c in df.columns if c.startswith("rmse_"))
    times = sorted((c for c in df.columns if c.startswith("time_") and c != "time_total"))
    order = [*_HEAD, *pcols, *rmse, "n_warnings", *times, "time_total", *_TAIL[1:]]
    df = df[order + [c for c in df.columns if c not in order]]
    for c in pcols[2::3]:
        df[c] = df[c].astype("boolean")
    df["reused"] = df["reused"].astype(bool)
    for c in ("system_id", "exit_code", "nfev", "n_warnings"):
        df[c] = pd.to_numeric(df[c], errors="coerce").astype("Int64")
    for c in ("duration_s", "time_total", *(p for p in pcols if not p.endswith("_identifiable")),
              *rmse, *times):
        df[c] = pd.to_numeric(df[c], errors="coerce").astype(float)
    return df


def write_summary(df: pd.DataFrame, out: str | Path, *, parquet: bool = True) -> dict[str, Path]:
    """Write ``summary.csv`` (and ``summary.parquet`` when pyarrow is installed), atomically.

    Returns
    -------
    dict
        ``"csv"`` and, if written, ``"parquet"`` -> path.
    """
    out = Path(out)
    written: dict[str, Path] = {}
    with atomic_target(out / "summary.csv") as tmp:
        df.to_csv(tmp, index=False, float_format="%.10g")
    written["csv"] = out / "summary.csv"
    if parquet:
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            _logger.info("pyarrow not installed: summary.parquet not written "
                         "(pip install -e '.[parquet]' in fprlog's folder)")
            return written
        with atomic_target(out / "summary.parquet") as tmp:
            df.to_parquet(tmp, engine="pyarrow", index=False)
        written["parquet"] = out / "summary.parquet"
    return written
