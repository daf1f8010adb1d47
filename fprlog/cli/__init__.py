"""The ``fprlog`` command line: click commands only; each parses, calls the library, prints.

Subcommands live one per module in this package and are imported only when
invoked (``LazyGroup``), so one command's import cost or failure never touches
another's. Errors from :mod:`fprlog.errors` become one line on stderr and the
documented exit code; nothing else reaches the user as a traceback unless
``FPRLOG_DEBUG=1`` is set.
"""

from __future__ import annotations

import importlib
import logging
import os
import sys

import click

from fprlog import __version__
from fprlog.errors import FprlogError

__all__ = ["main", "cli", "COMMANDS"]

#: command name -> (module in this package, attribute, one-line help)
COMMANDS: dict[str, tuple[str, str, str]] = {
    "inspect": ("inspect_cmd", "inspect", "Summarise a log: format, vehicle, streams, rates, repairs."),
    "simulate": ("simulate_cmd", "simulate", "Write a synthetic flight log with known sensor errors."),
    "plugins": ("plugins_cmd", "plugins", "List the optimizer plugins and any that failed to load."),
    "report": ("report_cmd", "report", "Post-flight report (HTML/Markdown) and autopilot parameter file."),
    "calibrate": ("calibrate_cmd", "calibrate", "Estimate IMU gains and biases from a flight log."),
    "bench": ("bench_cmd", "bench", "Rerun the source study's 260-scenario comparison with the Cramer-Rao bound."),
    "batch": ("batch_cmd", "batch", "Calibrate many logs (resumable; process pool or Dask) with a fleet summary."),
    "cache": ("cache_cmd", "cache", "Show or clear the folder of fprlog's compiled kernels."),
    "plan": ("plan_cmd", "plan", "Design a calibration flight and write it as a mission (.waypoints, .plan)."),
}


class LazyGroup(click.Group):
    """A click group whose subcommands are imported on first use."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in COMMANDS:
            return None
        module, attr, _ = COMMANDS[cmd_name]
        mod = importlib.import_module(f"{__name__}.{module}")
        return getattr(mod, attr)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        rows = [(name, COMMANDS[name][2]) for name in self.list_commands(ctx)]
        with formatter.section("Commands"):
            formatter.write_dl(rows)


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="fprlog")
@click.option("-v", "--verbose", count=True, help="More log messages on stderr (-vv for debug).")
def cli(verbose: int) -> None:
    """fprlog: in-flight IMU calibration from ArduPilot / PX4 logs."""
    level = logging.WARNING - 10 * min(verbose, 2)
    logging.basicConfig(level=level, format="fprlog: %(levelname)s: %(message)s", stream=sys.stderr)


#: click >= 8.2 raises this for a bare group (its message is the help); 8.1 exits 0 instead
_NO_ARGS_IS_HELP = getattr(click.exceptions, "NoArgsIsHelpError", ())


def _one_line(exc: click.ClickException) -> str:
    """A click error as one line (click's own form is a three-line usage block): its
    message, and where to read the syntax when the command line itself is not understood
    (an unknown option or command, a missing argument)."""
    text = " ".join(exc.format_message().split())
    ctx = getattr(exc, "ctx", None)
    if ctx is not None and (isinstance(exc, (click.NoSuchOption, click.MissingParameter))
                            or isinstance(ctx.command, click.Group)):
        text += f" (see {ctx.command_path} --help)"
    return text


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; return (and, as a console script, exit with) the exit code.

    Exit codes: 0 done; 1 internal error; 2 bad usage or unreadable input;
    3 calibration not possible from this log; 4 a ``--fail-on`` threshold exceeded;
    130 interrupted (Ctrl-C: the progress line is erased first, no partial file is left).
    """
    try:
        rv = cli.main(args=argv, prog_name="fprlog", standalone_mode=False)
        code = rv if isinstance(rv, int) else 0
    except click.exceptions.Exit as exc:
        code = exc.exit_code
    except _NO_ARGS_IS_HELP as exc:                       # bare `fprlog`: the help
        exc.show()
        code = 2
    except click.ClickException as exc:
        click.echo(f"fprlog: error: {_one_line(exc)}", err=True)
        code = 2 if isinstance(exc, click.UsageError) else exc.exit_code
    except click.Abort:
        click.echo("fprlog: aborted", err=True)
        code = 130
    except FprlogError as exc:
        click.echo(f"fprlog: error: {exc}", err=True)
        code = exc.exit_code
    except Exception as exc:  # noqa: BLE001 - last line of defence: no traceback for users
        if os.environ.get("FPRLOG_DEBUG"):
            raise
        click.echo(f"fprlog: internal error: {type(exc).__name__}: {exc} "
                   "(set FPRLOG_DEBUG=1 for the traceback)", err=True)
        code = 1
    if argv is None:
        sys.exit(code)
    return code
