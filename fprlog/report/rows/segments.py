"""The segments section's rows: each segment's window, maneuver, use and excitation scores,
the excitation table with a shade per score, and the captions of the outputs' figures."""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from fprlog.calibrate.result import Histories
from fprlog.report.rows.parameters import PARAM_ORDER
from fprlog.report.units import channel_unit

__all__ = ["segment_rows", "excitation_table", "output_captions"]


def segment_rows(result: Mapping[str, Any]) -> list[dict[str, Any]]:
    """One row per segment: window, duration, maneuver, used, reason, best excitation scores."""
    rows = []
    segs = sorted(result.get("segments") or [], key=lambda s: float(s["t_start"]))
    for k, s in enumerate(segs):
        exc = s.get("excitation") or {}
        top = sorted(exc.items(), key=lambda kv: -float(kv[1]))[:4]
        rows.append({
            "index": str(k), "window": f"{float(s['t_start']):.1f}–{float(s['t_end']):.1f}",
            "duration": f"{float(s['t_end']) - float(s['t_start']):.1f}",
            "kind": str(s.get("kind", "")), "used": "yes" if s.get("used", True) else "no",
            "reason": str(s.get("reason", "")),
            "excitation": ", ".join(f"{n} {float(v):.2f}" for n, v in top) or "–",
            "excitation_all": {n: f"{float(v):.2f}" for n, v in exc.items()},
        })
    return rows


def excitation_table(result: Mapping[str, Any]) -> dict[str, Any]:
    """Segment x parameter excitation scores (0..1) with a cell shade for each: ``names``
    (the parameters), ``short`` (their column heads), ``rows`` (the segment rows, each with
    ``cells``: text and CSS style)."""
    segs = segment_rows(result)
    names = [n for n in PARAM_ORDER if any(n in s["excitation_all"] for s in segs)]
    rows = []
    for s in segs:
        cells = []
        for n in names:
            v = s["excitation_all"].get(n)
            x = min(max(float(v), 0.0), 1.0) if v is not None else None
            cells.append({"text": v if v is not None else "–",
                          "style": "" if x is None else
                          f"background: rgba(33, 102, 172, {0.08 + 0.8 * x:.2f});"
                          f"color: {'#fff' if x > 0.55 else '#222'}"})
        rows.append({**s, "cells": cells})
    short = [n.replace("gyro_", "g.").replace("accel_", "a.").replace("bias_", "b").replace(
        "gain_", "k") for n in names]
    return {"names": names, "short": short, "rows": rows}


#: up to this many segments a figure's caption lists each one's RMS residual
CAPTION_SEGMENTS = 10


def output_captions(h: Histories) -> dict[str, str]:
    """channel -> the caption of its figure: the RMS residual of each used segment in the
    channel's display unit, or beyond :data:`CAPTION_SEGMENTS` segments their median,
    smallest and largest (with the segment)."""
    out = {}
    for ch in h.channels():
        traces = [o for o in h.outputs if o.channel == ch]
        unit, f = channel_unit(traces[0].unit)
        if len(traces) <= CAPTION_SEGMENTS:
            rms = ", ".join(f"seg {o.segment}: {o.rmse * f:.3g}" for o in traces)
            out[ch] = f"{ch}: RMS residual ({unit}) {rms}"
            continue
        by = sorted(traces, key=lambda o: o.rmse)
        med = float(np.median([o.rmse for o in traces])) * f
        out[ch] = (f"{ch}: RMS residual ({unit}) over {len(traces)} segments: median "
                   f"{med:.3g}, smallest {by[0].rmse * f:.3g} (seg {by[0].segment}), largest "
                   f"{by[-1].rmse * f:.3g} (seg {by[-1].segment})")
    return out
