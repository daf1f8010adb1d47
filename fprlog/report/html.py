"""The self-contained HTML post-flight report.

:func:`render_html` fills ``templates/report.html.j2`` (jinja2, autoescape on)
with a ``fprlog.calibration/1`` result, its rebuilt time histories
(:mod:`fprlog.calibrate.histories`) and the figures of
:mod:`fprlog.report.plots`, inlined as ``data:`` URIs: one file, no network,
no scripts. Sections (their ``id`` attributes, :data:`SECTION_IDS`): summary
(the key numbers and the warnings), the parameter table (output-error estimate,
1-sigma, identifiability with the reasons, UKF, onboard EKF) with a figure of
the estimates beside their references, the air data (the ``air_data`` block's
table: the airspeed sensor's pressure scale, scale error and offset, the ratio
parameter logged and new beside the autopilot's own estimate, the wind beside the
autopilot's, the vanes; figures of the airspeed reading against the model, the
wind against the autopilot's over time, and the reconstructed angle of attack and
sideslip with the vanes' readings), the segments with maneuver and the
excitation of every parameter, the NED track coloured by segment, measured vs
reconstructed outputs with residuals, the UKF's
parameter histories with 1-sigma bands, the onboard estimator's bias
histories, the log's health (streams, rates, gaps, repairs) and the versions
and options used.
"""

from __future__ import annotations

import json
import platform
from importlib import metadata
from typing import Any, Mapping

from fprlog.calibrate.result import Histories
from fprlog.report import plots
from fprlog.report.markdown import (PARAM_ORDER, air_data_info, air_data_rows, fit_rows,
                                    log_info, nuisance_rows, parameter_rows, rest_lines,
                                    segment_rows, template_environment)
from fprlog.report.compass_plots import compass_section
from fprlog.report.text import LEGEND, is_held, split_warnings

__all__ = ["SECTION_IDS", "render_html", "library_versions"]

#: the ``id`` of every section of the HTML report, in page order
SECTION_IDS = ("summary", "parameters", "air", "compass", "segments", "track", "outputs", "ukf",
               "onboard", "health", "versions")
_BIAS = [f"{k}_{a}" for k in ("gyro_bias", "accel_bias") for a in "xyz"]
_GAINS = [f"{k}_{a}" for k in ("gyro_gain", "accel_gain") for a in "xyz"]


def library_versions() -> dict[str, str]:
    """Versions of Python and of the libraries behind the result and the report."""
    out = {"python": platform.python_version()}
    for dist in ("fprlog", "numpy", "scipy", "pymavlink", "pyulog", "filterpy", "numba",
                 "matplotlib", "jinja2"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def _json(value: Any) -> str:
    return json.dumps(value, indent=2, sort_keys=True, default=str)


def _figures(h: Histories) -> dict[str, Any]:
    outputs = []
    for ch in h.channels():
        traces = [o for o in h.outputs if o.channel == ch]
        unit, f = plots.DISPLAY.get(traces[0].unit, (traces[0].unit, 1.0))
        rms = ", ".join(f"seg {o.segment}: {o.rmse * f:.3g}" for o in traces)
        outputs.append({"channel": ch, "uri": plots.output_figure(h, ch),
                        "caption": f"{ch}: RMS residual ({unit}) {rms}"})
    ukf = None
    if h.ukf is not None:
        ukf = {"bias": plots.bias_figure(h.ukf, _BIAS), "source": h.ukf.source,
               "gain": plots.bias_figure(h.ukf, _GAINS) if any(g in h.ukf.values for g in _GAINS)
               else None}
    onboard = [{"uri": plots.bias_figure(t), "source": t.source} for t in h.onboard]
    return {"track": plots.track_figure(h), "outputs": outputs, "ukf": ukf, "onboard": onboard}


def _air(result: Mapping[str, Any], h: Histories) -> dict[str, Any]:
    """The air-data section: its table, what it rests on, and its three figures."""
    air = result.get("air_data") or {}
    ratio = (air.get("airspeed") or {}).get("ratio") or {}
    scale = (air.get("airspeed") or {}).get("airspeed_scale") or {}
    card = None
    if ratio.get("estimate") is not None:
        old = ratio.get("logged")
        card = {"text": (f"{old:.4g} → " if old is not None else "") + f"{ratio['estimate']:.4g}",
                "what": str(ratio["parameter"]),
                "scale": (f"airspeed reads {100 * (float(scale['value']) - 1):+.1f} %"
                          if scale.get("value") is not None else "")}
    return {"present": bool(air), "rows": air_data_rows(result),
            "info": air_data_info(result), "card": card,
            "airspeed": plots.airspeed_figure(h), "wind": plots.wind_figure(h, air.get("wind")),
            "flow": plots.flow_angle_figure(h, air.get("flow_angles")) if air else None,
            "onboard_wind": h.onboard_wind.source if h.onboard_wind is not None else None,
            "vanes": bool(air.get("flow_angles")),
            "drift": bool((air.get("wind") or {}).get("wind_n_rate"))}


def _excitation(result: Mapping[str, Any]) -> dict[str, Any]:
    """Segment x parameter excitation scores (0..1) with a cell shade for each."""
    segs = segment_rows(result)
    names = [n for n in PARAM_ORDER if any(n in s["excitation_all"] for s in segs)]
    rows = []
    for s in segs:
        cells = []
        for n in names:
            v = s["excitation_all"].get(n)
            x = min(max(float(v), 0.0), 1.0) if v is not None else None
            cells.append({"text": v if v is not None else "–",
                          "style": "" if x is None else
                          f"background: rgba(33, 102, 172, {0.08 + 0.8 * x:.2f});"
                          f"color: {'#fff' if x > 0.55 else '#222'}"})
        rows.append({**s, "cells": cells})
    short = [n.replace("gyro_", "g.").replace("accel_", "a.").replace("bias_", "b").replace(
        "gain_", "k") for n in names]
    return {"names": names, "short": short, "rows": rows}


def _verdict(result: Mapping[str, Any], warnings: list[str]) -> dict[str, Any]:
    """The few numbers a reader wants first."""
    params = {n: p for n, p in (result.get("parameters") or {}).items() if n in PARAM_ORDER}
    ident = [n for n, p in params.items() if p.get("identifiable")]
    held = [n for n, p in params.items() if is_held(n, p)]
    segs = result.get("segments") or []
    used = [s for s in segs if s.get("used")]
    log = result.get("log") or {}
    method = result.get("method") or {}
    ukf = result.get("ukf") or {}
    return {"identified": len(ident), "requested": len(params), "held": held,
            "used": len(used), "segments": len(segs),
            "used_s": sum(float(s["t_end"]) - float(s["t_start"]) for s in used),
            "imu_rate": float(log.get("imu_rate_hz") or 0.0),
            "nfev": method.get("nfev") if isinstance(method, Mapping) else None,
            "success": method.get("success") if isinstance(method, Mapping) else None,
            "warnings": len(warnings), "ukf": bool(ukf),
            "onboard": (result.get("onboard") or {}).get("source"),
            "rest": bool((result.get("references") or {}).get("rest"))}


def _health(summary: Mapping[str, Any]) -> dict[str, Any]:
    streams = []
    for s in summary.get("streams", []):
        r = s.get("repairs", {})
        gaps = r.get("gaps") or []
        streams.append({
            "name": s["name"], "source": s.get("source", ""), "count": s.get("count", 0),
            "span": (f"{s['t_start_s']:.1f}–{s['t_end_s']:.1f}"
                     if s.get("t_start_s") is not None else "–"),
            "rate": f"{s['rate_hz']:.1f}" if s.get("rate_hz") else "–",
            "median_rate": f"{s['median_rate_hz']:.1f}" if s.get("median_rate_hz") else "–",
            "largest_gap": f"{s['largest_gap_s']:.2f}" if s.get("largest_gap_s") else "–",
            "gaps": len(gaps),
            "dropped": (r.get("duplicate_timestamps", 0) + r.get("backward_timestamps", 0)
                        + r.get("invalid_values", 0)),
            "notes": "; ".join(r.get("notes") or []),
        })
    return {"streams": streams, "gps": summary.get("gps") or {},
            "repairs": summary.get("repairs") or {}, "notes": summary.get("notes") or [],
            "corrupt_packets": summary.get("corrupt_packets", 0),
            "vehicle": summary.get("vehicle_type"), "autopilot": summary.get("autopilot"),
            "firmware": summary.get("firmware"), "onboard": summary.get("onboard_bias")}


def render_html(result: Mapping[str, Any], histories: Histories, *,
                title: str | None = None) -> str:
    """The HTML report of a result and its histories, as one self-contained page.

    Parameters
    ----------
    result : mapping
        A ``fprlog.calibration/1`` JSON report.
    histories : Histories
        From :mod:`fprlog.calibrate.histories`.
    title : str, optional
        Page title; default from the log's file name.

    Returns
    -------
    str
        The page (UTF-8 text).
    """
    log = log_info(result)
    method = result.get("method") or {}
    reasons, warnings = split_warnings(result)
    ctx = {
        "title": title or f"fprlog report: {log['path'].rsplit('/', 1)[-1]}",
        "log": log, "version": str(result.get("fprlog_version", "?")),
        "schema": str(result.get("schema", "?")),
        "method_name": str(method.get("name", "?")) if isinstance(method, Mapping) else str(method),
        "method_json": _json(method), "timing": result.get("timing") or {},
        "warnings": warnings, "reasons": reasons, "notes": list(histories.notes),
        "verdict": _verdict(result, warnings), "legend": LEGEND,
        "params": parameter_rows(result), "nuisance": nuisance_rows(result),
        "comparison": plots.comparison_figure(result), "excitation": _excitation(result),
        "segments": segment_rows(result),
        "fit": fit_rows(result), "figures": _figures(histories),
        "health": _health(histories.summary), "versions": library_versions(),
        "ukf_json": _json({k: v for k, v in (result.get("ukf") or {}).items()
                           if k not in ("parameters",)}) if result.get("ukf") else None,
        "onboard_source": (result.get("onboard") or {}).get("source"),
        "section_ids": SECTION_IDS, "rest": rest_lines(result), "air": _air(result, histories),
        "compass": compass_section(result, histories),
    }
    return template_environment(True).get_template("report.html.j2").render(**ctx)
