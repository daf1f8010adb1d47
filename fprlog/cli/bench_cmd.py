"""``fprlog bench``: the source study's comparison with the Cramér-Rao bound.

Exit codes: 0 every check met; 2 bad usage or an output folder that cannot be written;
4 a check not met (study.md, section Checks, says which), as ``--fail-on`` in
``fprlog calibrate``.
"""

from __future__ import annotations

import os
import time

import click

from fprlog.bench.machine import machine_line
from fprlog.cli._options import check_outputs

__all__ = ["bench"]

QUICK_SETS = (2, 4, 5)
QUICK_NOISE = (0.0, 1.0)


def _split(values: tuple[str, ...]) -> list[str]:
    return [v for item in values for v in item.replace(",", " ").split()]


def _seconds(s: float) -> str:
    """CPU or wall seconds, readable from milliseconds (a --quick scenario) to minutes."""
    return f"{s * 1000:.0f} ms" if s < 0.1 else f"{s:.1f} s"


def _numbers(values: tuple[str, ...], kind, what: str) -> list:
    try:
        return [kind(v) for v in _split(values)]
    except ValueError as exc:
        raise click.BadParameter(f"{what}: {exc}") from None


@click.command("bench")
@click.option("--algorithms", "-a", multiple=True,
              help="Optimizers to compare (space/comma separated or repeated; default all "
                   "installed, the study's 13 first, plugins after). NAME/prewhitened runs "
                   "NAME on the prewhitened objective (sets 3-5).")
@click.option("--objective", type=click.Choice(["output-error", "prewhitened"]),
              default="output-error", show_default=True,
              help="Objective of the algorithms named without /objective: the study's output "
                   "error, or its prewhitened (generalised least squares) form, which needs "
                   "attitude outputs (test sets 3-5).")
@click.option("--sets", multiple=True,
              help="Test sets 1-5, e.g. 4,5 or repeated (default all; --quick: 2,4,5).")
@click.option("--noise", multiple=True,
              help="Noise multiples of sigma, e.g. 0,1 (default 0,1,2,4; --quick: 0,1).")
@click.option("--realizations", type=click.IntRange(min=1), default=None,
              help="Realizations per scenario (default 50, 1 for multi-objective methods).")
@click.option("--jobs", "-j", type=click.IntRange(min=1), default=1, show_default=True,
              help="Worker processes.")
@click.option("--quick", is_flag=True,
              help="Small budgets and 2 realizations, sets 2,4,5, noise 0,1: a check of the "
                   "machinery (the bound checks are not made); under a minute once the "
                   "kernels are compiled, which a first run does (minutes).")
@click.option("--seed", type=int, default=2007, show_default=True, help="Seeds every draw.")
@click.option("--no-plots", is_flag=True, help="Skip the figures (no matplotlib needed).")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False),
              help="Directory for study.csv, study.md and fig_*.png.")
def bench(algorithms, objective, sets, noise, realizations, jobs, quick, seed, no_plots,
          out_dir) -> int:
    """Rerun the source study: algorithms x test sets x noise, indices I1-I4,% and the bound.

    Writes OUT/study.csv (one row per algorithm x set x noise), OUT/study.md (the
    study's table layout, its published I2 / I3 / I4,% beside fprlog's, the
    Cramér-Rao bound) and OUT/fig_<algorithm>.png.
    """
    from fprlog.bench.report import checks, write_all
    from fprlog.bench.runner import STUDY_ORDER, run_study, scenarios, split_name
    from fprlog.optimizers import available

    installed = available()
    algs = _split(algorithms) or ([a for a in STUDY_ORDER if a in installed]
                                  + [a for a in installed if a not in STUDY_ORDER])
    try:
        unknown = [a for a in algs if split_name(a, objective)[0] not in installed]
    except ValueError as exc:
        raise click.UsageError(str(exc)) from None
    if unknown:
        raise click.UsageError(f"unknown algorithm(s) {', '.join(unknown)}; installed: "
                               f"{', '.join(installed)}")
    set_list = _numbers(sets, int, "--sets") or list(QUICK_SETS if quick else (1, 2, 3, 4, 5))
    bad = [s for s in set_list if s not in (1, 2, 3, 4, 5)]
    if bad:
        raise click.UsageError(f"--sets must be among 1-5, got {bad}")
    noise_list = _numbers(noise, float, "--noise") or list(QUICK_NOISE if quick
                                                           else (0.0, 1.0, 2.0, 4.0))
    if any(n < 0 for n in noise_list):
        raise click.UsageError("--noise multiples must be >= 0")
    try:
        plan = scenarios(algs, set_list, noise_list, realizations, quick=quick, seed=seed,
                         objective=objective)
    except ValueError as exc:
        raise click.UsageError(str(exc)) from None
    check_outputs(("--out", out_dir), folder=True, parents=True)
    from fprlog.bench.runner import load_kernels
    from fprlog.threads import single_threaded

    started = machine_line()
    t0 = time.perf_counter()
    click.echo("loading the model kernels (a first run after installing compiles them: "
               "minutes)", err=True)
    with single_threaded():
        load_kernels()
    kernels_s = time.perf_counter() - t0
    done = [0]

    def progress(row):
        done[0] += 1
        click.echo(f"[{done[0]}/{len(plan)}] {row['algorithm']} set {row['set']} noise "
                   f"{row['noise']:g}: I4,% {row['I4_pct']:.3g} (bound {row['crlb_I4_pct']:.3g}) "
                   f"in {_seconds(row['seconds'])} CPU", err=True)

    rows = run_study(plan, jobs=jobs, on_row=progress)
    wall = time.perf_counter() - t0
    cpu = sum(r["seconds"] for r in rows)
    timing = (f"wall time {wall:.0f} s: {kernels_s:.0f} s loading (or compiling) the model "
              f"kernels, then the scenarios' {_seconds(cpu)} CPU")
    header = (f"Run: {len(plan)} scenarios ({len(algs)} algorithms x {len(set_list)} sets x "
              f"{len(noise_list)} noise levels){' --quick' if quick else ''}, seed {seed}, "
              f"{jobs} job(s); {timing}.  \nStarted {started}.  \n"
              f"Finished with load average "
              f"{', '.join(f'{v:.1f}' for v in os.getloadavg())}.")
    paths = write_all(rows, out_dir, header, plots=not no_plots, bound_checks=not quick)
    failed = [c for c in checks(rows, bound_checks=not quick) if c["pass"] is False]
    n_plots = len(paths["plots"])
    click.echo(f"{len(rows)} scenarios, {timing}; {time.perf_counter() - t0:.0f} s in all "
               f"with the report -> {paths['csv']}, {paths['markdown']}, {n_plots} plot(s)")
    if failed:
        click.echo(f"{len(failed)} check(s) not met (see {paths['markdown']}, section Checks): "
                   "exit code 4")
        return 4
    return 0
