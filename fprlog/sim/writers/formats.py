"""The log formats the simulator writes, and which sensors each can hold.

``tlog`` (MAVLink telemetry log), ``bin`` (ArduPilot DataFlash), ``ulg`` (PX4 ULog), ``csv``
(the source study's layout). Flow-angle vanes have a message in ULog (``airflow_aoa``,
``airflow_slip``) and a column pair in the CSV; ArduPilot logs none (its ``AOA`` /
``AOA_SSA`` messages are computed from airspeed, wind and velocity, not measured).
"""

from __future__ import annotations

import os
from pathlib import Path

from fprlog.errors import UnsupportedOutputError

__all__ = ["FORMATS", "VANE_FORMATS", "format_from_path", "check_format_holds"]

#: format name -> file extension
FORMATS = {"tlog": ".tlog", "bin": ".bin", "ulg": ".ulg", "csv": ".csv"}
#: the formats that hold flow-angle vanes
VANE_FORMATS = ("ulg", "csv")
_FORMAT_NAMES = {"tlog": "an ArduPilot MAVLink telemetry log (.tlog)",
                 "bin": "an ArduPilot DataFlash log (.bin)", "ulg": "a PX4 ULog (.ulg)",
                 "csv": "the study's CSV (.csv)"}


def check_format_holds(fmt: str, *, vanes: bool) -> None:
    """Check that format ``fmt`` has a message for every sensor of a flight.

    Parameters
    ----------
    fmt : {"tlog", "bin", "ulg", "csv"}
    vanes : bool
        The flight has flow-angle vanes.

    Raises
    ------
    UnsupportedOutputError
        Vanes in tlog or .bin (ArduPilot logs none).
    """
    if vanes and fmt not in VANE_FORMATS:
        raise UnsupportedOutputError(
            f"{_FORMAT_NAMES.get(fmt, fmt)} has no message for flow-angle vanes (ArduPilot "
            "logs none: its AOA is computed, not measured); write a flight with vanes as "
            ".ulg or .csv")


def format_from_path(path: str | os.PathLike) -> str:
    """The format implied by ``path``'s extension (``.tlog``, ``.bin``, ``.ulg``, ``.csv``).

    Raises
    ------
    ValueError
        For any other extension.
    """
    ext = Path(path).suffix.lower()
    for name, e in FORMATS.items():
        if ext == e:
            return name
    raise ValueError(f"cannot tell the log format from extension {ext or '(none)'!r}; "
                     f"use .tlog, .bin, .ulg or .csv, or give the format")
