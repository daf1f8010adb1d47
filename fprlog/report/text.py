"""The terminal report of ``fprlog calibrate``: one table row per sensor parameter.

Units for people: gyro biases in deg/s, accelerometer biases in mg (1 mg =
9.80665e-3 m/s^2), gains as the error ``gain - 1`` in %; the JSON report stays
SI. Columns: estimate, 1-sigma, identifiable, the UKF's value, the onboard
estimator's value. Non-identifiable parameters show their nominal value and
``no`` with the reason below the table.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

__all__ = ["human_unit", "to_human", "render_table", "render_report"]

_G0 = 9.80665


def human_unit(name: str) -> tuple[str, float, float]:
    """(unit, factor, offset) of a parameter: shown = (SI - offset) * factor."""
    if name.startswith("gyro_bias"):
        return "deg/s", 180.0 / math.pi, 0.0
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


def render_table(report: Mapping[str, Any]) -> str:
    """The parameter table of a ``fprlog.calibration/1`` report, as text."""
    params = report.get("parameters") or {}
    ukf = _section(report.get("ukf"))
    onb = _section(report.get("onboard"))
    head = (f"{'parameter':<16} {'unit':<6} {'estimate':>9} {'1-sigma':>9} {'ident.':>6} "
            f"{'UKF':>9} {'onboard':>9}")
    lines = [head, "-" * len(head)]
    for name, p in params.items():
        unit = human_unit(name)[0]
        u, o = ukf.get(name) or {}, onb.get(name) or {}
        ident = "yes" if p.get("identifiable") else "no"
        uv = to_human(name, u.get("value")) if u.get("identifiable", True) else None
        lines.append(f"{name:<16} {unit:<6} {_cell(to_human(name, p.get('value')))} "
                     f"{_cell(to_human(name, p.get('sigma'), sigma=True))} {ident:>6} "
                     f"{_cell(uv)} {_cell(to_human(name, o.get('value')))}")
    return "\n".join(lines)


def render_report(report: Mapping[str, Any]) -> str:
    """The whole terminal report: header, table, fit, warnings, timing."""
    lg = report.get("log") or {}
    segs = report.get("segments") or []
    used = [s for s in segs if s.get("used")]
    m = report.get("method") or {}
    onb = report.get("onboard") or {}
    out = [f"fprlog calibration of {lg.get('path')} ({lg.get('format')}, "
           f"{lg.get('vehicle') or 'vehicle ?'}, {lg.get('firmware') or 'firmware ?'})",
           f"IMU {lg.get('imu')} at {lg.get('imu_rate_hz', 0):.0f} Hz; {len(used)} of "
           f"{len(segs)} segments used ({sum(s['t_end'] - s['t_start'] for s in used):.0f} s); "
           f"method {m.get('name')} ({m.get('nfev')} simulations)",
           ""]
    out.append(render_table(report))
    notes = [f"  {n}: {p.get('reason')}" for n, p in (report.get("parameters") or {}).items()
             if not p.get("identifiable")]
    if notes:
        out += ["", "not identifiable (held at nominal):", *notes]
    if onb:
        out += ["", f"onboard: {onb.get('source')} ({onb.get('selection')})"]
    fit = report.get("fit") or {}
    if fit:
        out += ["", "fit RMSE: " + ", ".join(
            f"{ch} {f['rmse']:.3g} {f['unit']}" for ch, f in fit.items()
            if f.get("rmse") is not None)]
    warns = report.get("warnings") or []
    if warns:
        out += ["", "warnings:", *[f"  - {w}" for w in warns]]
    timing = report.get("timing") or {}
    if timing:
        out += ["", "timing: " + ", ".join(f"{k} {v:.2f} s" for k, v in timing.items())]
    return "\n".join(out)
