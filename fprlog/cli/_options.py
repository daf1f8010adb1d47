"""Option checks shared by the commands: a calibration's options (calibrate, batch) and
the output paths of every command that writes (checked before any work is done)."""

from __future__ import annotations

import os

import click

__all__ = ["parse_gps_offset", "check_method", "check_outputs", "parse_imu", "IMU", "IMU_HELP"]

#: the help of ``--imu`` wherever a calibration takes it
IMU_HELP = ("IMU instance: 'all' (every instance against the one flight, instance 0 the "
            "primary; a log with one IMU: that one) or N (that one only).")


class ImuType(click.ParamType):
    """``--imu``: ``all`` or an IMU instance number >= 0 (click reports anything else as
    ``Invalid value for '--imu'``)."""

    name = "all|N"

    def convert(self, value, param, ctx):
        t = str(value).strip().lower()
        if t == "all" or t.isdigit():
            return t
        self.fail(f"{value!r} is neither 'all' nor an IMU instance number (0, 1, ...)",
                  param, ctx)


#: the type of every ``--imu`` option
IMU = ImuType()


def parse_imu(text: str | int) -> tuple[int, bool]:
    """``--imu`` (as :data:`IMU` gives it): ``all`` -> (0, True): instance 0 the primary and
    every other one fitted against the same flight; ``N`` -> (N, False)."""
    t = str(text).strip().lower()
    return (0, True) if t == "all" else (int(t), False)


def check_outputs(*targets: tuple[str, str | os.PathLike | None],
                  folder: bool = False, parents: bool = False) -> None:
    """Raise a usage error (exit 2) naming the option and the path unless each output can
    be written (:func:`fprlog.atomic.write_problem`); ``None`` and ``-`` (stdout) paths
    are skipped.

    Parameters
    ----------
    *targets : (option, path)
        The option that names the output (e.g. ``--json``) and its path.
    folder : bool
        The paths name output folders (created if absent), not files.
    parents : bool
        With ``folder``: created with their missing parents.
    """
    from fprlog.atomic import write_problem

    for option, path in targets:
        if path is None or str(path) == "-":
            continue
        problem = write_problem(path, folder=folder, parents=parents)
        if problem is not None:
            raise click.UsageError(f"{option}: cannot write {str(path)!r}: {problem}")


def parse_gps_offset(text: str) -> float | None:
    """``--gps-time-offset``: ``auto`` (None: estimate it) or a fixed offset in seconds.

    Raises
    ------
    ValueError
        Naming the option and the bad value.
    """
    if text.strip().lower() == "auto":
        return None
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"--gps-time-offset: expected auto or seconds, got {text!r}") from None


def check_method(method: str | None) -> None:
    """``--method``: raise a usage error unless the optimizer is installed (None: the default)."""
    if method is None:
        return
    from fprlog.optimizers import available

    if method not in available():
        raise click.UsageError(f"--method: unknown optimizer {method!r}; installed: "
                               f"{', '.join(sorted(available()))}")
