"""The compass section's figures (:class:`fprlog.calibrate.result.CompassTrace`): the field
intensity over time, the heading error against heading, and the samples on the sphere.

Each returns a ``data:image/png;base64`` URI (:func:`fprlog.report.plots.to_data_uri`), or
None when there is nothing to draw. Field in mGauss, angles in deg.
"""

from __future__ import annotations

import numpy as np

from typing import Any, Mapping

from fprlog.calibrate.result import CompassTrace, Histories
from fprlog.report.magnetometer import compass_tables
from fprlog.report.plots import _figure, to_data_uri

__all__ = ["magnitude_figure", "heading_error_figure", "sphere_figure", "compass_section"]

#: at most this many points per series (evenly thinned), to keep the figures small
_MAX_POINTS = 4000


def _thin(n: int) -> slice:
    return slice(None, None, max(1, n // _MAX_POINTS))


def magnitude_figure(tr: CompassTrace) -> str | None:
    """The field intensity as logged and corrected over time, with the reference's."""
    if tr.time.size == 0:
        return None
    k = _thin(tr.time.size)
    fig, ax = _figure(7.5, 2.8)
    a = ax[0, 0]
    a.plot(tr.time[k], np.linalg.norm(tr.logged, axis=1)[k], ".", ms=1.5, color="tab:red",
           label="as logged (calibration in effect)")
    a.plot(tr.time[k], np.linalg.norm(tr.corrected, axis=1)[k], ".", ms=1.5, color="tab:blue",
           label="corrected (new calibration)")
    a.axhline(tr.reference_total_mgauss, color="k", lw=1, ls="--", label="reference (WMM)")
    a.set_xlabel("time (s)")
    a.set_ylabel("|field| (mGauss)")
    a.legend(loc="best", fontsize=7, markerscale=6)
    a.set_title(f"compass {tr.instance} ({tr.source}): field intensity", fontsize=9)
    return to_data_uri(fig)


def heading_error_figure(tr: CompassTrace) -> str | None:
    """The compass heading's error against the reference heading, before and after."""
    if tr.time.size == 0:
        return None
    k = _thin(tr.time.size)
    head = np.mod(tr.heading_deg, 360.0)[k]
    fig, ax = _figure(7.5, 2.8, 1, 2)
    for a, err, what, col in ((ax[0, 0], tr.heading_error_before_deg, "as logged", "tab:red"),
                              (ax[0, 1], tr.heading_error_after_deg, "corrected", "tab:blue")):
        a.plot(head, err[k], ".", ms=1.5, color=col)
        a.axhline(0.0, color="k", lw=0.8)
        a.set_xlim(0, 360)
        a.set_xticks([0, 90, 180, 270, 360])
        a.set_xlabel("heading (deg)")
        a.set_ylabel("heading error (deg)")
        a.set_title(f"{what}: RMS {np.sqrt(np.mean(err ** 2)):.2f} deg, worst "
                    f"{np.max(np.abs(err)):.2f} deg", fontsize=9)
    return to_data_uri(fig)


def sphere_figure(tr: CompassTrace) -> str | None:
    """The raw and corrected samples in three 2-D projections (x-y, x-z, y-z), with the
    reference sphere's circle."""
    if tr.time.size == 0:
        return None
    k = _thin(tr.time.size)
    fig, ax = _figure(9.0, 3.2, 1, 3)
    circle = np.linspace(0, 2 * np.pi, 181)
    r = tr.reference_total_mgauss
    for a, (i, j) in zip(ax[0], ((0, 1), (0, 2), (1, 2))):
        a.plot(tr.raw[k, i], tr.raw[k, j], ".", ms=1.2, color="tab:gray", label="raw")
        a.plot(tr.corrected[k, i], tr.corrected[k, j], ".", ms=1.2, color="tab:blue",
               label="corrected")
        a.plot(r * np.cos(circle), r * np.sin(circle), color="k", lw=0.8, ls="--",
               label="reference radius")
        a.set_aspect("equal", adjustable="datalim")
        a.set_xlabel(f"{'xyz'[i]} (mGauss)")
        a.set_ylabel(f"{'xyz'[j]} (mGauss)")
    ax[0, 0].legend(loc="best", fontsize=7, markerscale=6)
    return to_data_uri(fig)


def compass_section(result: Mapping[str, Any], histories: Histories | None) -> dict[str, Any]:
    """The HTML section's context: :func:`fprlog.report.magnetometer.compass_tables` with
    each compass's three figures (from ``histories.compass``)."""
    ctx = compass_tables(result)
    traces = list(getattr(histories, "compass", []) or [])
    for k, table in enumerate(ctx["compasses"]):
        tr = traces[k] if k < len(traces) else None
        table["figures"] = [] if tr is None else [
            {"uri": magnitude_figure(tr), "caption": "The field intensity as logged (with "
             "the calibration in effect during the flight) and with the new correction, "
             "against the reference field's."},
            {"uri": heading_error_figure(tr), "caption": "The compass's tilt-compensated "
             f"heading (with the reference declination) minus the heading of {tr.attitude}, "
             "against heading: as logged and corrected (the attitude's own error and the "
             "compass's noise included)."},
            {"uri": sphere_figure(tr), "caption": "The raw and corrected samples in the "
             "body axes' three planes, with the reference intensity's circle: corrected "
             "samples lie on the sphere."}]
    return ctx
