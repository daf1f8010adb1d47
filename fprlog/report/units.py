"""Display units and number text for people: the one place a report converts an SI value.

The JSON result stays SI (:mod:`fprlog.calibrate.summary`); every report shows gyro biases
in deg/s, gyro-bias drifts in deg/s per minute, accelerometer biases in mg (1 mg =
9.80665e-3 m/s^2), gains as the gain error ``gain - 1`` in %, the GPS time offset in ms and
angles of an output channel in deg: ``shown = (SI - offset) * factor``
(:func:`human_unit`, :func:`channel_unit`). :func:`num`, :func:`fmt` and :func:`pm` turn
numbers into the reports' text (4 significant digits, sigmas 2).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

__all__ = ["G0", "human_unit", "to_human", "channel_unit", "CHANNEL_DISPLAY", "UNITS_LEGEND",
           "num", "fmt", "pm"]

#: standard gravity (m/s^2): 1 mg = G0 / 1000
G0 = 9.80665
#: SI unit of an output channel -> (display unit, factor), as the figures and the fit show
CHANNEL_DISPLAY = {"rad": ("deg", 180.0 / math.pi), "rad/s": ("deg/s", 180.0 / math.pi),
                   "m": ("m", 1.0), "m/s": ("m/s", 1.0), "m/s^2": ("m/s²", 1.0),
                   "1": ("1", 1.0)}
#: what the table's units mean, printed under the terminal table and the HTML one
UNITS_LEGEND = ("units: gyro bias deg/s; accel bias mg (1 mg = 0.001 g = 9.81e-3 m/s^2);\n"
                "gain rows are the gain error, gain - 1, in % (+1.0 = reads 1 % high); "
                "held = not identifiable, kept at nominal")


def human_unit(name: str) -> tuple[str, float, float]:
    """(unit, factor, offset) of a parameter: shown = (SI - offset) * factor."""
    if name.startswith("gyro_bias"):
        return "deg/s", 180.0 / math.pi, 0.0
    if name.startswith("gyro_drift"):
        return "deg/s/min", 60.0 * 180.0 / math.pi, 0.0
    if name.startswith("accel_bias"):
        return "mg", 1000.0 / G0, 0.0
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


def channel_unit(si_unit: str) -> tuple[str, float]:
    """(display unit, factor) of an output channel's SI unit (angles in deg)."""
    return CHANNEL_DISPLAY.get(si_unit, (si_unit, 1.0))


def num(v: Any) -> float | None:
    """``v`` as a finite float, or None (missing, not a number, NaN or infinite)."""
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def fmt(value: Any, sigma: Any = None, factor: float = 1.0, offset: float = 0.0) -> str:
    """``value ± sigma`` shown as ``(value - offset) * factor`` (4 significant digits, the
    sigma 2), ``–`` without a value."""
    v = num(value)
    if v is None:
        return "–"
    text = f"{(v - offset) * factor:.4g}"
    s = num(sigma)
    return f"{text} ± {s * factor:.2g}" if s is not None else text


def pm(e: Mapping[str, Any] | None, factor: float = 1.0, offset: float = 0.0,
       digits: int = 4) -> str:
    """``value +- sigma`` of a JSON entry ``{value, sigma, identifiable[, held]}`` in display
    units (ASCII, for the terminal): ``held at v`` when held, ``v (not determined)`` when the
    flight does not identify it, ``-`` without a value."""
    if not e or e.get("value") is None:
        return "-"
    v = (float(e["value"]) - offset) * factor
    if e.get("held"):
        return f"held at {v:.{digits}g}"
    if not e.get("identifiable", True):
        return f"{v:.{digits}g} (not determined)"
    sig = e.get("sigma")
    return f"{v:.{digits}g}" + ("" if sig is None else f" +- {float(sig) * factor:.2g}")
