"""Missions: steps -> items -> file -> items -> steps, and bad files."""

import json

import pytest

from fprlog.plan.design import plan_steps
from fprlog.plan.library import BLOCKS
from fprlog.plan.mission import (FLIGHT_HEIGHT_M, MAV_CMD, items_from_steps, read_mission,
                                 steps_from_items, write_mission)

HOME = (-35.363261, 149.165230, 584.0)


def _same(a, b):
    return [(s[0], *map(float, s[1:])) for s in a] == [(s[0], *map(float, s[1:])) for s in b]


@pytest.mark.parametrize("suffix", [".waypoints", ".plan"])
@pytest.mark.parametrize("vehicle", ["fixed_wing", "multirotor"])
def test_round_trip(tmp_path, suffix, vehicle):
    steps = plan_steps([n for n, b in BLOCKS.items() if b.vehicle == vehicle] * 2)
    path = tmp_path / f"m{suffix}"
    path.write_text(write_mission(path, items_from_steps(steps, vehicle, HOME), vehicle))
    items, back_vehicle = read_mission(path)
    assert back_vehicle == vehicle
    assert _same(steps_from_items(items, back_vehicle), steps)
    assert (items[0].lat, items[0].lon, items[0].alt) == pytest.approx(HOME)


def test_the_waypoints_file_is_qgc_wpl_110(tmp_path):
    path = tmp_path / "m.waypoints"
    items = items_from_steps(BLOCKS["loiter_pair"].steps, "fixed_wing", HOME)
    lines = write_mission(path, items, "fixed_wing").splitlines()
    assert lines[0] == "QGC WPL 110"
    rows = [ln.split("\t") for ln in lines[1:]]
    assert all(len(r) == 12 for r in rows)
    assert [int(r[0]) for r in rows] == list(range(len(rows)))
    assert rows[0][1] == "1" and rows[0][3] == "16"            # home, current
    assert rows[1][3] == str(MAV_CMD["NAV_TAKEOFF"])
    assert float(rows[1][10]) == FLIGHT_HEIGHT_M["fixed_wing"]
    loiters = [r for r in rows if r[3] == "18"]
    assert [float(r[6]) for r in loiters] == [-300.0, 300.0]   # radius sign: direction
    assert rows[-1][3] == str(MAV_CMD["NAV_RETURN_TO_LAUNCH"])


def test_the_plan_file_is_qgroundcontrol_json(tmp_path):
    path = tmp_path / "m.plan"
    items = items_from_steps(BLOCKS["yaw_turns"].steps, "multirotor", HOME)
    doc = json.loads(write_mission(path, items, "multirotor"))
    assert doc["fileType"] == "Plan" and doc["mission"]["vehicleType"] == 2
    assert doc["mission"]["plannedHomePosition"] == pytest.approx(list(HOME))
    it = doc["mission"]["items"]
    assert all(i["type"] == "SimpleItem" and len(i["params"]) == 7 for i in it)
    yaw = [i for i in it if i["command"] == MAV_CMD["CONDITION_YAW"]]
    assert [i["params"][:4] for i in yaw] == [[270.0, 45.0, 1.0, 1.0], [270.0, 45.0, -1.0, 1.0]]


def test_bad_files(tmp_path):
    with pytest.raises(ValueError, match="must end in"):
        write_mission(tmp_path / "m.txt", [], "fixed_wing")
    p = tmp_path / "bad.waypoints"
    p.write_text("hello\n")
    with pytest.raises(ValueError, match="not a QGC WPL 110"):
        read_mission(p)
    p.write_text("QGC WPL 110\n0\t1\t0\n")
    with pytest.raises(ValueError, match="line 2"):
        read_mission(p)
    q = tmp_path / "bad.plan"
    q.write_text("{}")
    with pytest.raises(ValueError, match="not a QGroundControl plan"):
        read_mission(q)
    items = items_from_steps([], "fixed_wing", HOME)
    with pytest.raises(ValueError, match="MAV_CMD 183"):
        steps_from_items(items[:3] + [items[3].__class__(183, 0)], "fixed_wing")
    with pytest.raises(ValueError, match="NAV_TAKEOFF"):
        steps_from_items(items[:1], "fixed_wing")
