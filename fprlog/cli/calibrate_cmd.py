"""``fprlog calibrate LOG``: estimate the IMU's gains and biases from a flight log.

Prints the parameter table (human units) on stdout and progress on stderr
(:mod:`fprlog.cli.progress`: live on a terminal, one line per stage otherwise,
nothing with ``--quiet``), writes the ``fprlog.calibration/1`` JSON atomically
with ``--json FILE`` (or ``--out DIR`` as ``<log stem>.calibration.json``), and
says where each file went.
Exit codes: 0 done; 2 bad usage or unreadable log; 3 the log cannot give a
calibration (one line says why and what would fix it); 4 a ``--fail-on`` check
failed (the report is still written).
"""

from __future__ import annotations

import time
from pathlib import Path

import click

from fprlog.cli._options import (IMU, IMU_HELP, check_method, check_outputs, parse_gps_offset,
                                 parse_imu)
from fprlog.cli.sections import SectionedCommand

__all__ = ["calibrate"]

#: ``--help``'s sections: what is read, how it is estimated, what it is set beside, what
#: is written
SECTIONS = (
    ("Input", ["imu", "segments", "segment_length", "gps_offset", "fault_detection"]),
    ("Estimation", ["method", "estimator", "params", "outputs", "earth_rotation", "bias_drift",
                    "seed"]),
    ("References", ["ukf", "rest", "rest_fit"]),
    ("Outputs", ["json_file", "out_dir", "html_file", "params_out", "fail_on", "quiet"]),
)


def _json_path(json_file: str | None, out_dir: str | None, log: str) -> Path | None:
    if json_file:
        return Path(json_file)
    if out_dir:
        return Path(out_dir) / f"{Path(log).stem}.calibration.json"
    return None


def _segments(text: str):
    from fprlog.segments import parse_segment_spec

    try:
        return parse_segment_spec(text)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--segments") from None


@click.command("calibrate", cls=SectionedCommand, sections=SECTIONS)
@click.argument("log", type=click.Path(dir_okay=False))
@click.option("--method", default=None, metavar="NAME",
              help="Optimizer (see `fprlog plugins`); default levenberg-marquardt.")
@click.option("--params", "params", default="all", show_default=True, metavar="LIST|preset",
              help="Parameters to estimate: all, biases, gyro, accel, gyro_bias, accel_bias, "
                   "or names (gyro_bias_x,...).")
@click.option("--outputs", default="auto", show_default=True, metavar="LIST|auto",
              help="Outputs to fit, comma-separated: position, velocity, attitude, airspeed, "
                   "flow_angles (the vanes).")
@click.option("--segments", "segments", default="auto", show_default=True,
              metavar="auto|T0:T1,...", help="Segments (s on the log's clock) or auto.")
@click.option("--segment-length", "segment_length", default=30.0, show_default=True,
              type=click.FloatRange(min=10.0), metavar="SECONDS",
              help="Target length of the automatic segments (each has its own initial "
                   "state).")
@click.option("--estimator", default="output-error", show_default=True,
              type=click.Choice(["output-error", "gls"]),
              help="output-error: residuals weighted as white; gls: generalised least squares "
                   "with the slow errors and the IMU noise in the residuals' covariance.")
@click.option("--imu", default="all", show_default=True, type=IMU, metavar="all|N",
              help=IMU_HELP)
@click.option("--ukf/--no-ukf", default=True, show_default=True,
              help="Run the UKF baseline.")
@click.option("--json", "json_file", default=None, metavar="FILE",
              help="Write the JSON report here.")
@click.option("--out", "out_dir", default=None, metavar="DIR",
              help="Write <log>.calibration.json into DIR.")
@click.option("--html", "html_file", default=None, metavar="FILE",
              help="Write the self-contained HTML post-flight report here.")
@click.option("--params-out", "params_out", default=None, metavar="FILE",
              help="Write the corrections as the autopilot's parameters (ArduPilot / PX4).")
@click.option("--fail-on", "fail_on", default=None, metavar="EXPR",
              help="Exit 4 when an estimate exceeds a limit, e.g. "
                   "'gyro_bias>0.5deg/s,accel_bias>0.2m/s^2'.")
@click.option("--gps-time-offset", "gps_offset", default="auto", show_default=True,
              metavar="auto|SECONDS", help="GPS time offset: estimate it, or fix it (s).")
@click.option("--seed", default=0, show_default=True, type=int,
              help="Seed of stochastic optimizers.")
@click.option("--fault-detection/--no-fault-detection", "fault_detection", default=True,
              show_default=True,
              help="Find GPS glitches and dropouts, attitude resets, IMU clipping and a dead "
                   "IMU, report them as 'fault:' warnings and keep them out of the fit.")
@click.option("--earth-rotation/--no-earth-rotation", "earth_rotation", default=True,
              show_default=True,
              help="Model the Earth's rotation (7.3e-5 rad/s, which every real gyro senses) "
                   "and the Coriolis acceleration; off only for logs from a generator "
                   "with a flat, non-rotating Earth.")
@click.option("--rest/--no-rest", "rest", default=True, show_default=True,
              help="Find the rest windows (vehicle still on the ground) and report their "
                   "gyro-bias reading as a reference beside the UKF and onboard ones.")
@click.option("--rest-fit/--no-rest-fit", "rest_fit", default=True, show_default=True,
              help="Add the rest windows to the estimate as zero-motion measurements of the "
                   "gyro biases.")
@click.option("--bias-drift", "bias_drift", is_flag=True,
              help="Estimate a linear gyro-bias drift from rest windows before and after the "
                   "flight (reported only where identifiable).")
@click.option("--quiet", "-q", is_flag=True, help="No progress and no table.")
def calibrate(log: str, method: str | None, params: str, outputs: str, segments: str, imu: str,
              ukf: bool, json_file: str | None, out_dir: str | None, html_file: str | None,
              params_out: str | None, fail_on: str | None, gps_offset: str, seed: int,
              fault_detection: bool, earth_rotation: bool, rest: bool, rest_fit: bool,
              bias_drift: bool, quiet: bool, segment_length: float = 30.0,
              estimator: str = "output-error") -> int:
    """Estimate the IMU's gains and biases of LOG by output-error flight path reconstruction."""
    from fprlog.calibrate import CalibrationOptions, calibrate as run, parse_outputs, parse_params
    from fprlog.report.json_report import write_report
    from fprlog.report.text import render_report
    from fprlog.thresholds import enforce_thresholds, parse_fail_on

    imu_n, all_imus = parse_imu(imu)
    try:
        opts = CalibrationOptions(method=method, params=parse_params(params),
                                  outputs=parse_outputs(outputs), segments=_segments(segments),
                                  imu=imu_n, all_imus=all_imus, ukf=ukf, seed=seed,
                                  gps_time_offset=parse_gps_offset(gps_offset),
                                  detect_faults=fault_detection,
                                  earth_rotation=earth_rotation, rest=rest,
                                  rest_fit=rest_fit, bias_drift=bias_drift,
                                  segment_length=segment_length, estimator=estimator)
        checks = parse_fail_on(fail_on) if fail_on is not None else None
    except ValueError as exc:
        raise click.UsageError(str(exc)) from None
    check_method(method)
    target = _json_path(json_file, out_dir, log)
    check_outputs(("--json" if json_file else "--out", target), ("--html", html_file),
                  ("--params-out", params_out))
    from fprlog.calibrate import STAGES
    from fprlog.cli.progress import StageProgress
    from fprlog.cli.report_cmd import write_text_atomic

    t0 = time.perf_counter()
    with StageProgress("fprlog calibrate", STAGES, quiet=quiet) as progress:
        result = run(log, opts, progress=progress)
        report = result.report
        t_out = time.perf_counter()
        if html_file or params_out:
            progress.detail("writing the HTML report and parameter file")
        extra = _extra_outputs(result, html_file, params_out)
        report["timing"]["outputs"] = round(time.perf_counter() - t_out, 4)
        report["timing"]["total"] = round(time.perf_counter() - t0, 4)
        written = []
        if target is not None:
            write_report(report, target)
            written.append(("result (JSON)", target))
        for what, path, text in extra:
            write_text_atomic(path, text)
            written.append((what, path))
    if not quiet:
        click.echo(render_report(report))
        click.echo("")
        for what, path in written:
            click.echo(f"{what} written to {path}")
        if html_file is None:
            click.echo("(--html FILE writes the post-flight report; --json FILE the result for "
                       "`fprlog report`)")
    if checks:
        enforce_thresholds(report["parameters"], checks, log)
    return 0


def _extra_outputs(result, html_file: str | None,
                   params_out: str | None) -> list[tuple[str, Path, str]]:
    """The HTML report and the autopilot parameter file of a calibration, built (not yet
    written): (what, path, text) of each."""
    from fprlog.cli.report_cmd import params_text

    out: list[tuple[str, Path]] = []
    if html_file:
        from fprlog.calibrate.histories import histories_of
        from fprlog.report.html import render_html

        histories = histories_of(result)
        out.append(("HTML report", Path(html_file), render_html(result.report, histories)))
    if params_out:
        out.append(("parameter file", Path(params_out), params_text(result.report, result.log)))
    return out
