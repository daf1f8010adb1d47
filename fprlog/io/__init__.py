"""Log readers: one module per format, chosen by content through the reader registry.

``read_log(path)`` reads any supported log into a :class:`~fprlog.flightlog.FlightLog`;
``available_readers()`` lists the readers found through the ``fprlog.readers``
entry points.
"""

from fprlog.io.registry import Reader, available_readers, read_log, reader_errors

__all__ = ["read_log", "available_readers", "reader_errors", "Reader"]
