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
excitation of every parameter, the NED track coloured by maneuver, measured vs
reconstructed outputs with residuals, the UKF's
parameter histories with 1-sigma bands, the onboard estimator's bias
histories, the log's health (streams, rates, gaps, repairs) and the versions
and options used.
"""

from __future__ import annotations

from typing import Any, Mapping

from fprlog.calibrate.result import Histories
from fprlog.report import plots
from fprlog.report.rows.air_data import air_data_card, air_data_info, air_data_rows
from fprlog.report.rows.gps_lever import gps_lever_info, gps_lever_rows
from fprlog.report.rows.imu_noise import imu_noise_lines
from fprlog.report.rows.imus import imu_columns, imu_rows
from fprlog.report.rows.parameters import (fit_rows, nuisance_rows, parameter_rows, rest_lines,
                                           split_warnings)
from fprlog.report.rows.segments import excitation_table, output_captions, segment_rows
from fprlog.report.rows.summary import (health, library_versions, log_info, method_rows,
                                        option_rows, verdict)
from fprlog.report.templating import template_environment
from fprlog.report.units import UNITS_LEGEND
from fprlog.report.compass_plots import compass_section

__all__ = ["SECTION_IDS", "render_html"]

#: the ``id`` of every section of the HTML report, in page order
SECTION_IDS = ("summary", "parameters", "air", "compass", "segments", "track", "outputs", "ukf",
               "onboard", "health", "versions")
_BIAS = [f"{k}_{a}" for k in ("gyro_bias", "accel_bias") for a in "xyz"]
_GAINS = [f"{k}_{a}" for k in ("gyro_gain", "accel_gain") for a in "xyz"]


def _figures(h: Histories) -> dict[str, Any]:
    captions = output_captions(h)
    outputs = [{"channel": ch, "uri": plots.output_figure(h, ch), "caption": captions[ch]}
               for ch in h.channels()]
    ukf = None
    if h.ukf is not None:
        ukf = {"bias": plots.bias_figure(h.ukf, _BIAS), "source": h.ukf.source,
               "gain": plots.bias_figure(h.ukf, _GAINS) if any(g in h.ukf.values for g in _GAINS)
               else None}
    onboard = [{"uri": plots.bias_figure(t), "source": t.source} for t in h.onboard]
    return {"track": plots.track_figure(h), "outputs": outputs, "ukf": ukf, "onboard": onboard}


def _air(result: Mapping[str, Any], h: Histories) -> dict[str, Any]:
    """The air-data section: its table, what it rests on, its card and its three figures."""
    air = result.get("air_data") or {}
    return {"present": bool(air), "rows": air_data_rows(result),
            "info": air_data_info(result), "card": air_data_card(result),
            "airspeed": plots.airspeed_figure(h), "wind": plots.wind_figure(h, air.get("wind")),
            "flow": plots.flow_angle_figure(h, air.get("flow_angles")) if air else None,
            "onboard_wind": h.onboard_wind.source if h.onboard_wind is not None else None,
            "vanes": bool(air.get("flow_angles")),
            "drift": bool((air.get("wind") or {}).get("wind_n_rate"))}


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
        "method_rows": method_rows(result), "timing": result.get("timing") or {},
        "warnings": warnings, "reasons": reasons, "notes": list(histories.notes),
        "verdict": verdict(result, warnings), "legend": UNITS_LEGEND,
        "params": parameter_rows(result), "nuisance": nuisance_rows(result),
        "comparison": plots.comparison_figure(result), "excitation": excitation_table(result),
        "segments": segment_rows(result),
        "fit": fit_rows(result), "figures": _figures(histories),
        "health": health(histories.summary), "versions": library_versions(),
        "ukf_rows": option_rows({k: v for k, v in (result.get("ukf") or {}).items()
                                 if k != "parameters"}) if result.get("ukf") else None,
        "onboard_source": (result.get("onboard") or {}).get("source"),
        "section_ids": SECTION_IDS, "rest": rest_lines(result), "air": _air(result, histories),
        "compass": compass_section(result, histories),
        "imu_noise": {"lines": imu_noise_lines(result),
                      "figure": plots.allan_figure(result.get("imu_noise"))},
        "imu_cols": imu_columns(result), "imus": imu_rows(result),
        "lever": gps_lever_rows(result), "lever_info": gps_lever_info(result),
    }
    return template_environment(True).get_template("report.html.j2").render(**ctx)
