"""``fprlog batch PATHS... --out DIR``: calibrate many logs, resumably, locally or on Dask.

Writes into DIR: ``reports/<log>-<sha8>.calibration.json`` (and ``.html`` with
``--html``) per log, ``summary.csv`` (+ ``summary.parquet`` with pyarrow), the
fleet report ``fleet.md`` / ``fleet.html``, and the ``records/`` that make a rerun
skip the logs already done with the same options. Progress on stderr (tqdm),
the counts on stdout. A bad log is recorded (failed / skipped, with its reason)
and never stops the batch. Exit codes: 0 the batch ran to the end (whatever
the logs' statuses); 2 bad usage, no logs found, or Dask unavailable /
unreachable; 130 interrupted (rerun the same command to finish).
"""

from __future__ import annotations

import sys
from pathlib import Path

import click

from fprlog.cli._options import (IMU, IMU_HELP, check_method, check_outputs, parse_gps_offset,
                                 parse_imu)
from fprlog.cli.sections import SectionedCommand

__all__ = ["batch", "find_logs", "LOG_EXTENSIONS"]

#: ``--help``'s sections
SECTIONS = (
    ("Input", ["pattern"]),
    ("Workers", ["jobs", "scheduler", "use_dask"]),
    ("Estimation (as fprlog calibrate)", ["method", "params", "outputs", "imu", "ukf",
                                          "gps_offset", "seed", "max_segments",
                                          "robust_rounds", "fault_detection"]),
    ("Outputs", ["out_dir", "html", "quiet"]),
)

#: the extensions a folder is searched for when no --glob is given
LOG_EXTENSIONS = (".tlog", ".bin", ".log", ".ulg")


def find_logs(paths: tuple[str, ...], pattern: str | None, exclude: Path) -> list[Path]:
    """The log files named by PATHS: files as given, folders searched recursively.

    A folder yields the files matching ``pattern`` (a glob relative to it, e.g.
    ``**/*.bin``), or by default the files with a :data:`LOG_EXTENSIONS` extension;
    anything under ``exclude`` (the output folder) is left out. Order: as given,
    each folder's files sorted; a file named twice is kept once.
    """
    found: list[Path] = []
    ex = exclude.resolve()
    for p in map(Path, paths):
        if p.is_dir():
            cands = p.glob(pattern) if pattern else (
                f for f in p.rglob("*") if f.suffix.lower() in LOG_EXTENSIONS)
            found += sorted(f for f in cands if f.is_file() and ex not in f.resolve().parents)
        elif p.exists():
            found.append(p)
        else:
            raise click.BadParameter(f"{p}: no such file or folder", param_hint="PATHS")
    seen: set[Path] = set()
    return [f for f in found if not (f.resolve() in seen or seen.add(f.resolve()))]


def _settings(method, params, outputs, imu, ukf, gps_offset, seed, max_segments,
              robust_rounds, fault_detection=True) -> dict:
    from fprlog.batch.adapter import calibration_options
    from fprlog.calibrate import parse_outputs, parse_params

    try:
        imu_n, every = parse_imu(imu)
        out = {"method": method, "params": list(parse_params(params)), "imu": imu_n,
               "all_imus": every, "ukf": ukf,
               "seed": seed, "robust_rounds": robust_rounds, "max_segments": max_segments,
               "detect_faults": fault_detection}
        outs = parse_outputs(outputs)
        out["outputs"] = outs if outs == "auto" else list(outs)
        offset = parse_gps_offset(gps_offset)
        if offset is not None:
            out["gps_time_offset"] = offset
        calibration_options(out)
    except ValueError as exc:
        raise click.UsageError(str(exc)) from None
    check_method(method)
    return out


class _Progress:
    """tqdm over the logs with the running counts on a terminal; off a terminal one plain
    line per log done (as :mod:`fprlog.cli.progress` does for stages); nothing when quiet."""

    def __init__(self, total: int, enabled: bool) -> None:
        from tqdm import tqdm

        self.total, self.done = total, 0
        self.lines = enabled and not sys.stderr.isatty()
        self.bar = tqdm(total=total, desc="batch", unit="log", file=sys.stderr,
                        disable=not enabled or self.lines, dynamic_ncols=True)
        self.counts = {"ok": 0, "failed": 0, "skipped": 0, "reused": 0}

    def __call__(self, record) -> None:
        self.counts[record.get("status", "failed")] += 1
        self.counts["reused"] += bool(record.get("reused"))
        self.done += 1
        if self.lines:
            name = record.get("log") or record.get("path") or ""
            sys.stderr.write(f"fprlog batch: [{self.done}/{self.total}] "
                             f"{record.get('status', 'failed')} {name}\n")
            sys.stderr.flush()
            return
        self.bar.set_postfix(self.counts, refresh=False)
        self.bar.update(1)

    def close(self) -> None:
        self.bar.close()


@click.command("batch", cls=SectionedCommand, sections=SECTIONS)
@click.argument("paths", nargs=-1, required=True, metavar="PATHS...|DIR")
@click.option("--glob", "pattern", default=None, metavar="PATTERN",
              help="Files to take from each folder, e.g. '**/*.bin' [default: every .tlog, "
                   ".bin, .log, .ulg, recursively].")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False),
              help="Output folder (created; a rerun into it resumes).")
@click.option("--jobs", "-j", default=1, show_default=True, type=click.IntRange(min=1),
              help="Worker processes (local pool, or LocalCluster with --dask).")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Run on this Dask scheduler (tcp://host:8786); needs the dask extra.")
@click.option("--dask", "use_dask", is_flag=True,
              help="Run on a Dask LocalCluster of --jobs workers; needs the dask extra.")
@click.option("--method", default=None, metavar="NAME",
              help="Optimizer (see `fprlog plugins`); default levenberg-marquardt.")
@click.option("--params", "params", default="all", show_default=True, metavar="LIST|preset",
              help="Parameters to estimate (as fprlog calibrate).")
@click.option("--outputs", default="auto", show_default=True, metavar="LIST|auto",
              help="Outputs to fit, comma-separated: position, velocity, attitude, airspeed, "
                   "flow_angles.")
@click.option("--imu", default="all", show_default=True, type=IMU, metavar="all|N",
              help=IMU_HELP)
@click.option("--ukf/--no-ukf", default=True, show_default=True, help="Run the UKF baseline.")
@click.option("--gps-time-offset", "gps_offset", default="auto", show_default=True,
              metavar="auto|SECONDS", help="GPS time offset: estimate it, or fix it (s).")
@click.option("--seed", default=0, show_default=True, type=int,
              help="Seed of stochastic optimizers.")
@click.option("--max-segments", default=None, type=click.IntRange(min=1),
              help="Use at most this many segments per log (the best-scored) "
                   "[default: every usable segment].")
@click.option("--robust-rounds", default=1, show_default=True, type=click.IntRange(min=0),
              help="Huber reweighting rounds after the first fit.")
@click.option("--fault-detection/--no-fault-detection", "fault_detection", default=True,
              show_default=True, help="Find GPS glitches, attitude resets and IMU faults before "
                                      "fitting (as in `fprlog calibrate`).")
@click.option("--html", is_flag=True, help="Also write each log's HTML report.")
@click.option("--quiet", "-q", is_flag=True, help="No progress bar.")
def batch(paths, pattern, out_dir, jobs, scheduler, use_dask, method, params, outputs, imu, ukf,
          gps_offset, seed, max_segments, robust_rounds, fault_detection, html, quiet) -> int:
    """Calibrate every log in PATHS (files, or folders searched for logs) into --out DIR.

    A rerun with the same options skips the logs already done (same content
    hash), so an interrupted batch is finished by running it again.
    """
    from fprlog.batch import run_batch

    out = Path(out_dir)
    check_outputs(("--out", out), folder=True)
    settings = _settings(method, params, outputs, imu, ukf, gps_offset, seed, max_segments,
                         robust_rounds, fault_detection)
    logs = find_logs(paths, pattern, out)
    if not logs:
        raise click.UsageError(f"no logs found in {', '.join(paths)}"
                               + (f" matching {pattern!r}" if pattern else ""))
    executor = "dask" if (use_dask or scheduler) else "auto"
    progress = _Progress(len(logs), not quiet)
    try:
        result = run_batch(logs, out, settings, jobs=jobs, executor=executor,
                           scheduler=scheduler, html=html, progress=progress)
    except KeyboardInterrupt:
        progress.close()  # before the message, so the bar does not overwrite it
        click.echo(f"fprlog: interrupted; finished logs are kept in {out}: run the same "
                   "command again to do the rest", err=True)
        raise
    finally:
        progress.close()
    c = result.counts
    click.echo(f"{len(logs)} logs: {c['ok']} ok, {c['failed']} failed, {c['skipped']} skipped "
               f"({result.ran} run, {result.reused} reused) in {result.elapsed_s:.1f} s")
    for name, path in result.files.items():
        click.echo(f"{name}: {path}")
    return 0
