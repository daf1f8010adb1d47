"""The air-data section's rows: the airspeed sensor (pressure scale, airspeed scale error,
zero offset), the autopilot's ratio parameter, the wind and the vanes, from a result's
``air_data`` block (:mod:`fprlog.calibrate.air_data`), beside the plain GPS wind triangle
(:mod:`fprlog.wind_triangle`) and the autopilot's own estimates; flow angles in deg, scale
errors in %.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from fprlog.report.units import fmt, num

__all__ = ["air_data_rows", "air_data_info", "air_data_card", "airspeed_scale_error",
           "pressure_scale_sigmas", "wind_speed"]


def pressure_scale_sigmas(asp: Mapping[str, Any]) -> tuple[float | None, float | None,
                                                           float | None]:
    """(1-sigma with the air density's error, the fit's alone, the density's relative
    1-sigma) of the airspeed sensor's pressure scale (None where the result lacks one):
    the honest figure is the first, the density's assumed error being part of what the
    scale is known to (:mod:`fprlog.calibrate.air_data`)."""
    ps = asp.get("pressure_scale") or {}
    fit = num(ps.get("sigma"))
    dens = num(ps.get("sigma_with_density", fit))
    return dens, fit, num((asp.get("density") or {}).get("sigma_rel"))


def airspeed_scale_error(asp: Mapping[str, Any]) -> dict[str, Any] | None:
    """The airspeed scale error ``IAS / EAS - 1`` (%) of the sensor, the square root of the
    pressure scale: ``value``, ``sigma`` (with the air density's error: half the pressure
    scale's relative 1-sigma with it), ``sigma_fit`` (the fit's alone), ``density_pct``
    (the density's assumed relative 1-sigma, %), ``reads`` ("high" or "low"), the JSON
    ``entry`` with that sigma; the sigmas None when the flight does not identify it; None
    without an ``airspeed_scale``."""
    sc = asp.get("airspeed_scale")
    ps = asp.get("pressure_scale") or {}
    v = num((sc or {}).get("value"))
    if not sc or v is None:
        return None
    with_density, _, rel = pressure_scale_sigmas(asp)
    root = math.sqrt(num(ps.get("value")) or v * v)
    ident = bool(sc.get("identifiable", True))
    sig = with_density / (2.0 * root) if with_density is not None else num(sc.get("sigma"))
    sig = sig if ident else None
    fit = num(sc.get("sigma")) if ident else None
    return {"value": 100.0 * (v - 1.0), "sigma": None if sig is None else 100.0 * sig,
            "sigma_fit": None if fit is None else 100.0 * fit,
            "density_pct": None if rel is None else 100.0 * rel,
            "reads": "high" if v >= 1.0 else "low",
            "entry": {**sc, "sigma": sig}}


def wind_speed(wind: Mapping[str, Any]) -> dict[str, Any] | None:
    """The wind's speed (m/s), its 1-sigma and the direction it blows from (deg), or calm:
    ``speed``, ``sigma`` (from the components' sigmas, ``sqrt((n s_n)^2 + (e s_e)^2) /
    speed``, the larger component sigma at zero speed; None without them), ``from_deg``
    (None when calm), ``calm`` (the speed below its own 1-sigma: no direction to give) and
    ``text`` (``"5.0 m/s from 143 deg"`` or ``"calm within 0.017 m/s"``); None without a
    speed."""
    speed, frm = num(wind.get("speed_mps")), num(wind.get("from_deg"))
    if speed is None or frm is None:
        return None
    n, e = (num((wind.get(k) or {}).get("value")) for k in ("wind_n", "wind_e"))
    sn, se = (num((wind.get(k) or {}).get("sigma")) for k in ("wind_n", "wind_e"))
    sigma = None
    if None not in (n, e, sn, se):
        sigma = (math.hypot(n * sn, e * se) / math.hypot(n, e) if math.hypot(n, e) > 0
                 else max(sn, se))
    calm = sigma is not None and speed < sigma
    return {"speed": speed, "sigma": sigma, "calm": calm, "from_deg": None if calm else frm,
            "text": f"calm within {sigma:.2g} m/s" if calm else
            f"{speed:.3g} m/s from {frm:.0f} deg"}


def _air_row(name: str, unit: str, entry: Mapping[str, Any] | None, *, factor: float = 1.0,
             offset: float = 0.0, logged: str = "–", onboard: str = "–", baseline: str = "–",
             note: str = "") -> dict[str, str]:
    """A row of the air-data table from one ``{value, sigma, identifiable[, reason]}``
    entry: shown = (value - offset) * factor."""
    e = entry or {}
    ident = bool(e.get("identifiable", e.get("sigma") is not None))
    s = num(e.get("sigma")) if ident else None
    value = fmt(e.get("value"), None, factor, offset)
    if e.get("held") and e.get("value") is not None:
        value = "held at " + value
    elif not ident and e.get("value") is not None:
        value += " (not determined)"
    reason = "" if ident else str(e.get("reason") or "")
    return {"name": name, "unit": unit.replace("^2", "²"), "logged": logged,
            "value": value, "sigma": f"{s * factor:.2g}" if s is not None else "–",
            "estimate": value if s is None else fmt(e.get("value"), s, factor, offset),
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
    bps = num(base.get("pressure_scale"))
    bsig = num(base.get("pressure_scale_sigma_with_density", base.get("pressure_scale_sigma")))
    with_density, fit, rel = pressure_scale_sigmas(asp)
    rows.append(_air_row("pressure scale (IAS² / EAS²)", "1", {**ps, "sigma": with_density},
                         baseline=fmt(bps, bsig),
                         note=(f"1σ with the air density's ±{100 * rel:.1f} %; the fit "
                               f"alone ±{fit:.2g}" if rel is not None and fit is not None
                               else "")))
    sc = airspeed_scale_error(asp)
    if sc:
        labels = [f"the sensor reads {sc['reads']}"]
        if sc["density_pct"] is not None and sc["sigma_fit"] is not None:
            labels.append(f"1σ with the air density's ±{sc['density_pct']:.1f} %, the fit "
                          f"alone ±{sc['sigma_fit']:.2g} %")
        rows.append(_air_row("airspeed scale error (IAS / EAS − 1)", "%", sc["entry"],
                             factor=100.0, offset=1.0,
                             baseline="–" if bps is None or bps <= 0 else
                             f"{100 * (math.sqrt(bps) - 1):.4g}", note="; ".join(labels)))
    off = asp.get("offset_pa") or asp.get("offset_ias2")
    if off:
        rows.append(_air_row("zero offset", str(off.get("unit", "")), off))
    r = asp.get("ratio")
    if r:
        o = r.get("onboard") or {}
        br = base.get("ratio") or {}
        entry = {"value": r.get("estimate"), "identifiable": r.get("identifiable"),
                 "sigma": r.get("sigma_with_density"), "reason": r.get("reason")}
        rows.append(_air_row(str(r["parameter"]), "1", entry, logged=fmt(r.get("logged")),
                             onboard=fmt(o.get("value")) if o else "–",
                             baseline=("–" if not br else "not determined"
                                       if br.get("estimate") is None else
                                       fmt(br["estimate"], br.get("sigma_with_density"))),
                             note=(f"autopilot's: {o.get('what')} from {o.get('source')}"
                                   if o else "")))
    return rows


def _wind_rows(wind: Mapping[str, Any], base: Mapping[str, Any]) -> list[dict[str, str]]:
    """The wind's rows: north, east (m/s toward), with a drifting wind their rates (m/s per
    minute), the speed and the direction it blows from."""
    o = wind.get("onboard") or {}
    epoch = num(wind.get("epoch_s"))
    at = f" at t = {epoch:.0f} s" if epoch is not None else ""
    rows = []
    for key, axis in (("wind_n", "north"), ("wind_e", "east")):
        rows.append(_air_row(f"wind {axis} (toward)", "m/s", wind.get(key),
                             onboard=fmt(o.get(key)) if o else "–",
                             baseline=fmt(base.get(key), base.get(f"{key}_sigma"))
                             if base else "–",
                             note=str(wind.get("mode") or "") + at if key == "wind_n" else
                             (f"autopilot's: {o.get('source')}" if o else "")))
    for key, axis in (("wind_n_rate", "north"), ("wind_e_rate", "east")):
        if wind.get(key):
            rows.append(_air_row(f"wind {axis} drift", "m/s per min", wind[key], factor=60.0))
    ws = wind_speed(wind)
    if ws is not None and ws["calm"]:
        rows.append(_text_row("wind speed, from", "m/s", ws["text"].removesuffix(" m/s"),
                              "the speed is below its own 1σ: no direction" + at))
    elif ws is not None:
        rows.append(_text_row("wind speed, from", "m/s, deg",
                              f"{ws['speed']:.3g} from {ws['from_deg']:.0f}",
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
    rmse = num(asp.get("rmse_mps"))
    if rmse is not None:
        out.append(f"airspeed fit RMS residual {rmse:.3g} m/s (true-airspeed units)")
    base = asp.get("baseline") or {}
    if base:
        out.append(f"baseline ({base.get('method', 'GPS wind triangle')}): over the used "
                   f"segments, {base.get('samples')} samples, heading change "
                   f"{float(base.get('heading_change_deg') or 0):.0f} deg, RMS residual "
                   f"{float(base.get('rmse_mps') or 0):.3g} m/s")
    return out


def air_data_card(result: Mapping[str, Any]) -> dict[str, str] | None:
    """The summary's air-data card: the ratio parameter logged -> new (``text``), its name
    (``what``) and the airspeed scale error (``scale``); None without a ratio estimate."""
    asp = (result.get("air_data") or {}).get("airspeed") or {}
    ratio = asp.get("ratio") or {}
    sc = airspeed_scale_error(asp)
    if ratio.get("estimate") is None:
        return None
    old = ratio.get("logged")
    return {"text": (f"{old:.4g} → " if old is not None else "") + f"{ratio['estimate']:.4g}",
            "what": str(ratio["parameter"]),
            "scale": "" if sc is None else (
                f"airspeed reads {sc['value']:+.1f}"
                + ("" if sc["sigma"] is None else f" ± {sc['sigma']:.1g}") + " %")}
