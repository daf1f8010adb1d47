"""The errors fprlog raises, in one place.

Every error a user can cause carries a one-line message naming the file (where
there is one) and the problem; the CLI maps each class to an exit code.

Exit codes (see ``EXIT_CODES``): 0 done; 1 internal error; 2 bad usage or
unreadable input; 3 calibration not possible from this log; 4 a ``--fail-on``
threshold was exceeded.
"""

from __future__ import annotations

__all__ = [
    "FprlogError",
    "LogFormatError",
    "MissingStreamError",
    "InsufficientDataError",
    "PluginError",
    "ThresholdExceededError",
    "FastPathUnsupported",
    "CalibrationExportError",
    "ExecutorError",
    "UnsupportedOutputError",
    "exit_code_for",
]


class FprlogError(Exception):
    """Base class of every error fprlog raises on purpose.

    Parameters
    ----------
    message : str
        One line saying what is wrong.
    path : str or os.PathLike, optional
        The file concerned; it is put at the front of the message.
    """

    exit_code = 1

    def __init__(self, message: str, path: object | None = None) -> None:
        self.path = None if path is None else str(path)
        self.reason = message
        super().__init__(f"{self.path}: {message}" if self.path else message)


class LogFormatError(FprlogError):
    """The input cannot be read: not a log, or corrupt beyond recovery."""

    exit_code = 2


class MissingStreamError(FprlogError):
    """A stream the task needs (GPS, IMU, attitude...) is absent; the message names it."""

    exit_code = 3


class InsufficientDataError(FprlogError):
    """The log is readable but cannot give a calibration: too short, too slow, no excitation.

    The message says what was found and what would be needed.
    """

    exit_code = 3


class PluginError(FprlogError):
    """A plugin failed to load or broke the contract.

    Parameters
    ----------
    message : str
        The reason.
    distribution : str
        The distribution (package) that provides the entry point.
    entry_point : str
        The entry point, as ``name = module:attr``.
    group : str
        The entry-point group.
    """

    exit_code = 2

    def __init__(self, message: str, *, distribution: str = "?", entry_point: str = "?",
                 group: str = "") -> None:
        self.distribution = distribution
        self.entry_point = entry_point
        self.group = group
        where = f"plugin {entry_point!r} from distribution {distribution!r}"
        if group:
            where += f" (group {group})"
        super().__init__(f"{where}: {message}")


class ThresholdExceededError(FprlogError):
    """A ``--fail-on`` check failed; the message lists the parameters beyond their limit."""

    exit_code = 4


class FastPathUnsupported(FprlogError):
    """The fast columnar decoder (:mod:`fprlog.io.fast`) does not handle this file; the
    readers catch it and decode the file with pymavlink instead. The message says why."""

    exit_code = 1


class CalibrationExportError(FprlogError):
    """A calibration cannot be written as the autopilot's parameters (unknown autopilot or
    IMU instance, a custom board rotation, nothing identifiable); the message says why."""

    exit_code = 2


class ExecutorError(FprlogError):
    """A batch cannot start its workers: dask.distributed not installed, or the Dask
    scheduler cannot be reached; the message says which."""

    exit_code = 2


class UnsupportedOutputError(FprlogError):
    """A simulated flight cannot be written in the asked log format: the format has no
    message for one of its sensors (e.g. flow-angle vanes in an ArduPilot log); the
    message names the format and the sensor."""

    exit_code = 2


def exit_code_for(exc: BaseException) -> int:
    """Return the CLI exit code for an exception (1 for anything not an FprlogError)."""
    return exc.exit_code if isinstance(exc, FprlogError) else 1
