"""The manoeuvre library of a calibration flight: blocks a waypoint mission can fly.

A *block* is a short, named group of mission-level *steps*; a step is one of

* ``("leg", seconds)`` -- straight and level (a multirotor hovers, or cruises at the speed
  set last) for that long;
* ``("alt", metres)`` -- climb (> 0) or descend at the class's rate (:data:`CLIMB_RATE`);
* ``("loiter", turns, radius_m)`` -- fixed wing: circle ``turns`` times, clockwise for a
  positive radius (MAVLink's sign), at the bank a coordinated turn of that radius needs,
  ``atan(V^2 / (g R))``;
* ``("yaw", degrees, deg_per_s)`` -- multirotor: turn on the spot, clockwise for positive
  degrees;
* ``("speed", m_per_s)`` -- set the airspeed (fixed wing) or the horizontal speed
  (multirotor) to this value.

:func:`schedule_from_steps` turns steps into the :class:`fprlog.sim.autopilot.Manoeuvre`
schedule the JSBSim engine flies (:mod:`fprlog.sim.jsbsim_engine`), using the manoeuvre kinds
of :data:`fprlog.sim.autopilot.MANOEUVRE_CLASSES` / ``COPTER_MANOEUVRE_CLASSES``. The
doublets of those classes have no mission command; the library stands in for them with what a
mission can fly (docs/plan.md): the elevator doublet by a *pop-up* (a short climb and descent),
the aileron doublet by the roll-in and roll-out of the loiters, the multirotor's attitude
doublets by speed steps (a tilt and back) and yaw turns. The rudder doublet has no stand-in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from fprlog.sim.autopilot import Manoeuvre

__all__ = ["Block", "BLOCKS", "VEHICLES", "CRUISE", "CLIMB_RATE", "SPEED_SETTLE_S",
           "AIRCRAFT_OF", "LEAD_IN_S", "schedule_from_steps", "steps_duration", "block"]

G0 = 9.80665
#: vehicle class -> the JSBSim aircraft the plan is predicted and flown with
AIRCRAFT_OF = {"fixed_wing": "c172p", "multirotor": "F450"}
#: vehicle class -> cruise speed of a leg (m/s): the c172p's set point; a multirotor hovers
CRUISE = {"fixed_wing": 50.0, "multirotor": 0.0}
#: vehicle class -> (climb, descent) rate of an altitude step (m/s, both > 0)
CLIMB_RATE = {"fixed_wing": (2.5, 3.0), "multirotor": (2.0, 2.0)}
#: a speed step's manoeuvre (the engine's ``speed_up`` / ``speed_down``) lasts this long (s)
SPEED_SETTLE_S = {"fixed_wing": 12.0, "multirotor": 6.0}
#: straight and level at the start of every plan (s), before the first block
LEAD_IN_S = 8.0
#: the two vehicle classes
VEHICLES = ("fixed_wing", "multirotor")


@dataclass(frozen=True)
class Block:
    """One library entry.

    Attributes
    ----------
    name : str
    vehicle : str
        ``fixed_wing`` or ``multirotor``.
    steps : tuple
        Mission-level steps (module docstring); every block ends where it began (heading,
        height and speed), so blocks chain in any order.
    text : str
        What the pilot flies, one line.
    stands_for : str
        The engine manoeuvre classes it excites (and which doublet it approximates).
    """

    name: str
    vehicle: str
    steps: tuple
    text: str
    stands_for: str


_FW = "fixed_wing"
_MR = "multirotor"
#: the library: name -> Block
BLOCKS: dict[str, Block] = {b.name: b for b in (
    Block("loiter_pair", _FW, (("loiter", 1.0, -300.0), ("leg", 5.0), ("loiter", 1.0, 300.0),
                               ("leg", 5.0)),
          "one loiter turn left, then one right, radius 300 m (about 40 deg of bank)",
          "turn_left, turn_right; roll-in and roll-out stand in for aileron doublets"),
    Block("climb_descent", _FW, (("alt", 50.0), ("leg", 4.0), ("alt", -50.0), ("leg", 5.0)),
          "climb 50 m, level off, descend 50 m",
          "climb, descent"),
    Block("pop_ups", _FW, (("alt", 10.0), ("alt", -10.0), ("leg", 3.0), ("alt", 10.0),
                           ("alt", -10.0), ("leg", 5.0)),
          "two pop-ups: 10 m up and straight back down, twice",
          "climb, descent in quick succession: stands in for elevator doublets"),
    Block("speed_steps", _FW, (("speed", 57.0), ("speed", 42.0), ("speed", 57.0),
                               ("speed", 42.0), ("speed", 50.0), ("leg", 4.0)),
          "airspeed 57, 42, 57, 42 m/s (12 s each), then back to 50 m/s",
          "speed_up, speed_down"),
    Block("yaw_turns", _MR, (("yaw", 270.0, 45.0), ("leg", 2.0), ("yaw", -270.0, 45.0),
                             ("leg", 2.0)),
          "yaw 270 deg clockwise at 45 deg/s, then back",
          "turn_right, turn_left (yaw turns)"),
    Block("pumps", _MR, (("alt", 8.0), ("alt", -8.0), ("alt", 8.0), ("alt", -8.0),
                         ("leg", 2.0)),
          "vertical pumps: 8 m up and down, twice, at 2 m/s",
          "climb, descent: the throttle pumps that separate accel z bias and gain"),
    Block("dash", _MR, (("speed", 6.0), ("leg", 4.0), ("yaw", 90.0, 45.0), ("leg", 3.0),
                        ("speed", 0.0), ("leg", 2.0), ("yaw", -90.0, 45.0), ("leg", 1.0)),
          "dash forward at 6 m/s, yaw 90 deg while moving, stop, yaw back",
          "speed_up, speed_down and a turn at speed: tilts in pitch and roll, standing in "
          "for the attitude doublets"),
)}


def block(name: str) -> Block:
    """The library block ``name`` (ValueError naming the known ones otherwise)."""
    try:
        return BLOCKS[name]
    except KeyError:
        raise ValueError(f"unknown manoeuvre block {name!r}; known: "
                         f"{', '.join(BLOCKS)}") from None


def _step_manoeuvres(step: tuple, t: float, vehicle: str, speed: float
                     ) -> tuple[list[Manoeuvre], float]:
    """The manoeuvres of one step starting at ``t`` (s) at ``speed`` (m/s), and the speed
    after it."""
    kind = step[0]
    if kind == "leg":
        return [Manoeuvre("level", t, t + float(step[1]))], speed
    if kind == "alt":
        up, down = CLIMB_RATE[vehicle]
        rate = up if step[1] > 0 else -down
        return [Manoeuvre("climb" if rate > 0 else "descent", t,
                          t + abs(float(step[1])) / abs(rate), rate)], speed
    if kind == "loiter":
        turns, radius = float(step[1]), float(step[2])
        v = max(speed, 1.0)
        bank = math.atan(v * v / (G0 * abs(radius)))
        dur = turns * 2.0 * math.pi * abs(radius) / v
        return [Manoeuvre("turn_right" if radius > 0 else "turn_left", t, t + dur,
                          bank if radius > 0 else -bank)], speed
    if kind == "yaw":
        deg, rate = float(step[1]), math.radians(float(step[2]))
        return [Manoeuvre("turn_right" if deg > 0 else "turn_left", t,
                          t + math.radians(abs(deg)) / rate, rate if deg > 0 else -rate)], speed
    if kind == "speed":
        new = float(step[1])
        dv = new - speed
        return ([Manoeuvre("speed_up" if dv > 0 else "speed_down", t,
                           t + SPEED_SETTLE_S[vehicle], dv)] if dv else []), new
    raise ValueError(f"unknown plan step {step!r}")


def schedule_from_steps(steps: Sequence[tuple], vehicle: str, *, lead_in_s: float = LEAD_IN_S
                        ) -> list[Manoeuvre]:
    """The engine schedule of a plan's steps, after ``lead_in_s`` s of level flight.

    Times in s from the log's start; each manoeuvre's ``value`` as
    :class:`~fprlog.sim.autopilot.Manoeuvre` documents (bank rad, yaw rate rad/s, climb
    rate m/s, speed step m/s). Steps of zero length are dropped.
    """
    if vehicle not in VEHICLES:
        raise ValueError(f"unknown vehicle class {vehicle!r}; choose {', '.join(VEHICLES)}")
    sched = [Manoeuvre("level", 0.0, float(lead_in_s))]
    t, speed = float(lead_in_s), CRUISE[vehicle]
    for step in steps:
        ms, speed = _step_manoeuvres(tuple(step), t, vehicle, speed)
        for m in ms:
            if m.t_end > m.t_start:
                sched.append(m)
                t = m.t_end
    return sched


def steps_duration(steps: Sequence[tuple], vehicle: str) -> float:
    """Length of the flight the steps make, lead-in included (s)."""
    return schedule_from_steps(steps, vehicle)[-1].t_end
