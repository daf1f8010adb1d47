"""The summary's and the appendix's rows: the log, the key numbers a reader wants first,
the log's health (streams, rates, gaps, repairs) and the library versions."""

from __future__ import annotations

import platform
from importlib import metadata
from typing import Any, Mapping

from fprlog.report.rows.parameters import PARAM_ORDER, is_held
from fprlog.report.units import num

__all__ = ["log_info", "verdict", "health", "library_versions", "option_rows", "method_rows"]

#: JSON key (dotted path in the ``method`` block) -> (what it is, unit)
_METHOD_LABELS = {
    "name": ("optimizer", ""), "nfev": ("model simulations", ""),
    "nit": ("iterations", ""), "rounds": ("robust reweighting rounds", ""),
    "success": ("converged", ""), "message": ("optimizer's last word", ""),
    "elapsed_s": ("fit time", "s"), "outputs": ("outputs fitted", ""),
    "free_parameters": ("free parameters (sensor, states, offsets, nuisance)", ""),
    "residuals": ("residuals fitted", ""),
    "options.ftol": ("stop: relative cost change below", ""),
    "options.xtol": ("stop: relative step below", ""),
    "options.max_iter": ("at most, iterations per round", ""),
    "robust.loss": ("robust loss", ""), "robust.k": ("robust loss threshold", "sigmas"),
    "robust.reject_beyond": ("residuals rejected beyond", "robust sigmas"),
    "robust.fits": ("fits", ""), "robust.downweighted": ("residuals downweighted", ""),
    "robust.rejected": ("residuals rejected", ""),
}
#: the unit a key's name carries (its suffix), for keys without a label
_SUFFIX_UNITS = (("_radps", "rad/s"), ("_mps2", "m/s²"), ("_mps", "m/s"), ("_rad", "rad"),
                 ("_deg", "deg"), ("_hz", "Hz"), ("_kgpm3", "kg/m³"), ("_pa", "Pa"),
                 ("_c", "°C"), ("_s", "s"), ("_m", "m"))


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


def _value_text(v: Any) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        return ", ".join(_value_text(x) for x in v) or "–"
    return str(v)


def option_rows(block: Mapping[str, Any], labels: Mapping[str, tuple[str, str]] | None = None,
                prefix: str = "") -> list[dict[str, str]]:
    """A nested JSON block as a table, one row per leaf: ``key`` (the dotted JSON path),
    ``option`` (what it is, from ``labels``, else the key), ``value`` (numbers to 4
    significant digits, lists joined, yes / no) and ``unit`` (from ``labels``, else the
    key's suffix: ``_s`` s, ``_hz`` Hz, ``_m`` m, ``_mps`` m/s, ...)."""
    labels = labels or {}
    rows: list[dict[str, str]] = []
    for k, v in block.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping) and v:
            rows += option_rows(v, labels, key + ".")
            continue
        label, unit = labels.get(key, (key, next((u for suf, u in _SUFFIX_UNITS
                                                   if str(k).endswith(suf)), "")))
        rows.append({"key": key, "option": label, "value": _value_text(v), "unit": unit})
    return rows


def method_rows(result: Mapping[str, Any]) -> list[dict[str, str]]:
    """The ``method`` block (the optimizer, its options, what it did, the robust loss) as
    a table of option -> value with units (:func:`option_rows`)."""
    method = result.get("method") or {}
    if not isinstance(method, Mapping):
        return [{"key": "method", "option": "optimizer", "value": str(method), "unit": ""}]
    return option_rows(method, _METHOD_LABELS)
