"""A small autopilot and seeded manoeuvre schedules for the JSBSim engine.

The engine (:mod:`fprlog.sim.jsbsim_engine`) flies an aircraft model through a
schedule of manoeuvres drawn from a seed. This module holds the two parts that
do not need JSBSim:

* :func:`make_schedule` -- the manoeuvre list: a steady level leg first, then
  every manoeuvre class once in a shuffled order, then random repeats until
  the duration is filled, each followed by a short level recovery leg. The
  classes are doublets on each axis (``elevator_doublet``,
  ``aileron_doublet``, ``rudder_doublet``), banked turns both ways
  (``turn_left``, ``turn_right``, 30-40 deg of bank), ``climb`` and
  ``descent`` (constant climb rate) and speed changes (``speed_up``,
  ``speed_down``, a step of the airspeed set point);
* :class:`FixedWingAutopilot` and :class:`MultirotorAutopilot` -- PID loops
  that turn the schedule's set points into normalised control commands.

Fixed wing loops (all on the true state, rad, m, m/s; commands normalised as
JSBSim's ``fcs/*-cmd-norm``):

* heading -> bank command (P, limited to 25 deg outside the turns);
* bank -> aileron (PID with a roll-rate damper);
* height (after a climb or descent, the planned height: the start plus the
  scheduled rate x duration of every climb and descent so far) -> climb rate
  command (P, limited; lowered when the airspeed falls below ``v_min``: stall
  protection) -> pitch command (PI, plus the pitch needed in a banked turn) ->
  elevator (PID with a pitch-rate damper);
* true airspeed -> throttle (PI about the trimmed throttle);
* sideslip -> rudder (PI: turn coordination and yaw damping).

The multirotor autopilot commands body rates (the F450's own rate loops take
them): attitude P loops on roll / pitch / yaw, NED velocity -> tilt, climb rate
-> collective thrust.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

__all__ = ["Manoeuvre", "MANOEUVRE_CLASSES", "COPTER_MANOEUVRE_CLASSES", "make_schedule",
           "Pid", "FixedWingAutopilot", "MultirotorAutopilot", "AirState", "wrap_pi"]

#: manoeuvre classes of a fixed-wing schedule
MANOEUVRE_CLASSES = ("elevator_doublet", "aileron_doublet", "rudder_doublet", "turn_left",
                     "turn_right", "climb", "descent", "speed_up", "speed_down")
#: manoeuvre classes of a multirotor schedule (doublets act on the attitude set points;
#: "turn" = yaw turn; speed changes are horizontal translations)
COPTER_MANOEUVRE_CLASSES = ("pitch_doublet", "roll_doublet", "yaw_doublet", "turn_left",
                            "turn_right", "climb", "descent", "speed_up", "speed_down")


def wrap_pi(a: float) -> float:
    """Angle wrapped to [-pi, pi) (rad)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass
class Manoeuvre:
    """One scheduled manoeuvre.

    Attributes
    ----------
    kind : str
        ``level`` or one of :data:`MANOEUVRE_CLASSES` / :data:`COPTER_MANOEUVRE_CLASSES`.
    t_start, t_end : float
        s on the flight's clock (0 = start of the log).
    value : float
        Kind-dependent amplitude: doublets, the control deflection of each half
        (normalised, or rad for multirotor attitude doublets); turns, the bank
        angle (rad, signed: left < 0) or, for a multirotor, the yaw rate (rad/s);
        climb / descent, the climb rate (m/s, descent < 0); speed changes, the
        airspeed (fixed wing) or horizontal speed (multirotor) step (m/s).
    pulse_s : float
        Doublets: length of each half (s); 0 otherwise.
    """

    kind: str
    t_start: float
    t_end: float
    value: float = 0.0
    pulse_s: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready view (units as the attribute docs say)."""
        return {k: (round(v, 6) if isinstance(v, float) else v) for k, v in asdict(self).items()}


def _fixed_wing_manoeuvre(kind: str, rng: np.random.Generator, t: float,
                          speed: float, speed_range: tuple[float, float]) -> Manoeuvre:
    if kind.endswith("_doublet"):
        pulse = float(rng.uniform(0.7, 1.2))
        amp = {"elevator_doublet": (0.08, 0.14), "aileron_doublet": (0.12, 0.22),
               "rudder_doublet": (0.15, 0.3)}[kind]
        a = float(rng.uniform(*amp)) * (1.0 if rng.random() < 0.5 else -1.0)
        return Manoeuvre(kind, t, t + 2.0 * pulse, a, pulse)
    if kind in ("turn_left", "turn_right"):
        bank = math.radians(float(rng.uniform(30.0, 40.0)))
        dur = float(rng.uniform(12.0, 22.0))
        return Manoeuvre(kind, t, t + dur, -bank if kind == "turn_left" else bank)
    if kind in ("climb", "descent"):
        rate = float(rng.uniform(2.0, 3.0)) if kind == "climb" else -float(rng.uniform(2.5, 4.0))
        return Manoeuvre(kind, t, t + float(rng.uniform(12.0, 18.0)), rate)
    lo, hi = speed_range
    step = float(rng.uniform(5.0, 9.0))
    step = min(step, hi - speed) if kind == "speed_up" else -min(step, speed - lo)
    return Manoeuvre(kind, t, t + float(rng.uniform(10.0, 15.0)), step)


def _copter_manoeuvre(kind: str, rng: np.random.Generator, t: float) -> Manoeuvre:
    if kind.endswith("_doublet"):
        pulse = float(rng.uniform(0.5, 0.9))
        amp = math.radians(float(rng.uniform(8.0, 14.0))) if kind != "yaw_doublet" \
            else float(rng.uniform(0.5, 0.9))
        a = amp * (1.0 if rng.random() < 0.5 else -1.0)
        return Manoeuvre(kind, t, t + 2.0 * pulse, a, pulse)
    if kind in ("turn_left", "turn_right"):
        rate = math.radians(float(rng.uniform(30.0, 45.0)))
        dur = float(rng.uniform(4.0, 8.0))
        return Manoeuvre(kind, t, t + dur, -rate if kind == "turn_left" else rate)
    if kind in ("climb", "descent"):
        rate = float(rng.uniform(1.5, 2.5)) * (1.0 if kind == "climb" else -1.0)
        return Manoeuvre(kind, t, t + float(rng.uniform(4.0, 7.0)), rate)
    step = float(rng.uniform(3.0, 6.0)) * (1.0 if kind == "speed_up" else -1.0)
    return Manoeuvre(kind, t, t + float(rng.uniform(6.0, 10.0)), step)


def make_schedule(rng: np.random.Generator, duration_s: float, *, vehicle: str = "fixed_wing",
                  cruise_speed: float = 50.0, speed_range: tuple[float, float] = (40.0, 58.0),
                  lead_in_s: float = 8.0) -> list[Manoeuvre]:
    """A randomised manoeuvre schedule covering ``[0, duration_s]``.

    Parameters
    ----------
    rng : numpy.random.Generator
        The only source of randomness (same state -> same schedule).
    duration_s : float
        s.
    vehicle : {"fixed_wing", "quadrotor"}
    cruise_speed : float
        Fixed wing: the airspeed set point at the start (m/s).
    speed_range : (float, float)
        Fixed wing: speed set points stay inside (m/s).
    lead_in_s : float
        Length of the first steady level leg (s).

    Returns
    -------
    list of Manoeuvre
        In time order, ``level`` legs between the manoeuvres; the last one ends
        at ``duration_s``. Climbs and descents alternate in sign when the
        altitude excursion would exceed 150 m (fixed wing) / 30 m (multirotor).
    """
    classes = MANOEUVRE_CLASSES if vehicle == "fixed_wing" else COPTER_MANOEUVRE_CLASSES
    order = list(rng.permutation(classes))
    sched: list[Manoeuvre] = [Manoeuvre("level", 0.0, min(lead_in_s, duration_s))]
    t = sched[0].t_end
    speed, alt = cruise_speed, 0.0
    alt_limit = 150.0 if vehicle == "fixed_wing" else 30.0
    copter_speed = 0.0
    opposite = {"climb": "descent", "descent": "climb", "speed_up": "speed_down",
                "speed_down": "speed_up"}
    while t < duration_s:
        kind = str(order.pop(0)) if order else str(rng.choice(classes))
        if kind in opposite:
            if (kind == "climb" and alt > alt_limit / 2
                    or kind == "descent" and alt < -alt_limit / 2):
                flip = True          # keep the altitude inside +- alt_limit of the start
            elif vehicle == "fixed_wing":
                flip = (kind == "speed_up" and speed > speed_range[1] - 4.0
                        or kind == "speed_down" and speed < speed_range[0] + 4.0)
            else:
                flip = (kind == "speed_up" and copter_speed > 6.0
                        or kind == "speed_down" and copter_speed < 2.0)
            if flip:
                other = opposite[kind]
                if other in order:   # fly the opposite now and this one right after it
                    order.remove(other)
                    order.insert(0, kind)
                kind = other
        if vehicle == "fixed_wing":
            m = _fixed_wing_manoeuvre(kind, rng, t, speed, speed_range)
            if kind.startswith("speed"):
                speed += m.value
        else:
            m = _copter_manoeuvre(kind, rng, t)
            if kind.startswith("speed"):
                copter_speed = max(copter_speed + m.value, 0.0)
        if m.kind in ("climb", "descent"):
            alt += m.value * (m.t_end - m.t_start)
        m.t_end = min(m.t_end, duration_s)
        sched.append(m)
        t = m.t_end
        if t >= duration_s:
            break
        rec = float(rng.uniform(4.0, 7.0) if vehicle == "fixed_wing" else rng.uniform(2.0, 4.0))
        sched.append(Manoeuvre("level", t, min(t + rec, duration_s)))
        t = sched[-1].t_end
    return sched


@dataclass
class Pid:
    """A PID loop with output limits and a clamped integrator (anti wind-up).

    ``u = kp e + ki integral(e) - kd y_rate`` (the derivative acts on the
    measured rate, not on the error), limited to ``[lo, hi]``; the integrator
    stops growing while the output is saturated in the error's direction.
    """

    kp: float
    ki: float = 0.0
    kd: float = 0.0
    lo: float = -math.inf
    hi: float = math.inf
    integral: float = 0.0

    def __call__(self, err: float, rate: float, dt: float, bias: float = 0.0) -> float:
        """Output (units of the command) for error ``err`` and measured rate ``rate``."""
        u = bias + self.kp * err + self.ki * self.integral - self.kd * rate
        sat_hi, sat_lo = u > self.hi, u < self.lo
        if not ((sat_hi and err > 0) or (sat_lo and err < 0)):
            self.integral += err * dt
        return min(max(u, self.lo), self.hi)


@dataclass
class AirState:
    """The state an autopilot reads (true values; rad, rad/s, m, m/s).

    Attributes
    ----------
    phi, theta, psi : float
        Euler angles (rad).
    p, q, r : float
        Body rates (rad/s).
    alt : float
        Height (m).
    climb : float
        Climb rate, -v_down (m/s).
    tas : float
        True airspeed (m/s).
    beta : float
        Sideslip (rad).
    vel_ned : tuple of 3 float
        m/s.
    """

    phi: float
    theta: float
    psi: float
    p: float
    q: float
    r: float
    alt: float
    climb: float
    tas: float
    beta: float
    vel_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass
class Controls:
    """Normalised control commands (JSBSim ``fcs/*-cmd-norm``; throttle 0..1)."""

    aileron: float = 0.0
    elevator: float = 0.0
    rudder: float = 0.0
    throttle: float = 0.0


class _ScheduleCursor:
    def __init__(self, schedule: list[Manoeuvre]) -> None:
        self.schedule = schedule
        self.i = 0

    def at(self, t: float) -> tuple[Manoeuvre, bool]:
        """The manoeuvre active at ``t`` and whether it just started."""
        started = False
        while self.i + 1 < len(self.schedule) and t >= self.schedule[self.i].t_end:
            self.i += 1
            started = True
        return self.schedule[self.i], started


def _doublet(m: Manoeuvre, t: float) -> float:
    dt = t - m.t_start
    if dt < 0.0 or dt >= 2.0 * m.pulse_s:
        return 0.0
    return m.value if dt < m.pulse_s else -m.value


class _PlanFollower:
    """What both autopilots do when a manoeuvre ends: hold the heading a turn reached, and
    go back to the planned height after a climb or descent (a climb that fell short is made
    up level). Needs ``psi_ref``, ``h_ref``, ``alt0`` and ``_plan`` (m above ``alt0``)."""

    def _after(self, prev: Manoeuvre, s: AirState) -> None:
        if prev.kind in ("turn_left", "turn_right"):
            self.psi_ref = s.psi
        elif prev.kind in ("climb", "descent"):
            self._plan += prev.value * (prev.t_end - prev.t_start)
            self.h_ref = self.alt0 + self._plan


@dataclass
class FixedWingAutopilot(_PlanFollower):
    """PID autopilot of a light fixed wing (gains tuned on JSBSim's c172p / c172x).

    Parameters
    ----------
    schedule : list of Manoeuvre
    trim : Controls
        Trimmed commands at the start (the loops act about them).
    alt0, psi0, tas0, theta0 : float
        Initial height (m), heading (rad), airspeed (m/s) and pitch (rad).
    v_min : float
        Stall protection (m/s): below this airspeed the climb-rate command is lowered by
        ``k_stall`` (m/s per m/s) times the deficit, trading height for speed (0 = off).
    gains : dict
        Overrides of the loop gains (names as in ``__post_init__``).
    """

    schedule: list[Manoeuvre]
    trim: Controls
    alt0: float
    psi0: float
    tas0: float
    theta0: float
    v_min: float = 0.0
    gains: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        g = {"k_psi": 1.2, "bank_max": math.radians(25.0), "kp_phi": 1.2, "ki_phi": 0.1,
             "kd_p": 0.25, "k_h": 0.25, "climb_max": 4.0, "kp_hd": 0.03, "ki_hd": 0.02,
             "kp_th": 2.5, "ki_th": 0.8, "kd_q": 0.6, "kp_v": 0.08, "ki_v": 0.02,
             "kp_b": 1.5, "ki_b": 0.3, "k_stall": 1.5, **self.gains}
        self.g = g
        self._cur = _ScheduleCursor(self.schedule)
        self.h_ref, self.psi_ref, self.v_ref = self.alt0, self.psi0, self.tas0
        self._plan = 0.0
        self._ail = Pid(g["kp_phi"], g["ki_phi"], g["kd_p"], -1.0, 1.0)
        self._theta = Pid(g["kp_hd"], g["ki_hd"], 0.0, -math.radians(15), math.radians(20))
        self._theta.integral = self.theta0 / g["ki_hd"]
        self._ele = Pid(g["kp_th"], g["ki_th"], g["kd_q"], -1.0, 1.0)
        self._thr = Pid(g["kp_v"], g["ki_v"], 0.0, 0.0, 1.0)
        self._rud = Pid(g["kp_b"], g["ki_b"], 0.0, -1.0, 1.0)

    def __call__(self, t: float, s: AirState, dt: float) -> Controls:
        """Commands at time ``t`` (s) for state ``s``; ``dt`` (s) since the last call."""
        m, started = self._cur.at(t)
        g = self.g
        if started:
            self._after(self.schedule[self._cur.i - 1], s)
            if m.kind in ("speed_up", "speed_down"):
                self.v_ref += m.value
        # lateral
        if m.kind in ("turn_left", "turn_right"):
            phi_cmd = m.value
        else:
            phi_cmd = g["k_psi"] * wrap_pi(self.psi_ref - s.psi)
            phi_cmd = max(-g["bank_max"], min(g["bank_max"], phi_cmd))
        ail = self._ail(phi_cmd - s.phi, s.p, dt, self.trim.aileron)
        # vertical
        if m.kind in ("climb", "descent"):
            # the scheduled rate, corrected towards the planned height profile (an aircraft that
            # fell far below its plan climbs instead of descending further)
            h_plan = self.alt0 + self._plan + m.value * (t - m.t_start)
            climb_cmd = m.value + g["k_h"] * (h_plan - s.alt)
        else:
            climb_cmd = g["k_h"] * (self.h_ref - s.alt)
        climb_cmd = max(-g["climb_max"], min(g["climb_max"], climb_cmd))
        if s.tas < self.v_min:
            climb_cmd -= g["k_stall"] * (self.v_min - s.tas)
        turn_pitch = 0.12 * (1.0 / max(math.cos(s.phi), 0.5) - 1.0)
        theta_cmd = self._theta(climb_cmd - s.climb, 0.0, dt, turn_pitch)
        ele = -self._ele(theta_cmd - s.theta, s.q, dt, -self.trim.elevator)
        thr = self._thr(self.v_ref - s.tas, 0.0, dt, self.trim.throttle)
        rud = self._rud(-s.beta, 0.0, dt, self.trim.rudder)
        if m.kind == "elevator_doublet":
            ele += _doublet(m, t)
        elif m.kind == "aileron_doublet":
            ail += _doublet(m, t)
        elif m.kind == "rudder_doublet":
            rud += _doublet(m, t)
        clip = lambda x: min(max(x, -1.0), 1.0)  # noqa: E731
        return Controls(clip(ail), clip(ele), clip(rud), thr)


@dataclass
class MultirotorAutopilot(_PlanFollower):
    """Cascaded P/PI autopilot of a quadrotor that takes body-rate commands.

    Outputs are the rate commands (rad/s) and the collective (0..1) of
    :class:`Controls` as ``aileron`` = p command, ``elevator`` = q command,
    ``rudder`` = r command, ``throttle`` = collective.

    Parameters
    ----------
    schedule : list of Manoeuvre
    hover_throttle : float
        Collective that balances the weight (0..1).
    alt0, psi0 : float
        Initial height (m) and heading (rad).
    """

    schedule: list[Manoeuvre]
    hover_throttle: float
    alt0: float
    psi0: float
    gains: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        g = {"k_att": 5.0, "k_yaw": 2.0, "k_vel": 0.12, "ki_vel": 0.02,
             "tilt_max": math.radians(25.0), "k_h": 0.8, "kp_vz": 0.08, "ki_vz": 0.05,
             "rate_max": 2.5, **self.gains}
        self.g = g
        self._cur = _ScheduleCursor(self.schedule)
        self.h_ref, self.psi_ref = self.alt0, self.psi0
        self._plan = 0.0
        self.speed = 0.0
        self._vz = Pid(g["kp_vz"], g["ki_vz"], 0.0, 0.05, 0.95)
        self._vn = Pid(g["k_vel"], g["ki_vel"], 0.0, -g["tilt_max"], g["tilt_max"])
        self._ve = Pid(g["k_vel"], g["ki_vel"], 0.0, -g["tilt_max"], g["tilt_max"])

    def __call__(self, t: float, s: AirState, dt: float) -> Controls:
        """Rate commands and collective at time ``t`` (s) for state ``s``."""
        m, started = self._cur.at(t)
        g = self.g
        if started:
            self._after(self.schedule[self._cur.i - 1], s)
            if m.kind in ("speed_up", "speed_down"):
                self.speed = max(self.speed + m.value, 0.0)
        # horizontal velocity set point along the heading
        vn_cmd = self.speed * math.cos(self.psi_ref)
        ve_cmd = self.speed * math.sin(self.psi_ref)
        an = self._vn(vn_cmd - s.vel_ned[0], 0.0, dt)
        ae = self._ve(ve_cmd - s.vel_ned[1], 0.0, dt)
        cps, sps = math.cos(s.psi), math.sin(s.psi)
        # tilt forward (pitch down) to accelerate north in a north heading
        theta_cmd = -(an * cps + ae * sps)
        phi_cmd = -an * sps + ae * cps
        if m.kind == "pitch_doublet":
            theta_cmd += _doublet(m, t)
        elif m.kind == "roll_doublet":
            phi_cmd += _doublet(m, t)
        climb_cmd = m.value if m.kind in ("climb", "descent") else \
            max(-2.0, min(2.0, g["k_h"] * (self.h_ref - s.alt)))
        tilt = max(math.cos(s.phi) * math.cos(s.theta), 0.5)
        thr = self._vz(climb_cmd - s.climb, 0.0, dt, self.hover_throttle / tilt)
        rmax = g["rate_max"]
        clip = lambda x: min(max(x, -rmax), rmax)  # noqa: E731
        p_cmd = clip(g["k_att"] * (phi_cmd - s.phi))
        q_cmd = clip(g["k_att"] * (theta_cmd - s.theta))
        if m.kind in ("turn_left", "turn_right"):
            r_cmd = m.value
        else:
            r_cmd = clip(g["k_yaw"] * wrap_pi(self.psi_ref - s.psi))
        if m.kind == "yaw_doublet":
            r_cmd += _doublet(m, t)
        return Controls(p_cmd, q_cmd, r_cmd, thr)
