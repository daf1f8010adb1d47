"""The terminal report of ``fprlog calibrate``: one table row per parameter.

Lays out the display rows of :mod:`fprlog.report.rows` as plain text (units for people,
:mod:`fprlog.report.units`: gyro biases in deg/s, accelerometer biases in mg, gains as
the error ``gain - 1`` in %; the JSON report stays SI). Columns: estimate, 1-sigma,
identifiable, the UKF's value and its 1-sigma (``UKF sigma``), the onboard estimator's
value, the Cramer-Rao bound under the full error model (``CRLB``) and the efficiency
crlb / 1-sigma (``eff.``), and, where the log has rest windows, their reading (``rest``).
A sensor parameter the flight cannot determine shows ``held`` (it stays at its nominal
value) and ``no``, with the reason once, below the table (not again among the warnings).
Fit RMSEs are in the table's units (attitude in deg). docs/reading-the-table.md explains
every column.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from fprlog.report.magnetometer import render_compass
from fprlog.report.rows.imus import imu_columns, imu_rows
from fprlog.report.rows.air_data import airspeed_scale_error, pressure_scale_sigmas, wind_speed
from fprlog.report.rows.gps_lever import gps_lever_info, gps_lever_rows
from fprlog.report.rows.imu_noise import imu_noise_lines
from fprlog.report.rows.parameters import (fit_in_display_units, not_identifiable_notes,
                                           parameter_rows, rest_lines, split_warnings)
from fprlog.report.rows.summary import verdict
from fprlog.report.units import UNITS_LEGEND, pm

__all__ = ["render_table", "render_report", "render_rest", "render_air_data", "render_imus",
           "render_gps_lever"]


def _cell(v: float | None, width: int = 9) -> str:
    if v is None or not math.isfinite(v):
        return "-".rjust(width)
    return f"{v:{width}.4f}" if abs(v) < 1000 else f"{v:{width}.1f}"


def _bound_cells(r: Mapping[str, Any]) -> str:
    """The Cramer-Rao bound (display unit) and the efficiency crlb / sigma of a row."""
    eff = r.get("efficiency_shown")
    return f"{_cell(r.get('crlb_shown'))} " + ("-".rjust(5) if eff is None else f"{eff:5.2f}")


def render_table(report: Mapping[str, Any]) -> str:
    """The parameter table of a ``fprlog.calibration/1`` report, as text."""
    rows = parameter_rows(report, names=list(report.get("parameters") or {}))
    rest = bool(((report.get("references") or {}).get("rest") or {}).get("parameters"))
    head = (f"{'parameter':<16} {'unit':<6} {'estimate':>9} {'1-sigma':>9} {'ident.':>6} "
            f"{'UKF':>9} {'UKF sigma':>9} {'onboard':>9} {'CRLB':>9} {'eff.':>5}"
            + (f" {'rest':>9}" if rest else ""))
    lines = [head, "-" * len(head)]
    for r in rows:
        est = "held".rjust(9) if r["held"] else _cell(r["shown"])
        ident = "yes" if r["identifiable"] == "yes" else "no"
        rv = f" {_cell(r['rest_shown'])}" if rest else ""
        lines.append(f"{r['name']:<16} {r['unit']:<6} {est} {_cell(r['sigma_shown'])} "
                     f"{ident:>6} {_cell(r['ukf_shown'])} {_cell(r['ukf_sigma_shown'])} "
                     f"{_cell(r['onboard_shown'])} {_bound_cells(r)}{rv}")
    return "\n".join(lines)


def render_rest(result: Mapping[str, Any]) -> list[str]:
    """The lines under the table about the rest windows (none without a rest window)."""
    lines = rest_lines(result)
    return ["", lines[0], *(f"  {ln}" for ln in lines[1:])] if lines else []


def render_imu_noise(result: Mapping[str, Any]) -> list[str]:
    """The lines about the IMU noise measured at rest (none without a measurement)."""
    lines = imu_noise_lines(result)
    return ["", lines[0], *(f"  {ln}" for ln in lines[1:])] if lines else []


def render_air_data(block: Mapping[str, Any] | None) -> list[str]:
    """The air-data lines under the table: airspeed sensor, ratio parameter, wind, vanes
    (none without an ``air_data`` block); angles in deg, the scale error in %."""
    if not block:
        return []
    out = ["", "air data:"]
    asp = block.get("airspeed") or {}
    if asp.get("pressure_scale"):
        with_density, fit, rel = pressure_scale_sigmas(asp)
        ps = {**asp["pressure_scale"], "sigma": with_density}
        sc = airspeed_scale_error(asp)
        dens = asp.get("density") or {}
        reads = "" if sc is None else (
            f"reads {pm({**sc['entry'], 'value': abs(sc['value']), 'sigma': sc['sigma']}, digits=3)}"
            f" % {sc['reads']}, ")
        out.append(f"  airspeed sensor ({asp.get('source')}, {asp.get('kind')}): {reads}"
                   f"pressure scale {pm(ps)}")
        if rel is not None:
            alone = "" if fit is None else (
                f"; from the fit alone +-{fit:.2g}" if sc is None or sc["sigma_fit"] is None
                else f"; from the fit alone +-{sc['sigma_fit']:.2g} % (pressure scale "
                     f"+-{fit:.2g})")
            out.append(f"    1-sigma with the air density's +-{100 * rel:.1f} % "
                       f"({dens.get('source')}){alone}")
        off = asp.get("offset_pa") or asp.get("offset_ias2")
        if off:
            out.append(f"  zero offset: {pm(off, digits=3)} {off.get('unit')}")
        r = asp.get("ratio")
        if r:
            old = r.get("logged")
            new = r.get("estimate")
            line = (f"  {r['parameter']}: logged {old:.4g} -> " if old is not None
                    else f"  {r['parameter']}: -> ")
            line += ("held (" + str(r.get("reason")) + ")" if new is None else
                     f"{new:.4g} +- {r['sigma_with_density']:.2g} (with the density's error)")
            if r.get("onboard"):
                line += f"; autopilot's own estimate {r['onboard']['value']:.4g}"
            out.append(line)
        base = asp.get("baseline")
        if base:
            bsig = base.get("pressure_scale_sigma_with_density")
            out.append(f"  baseline ({base['method']}): pressure scale "
                       f"{base['pressure_scale']:.4g} +- "
                       + (f"{bsig:.2g} (with the density's error; statistical only "
                          f"+-{base['pressure_scale_sigma']:.2g})" if bsig is not None else
                          f"{base['pressure_scale_sigma']:.2g} (statistical only)")
                       + ", wind "
                       f"{base['wind_n']:.2f}, {base['wind_e']:.2f} m/s "
                       f"({base['heading_change_deg']:.0f} deg of turns)")
    elif asp:
        out.append(f"  airspeed ({asp.get('source')}, {asp.get('kind')}): {asp.get('note', '')}")
    wind = block.get("wind")
    if wind:
        ws = wind_speed(wind)
        line = (f"  wind: north {pm(wind.get('wind_n'), digits=3)} m/s, east "
                f"{pm(wind.get('wind_e'), digits=3)} m/s ("
                + ("" if ws is None else ws["text"] + ", ") + f"{wind.get('mode')})")
        if wind.get("wind_n_rate"):
            line += (f"; drift north {pm(wind['wind_n_rate'], 60.0, 0.0, 2)}, east "
                     f"{pm(wind['wind_e_rate'], 60.0, 0.0, 2)} m/s per minute")
        if wind.get("onboard"):
            o = wind["onboard"]
            line += f"; autopilot {o['wind_n']:.2f}, {o['wind_e']:.2f} m/s"
        out.append(line)
    for ch, v in (block.get("flow_angles") or {}).items():
        out.append(f"  {ch} vane: gain error {pm(v.get('gain'), 100.0, 1.0, 3)} %, bias "
                   f"{pm(v.get('bias'), 180.0 / math.pi, 0.0, 3)} deg")
    return out


def render_gps_lever(report: Mapping[str, Any]) -> list[str]:
    """The GPS antenna lines: configured beside estimated, per body axis (cm)."""
    rows = gps_lever_rows(report)
    if not rows:
        return []
    out = ["", "GPS antenna relative to the IMU (body axes, cm):"]
    out += [f"  {line}" for line in gps_lever_info(report)]
    for r in rows:
        est = (f"{r['value']} +- {r['sigma']}" if r["identifiable"] == "yes"
               else f"held: {r['note']}")
        out.append(f"  {r['name']}: configured {r['configured']}, estimate {est}")
    return out


def render_imus(report: Mapping[str, Any]) -> list[str]:
    """Every IMU instance side by side, a column per IMU and one per difference to the
    primary (``!`` beyond 3 sigma); none with a single IMU."""
    cols, rows = imu_columns(report), imu_rows(report)
    if len(cols) < 2:
        return []
    prim = next((c for c in cols if c["primary"]), cols[0])
    further = [c for c in cols if not c["primary"]]
    w = max(20, *(len(c["label"]) for c in cols))
    head = (f"{'parameter':<16} {'unit':<6} " + " ".join(f"{c['label']:>{w}}" for c in cols)
            + "".join(f" {'IMU %s - IMU %s' % (c['instance'], prim['instance']):>20} {'z':>7}"
                      for c in further))
    out = ["", "IMUs side by side (the difference's 1-sigma is correlated through the common "
               "flight):", head, "-" * len(head)]
    for r in rows:
        line = f"{r['name']:<16} {r['unit']:<6} " + " ".join(
            f"{_ascii(c):>{w}}" for c in r["cells"])
        for d in r["diffs"]:
            z = "- " if d["z"] is None else f"{d['z']:.1f}" + ("!" if abs(d["z"]) > 3 else " ")
            line += f" {_ascii(d['text']):>20} {z:>7}"
        out.append(line)
    out += [f"  IMU {c['instance']} not calibrated: {c['skipped']}" for c in further
            if c["skipped"]]
    return out


def _ascii(text: str) -> str:
    """A display cell for the terminal: ``+-`` for ``±``, ``-`` for the en dash."""
    return text.replace("±", "+-").replace("–", "-")


def _rate(hz: Any) -> str:
    hz = float(hz or 0.0)
    return f"{hz:.0f}" if hz >= 20 else f"{hz:.1f}"


def render_report(report: Mapping[str, Any]) -> str:
    """The whole terminal report: header, table, fit, warnings, timing."""
    lg = report.get("log") or {}
    m = report.get("method") or {}
    onb = report.get("onboard") or {}
    _, warns = split_warnings(report)
    v = verdict(report, warns)
    out = [f"fprlog calibration of {lg.get('path')} ({lg.get('format')}, "
           f"{lg.get('vehicle') or 'vehicle ?'}, {lg.get('firmware') or 'firmware ?'})",
           f"IMU {lg.get('imu')} at {_rate(lg.get('imu_rate_hz'))} Hz; {v['used']} of "
           f"{v['segments']} segments used ({v['used_s']:.0f} s); "
           f"method {m.get('name')} ({m.get('nfev')} simulations)",
           ""]
    out.append(render_table(report))
    out.append(UNITS_LEGEND)

    def note(n: dict[str, Any]) -> str:
        eff = ("\n      effective bias at the mean specific force (gain held): "
               + n["effective"]) if n["effective"] else ""
        return (f"  {n['name']}: {n['reason']}" + eff
                + (f"\n      to identify it, fly: {n['fly']}" if n["fly"] else ""))

    notes = not_identifiable_notes(report)
    held = [note(n) for n in notes if n["held"]]
    free = [note(n) for n in notes if not n["held"]]
    if held:
        out += ["", "not identifiable (held at nominal):", *held]
    if free:
        out += ["", "not identifiable (estimated, no sigma):", *free]
    if onb:
        out += ["", f"onboard: {onb.get('source')} ({onb.get('selection')})"]
    out += render_imus(report)
    out += render_rest(report)
    out += render_imu_noise(report)
    out += render_air_data(report.get("air_data"))
    out += render_gps_lever(report)
    out += render_compass(report)
    fit = fit_in_display_units(report.get("fit") or {})
    if fit:
        out += ["", "fit RMSE: " + ", ".join(f"{ch} {v:.3g} {u}" for ch, v, u in fit
                                             if v is not None)]
    if warns:
        out += ["", "warnings:", *[f"  - {w}" for w in warns]]
    timing = report.get("timing") or {}
    if timing:
        out += ["", "timing: " + ", ".join(f"{k} {v:.2f} s" for k, v in timing.items())]
    return "\n".join(out)
