"""Fast columnar decoding of tlog and DataFlash logs, value for value pymavlink's.

* :func:`decode_tlog` -> :class:`TlogColumns` (MAVLink v1/v2 telemetry logs);
* :func:`decode_dataflash` -> :class:`DataFlashColumns` (ArduPilot binary DataFlash logs).

Records are located by numba scanners over memory-mapped windows of the file and
decoded with numpy structured dtypes built from pymavlink's own definitions
(:mod:`fprlog.io.fast.dtypes`). pymavlink stays the reference: the scanners
replay its resynchronisation rules so corrupt files give the same messages.
See ``docs/fast_decoding.md``.

The names below are imported from their submodule on first use (PEP 562), so reading
a tlog never imports the DataFlash decoder (and its ``numba.typed``) or the reverse.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from fprlog.io.fast.dataflash import DataFlashColumns, dataflash_text, decode_dataflash
    from fprlog.io.fast.mavlink import TlogColumns, decode_tlog, mavlink_text

__all__ = ["decode_tlog", "TlogColumns", "mavlink_text",
           "decode_dataflash", "DataFlashColumns", "dataflash_text"]

#: public name -> the submodule that defines it
_WHERE = {"decode_tlog": "mavlink", "TlogColumns": "mavlink", "mavlink_text": "mavlink",
          "decode_dataflash": "dataflash", "DataFlashColumns": "dataflash",
          "dataflash_text": "dataflash"}


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
