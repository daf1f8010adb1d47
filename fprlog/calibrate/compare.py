"""Comparisons between the output-error estimate, the UKF baseline and the onboard estimator.

Each disagreement beyond its limit becomes one warning line with the numbers.
Limits: gyro biases 0.1 deg/s about x and y and 0.3 deg/s about z against the
onboard estimator (the acceptance limits of issue 8), accelerometer biases
0.1 m/s^2; against the UKF, 3 combined sigmas (and at least a tenth of those
limits, so tiny sigmas do not flag rounding).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

__all__ = ["ONBOARD_LIMITS", "comparison_warnings", "differences"]

#: largest |estimate - onboard| (SI) accepted silently
ONBOARD_LIMITS = {
    "gyro_bias_x": math.radians(0.1), "gyro_bias_y": math.radians(0.1),
    "gyro_bias_z": math.radians(0.3),
    "accel_bias_x": 0.1, "accel_bias_y": 0.1, "accel_bias_z": 0.1,
}


def _human(name: str, v: float) -> str:
    if name.startswith("gyro_bias"):
        return f"{math.degrees(v):.3f} deg/s"
    if name.startswith("accel_bias"):
        return f"{v:.3f} m/s^2"
    return f"{v:.5f}"


def differences(parameters: Mapping[str, Mapping[str, Any]],
                other: Mapping[str, Mapping[str, Any]] | None) -> dict[str, float]:
    """``estimate - other`` (SI) for every identifiable parameter both give."""
    out: dict[str, float] = {}
    for n, p in parameters.items():
        o = (other or {}).get(n)
        if o is None or not p.get("identifiable", True) or not o.get("identifiable", True):
            continue
        if p.get("value") is None or o.get("value") is None:
            continue
        out[n] = float(p["value"]) - float(o["value"])
    return out


def comparison_warnings(parameters: Mapping[str, Mapping[str, Any]],
                        onboard: Mapping[str, Any] | None,
                        ukf: Mapping[str, Mapping[str, Any]] | None) -> list[str]:
    """Warning lines for disagreements with the onboard estimator and with the UKF."""
    warns = []
    if onboard:
        src = onboard.get("source", "onboard")
        for n, d in differences(parameters, onboard.get("parameters")).items():
            lim = ONBOARD_LIMITS.get(n)
            if lim is not None and abs(d) > lim:
                warns.append(
                    f"{n}: fprlog {_human(n, parameters[n]['value'])} vs onboard {src} "
                    f"{_human(n, onboard['parameters'][n]['value'])}, difference "
                    f"{_human(n, d)} exceeds {_human(n, lim)}")
        note = onboard.get("imu_note", "")
        if warns and "blend" in note:
            warns.append(f"likely cause of the onboard differences: {src} estimates the bias of "
                         f"a {note}, not of the one IMU calibrated here; compare with the mean "
                         f"of the calibrations of those IMUs (--imu 0, --imu 1)")
    for n, d in differences(parameters, ukf).items():
        s1 = parameters[n].get("sigma") or 0.0
        s2 = (ukf or {})[n].get("sigma") or 0.0
        comb = math.hypot(s1, s2)
        floor = 0.1 * ONBOARD_LIMITS.get(n, 0.01)
        if abs(d) > max(3.0 * comb, floor):
            warns.append(f"{n}: output-error {_human(n, parameters[n]['value'])} and UKF "
                         f"{_human(n, ukf[n]['value'])} differ by {_human(n, d)} "
                         f"(> 3 combined sigmas, {_human(n, 3.0 * comb)})")
    return warns
