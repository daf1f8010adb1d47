"""The IMU instances side by side: one row per sensor parameter, a column per IMU
(value and 1-sigma in display units, :mod:`fprlog.report.units`) and, for each further IMU,
its difference to the primary with the difference's own sigma (correlated through the
common flight, :mod:`fprlog.calibrate.imus`) and how many sigmas that is."""

from __future__ import annotations

from typing import Any, Mapping

from fprlog.report.rows.parameters import PARAM_ORDER, is_held
from fprlog.report.units import fmt, human_unit, num

__all__ = ["imu_columns", "imu_rows"]


def imu_columns(result: Mapping[str, Any]) -> list[dict[str, Any]]:
    """One entry per IMU block of ``result["imus"]``: instance, source, primary, label
    (``IMU 0 (RAW_IMU)``), skipped (the reason, or "")."""
    return [{"instance": b.get("instance"), "source": b.get("source") or "",
             "primary": bool(b.get("primary")), "skipped": b.get("skipped") or "",
             "label": f"IMU {b.get('instance')} ({b.get('source')})"}
            for b in result.get("imus") or []]


def imu_rows(result: Mapping[str, Any]) -> list[dict[str, Any]]:
    """One row per sensor parameter any IMU block gives (empty without ``imus``).

    Keys: name, unit, cells (one text per IMU block: ``value ± sigma``, ``held``, ``–``),
    values (the numbers shown, None when held or absent), diffs (one per further IMU:
    text ``value ± sigma``, z (sigmas, net of the IMUs' positions) and the number shown),
    flagged (any |z| beyond 3).
    """
    blocks = result.get("imus") or []
    names = [n for n in PARAM_ORDER if any(n in (b.get("parameters") or {}) for b in blocks)]
    rows = []
    for n in names:
        unit, f, off = human_unit(n)
        cells, values, diffs = [], [], []
        for b in blocks:
            p = (b.get("parameters") or {}).get(n)
            if not p:
                cells.append("–"), values.append(None)
            elif is_held(n, p):
                cells.append("held"), values.append(None)
            else:
                cells.append(fmt(p.get("value"), p.get("sigma"), f, off))
                values.append((float(p["value"]) - off) * f)
            if b.get("primary"):
                continue
            d = (b.get("differences") or {}).get(n)
            z = num(d.get("z")) if d else None
            diffs.append({"text": fmt(d.get("value"), d.get("sigma"), f) if d else "–",
                          "z": z, "shown": num(d.get("value")) * f if d else None})
        rows.append({"name": n, "unit": unit, "cells": cells, "values": values,
                     "diffs": diffs,
                     "flagged": any(x["z"] is not None and abs(x["z"]) > 3 for x in diffs)})
    return rows
