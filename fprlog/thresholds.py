"""``--fail-on`` checks: limits on the estimated sensor errors, with units.

Grammar (comma-separated, spaces ignored)::

    check   := target op number [unit]
    target  := gyro_bias | gyro_gain | accel_bias | accel_gain      (all three axes)
             | gyro_bias_x | ... | accel_gain_z                     (one axis)
    op      := ">" | ">="

A check fails when the magnitude of an estimate exceeds the limit: ``|bias|``
for biases, ``|gain - 1|`` for gains. Units: gyro biases ``rad/s``,
``mrad/s``, ``deg/s``, ``deg/h``; accelerometer biases ``m/s^2`` (also
``m/s2``), ``mg``, ``g``; gains ``%``, ``ppm`` or none (a fraction). A number
without a unit is taken in SI. Parameters reported not identifiable are not
checked (they hold their nominal value). Example:
``gyro_bias>0.5deg/s,accel_bias>0.2m/s^2,gyro_gain_z>=2%``. A failed check is
reported in the check's own unit (SI when it gave none), e.g.
``gyro_bias_x = 0.977 deg/s exceeds 0.5 deg/s (gyro_bias>0.5deg/s)``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Mapping

from fprlog.errors import ThresholdExceededError

__all__ = ["Threshold", "parse_fail_on", "check_thresholds", "enforce_thresholds", "UNITS"]

_G0 = 9.80665
#: unit -> (family, factor to SI)
UNITS: dict[str, tuple[str, float]] = {
    "rad/s": ("rate", 1.0), "mrad/s": ("rate", 1e-3),
    "deg/s": ("rate", math.pi / 180.0), "deg/h": ("rate", math.pi / 180.0 / 3600.0),
    "m/s^2": ("accel", 1.0), "m/s2": ("accel", 1.0), "mg": ("accel", _G0 * 1e-3),
    "g": ("accel", _G0),
    "%": ("gain", 1e-2), "ppm": ("gain", 1e-6), "1": ("gain", 1.0),
}
_FAMILY = {"gyro_bias": "rate", "accel_bias": "accel", "gyro_gain": "gain", "accel_gain": "gain"}
#: the unit a check without one is read (and reported) in
_SI = {"rate": "rad/s", "accel": "m/s^2", "gain": "1"}
_RE = re.compile(r"^(?P<target>(?:gyro|accel)_(?:bias|gain)(?:_[xyz])?)\s*(?P<op>>=|>)\s*"
                 r"(?P<num>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(?P<unit>\S*)$")


@dataclass(frozen=True)
class Threshold:
    """One check: ``|estimate|`` (or ``|gain - 1|``) ``op`` ``limit`` (SI) fails.

    ``unit`` is the unit the check was written in (:data:`UNITS`; SI when it gave
    none), in which a failure is reported.
    """

    target: str
    op: str
    limit: float
    text: str
    unit: str = "1"

    def names(self) -> list[str]:
        """Parameter names the check covers."""
        if self.target[-2:] in ("_x", "_y", "_z"):
            return [self.target]
        return [f"{self.target}_{a}" for a in "xyz"]

    def magnitude(self, name: str, value: float) -> float:
        """The checked quantity of one estimate (SI)."""
        return abs(value - 1.0) if "_gain" in name else abs(value)

    def exceeded(self, magnitude: float) -> bool:
        return magnitude >= self.limit if self.op == ">=" else magnitude > self.limit

    def failure(self, name: str, value: float) -> str:
        """The line that says an estimate (SI) fails this check, in the check's unit,
        e.g. ``gyro_bias_x = 0.977 deg/s exceeds 0.5 deg/s (gyro_bias>0.5deg/s)`` or
        ``gyro_gain_z = 0.97 (gain error -3 %) exceeds 2 % (gyro_gain>2%)``."""
        factor = UNITS[self.unit][1]
        shown = "" if self.unit == "1" else f" {self.unit}"
        limit = self.limit / factor
        verb = "reaches" if self.op == ">=" else "exceeds"
        if "_gain" in name:
            err = (value - 1.0) / factor
            lim, mag = _pair(limit, abs(err), self.op)
            head = f"{name} = {value:.6g} (gain error {'+' if err >= 0 else '-'}{mag}{shown})"
        else:
            lim, mag = _pair(limit, abs(value) / factor, self.op)
            head = f"{name} = {'-' if value < 0 else ''}{mag}{shown}"
        tail = " in magnitude" if value < 0 and "_gain" not in name else ""
        return f"{head} {verb} {lim}{shown}{tail} ({self.text})"


def _pair(limit: float, magnitude: float, op: str) -> tuple[str, str]:
    """The limit and a magnitude written with 3 significant digits, more where 3 would
    show a failing magnitude equal to the limit (e.g. 0.5004 > 0.5)."""
    def text(v: float, digits: int) -> str:
        return f"{v:.0f}" if v >= 10 ** digits else f"{v:.{digits}g}"

    for digits in range(3, 10):
        lim, mag = text(limit, digits), text(magnitude, digits)
        if lim != mag or op == ">=":
            break
    return lim, mag


def parse_fail_on(text: str) -> list[Threshold]:
    """Parse a ``--fail-on`` expression.

    Raises
    ------
    ValueError
        Naming the part that is not understood and what is expected.
    """
    out = []
    for part in filter(None, (p.strip() for p in (text or "").split(","))):
        m = _RE.match(part.replace(" ", ""))
        if not m:
            raise ValueError(f"--fail-on: cannot read {part!r}; expected e.g. "
                             "'gyro_bias>0.5deg/s' or 'accel_gain_z>=2%'")
        target, unit = m.group("target"), m.group("unit")
        family = _FAMILY[target.rsplit("_", 1)[0] if target[-2:] in ("_x", "_y", "_z")
                         else target]
        unit = unit or _SI[family]
        if unit:
            if unit not in UNITS:
                raise ValueError(f"--fail-on: unknown unit {unit!r} in {part!r}; "
                                 f"known: {', '.join(UNITS)}")
            ufam, factor = UNITS[unit]
            if ufam != family:
                want = [u for u, (f, _) in UNITS.items() if f == family]
                raise ValueError(f"--fail-on: {target} takes {', '.join(want)}, not {unit!r}")
        limit = float(m.group("num")) * factor
        if limit < 0:
            raise ValueError(f"--fail-on: limit in {part!r} must not be negative")
        out.append(Threshold(target, m.group("op"), limit, part, unit))
    if not out:
        raise ValueError("--fail-on: no check given")
    return out


def check_thresholds(parameters: Mapping[str, Mapping[str, Any]],
                     thresholds: list[Threshold]) -> list[str]:
    """The checks that fail, one line each (empty when all pass).

    Parameters
    ----------
    parameters : mapping
        The report's ``parameters``: name -> {value, unit, identifiable, ...}.
    thresholds : list of Threshold
    """
    failed = []
    for th in thresholds:
        for name in th.names():
            p = parameters.get(name)
            if p is None or not p.get("identifiable", True):
                continue
            value = float(p["value"])
            if th.exceeded(th.magnitude(name, value)):
                failed.append(th.failure(name, value))
    return failed


def enforce_thresholds(parameters: Mapping[str, Mapping[str, Any]],
                       thresholds: list[Threshold], path: str | None = None) -> None:
    """Raise :class:`ThresholdExceededError` (exit code 4) listing the failed checks."""
    failed = check_thresholds(parameters, thresholds)
    if failed:
        raise ThresholdExceededError("; ".join(failed), path)
