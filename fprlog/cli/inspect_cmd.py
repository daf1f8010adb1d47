"""``fprlog inspect LOG [--json]``: what is in a log, before calibrating from it."""

from __future__ import annotations

import json
import pathlib
from typing import Any

import click

from fprlog.inspect import inspect_log

__all__ = ["inspect", "format_summary"]


def _f(x: Any, fmt: str = "{:.1f}") -> str:
    return "-" if x is None else fmt.format(x)


def _firmware(s: dict[str, Any]) -> str:
    if s.get("firmware"):
        return s["firmware"]
    fam = s.get("firmware_family")
    return f"{fam} (version not in the log)" if fam else "-"


def format_summary(s: dict[str, Any]) -> str:
    """The human-readable table for a summary from :func:`fprlog.inspect.summarize`.

    ``rate Hz`` is each stream's median sample rate, the rate ``fprlog calibrate``
    checks and reports (the JSON also has the mean, ``rate_hz``, which gaps lower).
    """
    lines = [
        f"log        {s['path']}",
        f"format     {s['format']}",
        f"vehicle    {s['vehicle_type']} ({s['vehicle_class']}), autopilot {s['autopilot'] or '-'}",
        f"firmware   {_firmware(s)}",
        f"duration   {_f(s['duration_s'])} s"
        + (f" (file spans {_f(s['file_span_s'])} s of receive time)" if s.get("file_span_s") else ""),
        "",
    ]
    # columns as wide as their longest entry: a source name is never cut
    wn = max([len("stream")] + [len(st["name"]) for st in s["streams"]])
    ws = max([len("source")] + [len(st["source"] or "") for st in s["streams"]])
    # the median rate: the one `fprlog calibrate` checks and integrates at
    lines.append(f"{'stream':<{wn}} {'source':<{ws}} {'count':>7} {'rate Hz':>8} "
                 f"{'max gap s':>9}  repairs")
    for st in s["streams"]:
        r = st["repairs"]
        fixes = []
        if r["duplicate_timestamps"]:
            fixes.append(f"{r['duplicate_timestamps']} dup")
        if r["backward_timestamps"]:
            fixes.append(f"{r['backward_timestamps']} back")
        if r["invalid_values"]:
            fixes.append(f"{r['invalid_values']} invalid")
        if r["corrupt_packets"]:
            fixes.append(f"{r['corrupt_packets']} corrupt")
        if r["gaps"]:
            fixes.append(f"{len(r['gaps'])} gaps")
        rate = st.get("median_rate_hz", st["rate_hz"])
        lines.append(f"{st['name']:<{wn}} {st['source'] or '':<{ws}} {st['count']:>7} "
                     f"{_f(rate, '{:.2f}'):>8} {_f(st['largest_gap_s'], '{:.2f}'):>9}  "
                     f"{', '.join(fixes) or '-'}")
    g = s["gps"]
    lines += ["", f"GPS        {g['receivers']} receiver(s), best fix {g['best_fix']}, "
                  f"3D fix in {100 * (g['fraction_3d_fix'] or 0):.0f} % of {g['samples']} samples, "
                  f"satellites max {_f(g['satellites_max'], '{:.0f}')}"]
    b = s["onboard_bias"]
    lines.append(f"onboard    {b['source']} ({b['cores']} core(s); {', '.join(b['axes']) or 'no axes'})"
                 if b else "onboard    no autopilot bias estimate in this log")
    r = s["repairs"]
    lines.append(f"repairs    {r['duplicate_timestamps']} duplicate and {r['backward_timestamps']} "
                 f"backward stamps dropped, {r['invalid_values']} invalid samples, "
                 f"{r['gaps']} gaps, {r['corrupt_packets']} corrupt packets")
    lines.append(f"params     {s['parameters']}")
    lines += [f"note       {n}" for n in s["notes"]]
    return "\n".join(lines)


@click.command("inspect")
@click.argument("log", type=click.Path(path_type=pathlib.Path))
@click.option("--json", "as_json", is_flag=True,
              help="Print the summary as one JSON object (schema fprlog.inspect/1).")
@click.option("--format", "fmt", default=None, metavar="NAME",
              help="Reader to use (tlog, dataflash, ulog, csv) instead of detecting it.")
def inspect(log: pathlib.Path, as_json: bool, fmt: str | None) -> None:
    """Summarise LOG: format, vehicle, firmware, streams with rates and gaps, GPS fix,
    onboard bias source, repairs and corrupt packets."""
    summary = inspect_log(log, format=fmt)
    if as_json:
        click.echo(json.dumps(summary, indent=2, allow_nan=False))
    else:
        click.echo(format_summary(summary))
