"""Comparisons between the output-error estimate, the UKF baseline, the onboard estimator and
the rest windows.

Each disagreement beyond its limit becomes one warning line with the numbers.
Limits: gyro biases 0.1 deg/s about x and y and 0.3 deg/s about z against the
onboard estimator (the acceptance limits of issue 8), accelerometer biases
0.1 m/s^2; against the UKF, 3 combined sigmas (and at least a tenth of those
limits, so tiny sigmas do not flag rounding), against the estimate the report shows
and, where the rest windows entered it, the flight's own estimate before them.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

__all__ = ["ONBOARD_LIMITS", "comparison_warnings", "ukf_warnings", "differences", "rest_block",
           "rest_warnings"]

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


def _pm(name: str, v: float, s: float | None) -> str:
    """``value +- sigma unit`` in the warnings' units (gyro biases deg/s)."""
    s = float(s or 0.0)
    if name.startswith("gyro_bias"):
        return f"{math.degrees(v):.4f} +- {math.degrees(s):.4f} deg/s"
    if name.startswith("accel_bias"):
        return f"{v:.4f} +- {s:.4f} m/s^2"
    return f"{v:.5f} +- {s:.5f}"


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
                        onboard: Mapping[str, Any] | None) -> list[str]:
    """Warning lines for disagreements with the onboard estimator."""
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
    return warns


def _disagree(p: Mapping[str, Any], u: Mapping[str, Any], name: str) -> tuple[bool, float, float]:
    """(beyond the limit, |p - u|, 3 combined sigmas) of two estimates of ``name``: the
    limit is 3 sqrt(sigma_p^2 + sigma_u^2), and at least a tenth of the onboard limit."""
    d = abs(float(p["value"]) - float(u["value"]))
    three = 3.0 * math.hypot(float(p.get("sigma") or 0.0), float(u.get("sigma") or 0.0))
    return d > max(three, 0.1 * ONBOARD_LIMITS.get(name, 0.01)), d, three


def ukf_warnings(parameters: Mapping[str, Mapping[str, Any]],
                 ukf: Mapping[str, Mapping[str, Any]] | None,
                 flight_only: Mapping[str, Mapping[str, Any]] | None = None) -> list[str]:
    """One warning per parameter where the UKF and fprlog differ beyond 3 combined sigmas,
    ``|a - b| > 3 sqrt(sigma_a^2 + sigma_b^2)`` (and at least a tenth of
    :data:`ONBOARD_LIMITS`, so tiny sigmas do not flag rounding), naming both values with
    their sigmas.

    ``parameters`` is the estimate the report shows; ``flight_only`` (name -> {value,
    sigma}) the flight's own estimate before the rest windows' zero-motion update
    (:mod:`fprlog.rest_fusion`), which the UKF, running on the flight alone, is also held
    against: the warning says whether that one agrees, and a disagreement with it alone
    is a warning too.
    """
    warns = []
    flight_only = flight_only or {}
    for n in differences(parameters, ukf):
        p, u = parameters[n], (ukf or {})[n]
        off, d, three = _disagree(p, u, n)
        alone = flight_only.get(n)
        off_alone = False
        if alone is not None and alone.get("value") is not None:
            off_alone, d_alone, three_alone = _disagree(alone, u, n)
        if off:
            line = (f"{n}: UKF {_pm(n, u['value'], u.get('sigma'))} and fprlog "
                    f"{_pm(n, p['value'], p.get('sigma'))} differ by {_human(n, d)}, beyond 3 "
                    f"combined sigmas ({_human(n, three)})")
            if alone is not None and alone.get("value") is not None:
                line += (f"; fprlog's estimate from the flight alone (without the rest windows, "
                         f"which the UKF does not use), "
                         f"{_pm(n, alone['value'], alone.get('sigma'))}, "
                         + ("differs from the UKF too" if off_alone else
                            "agrees with the UKF within 3 combined sigmas"))
            warns.append(line)
        elif off_alone:
            warns.append(f"{n}: UKF {_pm(n, u['value'], u.get('sigma'))} and fprlog's estimate "
                         f"from the flight alone (before the rest windows' update) "
                         f"{_pm(n, alone['value'], alone.get('sigma'))} differ by "
                         f"{_human(n, d_alone)}, beyond 3 combined sigmas "
                         f"({_human(n, three_alone)})")
    return warns


def _effective_z(parameters: Mapping[str, Any]) -> tuple[float, float] | None:
    """fprlog's z accelerometer effective bias at -g, ``bias + (gain - 1)(-g)``, and sigma."""
    b, k = parameters.get("accel_bias_z") or {}, parameters.get("accel_gain_z") or {}
    if b.get("effective_value") is not None:
        return float(b["effective_value"]), float(b["effective_sigma"])
    if not b.get("identifiable") or b.get("sigma") is None:
        return None
    g = 9.80665
    gain = float(k.get("value", 1.0)) if k.get("identifiable") else 1.0
    sk = float(k.get("sigma") or 0.0) if k.get("identifiable") else 0.0
    return float(b["value"]) - (gain - 1.0) * g, math.hypot(float(b["sigma"]), g * sk)


def rest_block(rest, fusion, parameters: Mapping[str, Any], options) -> dict[str, Any] | None:
    """The report's ``references.rest``: :meth:`fprlog.rest.RestReference.as_json` plus

    ``used_in_fit`` (the windows entered the estimate, :mod:`fprlog.rest_fusion`),
    ``stability_sigma`` (rad/s), ``flight_only`` (the flight fit's own gyro biases,
    before the windows' update) and ``comparison``: per gyro axis the flight-only
    estimate minus the rest reading, their combined 1-sigma (flight, rest, stability)
    and whether they agree within 3 of them; for the z accelerometer, fprlog's effective
    bias at -g against the rest windows' (``accel_bias_z_effective``).
    """
    if rest is None:
        return None
    from fprlog.rest_fusion import stability_sigma

    out = rest.as_json()
    stab = getattr(options, "rest_stability", None)
    stab = float(stab) if stab is not None else stability_sigma(rest)
    flight = dict(fusion.flight_only) if fusion is not None else {
        n: {"value": p["value"], "sigma": p["sigma"]} for n, p in parameters.items()
        if n.startswith("gyro_bias") and p.get("identifiable") and p.get("sigma") is not None}
    comparison: dict[str, Any] = {}
    for n, ref in rest.parameters.items():
        if n.startswith("gyro_bias") and n in flight:
            f = flight[n]
            comb = math.sqrt(f["sigma"] ** 2 + ref["sigma"] ** 2 + stab ** 2)
            d = f["value"] - ref["value"]
            comparison[n] = {"difference": d, "combined_sigma": comb,
                             "agree": bool(abs(d) <= 3.0 * comb)}
    eff = _effective_z(parameters)
    ref = rest.parameters.get("accel_bias_z_effective")
    if eff is not None and ref is not None:
        comb = math.hypot(eff[1], ref["sigma"])
        comparison["accel_bias_z_effective"] = {
            "fprlog": eff[0], "difference": eff[0] - ref["value"], "combined_sigma": comb,
            "agree": bool(abs(eff[0] - ref["value"]) <= 3.0 * comb)}
    out.update(used_in_fit=fusion is not None and bool(fusion.used), stability_sigma=stab,
               flight_only=flight, comparison=comparison)
    return out


def rest_warnings(block: Mapping[str, Any] | None) -> list[str]:
    """One warning per reference the flight's estimate disagrees with beyond 3 sigmas."""
    if not block:
        return []
    out = []
    for n, c in (block.get("comparison") or {}).items():
        if c["agree"]:
            continue
        if n.startswith("gyro_bias"):
            d, s = math.degrees(c["difference"]), math.degrees(c["combined_sigma"])
            out.append(f"{n}: the flight alone gives {d:+.4f} deg/s from the rest windows' "
                       f"reading, beyond 3 combined sigmas ({3 * s:.4f} deg/s): the bias "
                       "changed between ground and flight, or the flight's estimate is off")
        else:
            out.append(f"{n}: fprlog's effective z bias at -g is {c['difference']:+.4f} m/s^2 "
                       f"from the rest windows' |accel| - g reading, beyond 3 combined sigmas "
                       f"({3 * c['combined_sigma']:.4f} m/s^2)")
    drift = block.get("drift") or {}
    for axis, sig, rate in zip("xyz", drift.get("significant") or [], drift.get("rate") or []):
        if sig:
            out.append(f"gyro_bias_{axis} drifted {math.degrees(rate) * 60:+.4f} deg/s per "
                       f"minute between the first and last rest window "
                       f"({drift['span_s']:.0f} s apart)")
    return out
