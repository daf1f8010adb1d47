"""The Markdown report (for a CI comment or a ticket) and the tables both reports share.

:func:`parameter_rows` and :func:`segment_rows` turn a ``fprlog.calibration/1``
result into display rows (units for people: gyro biases in deg/s,
accelerometer biases in mg, gain errors ``gain - 1`` in %; the JSON stays SI);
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
           "render_markdown", "template_environment", "rest_lines"]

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
        rest=rest_lines(result))


def rest_lines(result: Mapping[str, Any]) -> list[str]:
    """What the rest windows say (:func:`fprlog.report.text.render_rest`), a line each."""
    from fprlog.report.text import render_rest

    return [ln.strip() for ln in render_rest((result.get("references") or {}).get("rest"))
            if ln.strip()]
