"""``fprlog inspect LOG [--json]``: what is in a log, before calibrating from it."""

from __future__ import annotations

import json
import pathlib
import re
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


#: a per-axis calibration parameter: ArduPilot COMPASS_OFS2_X, PX4 CAL_MAG1_XOFF
_AXIS_PARAM = (re.compile(r"^COMPASS_([A-Z]+?)\d?_([XYZ])$"),
               re.compile(r"^CAL_MAG\d_([XYZ])(OFF|SCALE|ODIAG|COMP)$"))
_PREFIX = re.compile(r"^(COMPASS_|CAL_MAG\d_)")


def calibration_text(cal: dict[str, Any]) -> str:
    """The calibration in effect in one line: per-axis parameters grouped (``OFS -97.8 118.1
    213.2``), the others by name (``MOTCT 0``); ``none logged`` when empty."""
    groups: dict[str, dict[str, Any]] = {}
    single = []
    for k, v in cal.items():
        m = _AXIS_PARAM[0].match(k)
        g, a = (m.group(1), m.group(2)) if m else (None, None)
        if m is None and (m := _AXIS_PARAM[1].match(k)):
            g, a = m.group(2), m.group(1)
        if g is None:
            single.append(f"{_PREFIX.sub('', k)} {_f(v, '{:g}')}")
        else:
            groups.setdefault(g, {})[a] = v
    parts = [f"{g} " + " ".join(_f(ax.get(a), "{:.4g}") for a in "XYZ") for g, ax in groups.items()]
    return ", ".join(parts + single) or "none logged"


def _mag_lines(s: dict[str, Any]) -> list[str]:
    out = [] if s.get("mag") else ["compass    no magnetometer stream in this log"]
    for m in s.get("mag", []):
        dropped = [f"{m[k]} {k.replace('_', ' ')}" for k in ("saturated", "spikes", "not_sent",
                                                             "unhealthy") if m.get(k)]
        state = ("correction undone" if m["undone"] else "raw as logged")
        out.append(f"compass    {m['name']} {m['source']} ({m['logged_units']}): "
                   f"{_f(m['median_rate_hz'], '{:.2f}')} Hz, {m['gaps']} gaps, |B| median "
                   f"{_f(m['field_median_mgauss'], '{:.0f}')} mGauss, "
                   f"{', '.join(dropped) + ' dropped' if dropped else 'nothing dropped'}; {state}")
        out.append(f"             in effect: {calibration_text(m['calibration_in_effect'])}")
    load = s.get("motor_load")
    out.append(f"motor load {load['source']} ({', '.join(load['columns'])})" if load
               else "motor load none in this log")
    return out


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
    lines += _mag_lines(s)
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
    onboard bias source, compasses (rate, gaps, saturation, the calibration in effect),
    repairs and corrupt packets."""
    summary = inspect_log(log, format=fmt)
    if as_json:
        click.echo(json.dumps(summary, indent=2, allow_nan=False))
    else:
        click.echo(format_summary(summary))
