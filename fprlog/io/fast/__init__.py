"""Fast columnar decoding of tlog and DataFlash logs, value for value pymavlink's.

* :func:`decode_tlog` -> :class:`TlogColumns` (MAVLink v1/v2 telemetry logs);
* :func:`decode_dataflash` -> :class:`DataFlashColumns` (ArduPilot binary DataFlash logs).

Records are located by numba scanners over memory-mapped windows of the file and
decoded with numpy structured dtypes built from pymavlink's own definitions
(:mod:`fprlog.io.fast.dtypes`). pymavlink stays the reference: the scanners
replay its resynchronisation rules so corrupt files give the same messages.
See ``docs/fast_decoding.md``.
"""

from fprlog.io.fast.dataflash import DataFlashColumns, dataflash_text, decode_dataflash
from fprlog.io.fast.mavlink import TlogColumns, decode_tlog, mavlink_text

__all__ = ["decode_tlog", "TlogColumns", "mavlink_text",
           "decode_dataflash", "DataFlashColumns", "dataflash_text"]
