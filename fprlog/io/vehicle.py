"""Vehicle-type vocabulary shared by every reader.

Readers put one of :data:`VEHICLE_TYPES` in ``FlightLog.meta["vehicle_type"]``
(the most specific type the log supports, e.g. ``"quadrotor"``) and the
matching :func:`vehicle_class` in ``meta["vehicle_class"]`` (the family a
calibration cares about: ``"multirotor"``, ``"fixed_wing"``, ``"vtol"``...).

The names follow MAVLink's ``MAV_TYPE`` enum (lower case, ``MAV_TYPE_`` removed)
so that tlog, DataFlash and ULog logs of the same airframe agree.
"""

from __future__ import annotations

import re

__all__ = [
    "VEHICLE_TYPES",
    "VEHICLE_CLASSES",
    "vehicle_class",
    "type_from_mav_type",
    "family_from_params",
    "type_from_ardupilot",
    "parse_ardupilot_firmware",
]

#: vehicle_type -> vehicle_class
VEHICLE_TYPES: dict[str, str] = {
    "quadrotor": "multirotor",
    "hexarotor": "multirotor",
    "octorotor": "multirotor",
    "tricopter": "multirotor",
    "coaxial": "multirotor",
    "dodecarotor": "multirotor",
    "decarotor": "multirotor",
    "multirotor": "multirotor",
    "helicopter": "helicopter",
    "fixed_wing": "fixed_wing",
    "vtol": "vtol",
    "airship": "airship",
    "rover": "ground",
    "boat": "surface",
    "submarine": "underwater",
    "unknown": "unknown",
}

VEHICLE_CLASSES = tuple(sorted(set(VEHICLE_TYPES.values())))

# MAVLink common.xml MAV_TYPE values.
_MAV_TYPE = {
    1: "fixed_wing", 2: "quadrotor", 3: "coaxial", 4: "helicopter", 7: "airship",
    10: "rover", 11: "boat", 12: "submarine", 13: "hexarotor", 14: "octorotor",
    15: "tricopter", 19: "vtol", 20: "vtol", 21: "vtol", 22: "vtol", 23: "vtol",
    24: "vtol", 25: "vtol", 29: "dodecarotor", 35: "decarotor",
}

# ArduCopter FRAME_CLASS (4.x): 1 quad, 2 hexa, 3 octa, 4 octaquad, 5 Y6, 6 heli,
# 7 tri, 8 single, 9 coax, 10 bicopter, 11 heli dual, 12 dodecahexa, 13 heli quad,
# 14 deca, 15 scripting, 16 6DoF scripting, 17 dynamic scripting.
_COPTER_FRAME_CLASS = {
    1: "quadrotor", 2: "hexarotor", 3: "octorotor", 4: "octorotor", 5: "hexarotor",
    6: "helicopter", 7: "tricopter", 8: "coaxial", 9: "coaxial", 11: "helicopter",
    12: "dodecarotor", 13: "helicopter", 14: "decarotor",
}

# The words ArduCopter prints in its "Frame: QUAD/X" banner.
_COPTER_FRAME_WORD = {
    "QUAD": "quadrotor", "HEXA": "hexarotor", "OCTA": "octorotor", "OCTAQUAD": "octorotor",
    "Y6": "hexarotor", "TRI": "tricopter", "HELI": "helicopter", "HELI_DUAL": "helicopter",
    "HELI_QUAD": "helicopter", "COAX": "coaxial", "SINGLE": "coaxial",
    "DODECAHEXA": "dodecarotor", "DECA": "decarotor",
}

_FIRMWARE_RE = re.compile(
    r"\b(ArduCopter|ArduPlane|ArduRover|APMrover2|ArduSub|Blimp|AntennaTracker|"
    r"APM:Copter|APM:Plane|APM:Rover)\s+V?(\d+\.\d+(?:\.\d+)?[\w.\-]*)")

# ArduPilot firmware family -> vehicle_type before frame parameters refine it.
_FAMILY_TYPE = {
    "ArduCopter": "multirotor", "APM:Copter": "multirotor",
    "ArduPlane": "fixed_wing", "APM:Plane": "fixed_wing",
    "ArduRover": "rover", "APMrover2": "rover", "APM:Rover": "rover",
    "ArduSub": "submarine", "Blimp": "airship", "AntennaTracker": "unknown",
}

_MODERN_NAME = {"APM:Copter": "ArduCopter", "APM:Plane": "ArduPlane", "APM:Rover": "ArduRover",
                "APMrover2": "ArduRover"}

# ArduPilot SYSID_SW_TYPE (older firmware): 0 plane, 10 copter, 20 rover, 40 sub.
_SW_TYPE_FAMILY = {0: "ArduPlane", 10: "ArduCopter", 20: "ArduRover", 40: "ArduSub"}


def family_from_params(params: dict[str, float]) -> str | None:
    """ArduPilot firmware family from ``SYSID_SW_TYPE`` (older firmware), or None."""
    if "SYSID_SW_TYPE" in params:
        return _SW_TYPE_FAMILY.get(int(params["SYSID_SW_TYPE"]))
    return None


def vehicle_class(vehicle_type: str | None) -> str:
    """The family of a vehicle type (``"quadrotor"`` -> ``"multirotor"``); ``"unknown"`` if not known."""
    return VEHICLE_TYPES.get(vehicle_type or "unknown", "unknown")


def type_from_mav_type(mav_type: int) -> str:
    """vehicle_type for a MAVLink ``HEARTBEAT.type`` (``MAV_TYPE``) value."""
    return _MAV_TYPE.get(int(mav_type), "unknown")


def parse_ardupilot_firmware(text: str) -> tuple[str, str] | None:
    """``("ArduCopter", "3.3-dev")`` from a banner such as ``"APM:Copter V3.3-dev (ae3192b8)"``
    (old ``APM:`` names are given their current ``Ardu...`` name)."""
    m = _FIRMWARE_RE.search(text)
    return (_MODERN_NAME.get(m.group(1), m.group(1)), m.group(2)) if m else None


def type_from_ardupilot(family: str | None, params: dict[str, float],
                        frame_text: str | None = None,
                        base_type: str | None = None) -> str:
    """Refine an ArduPilot vehicle type with the frame parameters.

    Parameters
    ----------
    family : str or None
        Firmware family from :func:`parse_ardupilot_firmware` (``"ArduCopter"``...);
        when None, ``SYSID_SW_TYPE`` is tried.
    params : dict
        Autopilot parameters: ``FRAME_CLASS`` (Copter 3.5+), ``Q_ENABLE`` (Plane).
    frame_text : str, optional
        The ``"Frame: QUAD/X"`` banner, used when ``FRAME_CLASS`` is absent.
    base_type : str, optional
        A type already known from elsewhere (e.g. the HEARTBEAT's MAV_TYPE).
    """
    family = family or family_from_params(params)
    vtype = base_type if base_type not in (None, "unknown") else _FAMILY_TYPE.get(family or "", "unknown")
    if family in ("ArduPlane", "APM:Plane") or vtype == "fixed_wing":
        if params.get("Q_ENABLE", 0) >= 1:
            return "vtol"
        return vtype
    if vehicle_class(vtype) == "multirotor" or family in ("ArduCopter", "APM:Copter"):
        if "FRAME_CLASS" in params and int(params["FRAME_CLASS"]) in _COPTER_FRAME_CLASS:
            return _COPTER_FRAME_CLASS[int(params["FRAME_CLASS"])]
        if frame_text:
            word = frame_text.split(":", 1)[-1].strip().split("/")[0].strip().upper()
            if word in _COPTER_FRAME_WORD:
                return _COPTER_FRAME_WORD[word]
        return vtype if vtype != "unknown" else "multirotor"
    if vtype == "rover" and params.get("FRAME_CLASS") == 2:
        return "boat"
    return vtype
