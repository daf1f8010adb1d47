"""The Markdown report (for a CI comment or a ticket) and the tables both reports share.

:func:`parameter_rows` and :func:`segment_rows` turn a ``fprlog.calibration/1``
result into display rows (units for people: gyro biases in deg/s,
accelerometer biases in mg, gain errors ``gain - 1`` in %; the JSON stays SI);
:func:`air_data_rows` and :func:`air_data_info` do the same for its ``air_data`` block
(:mod:`fprlog.calibrate.air_data`: airspeed sensor, ratio parameter, wind, vanes; flow
angles in deg, scale errors in %);
:func:`render_markdown` fills ``templates/report.md.j2`` with them. The HTML
report (:mod:`fprlog.report.html`) uses the same rows.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

import jinja2

from fprlog.report.text import (fit_in_display_units, fly_hint, human_unit, is_held,
                                split_warnings)

__all__ = ["PARAM_ORDER", "display", "parameter_rows", "segment_rows", "estimator_parameters",
           "fit_rows", "nuisance_rows", "log_info",
           "render_markdown", "template_environment", "rest_lines", "air_data_rows",
           "air_data_info"]

#: sensor parameters in report order
PARAM_ORDER = tuple(f"{k}_{a}" for k in ("gyro_bias", "accel_bias", "gyro_gain", "accel_gain")
                    for a in "xyz")
_TEMPLATES = Path(__file__).with_name("templates")


def display(name: str) -> tuple[str, float, float]:
    """(display unit, factor, offset) of a parameter: shown = (SI - offset) * factor.

    The terminal table's units (:func:`fprlog.report.text.human_unit`).
    """
    return human_unit(name)


def _num(v: Any) -> float | None:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def _fmt(value: Any, sigma: Any = None, factor: float = 1.0, offset: float = 0.0) -> str:
    v = _num(value)
    if v is None:
        return "–"
    text = f"{(v - offset) * factor:.4g}"
    s = _num(sigma)
    return f"{text} ± {s * factor:.2g}" if s is not None else text


def estimator_parameters(section: Mapping[str, Any] | None) -> dict[str, dict[str, Any]]:
    """``name -> {value, sigma, ...}`` of a ``ukf`` / ``onboard`` section (either with a
    ``parameters`` key or flat)."""
    if not section:
        return {}
    params = section.get("parameters", section)
    return {k: v for k, v in params.items() if isinstance(v, Mapping) and "value" in v}


def parameter_rows(result: Mapping[str, Any]) -> list[dict[str, str]]:
    """One row per sensor parameter: name, unit, estimate ± 1-sigma, identifiable, UKF, onboard,
    rest windows (``references.rest``) and what determined the estimate (``from``)."""
    oe = result.get("parameters") or {}
    ukf = estimator_parameters(result.get("ukf"))
    onb = estimator_parameters(result.get("onboard"))
    rest = estimator_parameters((result.get("references") or {}).get("rest"))
    names = [n for n in PARAM_ORDER if n in oe or n in ukf or n in onb]
    rows = []
    for n in names:
        unit, f, off = display(n)
        p = oe.get(n, {})
        ident = p.get("identifiable")
        u, o = ukf.get(n, {}), onb.get(n, {})
        held = bool(p) and is_held(n, p)
        s = _num(p.get("sigma")) if ident else None
        rows.append({
            "name": n, "unit": unit,
            "estimate": ("held" if held else
                         _fmt(p.get("value"), p.get("sigma") if ident else None, f, off)),
            "value": "held" if held else _fmt(p.get("value"), None, f, off),
            "sigma": f"{s * f:.2g}" if s is not None else "–",
            "held": held, "reason": str(p.get("reason") or "") if not ident else "",
            "fly": fly_hint(n) if not ident else "",
            "identifiable": "yes" if ident else ("no" if ident is not None else "–"),
            "ukf": _fmt(u.get("value"), u.get("sigma") if u.get("identifiable", True) else None,
                        f, off) + ("" if u.get("identifiable", True) else " (n.i.)") if u else "–",
            "onboard": _fmt(o.get("value"), o.get("sigma"), f, off) if o else "–",
            "rest": (_fmt(rest[n].get("value"), rest[n].get("sigma"), f, off)
                     if n in rest else "–"),
            "from": str(p.get("from") or "flight"),
        })
    return rows


def segment_rows(result: Mapping[str, Any]) -> list[dict[str, str]]:
    """One row per segment: window, duration, maneuver, used, reason, best excitation scores."""
    rows = []
    segs = sorted(result.get("segments") or [], key=lambda s: float(s["t_start"]))
    for k, s in enumerate(segs):
        exc = s.get("excitation") or {}
        top = sorted(exc.items(), key=lambda kv: -float(kv[1]))[:4]
        rows.append({
            "index": str(k), "window": f"{float(s['t_start']):.1f}–{float(s['t_end']):.1f}",
            "duration": f"{float(s['t_end']) - float(s['t_start']):.1f}",
            "kind": str(s.get("kind", "")), "used": "yes" if s.get("used", True) else "no",
            "reason": str(s.get("reason", "")),
            "excitation": ", ".join(f"{n} {float(v):.2f}" for n, v in top) or "–",
            "excitation_all": {n: f"{float(v):.2f}" for n, v in exc.items()},
        })
    return rows


def _md_cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def template_environment(autoescape: bool) -> jinja2.Environment:
    """The jinja2 environment over ``fprlog/report/templates`` (autoescape for HTML)."""
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(_TEMPLATES)),
                             autoescape=autoescape, undefined=jinja2.StrictUndefined,
                             trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True)
    env.filters["md"] = _md_cell
    return env


def fit_rows(result: Mapping[str, Any]) -> list[tuple[str, str]]:
    """(output, "RMSE unit") per fitted output, in the table's units (attitude in deg)."""
    return [(ch, f"{v:.4g} {u}" if v is not None else "–")
            for ch, v, u in fit_in_display_units(result.get("fit") or {})]


def nuisance_rows(result: Mapping[str, Any]) -> list[dict[str, str]]:
    """The nuisance parameters fitted alongside (GPS time offset, wind), table units."""
    rows = []
    for n, p in (result.get("parameters") or {}).items():
        if n in PARAM_ORDER or not isinstance(p, Mapping) or "." in n:
            continue
        unit, f, off = display(n)
        ident = bool(p.get("identifiable"))
        s = _num(p.get("sigma")) if ident else None
        rows.append({"name": n, "unit": unit, "value": _fmt(p.get("value"), None, f, off),
                     "sigma": f"{s * f:.2g}" if s is not None else "–",
                     "identifiable": "yes" if ident else "no",
                     "reason": "" if ident else str(p.get("reason") or ""),
                     "fly": "" if ident else fly_hint(n)})
    return rows


def _air_row(name: str, unit: str, entry: Mapping[str, Any] | None, *, factor: float = 1.0,
             offset: float = 0.0, logged: str = "–", onboard: str = "–", baseline: str = "–",
             note: str = "") -> dict[str, str]:
    """A row of the air-data table from one ``{value, sigma, identifiable[, reason]}``
    entry: shown = (value - offset) * factor."""
    e = entry or {}
    ident = bool(e.get("identifiable", e.get("sigma") is not None))
    s = _num(e.get("sigma")) if ident else None
    value = _fmt(e.get("value"), None, factor, offset)
    if e.get("held") and e.get("value") is not None:
        value = "held at " + value
    elif not ident and e.get("value") is not None:
        value += " (not determined)"
    reason = "" if ident else str(e.get("reason") or "")
    return {"name": name, "unit": unit.replace("^2", "²"), "logged": logged,
            "value": value, "sigma": f"{s * factor:.2g}" if s is not None else "–",
            "estimate": value if s is None else _fmt(e.get("value"), s, factor, offset),
            "identifiable": "yes" if ident else "no", "onboard": onboard, "baseline": baseline,
            "note": "; ".join(x for x in (note, reason) if x)}


def _text_row(name: str, unit: str, value: str, note: str = "") -> dict[str, str]:
    return {"name": name, "unit": unit, "logged": "–", "value": value, "sigma": "–",
            "estimate": value, "identifiable": "–", "onboard": "–", "baseline": "–",
            "note": note}


def _airspeed_rows(asp: Mapping[str, Any]) -> list[dict[str, str]]:
    """The airspeed sensor's rows: pressure scale, airspeed scale error, offset, ratio."""
    rows: list[dict[str, str]] = []
    ps = asp["pressure_scale"]
    base = asp.get("baseline") or {}
    bps, bsig = _num(base.get("pressure_scale")), _num(base.get("pressure_scale_sigma"))
    dens = asp.get("density") or {}
    rel = _num(dens.get("sigma_rel"))
    rows.append(_air_row("pressure scale (IAS² / EAS²)", "1",
                         {**ps, "sigma": ps.get("sigma_with_density", ps.get("sigma"))},
                         baseline=_fmt(bps, bsig),
                         note=(f"1σ with the air density's ±{100 * rel:.1f} %; the fit "
                               f"alone ±{_num(ps['sigma']):.2g}" if rel is not None
                               and _num(ps.get("sigma")) is not None else "")))
    sc = asp.get("airspeed_scale")
    if sc:
        # the square root of the pressure scale: half its relative 1-sigma
        v, sw = _num(sc.get("value")), _num(ps.get("sigma_with_density"))
        sig = sw / (2.0 * math.sqrt(_num(ps["value"]))) if sw is not None else sc.get("sigma")
        rows.append(_air_row("airspeed scale error (IAS / EAS − 1)", "%",
                             {**sc, "sigma": sig}, factor=100.0, offset=1.0,
                             baseline="–" if bps is None or bps <= 0 else
                             f"{100 * (math.sqrt(bps) - 1):.4g}",
                             note="" if v is None else
                             f"the sensor reads {'high' if v > 1 else 'low'}"))
    off = asp.get("offset_pa") or asp.get("offset_ias2")
    if off:
        rows.append(_air_row("zero offset", str(off.get("unit", "")), off))
    r = asp.get("ratio")
    if r:
        o = r.get("onboard") or {}
        br = base.get("ratio") or {}
        entry = {"value": r.get("estimate"), "identifiable": r.get("identifiable"),
                 "sigma": r.get("sigma_with_density"), "reason": r.get("reason")}
        rows.append(_air_row(str(r["parameter"]), "1", entry, logged=_fmt(r.get("logged")),
                             onboard=_fmt(o.get("value")) if o else "–",
                             baseline=("–" if not br else "not determined"
                                       if br.get("estimate") is None else
                                       _fmt(br["estimate"], br.get("sigma_with_density"))),
                             note=(f"autopilot's: {o.get('what')} from {o.get('source')}"
                                   if o else "")))
    return rows


def _wind_rows(wind: Mapping[str, Any], base: Mapping[str, Any]) -> list[dict[str, str]]:
    """The wind's rows: north, east (m/s toward), with a drifting wind their rates (m/s per
    minute), the speed and the direction it blows from."""
    o = wind.get("onboard") or {}
    epoch = _num(wind.get("epoch_s"))
    at = f" at t = {epoch:.0f} s" if epoch is not None else ""
    rows = []
    for key, axis in (("wind_n", "north"), ("wind_e", "east")):
        rows.append(_air_row(f"wind {axis} (toward)", "m/s", wind.get(key),
                             onboard=_fmt(o.get(key)) if o else "–",
                             baseline=_fmt(base.get(key), base.get(f"{key}_sigma"))
                             if base else "–",
                             note=str(wind.get("mode") or "") + at if key == "wind_n" else
                             (f"autopilot's: {o.get('source')}" if o else "")))
    for key, axis in (("wind_n_rate", "north"), ("wind_e_rate", "east")):
        if wind.get(key):
            rows.append(_air_row(f"wind {axis} drift", "m/s per min", wind[key], factor=60.0))
    speed, frm = _num(wind.get("speed_mps")), _num(wind.get("from_deg"))
    if speed is not None and frm is not None:
        rows.append(_text_row("wind speed, from", "m/s, deg", f"{speed:.3g} from {frm:.0f}",
                              "direction the wind blows from" + at))
    return rows


def air_data_rows(result: Mapping[str, Any]) -> list[dict[str, str]]:
    """One row per air-data quantity of a result's ``air_data`` block (none without one):
    the airspeed sensor's pressure scale, its airspeed scale error (%), zero offset, the
    autopilot's ratio parameter (logged, new, the autopilot's own in-flight estimate), the
    wind (with the autopilot's; a drifting wind's rates in m/s per minute) and each vane's
    gain error (%) and bias (deg).

    Keys: name, unit, logged, estimate (value ± 1-sigma), value, sigma, identifiable,
    onboard (the autopilot's own estimate), baseline (the plain GPS wind triangle's,
    ``air_data.airspeed.baseline``: :mod:`fprlog.wind_triangle`), note. The ratio's 1-sigma
    includes the air density's assumed error (``sigma_with_density``); the pressure
    scale's too.
    """
    air = result.get("air_data") or {}
    rows: list[dict[str, str]] = []
    asp = air.get("airspeed") or {}
    if asp.get("pressure_scale"):
        rows += _airspeed_rows(asp)
    elif asp:
        rows.append(_text_row("airspeed (true)", "m/s", "–", str(asp.get("note") or "")))
    if air.get("wind"):
        rows += _wind_rows(air["wind"], asp.get("baseline") or {})
    for ch, vane in (air.get("flow_angles") or {}).items():
        label = {"alpha": "angle-of-attack", "beta": "sideslip"}.get(ch, ch)
        rows.append(_air_row(f"{label} vane gain error", "%", vane.get("gain"), factor=100.0,
                             offset=1.0))
        rows.append(_air_row(f"{label} vane bias", "deg", vane.get("bias"),
                             factor=180.0 / math.pi))
    return rows


def air_data_info(result: Mapping[str, Any]) -> list[str]:
    """What the air-data table rests on, a line each: the airspeed sensor and its kind, the
    air density's source, the airspeed fit's RMS residual, the plain baseline's samples
    (none without an ``air_data`` block)."""
    asp = (result.get("air_data") or {}).get("airspeed") or {}
    if not asp:
        return []
    out = [f"airspeed sensor {asp.get('source')} ({asp.get('kind')} airspeed), fitted as "
           f"channel {asp.get('channel')}"]
    dens = asp.get("density") or {}
    if dens:
        out.append(f"air density from {dens.get('source')} (assumed ±"
                   f"{100 * float(dens.get('sigma_rel') or 0):.1f} %): mean "
                   f"{float(dens['mean_kgpm3']):.4g} kg/m³, EAS to TAS factor "
                   f"{float(dens['eas2tas_mean']):.4g}")
    rmse = _num(asp.get("rmse_mps"))
    if rmse is not None:
        out.append(f"airspeed fit RMS residual {rmse:.3g} m/s (true-airspeed units)")
    base = asp.get("baseline") or {}
    if base:
        out.append(f"baseline ({base.get('method', 'GPS wind triangle')}): over the used "
                   f"segments, {base.get('samples')} samples, heading change "
                   f"{float(base.get('heading_change_deg') or 0):.0f} deg, RMS residual "
                   f"{float(base.get('rmse_mps') or 0):.3g} m/s")
    return out


def log_info(result: Mapping[str, Any]) -> dict[str, str]:
    log = result.get("log") or {}
    dur = _num(log.get("duration_s"))
    return {"path": str(log.get("path", "?")), "format": str(log.get("format", "?")),
            "sha256": str(log.get("sha256") or "?"),
            "duration": f"{dur:.1f} s" if dur is not None else "?",
            "vehicle": str(log.get("vehicle") or "?"), "firmware": str(log.get("firmware") or "?")}


def render_markdown(result: Mapping[str, Any], *, html_link: str | None = None) -> str:
    """The Markdown report of a ``fprlog.calibration/1`` result.

    Parameters
    ----------
    result : mapping
        The JSON report.
    html_link : str, optional
        Where the full HTML report is (a link line is added).
    """
    method = result.get("method") or {}
    reasons, warnings = split_warnings(result)
    fly = {n: fly_hint(n) for n in reasons}
    return template_environment(False).get_template("report.md.j2").render(fly=fly,
        log=log_info(result), params=parameter_rows(result), segments=segment_rows(result),
        fit=fit_rows(result), warnings=warnings, reasons=reasons,
        method=str(method.get("name", method) if isinstance(method, Mapping) else method),
        version=str(result.get("fprlog_version", "?")), html_link=html_link,
        rest=rest_lines(result), air=air_data_rows(result), air_info=air_data_info(result),
        compass=_compass_rows(result))


def _compass_rows(result: Mapping[str, Any]) -> dict[str, Any]:
    from fprlog.report.magnetometer import compass_tables

    return compass_tables(result)


def rest_lines(result: Mapping[str, Any]) -> list[str]:
    """What the rest windows say (:func:`fprlog.report.text.render_rest`), a line each."""
    from fprlog.report.text import render_rest

    return [ln.strip() for ln in render_rest((result.get("references") or {}).get("rest"))
            if ln.strip()]
