"""Option checks shared by the commands that run a calibration (calibrate, batch)."""

from __future__ import annotations

import click

__all__ = ["parse_gps_offset", "check_method"]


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
