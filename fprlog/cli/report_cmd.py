"""``fprlog report``: the post-flight report (HTML or Markdown) and the calibration parameter file."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from fprlog.cli._options import IMU, IMU_HELP, check_outputs, parse_imu
from fprlog.errors import FprlogError, LogFormatError

__all__ = ["report", "load_result", "write_text_atomic", "params_text"]

SCHEMA = "fprlog.calibration/1"


def load_result(path: Path) -> dict[str, Any]:
    """Load and check a ``fprlog.calibration/1`` JSON report.

    Raises
    ------
    LogFormatError
        Not JSON, or not that schema (exit code 2).
    """
    try:
        result = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise LogFormatError(f"cannot read: {getattr(exc, 'strerror', None) or exc}", path) from exc
    except json.JSONDecodeError as exc:
        raise LogFormatError(f"not a JSON file ({exc.msg} at line {exc.lineno})", path) from exc
    if not isinstance(result, dict) or result.get("schema") != SCHEMA:
        found = result.get("schema") if isinstance(result, dict) else type(result).__name__
        raise LogFormatError(f"not a fprlog calibration result (schema {found!r}, expected "
                             f"{SCHEMA!r})", path)
    if not isinstance(result.get("parameters"), dict):
        raise LogFormatError("calibration result has no 'parameters' table", path)
    return result


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` to a temp file beside ``path``, then move it into place."""
    from fprlog.report.params_export import write_params

    write_params(path, text)


def _calibrate(log: Path, *, quiet: bool = False, imu: str = "all"):
    """Run ``fprlog calibrate``'s default calibration on a log (progress on stderr) and
    return the :class:`fprlog.calibrate.Calibration` (its ``report`` is the JSON dict)."""
    from fprlog.calibrate import STAGES, CalibrationOptions, calibrate
    from fprlog.cli.progress import StageProgress

    n, every = parse_imu(imu)
    with StageProgress("fprlog report", STAGES, quiet=quiet) as progress:
        return calibrate(str(log), CalibrationOptions(imu=n, all_imus=every), progress=progress)


def _flight_info(result: dict[str, Any], flog) -> dict[str, Any]:
    import datetime as dt

    log = result.get("log") or {}
    start = flog.meta.get("start_wall_time")
    date = (dt.datetime.fromtimestamp(float(start), dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
            if start else None)
    method = result.get("method") or {}
    return {"path": log.get("path"), "sha256": log.get("sha256"), "date": date,
            "vehicle": log.get("vehicle") or flog.meta.get("vehicle_type"),
            "firmware": log.get("firmware") or flog.meta.get("firmware"),
            "method": method.get("name") if isinstance(method, dict) else method}


def params_text(result: dict[str, Any], flog, autopilot: str = "auto",
                imu: int | None = None) -> str:
    """The parameter-file text of a result for the log it came from (see params_export).

    ``imu`` None: the primary IMU (the top-level ``parameters``, with the airspeed and
    compass parameters) and then every further instance of the result's ``imus`` under its
    own names (INS_GYR2OFFS_*, CAL_GYRO1_*...); an instance the result has a block for:
    that one; another number: the top-level estimate written for that instance."""
    from fprlog.calibrate.histories import imu_instance
    from fprlog.errors import CalibrationExportError
    from fprlog.report.params_export import format_params, plan_export

    ap = (flog.meta.get("autopilot") or "") if autopilot == "auto" else autopilot
    if ap not in ("ardupilot", "px4"):
        raise FprlogError(f"the log does not say whether it is ArduPilot or PX4 (autopilot "
                          f"{ap or 'unknown'!r}): give --autopilot", flog.path)
    primary = imu_instance(result)
    further = {int(b["instance"]): b for b in result.get("imus") or []
               if not b.get("primary") and b.get("parameters")}
    info = _flight_info(result, flog)
    if imu is not None and imu in further:
        return format_params(plan_export(further[imu]["parameters"], flog.params, ap, imu),
                             info)
    instance = primary if imu is None else imu
    export = plan_export(result["parameters"], flog.params, ap, instance,
                         air_data=result.get("air_data"),
                         magnetometer=result.get("magnetometer"),
                         gps_lever=result.get("gps_lever"))
    text = format_params(export, info)
    for k, block in (further.items() if imu is None else ()):
        try:
            text += "#\n" + format_params(plan_export(block["parameters"], flog.params, ap, k),
                                          info)
        except CalibrationExportError as exc:
            text += f"#\n# IMU instance {k} ({block.get('source')}): nothing written: {exc}\n"
    return text


@click.command("report")
@click.argument("source", type=click.Path(dir_okay=False, path_type=Path))
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path),
              help="Report file ('-' for stdout). Default: SOURCE with .html (html) or stdout (md).")
@click.option("--format", "fmt", type=click.Choice(["html", "md"]), default="html",
              show_default=True, help="HTML with inline plots, or Markdown for a CI comment.")
@click.option("--log", "log_path", type=click.Path(dir_okay=False, path_type=Path),
              help="The flight log, when not at the path the result names.")
@click.option("--params-out", type=click.Path(dir_okay=False, path_type=Path),
              help="Also write the corrections as the autopilot's parameter file.")
@click.option("--autopilot", type=click.Choice(["auto", "ardupilot", "px4"]), default="auto",
              show_default=True, help="Parameter names for --params-out (auto: from the log).")
@click.option("--imu", default="all", show_default=True, type=IMU, metavar="all|N",
              help=IMU_HELP + " For a LOG: as fprlog calibrate; for --params-out: every "
              "instance the result has, or instance N.")
@click.option("--ukf/--no-ukf", "rerun_ukf", default=True, show_default=True,
              help="Re-run the UKF for its parameter histories (HTML, when the result has one).")
@click.option("--quiet", "-q", is_flag=True, help="No progress and no 'written to' lines.")
def report(source: Path, output: Path | None, fmt: str, log_path: Path | None,
           params_out: Path | None, autopilot: str, imu: str, rerun_ukf: bool,
           quiet: bool) -> int:
    """Write the post-flight report of SOURCE (a calibration RESULT.json, or a LOG to calibrate).

    Exit codes: 0 done; 1 internal error; 2 unreadable input or a parameter file
    that cannot be written; 3 the log cannot give a calibration.
    """
    from fprlog.io import read_log
    from fprlog.report.markdown import render_markdown

    if not source.is_file():
        raise LogFormatError("no such file", source)
    option = "-o"
    if output is None and fmt == "html":
        output, option = source.with_suffix(".html"), "-o (default: SOURCE with .html)"
    check_outputs((option, output), ("--params-out", params_out))
    run = None
    if source.suffix.lower() == ".json":
        result = load_result(source)
    else:
        run = _calibrate(source, quiet=quiet, imu=imu)
        result = run.report
        log_path = log_path or source
    log_file = log_path or Path((result.get("log") or {}).get("path") or "")
    need_log = fmt == "html" or params_out is not None
    flog = run.log if run is not None else None
    if need_log and flog is None:
        if not str(log_file) or not log_file.is_file():
            raise LogFormatError(f"the flight log {str(log_file) or '(none named)'} is not there: "
                                 "give it with --log", source)
        flog = read_log(log_file)
    # build everything first, then write: nothing half-written on error
    imu_n, every = parse_imu(imu)
    param_file = (params_text(result, flog, autopilot, None if every else imu_n)
                  if params_out is not None else None)
    if fmt == "md":
        text = render_markdown(result)
    else:
        from fprlog.calibrate.histories import build_histories, histories_of
        from fprlog.report.html import render_html

        if run is not None:
            hist = histories_of(run)
        else:
            hist = build_histories(result, flog, rerun_ukf=rerun_ukf)
        text = render_html(result, hist)
    files = [(p, t) for p, t in ((None if output is None or str(output) == "-" else output, text),
                                 (params_out, param_file)) if p is not None and t is not None]
    if files:
        from fprlog.atomic import atomic_write_many

        atomic_write_many([(Path(p), lambda fh, t=t: fh.write(t.encode("utf-8")))
                           for p, t in files])
    if output is None or str(output) == "-":
        click.echo(text, nl=False)
    elif not quiet:
        click.echo(f"report written to {output}", err=True)
    if param_file is not None and not quiet:
        click.echo(f"parameters written to {params_out}", err=True)
    return 0
