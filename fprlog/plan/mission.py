"""A plan's steps as a mission: MAVLink mission items and the two files that carry them.

Files (chosen by the suffix): ``.waypoints`` -- the plain-text QGC WPL 110 format ArduPilot's
Mission Planner and MAVProxy read (first line ``QGC WPL 110``, then one tab-separated item a
line: index, current, frame, command, param1-4, latitude, longitude, altitude,
autocontinue; row 0 is home); ``.plan`` -- QGroundControl's JSON plan (``fileType`` "Plan",
``mission.items`` of ``SimpleItem`` with ``params`` [p1..p4, lat, lon, alt],
``plannedHomePosition``), mavlink.io/en/file_formats and QGroundControl's dev guide.

MAVLink commands used (MAV_CMD, common.xml): NAV_WAYPOINT 16, NAV_LOITER_TURNS 18 (param1
turns, param3 radius in m, positive clockwise), NAV_LOITER_TIME 19 (param1 s), NAV_RETURN_TO_LAUNCH
20, NAV_TAKEOFF 22, CONDITION_YAW 115 (param1 deg, param2 deg/s, param3 direction -1 ccw / 1
cw, param4 1 = relative), DO_CHANGE_SPEED 178 (param1 speed type 0 airspeed / 1 ground
speed, param2 m/s, param3 -1 = throttle unchanged). Frames: 0 global (home), 3 global with
the altitude relative to home, 2 mission (DO and CONDITION commands).

:func:`items_from_steps` lays the steps out from home, heading north, at the class's
flying height; :func:`steps_from_items` reads them back (the item after the take-off is the
lead-in and is skipped, as is the return to launch): a waypoint that changes the altitude is
an ``alt`` step, one that does not a ``leg`` of its length over the speed then set; a
CONDITION_YAW with the NAV_LOITER_TIME after it a ``yaw`` step (and a ``leg`` for any time
left over). Positions only set leg lengths: the engine flies the steps in time
(:func:`fprlog.plan.library.schedule_from_steps`), not the geography.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from fprlog.geodesy import geodetic2ned, ned2geodetic
from fprlog.plan.library import (CLIMB_RATE, CRUISE, LEAD_IN_S, VEHICLES)

__all__ = ["MissionItem", "MAV_CMD", "FLIGHT_HEIGHT_M", "items_from_steps", "steps_from_items",
           "write_mission", "read_mission", "vehicle_of", "SUFFIXES"]

#: the MAV_CMD numbers used (MAVLink common.xml)
MAV_CMD = {"NAV_WAYPOINT": 16, "NAV_LOITER_TURNS": 18, "NAV_LOITER_TIME": 19,
           "NAV_RETURN_TO_LAUNCH": 20, "NAV_TAKEOFF": 22, "CONDITION_YAW": 115,
           "DO_CHANGE_SPEED": 178}
_FRAME_GLOBAL, _FRAME_MISSION, _FRAME_REL = 0, 2, 3
#: vehicle class -> flying height above home (m), the JSBSim engine's start height
FLIGHT_HEIGHT_M = {"fixed_wing": 400.0, "multirotor": 60.0}
#: the file suffixes :func:`write_mission` and :func:`read_mission` know
SUFFIXES = (".waypoints", ".plan")
#: MAV_TYPE of a .plan's vehicleType, and MAV_AUTOPILOT_ARDUPILOTMEGA
_MAV_TYPE = {"fixed_wing": 1, "multirotor": 2}
_MAV_TYPE_BACK = {1: "fixed_wing", 2: "multirotor", 13: "multirotor", 14: "multirotor"}
_ARDUPILOT = 3


@dataclass(frozen=True)
class MissionItem:
    """One mission item: MAV_CMD ``command`` in MAV_FRAME ``frame``, ``params`` p1-p4, and
    the position (deg, deg, m: above home in frame 3, above the ellipsoid in frame 0)."""

    command: int
    frame: int
    params: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    lat: float = 0.0
    lon: float = 0.0
    alt: float = 0.0


class _Track:
    """Where the mission is (north, east, m from home; height above home), heading north."""

    def __init__(self, home: tuple[float, float, float], height: float) -> None:
        self.home, self.n, self.e, self.h = home, 0.0, 0.0, height

    def ahead(self, metres: float, dh: float = 0.0) -> MissionItem:
        self.n += metres
        self.h += dh
        return self.point(MAV_CMD["NAV_WAYPOINT"])

    def point(self, command: int, params=(0.0, 0.0, 0.0, 0.0), east: float = 0.0) -> MissionItem:
        lat, lon, _ = ned2geodetic(self.n, self.e + east, 0.0, *self.home)
        return MissionItem(command, _FRAME_REL, tuple(float(p) for p in params),
                           round(float(lat), 7), round(float(lon), 7), round(self.h, 2))


def items_from_steps(steps: Sequence[tuple], vehicle: str,
                     home: tuple[float, float, float]) -> list[MissionItem]:
    """The mission of ``steps`` (:mod:`fprlog.plan.library`) from ``home`` (lat deg, lon deg,
    height m above the WGS-84 ellipsoid): home, take-off, the lead-in, the steps, return to
    launch."""
    if vehicle not in VEHICLES:
        raise ValueError(f"unknown vehicle class {vehicle!r}; choose {', '.join(VEHICLES)}")
    fixed = vehicle == "fixed_wing"
    height = FLIGHT_HEIGHT_M[vehicle]
    tr = _Track(home, height)
    speed = CRUISE[vehicle]
    items = [MissionItem(MAV_CMD["NAV_WAYPOINT"], _FRAME_GLOBAL, lat=home[0], lon=home[1],
                         alt=home[2]),
             tr.point(MAV_CMD["NAV_TAKEOFF"], (15.0 if fixed else 0.0, 0.0, 0.0, 0.0))]
    items.append(tr.ahead(speed * LEAD_IN_S) if fixed else
                 tr.point(MAV_CMD["NAV_LOITER_TIME"], (LEAD_IN_S, 0.0, 0.0, 0.0)))
    up, down = CLIMB_RATE[vehicle]
    for step in steps:
        kind = step[0]
        if kind == "leg":
            if speed > 0:
                items.append(tr.ahead(speed * float(step[1])))
            else:
                items.append(tr.point(MAV_CMD["NAV_LOITER_TIME"], (float(step[1]), 0, 0, 0)))
        elif kind == "alt":
            dh = float(step[1])
            items.append(tr.ahead(speed * abs(dh) / (up if dh > 0 else down), dh))
        elif kind == "loiter":
            turns, radius = float(step[1]), float(step[2])
            items.append(tr.point(MAV_CMD["NAV_LOITER_TURNS"], (turns, 0.0, radius, 0.0),
                                  east=radius))
        elif kind == "yaw":
            deg, rate = float(step[1]), float(step[2])
            items.append(MissionItem(MAV_CMD["CONDITION_YAW"], _FRAME_MISSION,
                                     (abs(deg), rate, 1.0 if deg > 0 else -1.0, 1.0)))
            items.append(tr.point(MAV_CMD["NAV_LOITER_TIME"], (abs(deg) / rate, 0, 0, 0)))
        elif kind == "speed":
            speed = float(step[1])
            items.append(MissionItem(MAV_CMD["DO_CHANGE_SPEED"], _FRAME_MISSION,
                                     (0.0 if fixed else 1.0, speed, -1.0, 0.0)))
        else:
            raise ValueError(f"unknown plan step {step!r}")
    items.append(MissionItem(MAV_CMD["NAV_RETURN_TO_LAUNCH"], _FRAME_MISSION))
    return items


def steps_from_items(items: Sequence[MissionItem], vehicle: str) -> list[tuple]:
    """The steps of a mission written by :func:`items_from_steps` (module docstring).

    Raises
    ------
    ValueError
        A command the plan does not use, or a mission without home and take-off.
    """
    if len(items) < 3 or items[1].command != MAV_CMD["NAV_TAKEOFF"]:
        raise ValueError("not a calibration plan: expected home, then NAV_TAKEOFF (22), "
                         "then the lead-in")
    home = (items[0].lat, items[0].lon, items[0].alt)
    up, down = CLIMB_RATE[vehicle]
    speed = CRUISE[vehicle]
    steps: list[tuple] = []
    prev = items[2]
    yaw: tuple[float, float] | None = None
    known = set(MAV_CMD.values())
    used = ", ".join(f"{n} {c}" for n, c in MAV_CMD.items())
    for k, it in enumerate(items[3:], start=3):
        if it.command not in known:
            raise ValueError(f"mission item {k}: MAV_CMD {it.command} is not one a "
                             f"calibration plan uses ({used})")
        if it.command == MAV_CMD["NAV_WAYPOINT"]:
            n0, e0, _ = geodetic2ned(prev.lat, prev.lon, 0.0, *home)
            n1, e1, _ = geodetic2ned(it.lat, it.lon, 0.0, *home)
            dist = math.hypot(float(n1) - float(n0), float(e1) - float(e0))
            dh = round(it.alt - prev.alt, 2)
            if abs(dh) > 0.05:
                steps.append(("alt", dh))
            elif speed > 0:
                steps.append(("leg", round(dist / speed, 2)))
            prev = it
        elif it.command == MAV_CMD["NAV_LOITER_TURNS"]:
            steps.append(("loiter", it.params[0], it.params[2]))
        elif it.command == MAV_CMD["CONDITION_YAW"]:
            yaw = (it.params[0] * (1.0 if it.params[2] >= 0 else -1.0), it.params[1])
        elif it.command == MAV_CMD["NAV_LOITER_TIME"]:
            hold = float(it.params[0])
            if yaw is not None:
                steps.append(("yaw", yaw[0], yaw[1]))
                hold -= abs(yaw[0]) / yaw[1]
                yaw = None
            if hold > 1e-3:
                steps.append(("leg", round(hold, 2)))
            prev = it
        elif it.command == MAV_CMD["DO_CHANGE_SPEED"]:
            speed = float(it.params[1])
            steps.append(("speed", speed))
    return steps


def _plan_json(items: Sequence[MissionItem], vehicle: str) -> dict[str, Any]:
    out = []
    for k, it in enumerate(items[1:], start=1):
        out.append({"autoContinue": True, "command": it.command, "doJumpId": k,
                    "frame": it.frame, "params": [*it.params, it.lat, it.lon, it.alt],
                    "type": "SimpleItem"})
    home = items[0]
    return {"fileType": "Plan", "version": 1, "groundStation": "fprlog plan",
            "geoFence": {"circles": [], "polygons": [], "version": 2},
            "rallyPoints": {"points": [], "version": 2},
            "mission": {"version": 2, "firmwareType": _ARDUPILOT,
                        "vehicleType": _MAV_TYPE[vehicle], "globalPlanAltitudeMode": 1,
                        "cruiseSpeed": CRUISE["fixed_wing"], "hoverSpeed": 5,
                        "plannedHomePosition": [home.lat, home.lon, home.alt],
                        "items": out}}


def write_mission(path: str | Path, items: Sequence[MissionItem], vehicle: str) -> str:
    """The text of ``items`` in the format of ``path``'s suffix (:data:`SUFFIXES`).

    Raises
    ------
    ValueError
        Another suffix.
    """
    suffix = Path(path).suffix.lower()
    if suffix == ".plan":
        return json.dumps(_plan_json(items, vehicle), indent=2) + "\n"
    if suffix != ".waypoints":
        raise ValueError(f"{path}: the plan file must end in .waypoints (QGC WPL 110) or "
                         f".plan (QGroundControl), not {suffix or 'no suffix'!r}")
    lines = ["QGC WPL 110"]
    for k, it in enumerate(items):
        cols = ([str(c) for c in (k, 1 if k == 0 else 0, it.frame, it.command)]
                + [f"{v:.8g}" for v in it.params]
                + [f"{it.lat:.8f}", f"{it.lon:.8f}", f"{it.alt:.3f}", "1"])
        lines.append("\t".join(cols))
    return "\n".join(lines) + "\n"


def vehicle_of(items: Sequence[MissionItem]) -> str:
    """The vehicle class of a mission :func:`items_from_steps` wrote: a fixed wing's
    NAV_TAKEOFF has a pitch (param1 > 0), a multirotor's none."""
    return "fixed_wing" if len(items) > 1 and items[1].params[0] > 0 else "multirotor"


def read_mission(path: str | Path) -> tuple[list[MissionItem], str]:
    """The items of a ``.waypoints`` or ``.plan`` file, and the vehicle class: a ``.plan``'s
    ``vehicleType``, else :func:`vehicle_of`.

    Raises
    ------
    ValueError
        Naming the file and what is wrong with it.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{p}: cannot read the plan ({exc})") from None
    if p.suffix.lower() == ".plan":
        try:
            doc = json.loads(text)
            mission = doc["mission"]
            home = mission["plannedHomePosition"]
            items = [MissionItem(0 + MAV_CMD["NAV_WAYPOINT"], _FRAME_GLOBAL, lat=float(home[0]),
                                 lon=float(home[1]), alt=float(home[2]))]
            for it in mission["items"]:
                pr = [0.0 if v is None else float(v) for v in it["params"]]
                items.append(MissionItem(int(it["command"]), int(it["frame"]),
                                         tuple(pr[:4]), pr[4], pr[5], pr[6]))
            vehicle = _MAV_TYPE_BACK.get(int(mission.get("vehicleType", 0)))
        except (ValueError, KeyError, TypeError, IndexError) as exc:
            raise ValueError(f"{p}: not a QGroundControl plan ({exc})") from None
        return items, vehicle or vehicle_of(items)
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if not lines or not lines[0].startswith("QGC WPL 110"):
        raise ValueError(f"{p}: not a QGC WPL 110 mission (first line {lines[0][:30]!r})"
                         if lines else f"{p}: empty mission file")
    items = []
    for ln_no, ln in enumerate(lines[1:], start=2):
        c = ln.split()
        try:
            items.append(MissionItem(int(c[3]), int(c[2]), tuple(float(v) for v in c[4:8]),
                                     float(c[8]), float(c[9]), float(c[10])))
        except (ValueError, IndexError):
            raise ValueError(f"{p}: line {ln_no} is not a mission item (12 columns)") from None
    return items, vehicle_of(items)
