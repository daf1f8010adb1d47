"""Write a :class:`~fprlog.sim.flight.SimulatedFlight` as a real log file plus its truth JSON.

Formats: ``tlog`` (MAVLink telemetry log, :mod:`.tlog`), ``bin`` (ArduPilot
DataFlash, :mod:`.dataflash`), ``ulg`` (PX4 ULog, :mod:`.ulog`), ``csv`` (the
source study's 25-column layout, :mod:`.studycsv`). Each log ``NAME.ext`` gets
``NAME.truth.json`` beside it.

Both files are written atomically: each goes to a temporary file in the
target directory and is moved into place with ``os.replace`` only when both
are complete, so an error never leaves a half-written log. The output is a
pure function of the flight: no wall-clock time, host name or random state
enters the bytes, so the same seed gives byte-identical files.

Flow-angle vanes (``log.extra["flow_angles"]``) are written to ULog
(``airflow_aoa``, ``airflow_slip``) and the CSV only: ArduPilot logs no vane
angles (its ``AOA`` / ``AOA_SSA`` are computed from airspeed, wind and velocity), so
a flight with vanes as tlog or .bin raises
:class:`~fprlog.errors.UnsupportedOutputError`
(:func:`~fprlog.sim.writers.formats.check_format_holds`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from fprlog.atomic import atomic_write_many
from fprlog.errors import FprlogError
from fprlog.sim.writers.formats import (FORMATS, VANE_FORMATS, check_format_holds,
                                        format_from_path)

__all__ = ["FORMATS", "VANE_FORMATS", "format_from_path", "truth_path", "check_format_holds",
           "write_log"]

def truth_path(path: str | os.PathLike) -> Path:
    """``dir/NAME.truth.json`` for the log ``dir/NAME.ext``."""
    p = Path(path)
    return p.with_name(p.stem + ".truth.json")


def _truth_bytes(truth: dict) -> bytes:
    return (json.dumps(truth, indent=2, sort_keys=False, allow_nan=False) + "\n").encode()


def write_log(flight, path: str | os.PathLike, fmt: str | None = None, *,
              imu_message: str = "raw") -> tuple[Path, Path]:
    """Write ``flight`` to ``path`` in ``fmt`` (default: from the extension) and its truth JSON.

    Parameters
    ----------
    flight : SimulatedFlight
    path : str or PathLike
        The log file to write; its directory must exist.
    fmt : {"tlog", "bin", "ulg", "csv"}, optional
    imu_message : {"raw", "highres"}
        tlog only: the IMU as RAW_IMU (milli-g, mrad/s) or HIGHRES_IMU (float SI units).

    Returns
    -------
    (log path, truth path)

    Raises
    ------
    ValueError
        Unknown format.
    FprlogError
        The directory does not exist or is not writable.
    UnsupportedOutputError
        The format has no message for one of the flight's sensors (vanes in tlog or .bin,
        further IMUs in .csv).
    """
    path = Path(path)
    fmt = format_from_path(path) if fmt is None else fmt.lower()
    if fmt not in FORMATS:
        raise ValueError(f"unknown format {fmt!r}; choose tlog, bin, ulg or csv")
    if imu_message != "raw" and fmt != "tlog":
        raise ValueError(f"imu_message={imu_message!r} is for tlog only, not {fmt}")
    if not path.parent.is_dir():
        raise FprlogError("directory does not exist", path.parent)
    check_format_holds(fmt, vanes="flow_angles" in flight.log.extra)
    if len(flight.log.imu) > 1 and fmt == "csv":
        raise ValueError("further IMU instances are written to tlog, bin and ulg, not csv")
    if fmt == "tlog":
        from fprlog.sim.writers.tlog import tlog_bytes as encode
    elif fmt == "bin":
        from fprlog.sim.writers.dataflash import dataflash_bytes as encode
    elif fmt == "ulg":
        from fprlog.sim.writers.ulog import ulog_bytes as encode
    else:
        from fprlog.sim.writers.studycsv import csv_bytes as encode
    data, details = encode(flight, imu_message=imu_message) if fmt == "tlog" else encode(flight)
    truth = dict(flight.truth)
    truth["log"] = {"file": path.name, "format": fmt, **details}
    tpath = truth_path(path)
    try:
        atomic_write_many([(path, lambda fh: fh.write(data)),
                           (tpath, lambda fh: fh.write(_truth_bytes(truth)))])
    except OSError as exc:
        raise FprlogError(f"cannot write: {exc.strerror or exc}", path) from exc
    return path, tpath
