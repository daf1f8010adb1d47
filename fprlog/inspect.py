"""What is in a log: the summary behind ``fprlog inspect``.

:func:`inspect_log` reads a log and :func:`summarize` turns a FlightLog into a
JSON-ready dict (schema ``"fprlog.inspect/1"``). Its keys:

``schema``            ``"fprlog.inspect/1"``
``path``, ``size_bytes``
``format``            reader name (``tlog``, ``dataflash``, ``ulog``, ``csv``)
``vehicle_type``      e.g. ``"quadrotor"`` (see :mod:`fprlog.io.vehicle`)
``vehicle_class``     ``"multirotor"``, ``"fixed_wing"``, ``"vtol"``, ...
``autopilot``, ``firmware`` (the banner, null if the log has none),
``firmware_family``   e.g. ``"ArduCopter"`` (ArduPilot logs; from the banner or
                      ``SYSID_SW_TYPE``)
``duration_s``        first to last sample of any stream (s)
``file_span_s``       first to last record of the whole file on the receive
                      clock (tlog only, else null)
``streams``           list, one per stream: ``name`` (``imu[0]``, ``gps[0]``,
                      ``attitude``...), ``kind``, ``source``, ``instance``,
                      ``count``, ``t_start_s``, ``t_end_s``, ``rate_hz`` (mean:
                      (count - 1) / span), ``median_rate_hz``,
                      ``largest_gap_s``, ``repairs`` (as ``Repairs.as_dict``)
``gps``               ``receivers``, ``samples``, ``best_fix_type`` (0-6),
                      ``best_fix`` (name), ``fraction_3d_fix`` (share of
                      samples with fix_type >= 3), ``satellites_max``,
                      ``satellites_median_3d`` (over 3D-fix samples),
                      ``has_3d_fix``
``onboard_bias``      null, or ``source`` (e.g. ``"EKF3 XKF1+XKF2"``),
                      ``cores``, ``axes`` (the bias columns with data)
``mag``               list, one per compass (``FlightLog.mag``): ``name``
                      (``mag[0]``), ``source``, ``instance``, ``count``,
                      ``median_rate_hz``, ``gaps``, ``largest_gap_s``,
                      ``field_median_mgauss`` (median length of the raw
                      field), ``logged_units``, ``undone``, ``saturated``,
                      ``spikes``, ``not_sent``, ``unhealthy`` (dropped
                      sample counts, null where not counted),
                      ``calibration_in_effect`` (the logged parameters)
``motor_load``        null, or ``source`` and ``columns`` (throttle, current)
``repairs``           totals over all streams: ``duplicate_timestamps``,
                      ``backward_timestamps``, ``invalid_values``,
                      ``corrupt_packets`` (the log's count), ``gaps``
``corrupt_packets``   records the reader could not decode
``parameters``        number of autopilot parameters
``notes``             the reader's log-level remarks
"""

from __future__ import annotations

import math
import os
import pathlib
from typing import Any

import numpy as np

from fprlog.flightlog import BIAS_COLUMNS, MAG_COLUMNS, FlightLog, Stream
from fprlog.io import read_log
from fprlog.io.vehicle import vehicle_class

__all__ = ["SCHEMA", "FIX_NAMES", "inspect_log", "summarize", "stream_summary", "gps_summary",
           "mag_summary"]

SCHEMA = "fprlog.inspect/1"
#: MAVLink GPS_FIX_TYPE names
FIX_NAMES = {0: "no GPS", 1: "no fix", 2: "2D", 3: "3D", 4: "DGPS", 5: "RTK float",
             6: "RTK fixed", 7: "static", 8: "PPP"}


def _num(x: Any) -> Any:
    """JSON-safe number: NaN/inf -> None, numpy scalars -> Python."""
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if math.isfinite(x) else None
    return x


def stream_summary(name: str, s: Stream) -> dict[str, Any]:
    """Count, span, rates and repairs of one stream."""
    n = len(s)
    return {
        "name": name, "kind": s.kind, "source": s.source, "instance": int(s.instance),
        "count": n,
        "t_start_s": _num(s.time[0]) if n else None,
        "t_end_s": _num(s.time[-1]) if n else None,
        "rate_hz": _num(s.rate_hz), "median_rate_hz": _num(s.median_rate_hz),
        "largest_gap_s": _num(s.largest_gap),
        "repairs": s.repairs.as_dict(),
    }


def gps_summary(flog: FlightLog) -> dict[str, Any]:
    """Best fix, share of samples with a 3D fix, satellites (over all receivers)."""
    fix = np.concatenate([np.asarray(g["fix_type"], float) for g in flog.gps if "fix_type" in g]
                         or [np.empty(0)])
    sats = np.concatenate([np.asarray(g["satellites"], float) for g in flog.gps if "satellites" in g]
                          or [np.empty(0)])
    fix = fix[np.isfinite(fix)]
    best = int(fix.max()) if fix.size else None
    three_d = fix >= 3
    sats3 = sats[:len(fix)][three_d] if sats.size == fix.size else np.empty(0)
    return {
        "receivers": len(flog.gps),
        "samples": int(fix.size),
        "best_fix_type": best,
        "best_fix": FIX_NAMES.get(best, str(best)) if best is not None else "no GPS data",
        "fraction_3d_fix": _num(three_d.mean()) if fix.size else 0.0,
        "satellites_max": _num(np.nanmax(sats)) if sats.size and np.any(np.isfinite(sats)) else None,
        "satellites_median_3d": _num(np.median(sats3)) if sats3.size else None,
        "has_3d_fix": bool(three_d.any()),
    }


def _bias_summary(flog: FlightLog) -> dict[str, Any] | None:
    if not flog.onboard_bias:
        return None
    first = flog.onboard_bias[0]
    axes = [c for c in BIAS_COLUMNS
            if any(c in s and np.any(np.isfinite(s[c])) for s in flog.onboard_bias)]
    source = first.source.split("[")[0]
    est = first.notes.get("estimator")
    return {"source": f"{est} {source}" if est else source, "cores": len(flog.onboard_bias),
            "axes": axes}


def mag_summary(flog: FlightLog) -> list[dict[str, Any]]:
    """Per compass: rate, gaps, the raw field's median length (mGauss), the dropped-sample
    counts and the calibration that was in effect (see the module docstring)."""
    out = []
    for i, s in enumerate(flog.mag):
        field = np.linalg.norm(s.stack(MAG_COLUMNS), axis=1) if len(s) else np.empty(0)
        n = s.notes
        out.append({
            "name": f"mag[{i}]", "source": s.source, "instance": int(s.instance), "count": len(s),
            "median_rate_hz": _num(s.median_rate_hz), "gaps": len(s.repairs.gaps),
            "largest_gap_s": _num(s.largest_gap),
            "field_median_mgauss": _num(np.median(field)) if field.size else None,
            "logged_units": n.get("logged_units"), "undone": bool(n.get("undone", False)),
            **{k: (int(n[k]) if k in n else None)
               for k in ("saturated", "spikes", "not_sent", "unhealthy")},
            "calibration_in_effect": {k: _num(v) for k, v in
                                      n.get("calibration_in_effect", {}).items()},
        })
    return out


def summarize(flog: FlightLog) -> dict[str, Any]:
    """The inspect summary of a FlightLog (keys in the module docstring)."""
    streams = [stream_summary(k, s) for k, s in flog.streams()]
    totals = {"duplicate_timestamps": 0, "backward_timestamps": 0, "invalid_values": 0, "gaps": 0}
    for st in streams:
        r = st["repairs"]
        for k in ("duplicate_timestamps", "backward_timestamps", "invalid_values"):
            totals[k] += r[k]
        totals["gaps"] += len(r["gaps"])
    totals["corrupt_packets"] = int(flog.corrupt_packets)
    meta = flog.meta
    vtype = meta.get("vehicle_type") or "unknown"
    try:
        size = os.path.getsize(flog.path)
    except OSError:
        size = None
    return {
        "schema": SCHEMA,
        "path": str(flog.path),
        "size_bytes": size,
        "format": flog.format,
        "vehicle_type": vtype,
        "vehicle_class": meta.get("vehicle_class") or vehicle_class(vtype),
        "autopilot": meta.get("autopilot"),
        "firmware": meta.get("firmware"),
        "firmware_family": meta.get("firmware_family"),
        "duration_s": _num(flog.duration),
        "file_span_s": _num(meta.get("file_span_s")),
        "streams": streams,
        "gps": gps_summary(flog),
        "onboard_bias": _bias_summary(flog),
        "mag": mag_summary(flog),
        "motor_load": ({"source": flog.extra["motor_load"].source,
                        "columns": [c for c in ("throttle", "current")
                                    if c in flog.extra["motor_load"]]}
                       if "motor_load" in flog.extra else None),
        "repairs": totals,
        "corrupt_packets": int(flog.corrupt_packets),
        "parameters": len(flog.params),
        "notes": list(flog.notes),
    }


def inspect_log(path: str | os.PathLike, *, format: str | None = None) -> dict[str, Any]:
    """Read ``path`` (any supported format) and summarize it; errors as :func:`fprlog.io.read_log`."""
    return summarize(read_log(pathlib.Path(path), format=format))
