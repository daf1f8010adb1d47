"""The manoeuvre library and the engine schedule of its steps."""

import math

import pytest

from fprlog.plan.library import (BLOCKS, CLIMB_RATE, CRUISE, LEAD_IN_S, VEHICLES, block,
                                 schedule_from_steps, steps_duration)
from fprlog.sim.autopilot import COPTER_MANOEUVRE_CLASSES, MANOEUVRE_CLASSES


def test_a_loiter_is_a_coordinated_turn_of_its_radius():
    sched = schedule_from_steps([("loiter", 1.0, -300.0), ("loiter", 2.0, 300.0)], "fixed_wing")
    left, right = sched[1], sched[2]
    v = CRUISE["fixed_wing"]
    assert left.kind == "turn_left" and right.kind == "turn_right"
    assert left.value == pytest.approx(-math.atan(v * v / (9.80665 * 300.0)))
    assert left.t_end - left.t_start == pytest.approx(2 * math.pi * 300.0 / v)
    assert right.t_end - right.t_start == pytest.approx(2 * 2 * math.pi * 300.0 / v)


def test_altitude_speed_and_yaw_steps():
    sched = schedule_from_steps([("alt", 10.0), ("alt", -6.0), ("speed", 4.0), ("leg", 3.0),
                                 ("yaw", -90.0, 45.0), ("speed", 0.0)], "multirotor")
    kinds = [m.kind for m in sched]
    assert kinds == ["level", "climb", "descent", "speed_up", "level", "turn_left", "speed_down"]
    up, down = CLIMB_RATE["multirotor"]
    assert sched[1].t_end - sched[1].t_start == pytest.approx(10.0 / up)
    assert sched[2].value == -down
    assert sched[3].value == 4.0 and sched[6].value == -4.0
    assert sched[5].value == pytest.approx(-math.radians(45.0))
    assert sched[5].t_end - sched[5].t_start == pytest.approx(2.0)
    assert sched[0].t_end == LEAD_IN_S
    assert all(a.t_end == b.t_start for a, b in zip(sched, sched[1:]))


def test_blocks_use_the_engine_classes_and_end_where_they_began():
    for b in BLOCKS.values():
        sched = schedule_from_steps(b.steps, b.vehicle)
        classes = MANOEUVRE_CLASSES if b.vehicle == "fixed_wing" else COPTER_MANOEUVRE_CLASSES
        assert {m.kind for m in sched} <= set(classes) | {"level"}, b.name
        climb = sum(m.value * (m.t_end - m.t_start) for m in sched
                    if m.kind in ("climb", "descent"))
        assert climb == pytest.approx(0.0, abs=1e-9), b.name
        speeds = [s[1] for s in b.steps if s[0] == "speed"]
        assert not speeds or speeds[-1] == CRUISE[b.vehicle], b.name
        assert steps_duration(b.steps, b.vehicle) > LEAD_IN_S
    assert {b.vehicle for b in BLOCKS.values()} == set(VEHICLES)


def test_bad_input():
    with pytest.raises(ValueError, match="unknown manoeuvre block"):
        block("barrel_roll")
    with pytest.raises(ValueError, match="unknown plan step"):
        schedule_from_steps([("roll", 1.0)], "fixed_wing")
    with pytest.raises(ValueError, match="unknown vehicle class"):
        schedule_from_steps([], "rover")
