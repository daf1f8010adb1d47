"""The terminal report of ``fprlog calibrate``: one table row per sensor parameter.

Units for people: gyro biases in deg/s, accelerometer biases in mg (1 mg =
9.80665e-3 m/s^2), gains as the error ``gain - 1`` in %; the JSON report stays
SI. Columns: estimate, 1-sigma, identifiable, the UKF's value, the onboard
estimator's value and, where the log has rest windows, their reading (``rest``). A sensor parameter the flight cannot determine shows
``held`` (it stays at its nominal value) and ``no``, with the reason once, below
the table (not again among the warnings). Fit RMSEs are in the table's units
(attitude in deg). docs/reading-the-table.md explains every column.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

__all__ = ["human_unit", "to_human", "render_table", "render_report", "render_rest",
           "render_air_data",
           "split_warnings",
           "is_held", "fit_in_display_units", "fly_hint", "LEGEND", "FLY"]

#: nuisance parameters: estimated even when the flight does not determine them (never held)
NUISANCE = ("gps_time_offset", "wind_n", "wind_e", "wind_d")
#: what the units and columns mean, printed under the table
LEGEND = ("units: gyro bias deg/s; accel bias mg (1 mg = 0.001 g = 9.81e-3 m/s^2);\n"
          "gain rows are the gain error, gain - 1, in % (+1.0 = reads 1 % high); "
          "held = not identifiable, kept at nominal")
#: what to fly when a parameter is not identifiable (docs/reading-the-table.md)
FLY = {
    "gyro_bias": "any flight with attitude and GPS gives it: check the attitude stream and "
                 "the flight's length",
    "gyro_gain_x": "roll sequences, 30-45 deg bank left and right",
    "gyro_gain_y": "pitch doublets, nose up and down a few times",
    "gyro_gain_z": "full turns both ways",
    "accel_bias_x": "turns both ways (heading changes)",
    "accel_bias_y": "turns both ways (heading changes)",
    "accel_bias_z": "load-factor changes: 30-35 deg banked turns, pull-ups and push-overs "
                    "(multirotor: vertical throttle pumps)",
    "accel_gain_z": "load-factor changes: 30-35 deg banked turns, pull-ups and push-overs "
                    "(multirotor: vertical throttle pumps)",
    "accel_gain_x": "throttle steps, climbs and dives (a multirotor cannot give it)",
    "accel_gain_y": "sustained sideslips (seldom identifiable; a multirotor cannot give it)",
    "gps_time_offset": "speed and heading changes, or fix it with --gps-time-offset SECONDS",
}


def fly_hint(name: str) -> str:
    """The manoeuvre that would make ``name`` identifiable ('' when none is known)."""
    return FLY.get(name) or FLY.get(name[:-2], "")


#: SI channel unit -> (display unit, factor), as the HTML plots show them
_CHANNEL_DISPLAY = {"rad": ("deg", 180.0 / math.pi), "rad/s": ("deg/s", 180.0 / math.pi)}

_G0 = 9.80665


def human_unit(name: str) -> tuple[str, float, float]:
    """(unit, factor, offset) of a parameter: shown = (SI - offset) * factor."""
    if name.startswith("gyro_bias"):
        return "deg/s", 180.0 / math.pi, 0.0
    if name.startswith("gyro_drift"):
        return "deg/s/min", 60.0 * 180.0 / math.pi, 0.0
    if name.startswith("accel_bias"):
        return "mg", 1000.0 / _G0, 0.0
    if "_gain_" in name:
        return "%", 100.0, 1.0
    if name == "gps_time_offset":
        return "ms", 1000.0, 0.0
    if name.startswith("wind_"):
        return "m/s", 1.0, 0.0
    return "", 1.0, 0.0


def to_human(name: str, value: float | None, *, sigma: bool = False) -> float | None:
    """A value (or, with ``sigma``, a standard deviation) in the parameter's human unit."""
    if value is None:
        return None
    _, f, off = human_unit(name)
    return float(value) * f if sigma else (float(value) - off) * f


def _cell(v: float | None, width: int = 9) -> str:
    if v is None or not math.isfinite(v):
        return "-".rjust(width)
    return f"{v:{width}.4f}" if abs(v) < 1000 else f"{v:{width}.1f}"


def _section(block: Mapping[str, Any] | None) -> Mapping[str, Mapping[str, Any]]:
    if not block:
        return {}
    return block.get("parameters", block)


def is_held(name: str, p: Mapping[str, Any]) -> bool:
    """A sensor parameter the flight could not determine: held at its nominal value."""
    return not p.get("identifiable") and name not in NUISANCE


def split_warnings(report: Mapping[str, Any]) -> tuple[dict[str, str], list[str]]:
    """(name -> reason of each parameter not identifiable, the other warnings).

    The JSON's warnings repeat each not-identifiable reason for machines; a report
    for people prints those once, beside the table, and the rest as warnings.
    """
    params = report.get("parameters") or {}
    reasons = {n: str(p.get("reason") or "not identifiable") for n, p in params.items()
               if not p.get("identifiable")}
    rest = [w for w in report.get("warnings") or []
            if not any(w.startswith(f"{n} not identifiable") for n in reasons)]
    return reasons, rest


def fit_in_display_units(fit: Mapping[str, Any]) -> list[tuple[str, float | None, str]]:
    """(channel, RMSE, unit) of the report's ``fit`` block, angles in deg."""
    out = []
    for ch, f in (fit or {}).items():
        if not isinstance(f, Mapping):          # a bare RMSE, unit unknown
            f = {"rmse": f, "unit": ""}
        try:
            f = {**f, "rmse": None if f.get("rmse") is None else float(f["rmse"])}
        except (TypeError, ValueError):
            continue
        unit, factor = _CHANNEL_DISPLAY.get(f.get("unit", ""), (f.get("unit", ""), 1.0))
        rmse = f.get("rmse")
        out.append((ch, None if rmse is None else float(rmse) * factor, unit))
    return out


def render_table(report: Mapping[str, Any]) -> str:
    """The parameter table of a ``fprlog.calibration/1`` report, as text."""
    params = report.get("parameters") or {}
    ukf = _section(report.get("ukf"))
    onb = _section(report.get("onboard"))
    rest = _section((report.get("references") or {}).get("rest"))
    head = (f"{'parameter':<16} {'unit':<6} {'estimate':>9} {'1-sigma':>9} {'ident.':>6} "
            f"{'UKF':>9} {'onboard':>9}" + (f" {'rest':>9}" if rest else ""))
    lines = [head, "-" * len(head)]
    for name, p in params.items():
        unit = human_unit(name)[0]
        u, o = ukf.get(name) or {}, onb.get(name) or {}
        ident = "yes" if p.get("identifiable") else "no"
        uv = to_human(name, u.get("value")) if u.get("identifiable", True) else None
        est = "held".rjust(9) if is_held(name, p) else _cell(to_human(name, p.get("value")))
        rv = f" {_cell(to_human(name, (rest.get(name) or {}).get('value')))}" if rest else ""
        lines.append(f"{name:<16} {unit:<6} {est} "
                     f"{_cell(to_human(name, p.get('sigma'), sigma=True))} {ident:>6} "
                     f"{_cell(uv)} {_cell(to_human(name, o.get('value')))}{rv}")
    return "\n".join(lines)


def render_rest(block: Mapping[str, Any] | None) -> list[str]:
    """The lines under the table about the rest windows (none without a rest window)."""
    if not block:
        return []
    wins = ", ".join(f"{w['t_start']:.0f}-{w['t_end']:.0f} s ({w['kind']}, "
                     f"{w['duration_s']:.0f} s)" for w in block.get("windows") or [])
    how = ("in the estimate as zero-motion measurements" if block.get("used_in_fit")
           else "a reference only (--no-rest-fit)")
    out = ["", f"rest windows: {wins}; {how}"]
    flight = block.get("flight_only") or {}
    cmp_ = block.get("comparison") or {}
    cells = []
    for n in ("gyro_bias_x", "gyro_bias_y", "gyro_bias_z"):
        if n in cmp_:
            c = cmp_[n]
            cells.append(f"{n[-1]} {math.degrees(c['difference']):+.4f} +- "
                         f"{math.degrees(c['combined_sigma']):.4f}")
    if cells and block.get("used_in_fit") and flight:
        out.append("  flight alone minus rest (deg/s, combined 1-sigma): " + ", ".join(cells))
    elif cells:
        out.append("  estimate minus rest (deg/s, combined 1-sigma): " + ", ".join(cells))
    eff = cmp_.get("accel_bias_z_effective")
    if eff:
        out.append(f"  z accel effective bias at -g: fprlog {eff['fprlog'] * 1000 / _G0:.1f} mg, "
                   f"rest {(eff['fprlog'] - eff['difference']) * 1000 / _G0:.1f} mg")
    temp = block.get("temperature")
    if temp:
        out.append(f"  IMU temperature: {temp['rest_c']:.1f} C at rest, {temp['flight_c']:.1f} C "
                   f"in flight ({temp['change_c']:+.1f} C)")
    return out


def _pm(e: Mapping[str, Any] | None, factor: float = 1.0, offset: float = 0.0,
        digits: int = 4) -> str:
    """``value +- sigma`` of a JSON entry in display units, ``value (not determined)`` when
    the flight does not identify it."""
    if not e or e.get("value") is None:
        return "-"
    v = (float(e["value"]) - offset) * factor
    if e.get("held"):
        return f"held at {v:.{digits}g}"
    if not e.get("identifiable", True):
        return f"{v:.{digits}g} (not determined)"
    sig = e.get("sigma")
    return f"{v:.{digits}g}" + ("" if sig is None else f" +- {float(sig) * factor:.2g}")


def render_air_data(block: Mapping[str, Any] | None) -> list[str]:
    """The air-data lines under the table: airspeed sensor, ratio parameter, wind, vanes
    (none without an ``air_data`` block); angles in deg, the scale error in %."""
    if not block:
        return []
    out = ["", "air data:"]
    asp = block.get("airspeed") or {}
    if asp.get("pressure_scale"):
        ps, sc = asp["pressure_scale"], asp.get("airspeed_scale") or {}
        dens = asp.get("density") or {}
        high = float(sc.get("value", 1.0)) >= 1.0
        shown = {**sc, "value": sc["value"] if high else 2.0 - sc["value"]}
        out.append(f"  airspeed sensor ({asp.get('source')}, {asp.get('kind')}): reads "
                   f"{_pm(shown, 100.0, 1.0, 3)} % {'high' if high else 'low'} (pressure scale "
                   f"{_pm(ps)}; density {dens.get('source')}, "
                   f"+-{100 * float(dens.get('sigma_rel', 0)):.1f} %)")
        off = asp.get("offset_pa") or asp.get("offset_ias2")
        if off:
            out.append(f"  zero offset: {_pm(off, digits=3)} {off.get('unit')}")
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
            out.append(f"  baseline ({base['method']}): pressure scale "
                       f"{base['pressure_scale']:.4g} +- {base['pressure_scale_sigma']:.2g} "
                       f"(statistical only), wind "
                       f"{base['wind_n']:.2f}, {base['wind_e']:.2f} m/s "
                       f"({base['heading_change_deg']:.0f} deg of turns)")
    elif asp:
        out.append(f"  airspeed ({asp.get('source')}, {asp.get('kind')}): {asp.get('note', '')}")
    wind = block.get("wind")
    if wind:
        line = (f"  wind: north {_pm(wind.get('wind_n'), digits=3)} m/s, east "
                f"{_pm(wind.get('wind_e'), digits=3)} m/s ({wind['speed_mps']:.1f} m/s from "
                f"{wind['from_deg']:.0f} deg, {wind.get('mode')})")
        if wind.get("wind_n_rate"):
            line += (f"; drift north {_pm(wind['wind_n_rate'], 60.0, 0.0, 2)}, east "
                     f"{_pm(wind['wind_e_rate'], 60.0, 0.0, 2)} m/s per minute")
        if wind.get("onboard"):
            o = wind["onboard"]
            line += f"; autopilot {o['wind_n']:.2f}, {o['wind_e']:.2f} m/s"
        out.append(line)
    for ch, v in (block.get("flow_angles") or {}).items():
        out.append(f"  {ch} vane: gain error {_pm(v.get('gain'), 100.0, 1.0, 3)} %, bias "
                   f"{_pm(v.get('bias'), 180.0 / math.pi, 0.0, 3)} deg")
    return out


def _rate(hz: Any) -> str:
    hz = float(hz or 0.0)
    return f"{hz:.0f}" if hz >= 20 else f"{hz:.1f}"


def render_report(report: Mapping[str, Any]) -> str:
    """The whole terminal report: header, table, fit, warnings, timing."""
    lg = report.get("log") or {}
    segs = report.get("segments") or []
    used = [s for s in segs if s.get("used")]
    m = report.get("method") or {}
    onb = report.get("onboard") or {}
    out = [f"fprlog calibration of {lg.get('path')} ({lg.get('format')}, "
           f"{lg.get('vehicle') or 'vehicle ?'}, {lg.get('firmware') or 'firmware ?'})",
           f"IMU {lg.get('imu')} at {_rate(lg.get('imu_rate_hz'))} Hz; {len(used)} of "
           f"{len(segs)} segments used ({sum(s['t_end'] - s['t_start'] for s in used):.0f} s); "
           f"method {m.get('name')} ({m.get('nfev')} simulations)",
           ""]
    out.append(render_table(report))
    out.append(LEGEND)
    reasons, warns = split_warnings(report)
    params = report.get("parameters") or {}
    def note(n: str, r: str) -> str:
        hint = fly_hint(n)
        p = params.get(n, {})
        eff = ""
        if p.get("effective_value") is not None:
            unit = human_unit(n)[0]
            eff = (f"\n      effective bias at the mean specific force (gain held): "
                   f"{to_human(n, p['effective_value']):.4g} +- "
                   f"{to_human(n, p['effective_sigma'], sigma=True):.2g} {unit}")
        return f"  {n}: {r}" + eff + (f"\n      to identify it, fly: {hint}" if hint else "")

    held = [note(n, r) for n, r in reasons.items() if is_held(n, params.get(n, {}))]
    free = [note(n, r) for n, r in reasons.items() if not is_held(n, params.get(n, {}))]
    if held:
        out += ["", "not identifiable (held at nominal):", *held]
    if free:
        out += ["", "not identifiable (estimated, no sigma):", *free]
    if onb:
        out += ["", f"onboard: {onb.get('source')} ({onb.get('selection')})"]
    out += render_rest((report.get("references") or {}).get("rest"))
    out += render_air_data(report.get("air_data"))
    from fprlog.report.magnetometer import render_compass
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
