"""The :class:`FoundSegment` record and :func:`find_segments`, which builds and chooses them.

``segments="auto"``: airborne intervals (:mod:`fprlog.segments.airborne`) minus
IMU, GPS and attitude gaps and IMU over-range (impact) stretches, cut to
``length`` (:mod:`fprlog.segments.splitting`);
each piece is classified and scored. A piece is used when it is at least
``min_length`` long and its mean excitation over the estimated parameters
reaches ``min_score``; with ``max_segments`` only the best-ranked that many are
used. An explicit list of ``(t0, t1)`` windows is taken as asked (clipped to the
data), unless a window holds no data or straddles an IMU gap.
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from fprlog.errors import InsufficientDataError
from fprlog.segments.airborne import AirborneConfig, detect_airborne
from fprlog.segments.excitation import PARAM_NAMES, OutputNoise, available_outputs, excitation
from fprlog.segments.maneuvers import ManeuverConfig, classify_maneuver
from fprlog.segments.splitting import overrange_gaps, split_intervals
from fprlog.timestamps import data_gaps, gap_threshold

__all__ = ["FoundSegment", "find_segments", "parse_segment_spec", "require_usable", "log_cues"]

_logger = logging.getLogger(__name__)


@dataclass
class FoundSegment:
    """One stretch of flight the calibration may use: its window, scores, and used or not.

    What :func:`find_segments` found; the data of a window for the model is
    :class:`fprlog.model.segment.Segment`.

    Attributes
    ----------
    t_start, t_end : float
        s, on the log's time base.
    kind : str
        Maneuver class (:data:`fprlog.segments.maneuvers.KINDS`).
    excitation : dict of str -> float
        Score 0..1 per parameter (:mod:`fprlog.segments.excitation`).
    used : bool
        Whether the calibration uses this segment.
    reason : str
        Why it is used or not, one line.
    expected_sigma : dict of str -> float
        Expected 1-sigma of each parameter from this segment alone (SI units).
    features : dict of str -> float
        The maneuver features behind ``kind`` (SI units).
    """

    t_start: float
    t_end: float
    kind: str
    excitation: dict[str, float]
    used: bool
    reason: str
    expected_sigma: dict[str, float] = field(default_factory=dict)
    features: dict[str, float] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """Length (s)."""
        return self.t_end - self.t_start

    @property
    def mean_score(self) -> float:
        """Mean excitation score over the scored parameters (0 when none)."""
        return float(np.mean(list(self.excitation.values()))) if self.excitation else 0.0

    def as_dict(self) -> dict[str, Any]:
        """The JSON report's ``segments`` entry (schema ``fprlog.calibration/1``)."""
        return {
            "t_start": float(self.t_start), "t_end": float(self.t_end),
            "duration_s": float(self.duration), "kind": self.kind,
            "excitation": {k: round(float(v), 4) for k, v in self.excitation.items()},
            "expected_sigma": {k: float(v) for k, v in self.expected_sigma.items()},
            "used": bool(self.used), "reason": self.reason,
        }


def parse_segment_spec(text: str) -> str | list[tuple[float, float]]:
    """``"auto"`` or ``"T0:T1,T2:T3"`` (seconds) -> ``"auto"`` or a list of (t0, t1).

    Raises
    ------
    ValueError
        On anything else, or a window with t1 <= t0.
    """
    text = text.strip()
    if text.lower() == "auto":
        return "auto"
    out = []
    for part in filter(None, (p.strip() for p in text.split(","))):
        m = re.fullmatch(r"([-+0-9.eE]+)\s*:\s*([-+0-9.eE]+)", part)
        if not m:
            raise ValueError(f"segment {part!r} is not T0:T1 in seconds")
        a, b = float(m.group(1)), float(m.group(2))
        if not b > a:
            raise ValueError(f"segment {part!r} ends before it starts")
        out.append((a, b))
    if not out:
        raise ValueError("no segment given: use 'auto' or T0:T1[,T0:T1...]")
    return out


def log_cues(log) -> dict[str, Any]:
    """Arming, throttle and vehicle class from a FlightLog, where its reader gave them.

    Looks for an ``extra`` stream with an ``armed`` column (nonzero = armed) and
    one with a ``throttle`` column (0..1), and ``meta["vehicle_class"]`` (else
    ``meta["vehicle_type"]``). An armed column that never says armed is no cue: no vehicle
    flies disarmed, and a log whose heartbeat never sets the armed flag (some generators
    and ground stations) would otherwise have no airborne time at all.
    """
    cues: dict[str, Any] = {"armed": None, "throttle": None, "vehicle": None}
    if log is None:
        return cues
    for stream in getattr(log, "extra", {}).values():
        for col in ("armed", "throttle"):
            if cues[col] is None and col in stream and len(stream):
                values = np.asarray(stream[col], dtype=np.float64)
                if col == "armed" and not np.any(values > 0):
                    continue
                cues[col] = (stream.time, values)
    meta = getattr(log, "meta", {}) or {}
    cues["vehicle"] = meta.get("vehicle_class") or meta.get("vehicle_type")
    return cues


def _gaps(flight, outputs: tuple[str, ...]) -> tuple[list, list]:
    """Hard gaps that segments never straddle, and a description of each.

    IMU, GPS and (when observed) attitude gaps longer than 3 median intervals
    (at least 0.1 s, 2 s and 1 s), and IMU over-range stretches.
    """
    gaps, what = [], []
    series = [("IMU", flight.t_imu, 3.0, 0.1), ("GPS", flight.t_gps, 3.0, 2.0)]
    if "attitude" in outputs and flight.t_att is not None:
        series.append(("attitude", flight.t_att, 3.0, 1.0))
    for name, t, factor, floor in series:
        for g in data_gaps(t, gap_threshold(t, factor, floor)):
            gaps.append(g)
            what.append(f"{name} gap of {g[1] - g[0]:.1f} s at {g[0]:.1f} s")
    for g in overrange_gaps(flight.t_imu, flight.gyro, flight.accel):
        gaps.append(g)
        what.append(f"IMU over-range (impact or saturation) at {g[0]:.1f}-{g[1]:.1f} s")
    if gaps:
        _logger.info("segments avoid: %s", "; ".join(what))
    return gaps, what


def _score(flight, t0, t1, params, outputs, noise, prior, imu_noise, vehicle, mcfg):
    win = flight.window(t0, t1)
    outs = tuple(o for o in outputs if o in available_outputs(win))
    ex = excitation(win, params=params, outputs=outs, noise=noise, prior=prior,
                    imu_noise=imu_noise)
    kind, feats = classify_maneuver(win, vehicle, mcfg)
    return ex, kind, feats


def find_segments(flight, *, segments: str | Sequence[tuple[float, float]] = "auto",
                  length: float = 30.0, min_length: float = 10.0,
                  params: Sequence[str] = PARAM_NAMES, outputs: str | Sequence[str] = "auto",
                  min_score: float = 0.1, max_segments: int | None = None,
                  noise: OutputNoise | None = None, prior: dict[str, float] | None = None,
                  imu_noise: tuple[float, float] | None = None,
                  airborne: AirborneConfig | None = None,
                  maneuvers: ManeuverConfig | None = None,
                  exclude: Sequence[tuple[float, float]] = ()) -> list[FoundSegment]:
    """Segments of a prepared flight, classified, scored, and marked used or not.

    Parameters
    ----------
    flight : PreparedFlight
    segments : "auto" or sequence of (t0, t1)
        Automatic detection, or explicit windows (s).
    length, min_length : float
        Target and shortest usable segment length (s) for ``"auto"``.
    params : sequence of str
        Parameters to be estimated (scores are for these, jointly).
    outputs : "auto" or sequence of str
        Observed outputs (see :func:`fprlog.segments.excitation.excitation`).
    min_score : float
        Smallest mean score (0..1) of a used automatic segment.
    max_segments : int, optional
        Use at most this many automatic segments, the best-scored.
    noise, prior, imu_noise
        Passed to :func:`~fprlog.segments.excitation.excitation`.
    airborne, maneuvers : config objects, optional
        Thresholds of the airborne detector and the maneuver classifier.
    exclude : sequence of (t0, t1)
        Spans (s) of faulty data (:func:`fprlog.faults.excluded_spans`): automatic
        segments never overlap them, and an explicit window that does is not used.

    Returns
    -------
    list of FoundSegment
        In time order; may be empty (no airborne time) or have none used: see
        :func:`require_usable`.
    """
    if not 0 < min_length <= length:
        raise ValueError(f"need 0 < min_length <= length, got {min_length} and {length}")
    params = tuple(params)
    outs = available_outputs(flight) if outputs == "auto" else tuple(outputs)
    cues = log_cues(getattr(flight, "log", None))
    hard_gaps, gap_text = _gaps(flight, outs)
    for a, b in exclude:
        hard_gaps.append((float(a), float(b)))
        gap_text.append(f"IMU-or-aiding fault excluded at {a:.1f}-{b:.1f} s")
    score_args = (params, outs, noise, prior, imu_noise, cues["vehicle"], maneuvers)
    if isinstance(segments, str):
        segments = parse_segment_spec(segments)
    if segments == "auto":
        det = detect_airborne(flight.t_gps, flight.pos_ned, flight.vel_ned, t_imu=flight.t_imu,
                              accel=flight.accel, armed=cues["armed"], throttle=cues["throttle"],
                              vehicle=cues["vehicle"], config=airborne)
        lo = max(flight.t_imu[0], flight.t_gps[0])
        hi = min(flight.t_imu[-1], flight.t_gps[-1])
        spans = [(max(a, lo), min(b, hi)) for a, b in det.intervals if min(b, hi) > max(a, lo)]
        pieces = split_intervals(spans, hard_gaps, length)
        out = [_auto_segment(flight, a, b, min_length, score_args) for a, b in pieces]
        _rank(out, min_score, max_segments)
    else:
        out = [_explicit_segment(flight, a, b, hard_gaps, gap_text, score_args)
               for a, b in segments]
    _logger.info("segments: %d found, %d used", len(out), sum(s.used for s in out))
    return out


def _auto_segment(flight, a, b, min_length, score_args) -> FoundSegment:
    if np.count_nonzero((flight.t_imu >= a) & (flight.t_imu <= b)) < 2:
        return FoundSegment(a, b, "level", {}, False, f"too short: {b - a:.1f} s between data gaps")
    ex, kind, feats = _score(flight, a, b, *score_args)
    seg = FoundSegment(a, b, kind, ex.score, True, "", ex.sigma, feats)
    if b - a < min_length:
        seg.used, seg.reason = False, f"too short: {b - a:.1f} s < {min_length:g} s"
    return seg


def _rank(segs: list[FoundSegment], min_score: float, max_segments: int | None) -> None:
    """Mark used / unused with a reason, ranking the long-enough segments by mean score."""
    cand = sorted((s for s in segs if s.used), key=lambda s: -s.mean_score)
    for rank, s in enumerate(cand, 1):
        if s.mean_score < min_score:
            s.used = False
            s.reason = f"too little excitation: mean score {s.mean_score:.2f} < {min_score:g}"
        elif max_segments is not None and rank > max_segments:
            s.used = False
            s.reason = f"rank {rank} by excitation, beyond max_segments={max_segments}"
        else:
            s.reason = f"rank {rank} of {len(cand)} by excitation (mean score {s.mean_score:.2f})"


def _explicit_segment(flight, a, b, gaps, gap_text, score_args) -> FoundSegment:
    lo, hi = max(a, flight.t_imu[0]), min(b, flight.t_imu[-1])
    if hi - lo <= 0 or np.count_nonzero((flight.t_imu >= lo) & (flight.t_imu <= hi)) < 2:
        return FoundSegment(a, b, "level", {}, False, f"no IMU data in [{a:g}, {b:g}] s")
    ex, kind, feats = _score(flight, lo, hi, *score_args)
    seg = FoundSegment(lo, hi, kind, ex.score, True, "requested", ex.sigma, feats)
    inside = [w for (g0, g1), w in zip(gaps, gap_text)
              if g0 < hi and g1 > lo and w.startswith("IMU")]
    if inside:
        seg.used, seg.reason = False, f"requested, but it holds an {inside[0]}"
    elif (lo, hi) != (a, b):
        seg.reason = f"requested {a:g}:{b:g} s, clipped to the IMU data"
    return seg


_HINTS = {
    "too short": "fly longer stretches without data gaps, or lower the minimum segment length",
    "too little excitation": "fly rolls, pitch doublets and turns, or estimate fewer parameters",
    "requested": "choose windows without IMU gaps or impacts",
    "no IMU data": "choose windows inside the log's IMU record",
}


def require_usable(segments: list[FoundSegment], path: str | None = None) -> list[FoundSegment]:
    """The used segments; raises InsufficientDataError saying why when there are none.

    The message names what was found (the longest segment, the best mean score)
    and what would fix it.
    """
    used = [s for s in segments if s.used]
    if used:
        return used
    if not segments:
        raise InsufficientDataError(
            "no airborne flight found (GPS ground speed and height above the ground level "
            "never showed flight): a log of a flight with a GPS fix is needed", path)
    found = sorted({k for s in segments for k in _HINTS if s.reason.startswith(k)})
    longest = max(s.duration for s in segments)
    best = max(s.mean_score for s in segments)
    hints = "; ".join(_HINTS[k] for k in found) or "see the segments' reasons"
    raise InsufficientDataError(
        f"none of {len(segments)} segments is usable ({', '.join(found) or 'rejected'}; "
        f"longest {longest:.1f} s, best mean excitation {best:.2f}): {hints}", path)
