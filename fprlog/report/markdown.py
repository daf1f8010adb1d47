"""The Markdown report (for a CI comment or a ticket).

:func:`render_markdown` lays out the display rows of :mod:`fprlog.report.rows` (the
parameter table, the rest windows, the not-identifiable reasons, the air data, the
segments, the fit) in ``templates/report.md.j2``; it computes nothing itself.
"""

from __future__ import annotations

from typing import Any, Mapping

from fprlog.report.rows.air_data import air_data_info, air_data_rows
from fprlog.report.rows.gps_lever import gps_lever_info, gps_lever_rows
from fprlog.report.rows.imu_noise import imu_noise_lines
from fprlog.report.rows.imus import imu_columns, imu_rows
from fprlog.report.rows.parameters import (fit_rows, fly_hint, parameter_rows, rest_lines,
                                           split_warnings)
from fprlog.report.rows.segments import segment_rows
from fprlog.report.rows.summary import log_info
from fprlog.report.magnetometer import compass_tables
from fprlog.report.templating import template_environment

__all__ = ["render_markdown"]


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
        estimator=str(method.get("estimator", "output-error") if isinstance(method, Mapping)
                      else "output-error"),
        version=str(result.get("fprlog_version", "?")), html_link=html_link,
        rest=rest_lines(result), air=air_data_rows(result), air_info=air_data_info(result),
        compass=compass_tables(result), imu_noise=imu_noise_lines(result),
        imu_cols=imu_columns(result), imus=imu_rows(result), lever=gps_lever_rows(result),
        lever_info=gps_lever_info(result))
