"""The summary's and the appendix's rows: the log, the key numbers a reader wants first,
the log's health (streams, rates, gaps, repairs) and the library versions."""

from __future__ import annotations

import platform
from importlib import metadata
from typing import Any, Mapping

from fprlog.report.rows.parameters import PARAM_ORDER, is_held
from fprlog.report.units import num

__all__ = ["log_info", "verdict", "health", "library_versions"]


def log_info(result: Mapping[str, Any]) -> dict[str, str]:
    """The log's path, format, sha256, duration, vehicle and firmware as text."""
    log = result.get("log") or {}
    dur = num(log.get("duration_s"))
    return {"path": str(log.get("path", "?")), "format": str(log.get("format", "?")),
            "sha256": str(log.get("sha256") or "?"),
            "duration": f"{dur:.1f} s" if dur is not None else "?",
            "vehicle": str(log.get("vehicle") or "?"), "firmware": str(log.get("firmware") or "?")}


def verdict(result: Mapping[str, Any], warnings: list[str]) -> dict[str, Any]:
    """The few numbers a reader wants first: sensor parameters identified of those asked
    for and the held ones, segments used and their seconds, the IMU rate, the simulations
    and convergence, the warnings, the references present."""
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


def health(summary: Mapping[str, Any]) -> dict[str, Any]:
    """The log's health (:func:`fprlog.inspect.summarize`): one row per stream (samples,
    span, rates, largest gap, gaps, samples dropped, notes), GPS, repairs, notes."""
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
