"""The parameter section's rows: the sensor parameters beside the UKF, the onboard estimator
and the rest windows, what the flight could not identify (and what to fly), the nuisance
parameters, the fit RMSEs and the rest windows' reading.

Units for people (:mod:`fprlog.report.units`): gyro biases in deg/s, accelerometer biases
in mg, gain errors ``gain - 1`` in %; the JSON stays SI. A sensor parameter the flight
cannot determine is ``held`` (kept at its nominal value), with its reason once.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

from fprlog.report.units import G0, channel_unit, fmt, human_unit, num, to_human

__all__ = ["PARAM_ORDER", "NUISANCE", "FLY", "fly_hint", "is_held", "split_warnings",
           "estimator_parameters", "parameter_rows", "nuisance_rows", "not_identifiable_notes",
           "fit_in_display_units", "fit_rows", "rest_lines"]

#: sensor parameters in report order
PARAM_ORDER = tuple(f"{k}_{a}" for k in ("gyro_bias", "accel_bias", "gyro_gain", "accel_gain")
                    for a in "xyz")
#: nuisance parameters: estimated even when the flight does not determine them (never held)
NUISANCE = ("gps_time_offset", "wind_n", "wind_e", "wind_d")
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


def estimator_parameters(section: Mapping[str, Any] | None) -> dict[str, dict[str, Any]]:
    """``name -> {value, sigma, ...}`` of a ``ukf`` / ``onboard`` section (either with a
    ``parameters`` key or flat)."""
    if not section:
        return {}
    params = section.get("parameters", section)
    return {k: v for k, v in params.items() if isinstance(v, Mapping) and "value" in v}


def parameter_rows(result: Mapping[str, Any],
                   names: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """One row per parameter: the sensor parameters of :data:`PARAM_ORDER` that the result,
    its UKF or its onboard estimator give, or the ``names`` asked for.

    Text keys: name, unit, estimate (value ± 1-sigma, ``held``), value, sigma, identifiable
    (yes / no / –), reason and fly (when not identifiable), ukf (value ± 1-sigma, ``(n.i.)``
    when the UKF could not identify it), onboard, rest (the rest windows'
    ``references.rest``), from (what determined the estimate). Number keys, in the display
    unit (None when absent): shown (None when held), sigma_shown, ukf_shown (None when the
    UKF could not identify it), ukf_sigma_shown, onboard_shown, rest_shown, crlb_shown (the
    Cramer-Rao bound under the full error model) and efficiency (crlb / sigma); text keys
    crlb and efficiency ("–" when absent). ``held``: bool.
    """
    oe = result.get("parameters") or {}
    ukf = estimator_parameters(result.get("ukf"))
    onb = estimator_parameters(result.get("onboard"))
    rest = estimator_parameters((result.get("references") or {}).get("rest"))
    if names is None:
        names = [n for n in PARAM_ORDER if n in oe or n in ukf or n in onb]
    rows = []
    for n in names:
        unit, f, off = human_unit(n)
        p = oe.get(n, {})
        ident = p.get("identifiable")
        u, o = ukf.get(n, {}), onb.get(n, {})
        held = bool(p) and is_held(n, p)
        s = num(p.get("sigma")) if ident else None
        u_ident = u.get("identifiable", True)
        rows.append({
            "name": n, "unit": unit,
            "estimate": ("held" if held else
                         fmt(p.get("value"), p.get("sigma") if ident else None, f, off)),
            "value": "held" if held else fmt(p.get("value"), None, f, off),
            "sigma": f"{s * f:.2g}" if s is not None else "–",
            **_bound_cells(n, p if ident else {}, f),
            "held": held, "reason": str(p.get("reason") or "") if not ident else "",
            "fly": (p.get("fly") or fly_hint(n)) if not ident else "",
            "identifiable": "yes" if ident else ("no" if ident is not None else "–"),
            "ukf": fmt(u.get("value"), u.get("sigma") if u_ident else None,
                       f, off) + ("" if u_ident else " (n.i.)") if u else "–",
            "onboard": fmt(o.get("value"), o.get("sigma"), f, off) if o else "–",
            "rest": (fmt(rest[n].get("value"), rest[n].get("sigma"), f, off)
                     if n in rest else "–"),
            "from": str(p.get("from") or "flight"),
            "shown": None if held else to_human(n, num(p.get("value"))),
            "sigma_shown": to_human(n, num(p.get("sigma")), sigma=True),
            "ukf_shown": to_human(n, num(u.get("value"))) if u_ident else None,
            "ukf_sigma_shown": to_human(n, num(u.get("sigma")), sigma=True) if u_ident else None,
            "onboard_shown": to_human(n, num(o.get("value"))),
            "rest_shown": to_human(n, num((rest.get(n) or {}).get("value"))),
        })
    return rows


def _bound_cells(name: str, p: Mapping[str, Any], factor: float) -> dict[str, Any]:
    """The Cramer-Rao bound and the efficiency crlb / sigma of one parameter's entry."""
    b, e = num(p.get("crlb")), num(p.get("efficiency"))
    return {"crlb": f"{b * factor:.2g}" if b is not None else "–",
            "efficiency": f"{e:.2f}" if e is not None else "–",
            "crlb_shown": to_human(name, b, sigma=True), "efficiency_shown": e}


def nuisance_rows(result: Mapping[str, Any]) -> list[dict[str, str]]:
    """The nuisance parameters fitted alongside (GPS time offset, wind), table units."""
    rows = []
    for n, p in (result.get("parameters") or {}).items():
        if n in PARAM_ORDER or not isinstance(p, Mapping) or "." in n:
            continue
        unit, f, off = human_unit(n)
        ident = bool(p.get("identifiable"))
        s = num(p.get("sigma")) if ident else None
        rows.append({"name": n, "unit": unit, "value": fmt(p.get("value"), None, f, off),
                     "sigma": f"{s * f:.2g}" if s is not None else "–",
                     "identifiable": "yes" if ident else "no",
                     "reason": "" if ident else str(p.get("reason") or ""),
                     "fly": "" if ident else fly_hint(n)})
    return rows


def not_identifiable_notes(result: Mapping[str, Any]) -> list[dict[str, Any]]:
    """One entry per parameter not identifiable: name, reason, held (a sensor parameter
    kept at nominal; else a nuisance parameter estimated without a sigma), fly (what
    would identify it), effective (an accelerometer bias held with its gain: its
    effective value at the flight's mean specific force, ``value +- sigma unit``, or '')."""
    reasons, _ = split_warnings(result)
    params = result.get("parameters") or {}
    out = []
    for n, r in reasons.items():
        p = params.get(n, {})
        eff = ""
        if p.get("effective_value") is not None:
            eff = (f"{to_human(n, p['effective_value']):.4g} +- "
                   f"{to_human(n, p['effective_sigma'], sigma=True):.2g} {human_unit(n)[0]}")
        out.append({"name": n, "reason": r, "held": is_held(n, p),
                    "fly": p.get("fly") or fly_hint(n),
                    "effective": eff})
    return out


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
        unit, factor = channel_unit(f.get("unit", ""))
        rmse = f.get("rmse")
        out.append((ch, None if rmse is None else float(rmse) * factor, unit))
    return out


def fit_rows(result: Mapping[str, Any]) -> list[tuple[str, str]]:
    """(output, "RMSE unit") per fitted output, in the table's units (attitude in deg)."""
    return [(ch, f"{v:.4g} {u}" if v is not None else "–")
            for ch, v, u in fit_in_display_units(result.get("fit") or {})]


def rest_lines(result: Mapping[str, Any]) -> list[str]:
    """What the rest windows (``references.rest``) say, a line each (none without a rest
    window): the windows and how they were used, the gyro biases of the flight (alone,
    when the windows entered the estimate) minus the rest reading with their combined
    1-sigma (deg/s), the z accelerometer's effective bias at -g, the IMU temperature."""
    block = (result.get("references") or {}).get("rest")
    if not block:
        return []
    wins = ", ".join(f"{w['t_start']:.0f}-{w['t_end']:.0f} s ({w['kind']}, "
                     f"{w['duration_s']:.0f} s)" for w in block.get("windows") or [])
    how = ("in the estimate as zero-motion measurements" if block.get("used_in_fit")
           else "a reference only (--no-rest-fit)")
    out = [f"rest windows: {wins}; {how}"]
    flight = block.get("flight_only") or {}
    cmp_ = block.get("comparison") or {}
    cells = []
    for n in ("gyro_bias_x", "gyro_bias_y", "gyro_bias_z"):
        if n in cmp_:
            c = cmp_[n]
            cells.append(f"{n[-1]} {math.degrees(c['difference']):+.4f} +- "
                         f"{math.degrees(c['combined_sigma']):.4f}")
    if cells and block.get("used_in_fit") and flight:
        out.append("flight alone minus rest (deg/s, combined 1-sigma): " + ", ".join(cells))
    elif cells:
        out.append("estimate minus rest (deg/s, combined 1-sigma): " + ", ".join(cells))
    eff = cmp_.get("accel_bias_z_effective")
    if eff:
        out.append(f"z accel effective bias at -g: fprlog {eff['fprlog'] * 1000 / G0:.1f} mg, "
                   f"rest {(eff['fprlog'] - eff['difference']) * 1000 / G0:.1f} mg")
    temp = block.get("temperature")
    if temp:
        out.append(f"IMU temperature: {temp['rest_c']:.1f} C at rest, {temp['flight_c']:.1f} C "
                   f"in flight ({temp['change_c']:+.1f} C)")
    return out
