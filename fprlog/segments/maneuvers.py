"""Maneuver class of a segment from its attitude, rates and GPS velocity.

Kinds, tested in this order (the first that applies wins):

``turn``
    net heading change of at least ``turn_heading`` (for a rotorcraft this
    includes a pedal turn in hover: heading changes are what separate
    horizontal accelerometer biases from tilt errors);
``hover``
    rotorcraft only: at least ``hover_fraction`` of the time with ground speed
    below ``hover_speed`` and climb rate below ``hover_climb``;
``lateral-directional``
    roll excursions to both sides (above ``+roll_swing`` and below
    ``-roll_swing`` about zero): aileron doublets, bank-to-bank rolls, the source
    study's M3;
``turn`` (again)
    a mean bank above ``turn_bank`` without the heading change yet;
``longitudinal``
    pitch excursions both above and below the segment's median pitch by at
    least ``pitch_swing``: elevator doublets, the study's M2;
``climb``
    height change of at least ``climb_height`` (climb or descent);
``level``
    none of these: steady, wings-level flight (the study's M1).

Angles in rad, speeds in m/s, heights in m; the features are returned with
the kind so that reports can show why.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fprlog.segments.airborne import is_fixed_wing
from fprlog.segments.kinematics import attitude_on_imu, lowpass

__all__ = ["KINDS", "ManeuverConfig", "maneuver_features", "classify_maneuver"]

KINDS = ("turn", "hover", "lateral-directional", "longitudinal", "climb", "level")

_D = float(np.pi / 180.0)


@dataclass(frozen=True)
class ManeuverConfig:
    """Thresholds of :func:`classify_maneuver` (rad, m/s, m, fractions)."""

    hover_speed: float = 1.5
    hover_climb: float = 0.5
    hover_fraction: float = 0.6
    roll_swing: float = 8.0 * _D
    turn_heading: float = 60.0 * _D
    turn_bank: float = 15.0 * _D
    pitch_swing: float = 2.0 * _D
    climb_height: float = 15.0


def maneuver_features(flight, config: ManeuverConfig | None = None) -> dict[str, float]:
    """Features of a (windowed) PreparedFlight used by :func:`classify_maneuver` (SI units).

    Returns
    -------
    dict
        ``duration_s``; ``roll_max``, ``roll_min``, ``roll_mean`` (rad);
        ``pitch_up``, ``pitch_down`` (rad above / below the median pitch);
        ``heading_change`` (rad, net); ``p_rms``, ``q_rms``, ``r_rms`` (rad/s,
        low-passed gyro); ``speed_mean`` (m/s); ``height_change`` (m);
        ``hover_fraction`` (0..1).
    """
    t = np.asarray(flight.t_imu, float)
    _, eu = attitude_on_imu(t, flight.gyro, flight.accel, flight.t_att, flight.euler)
    rates = lowpass(t, flight.gyro, 2.0)
    eu = lowpass(t, eu, 2.0)
    roll, pitch, yaw = eu[:, 0], eu[:, 1], eu[:, 2]
    med = float(np.median(pitch))
    feats = {
        "duration_s": float(t[-1] - t[0]),
        "roll_max": float(roll.max()), "roll_min": float(roll.min()),
        "roll_mean": float(roll.mean()),
        "pitch_up": float(pitch.max() - med), "pitch_down": float(med - pitch.min()),
        "heading_change": float(yaw[-1] - yaw[0]),
        "p_rms": float(np.sqrt(np.mean(rates[:, 0] ** 2))),
        "q_rms": float(np.sqrt(np.mean(rates[:, 1] ** 2))),
        "r_rms": float(np.sqrt(np.mean(rates[:, 2] ** 2))),
    }
    feats.update(_gps_features(flight, config or ManeuverConfig()))
    return feats


def _gps_features(flight, cfg: ManeuverConfig) -> dict[str, float]:
    tg = np.asarray(flight.t_gps, float)
    if tg.size < 2:
        return {"speed_mean": float("nan"), "height_change": 0.0, "hover_fraction": 0.0}
    h = -np.asarray(flight.pos_ned, float)[:, 2]
    if flight.vel_ned is not None:
        v = np.asarray(flight.vel_ned, float)
        speed = np.hypot(np.nan_to_num(v[:, 0]), np.nan_to_num(v[:, 1]))
        climb = -v[:, 2] if np.all(np.isfinite(v[:, 2])) else np.gradient(h, tg)
    else:
        pos = np.asarray(flight.pos_ned, float)
        speed = np.hypot(np.gradient(pos[:, 0], tg), np.gradient(pos[:, 1], tg))
        climb = np.gradient(h, tg)
    k = max(int(round(1.0 / np.median(np.diff(tg)))), 1)
    kernel = np.ones(k) / k
    speed_s = np.convolve(speed, kernel, mode="same")
    climb_s = np.convolve(climb, kernel, mode="same")
    return {"speed_mean": float(np.mean(speed)),
            "height_change": float(np.median(h[-k:]) - np.median(h[:k])),
            "hover_fraction": float(np.mean((speed_s < cfg.hover_speed)
                                            & (np.abs(climb_s) < cfg.hover_climb)))}


def classify_maneuver(flight, vehicle: str | None = None, config: ManeuverConfig | None = None
                      ) -> tuple[str, dict[str, float]]:
    """The maneuver kind of a (windowed) PreparedFlight and the features behind it.

    Parameters
    ----------
    flight : PreparedFlight
        One segment (``prepared.window(t0, t1)``).
    vehicle : str, optional
        Vehicle class or type; ``fixed_wing`` never hovers.
    config : ManeuverConfig, optional

    Returns
    -------
    kind : str
        One of :data:`KINDS`.
    features : dict
        As :func:`maneuver_features`.
    """
    cfg = config or ManeuverConfig()
    f = maneuver_features(flight, cfg)
    if abs(f["heading_change"]) >= cfg.turn_heading:
        return "turn", f
    if not is_fixed_wing(vehicle) and f["hover_fraction"] >= cfg.hover_fraction:
        return "hover", f
    if f["roll_max"] > cfg.roll_swing and f["roll_min"] < -cfg.roll_swing:
        return "lateral-directional", f
    if abs(f["roll_mean"]) > cfg.turn_bank:
        return "turn", f
    if f["pitch_up"] >= cfg.pitch_swing and f["pitch_down"] >= cfg.pitch_swing:
        return "longitudinal", f
    if abs(f["height_change"]) >= cfg.climb_height:
        return "climb", f
    return "level", f
