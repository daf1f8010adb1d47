"""The GPS antenna's lever arm as display rows: configured, estimate, 1-sigma, per axis (cm).

From the result's ``gps_lever`` block (:mod:`fprlog.calibrate.gps_lever`): the antenna's
position relative to the IMU in body axes, the value the log's parameters configure beside
the flight's estimate; an axis the flight does not determine is held at the configured
value, with the reason.
"""

from __future__ import annotations

from typing import Any, Mapping

__all__ = ["gps_lever_rows", "gps_lever_info", "LEVER_UNIT"]

#: display unit of the lever arm (the JSON holds m)
LEVER_UNIT = "cm"
_CM = 100.0


def _num(v: float | None) -> str:
    return "–" if v is None else f"{v * _CM:+.1f}"


def gps_lever_rows(result: Mapping[str, Any]) -> list[dict[str, str]]:
    """One row per body axis (none without a ``gps_lever`` block).

    Keys: name, unit, configured, value (the estimate, or ``held`` when not identifiable),
    sigma, identifiable (``yes``/``no``), note (the reason where not identifiable).
    """
    block = result.get("gps_lever") or {}
    rows = []
    for name, p in (block.get("parameters") or {}).items():
        ok = bool(p.get("identifiable"))
        rows.append({"name": name, "unit": LEVER_UNIT, "configured": _num(p.get("configured")),
                     "value": _num(p.get("estimate")) if ok else "held",
                     "sigma": _num(p.get("sigma")).lstrip("+") if ok else "–",
                     "identifiable": "yes" if ok else "no",
                     "note": "" if ok else str(p.get("reason") or "")})
    return rows


def gps_lever_info(result: Mapping[str, Any]) -> list[str]:
    """What the configured value rests on: the parameters read, or the note that there were
    none."""
    conf = (result.get("gps_lever") or {}).get("configured") or {}
    if not conf:
        return []
    if conf.get("note"):
        return [str(conf["note"])]
    names = list(conf.get("gps_params") or [])
    imu = list(conf.get("imu_params") or [])
    return ["configured: " + ", ".join(names) + (" less " + ", ".join(imu) if imu else "")
            + " (antenna relative to the IMU, body axes)"]
