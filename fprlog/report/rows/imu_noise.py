"""The IMU noise measured in the rest windows (the result's ``imu_noise`` block,
:mod:`fprlog.imu_noise`) as display lines: per sensor the random walk and bias
instability of each axis with the tau they were read at, what the error model used, and
the temperature slopes. Gyro figures in deg/sqrt(h) and deg/h, accelerometer figures in
m/s/sqrt(s) and mg (display units; the JSON stays SI)."""

from __future__ import annotations

import math
import re
from typing import Any, Mapping

from fprlog.report.units import G0

__all__ = ["imu_noise_lines"]

_DEG_H = math.degrees(1.0) * 3600.0


def _rw(a: str, v: Mapping[str, Any]) -> str:
    n = v.get("random_walk")
    if n is None:
        return f"{a[-1]} - ({v.get('random_walk_status')})"
    s = v.get("random_walk_sigma") or 0.0
    if a.startswith("gyro"):
        k = math.degrees(1.0) * 60.0
        return f"{a[-1]} {n * k:.3g} +- {s * k:.2g}"
    return f"{a[-1]} {n:.3g} +- {s:.2g}"


def _bi(a: str, v: Mapping[str, Any]) -> str:
    b = v.get("bias_instability")
    if b is None:
        return f"{a[-1]} - ({v.get('bias_instability_status')})"
    k = _DEG_H if a.startswith("gyro") else 1000.0 / G0
    bound = "< " if str(v.get("bias_instability_status", "")).startswith("too short") else ""
    s = v.get("bias_instability_sigma")
    pm = f" +- {s * k:.2g}" if s else ""
    return f"{a[-1]} {bound}{b * k:.3g}{pm} at {v.get('bias_instability_tau_s'):.3g} s"


def imu_noise_lines(result: Mapping[str, Any]) -> list[str]:
    """A line each: the window, the gyro's and accelerometer's random walk and bias
    instability, what the error model used, and the temperature slopes (none without a
    measurement)."""
    block = result.get("imu_noise")
    if not block or not block.get("axes"):
        return []
    axes = block["axes"]
    out = [f"IMU noise (Allan deviation, rest window {block['window_s']:.0f} s at "
           f"{block['rate_hz']:.0f} Hz, read to tau = {block['reliable_tau_max_s']:.2g} s = "
           "T/10; random walk: the slope -1/2 line at tau = 1 s, bias instability: the "
           "floor / 0.664)"]
    g = [a for a in axes if a.startswith("gyro")]
    c = [a for a in axes if a.startswith("accel")]
    out.append("gyro angle random walk (deg/sqrt(h)): " + ", ".join(_rw(a, axes[a]) for a in g))
    out.append("gyro bias instability (deg/h): " + ", ".join(_bi(a, axes[a]) for a in g))
    out.append("accel velocity random walk (m/s/sqrt(s)): "
               + ", ".join(_rw(a, axes[a]) for a in c))
    out.append("accel bias instability (mg): " + ", ".join(_bi(a, axes[a]) for a in c))
    if any(str(axes[a].get("bias_instability_status", "")).startswith("too short")
           for a in axes):
        out.append("'<': too short, the curve still falls at T/10 (an upper bound)")
    used = block.get("used") or {}
    rate = float((result.get("log") or {}).get("imu_rate_hz") or 0.0)
    ratios = [f"{a} {u['flight_sigma_per_sample'] / (axes[a]['random_walk'] * rate ** 0.5):.2g}"
              for a, u in used.items() if "flight_sigma_per_sample" in u and rate > 0
              and (axes.get(a) or {}).get("random_walk")]
    if ratios:
        out.append("flight's white noise over the rest's (above 2: vibration or motion, the "
                   "flight's kept): " + ", ".join(ratios))
    if used:
        # the ratio is on the line above: one group per kind of source
        kind = {a: re.sub(r"[\d.]+ x the rest's: ", "", u["source"]) for a, u in used.items()}
        out.append("error model's IMU noise: " + "; ".join(
            f"{src} ({', '.join(a for a in used if kind[a] == src)})"
            for src in dict.fromkeys(kind.values())))
    temp = block.get("temperature") or {}
    tax = temp.get("axes") or {}
    if tax:
        ok = [a for a in tax if tax[a].get("identifiable")]
        if ok:
            cells = [f"{a} {tax[a]['slope']:+.2g} +- {tax[a]['sigma']:.2g} {tax[a]['unit']}"
                     for a in ok]
            out.append(f"bias temperature slope (the IMU temperature spans "
                       f"{temp.get('span_c'):.1f} degC over the rest windows): "
                       + ", ".join(cells))
            out.append("reason: " + str(tax[ok[0]].get("reason")))
            out.append("apply it with " + str(temp.get("apply_with")))
        else:
            out.append("bias temperature slope: not identifiable: "
                       + str(next(iter(tax.values())).get("reason")))
    return out
