"""The GPS antenna's lever arm: the configured offset from the log, the estimate beside it.

A GPS receiver measures its antenna's motion, ``r`` (m, body forward-right-down axes)
from the IMU, whose motion the model integrates: ``p_ant = p + C r``, ``v_ant = v + C
(omega x r)`` (:mod:`fprlog.model.kernels`). The autopilot is told where the antenna and
the IMU sit relative to the body origin:

* ArduPilot: ``GPS_POS1_X|Y|Z`` (4.6 and later ``GPS1_POS_X|Y|Z``; "X position of the
  first GPS antenna in body frame, positive X forward of the origin", m) and the IMU's
  ``INS_POS1_X|Y|Z`` (the first IMU's accelerometer, same frame, m; ``INS_POS2_*``,
  ``INS_POS3_*`` the second and third IMU's);
* PX4: ``EKF2_GPS_POS_X|Y|Z`` and ``EKF2_IMU_POS_X|Y|Z`` (m, body frame, relative to the
  vehicle's centre of gravity).

The antenna relative to the IMU is then ``GPS_POS - IMU_POS``; a log without them is
taken as 0 (the autopilots' defaults), with a note. That configured value is the fit's
nominal ``gps_lever_x|y|z``: estimated where the flight identifies it (the one rule of
:func:`fprlog.calibrate.identify.identify`, at most a tenth of
:data:`fprlog.model.parameters.GPS_LEVER_HALF` of 1-sigma), held at the configured value
otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from fprlog.model.parameters import GPS_LEVER_PARAMS

__all__ = ["ConfiguredLever", "configured_lever", "lever_nominal", "gps_lever_block",
           "GPS_PARAM_NAMES", "IMU_PARAM_NAMES", "imu_param_names"]

_AX = ("X", "Y", "Z")
#: the antenna's position parameters per autopilot, in the order they are looked for
GPS_PARAM_NAMES = {"ardupilot": (tuple(f"GPS1_POS_{a}" for a in _AX),
                                 tuple(f"GPS_POS1_{a}" for a in _AX)),
                   "px4": (tuple(f"EKF2_GPS_POS_{a}" for a in _AX),)}
#: the IMU's own position parameters per autopilot (ArduPilot's first IMU's; see
#: :func:`imu_param_names` for the others)
IMU_PARAM_NAMES = {"ardupilot": (tuple(f"INS_POS1_{a}" for a in _AX),),
                   "px4": (tuple(f"EKF2_IMU_POS_{a}" for a in _AX),)}


def imu_param_names(autopilot: str, imu_instance: int = 0) -> tuple[str, ...]:
    """The position parameters of IMU ``imu_instance`` (0-based, the log's instance
    order): ArduPilot ``INS_POS{k+1}_X|Y|Z``; PX4 has one, ``EKF2_IMU_POS_X|Y|Z``, for
    whichever IMU the EKF uses."""
    if autopilot == "px4":
        return IMU_PARAM_NAMES["px4"][0]
    return tuple(f"INS_POS{imu_instance + 1}_{a}" for a in _AX)


@dataclass(frozen=True)
class ConfiguredLever:
    """The lever arm the log's parameters configure.

    Attributes
    ----------
    lever_m : ndarray (3,)
        Antenna relative to the IMU, m (body x, y, z): ``GPS_POS - IMU_POS``.
    autopilot : {"ardupilot", "px4"}
    gps_params, imu_params : tuple of str or None
        The parameter names found (None: not in the log, taken as 0).
    note : str or None
        What was assumed where the log has none.
    """

    lever_m: np.ndarray
    autopilot: str
    gps_params: tuple[str, ...] | None
    imu_params: tuple[str, ...] | None
    note: str | None


def _find(params: Mapping[str, float], options: tuple[tuple[str, ...], ...]
          ) -> tuple[np.ndarray, tuple[str, ...] | None]:
    for names in options:
        if any(n in params for n in names):
            return np.array([float(params.get(n, 0.0)) for n in names]), names
    return np.zeros(3), None


def configured_lever(params: Mapping[str, float], autopilot: str,
                     imu_instance: int = 0) -> ConfiguredLever:
    """The configured antenna position relative to an IMU from a log's parameters.

    Parameters
    ----------
    params : mapping
        The log's parameters (:attr:`fprlog.flightlog.FlightLog.params`).
    autopilot : str
        ``"px4"`` for PX4's names, anything else ArduPilot's.
    imu_instance : int
        The IMU whose position is subtracted (:func:`imu_param_names`).
    """
    ap = "px4" if autopilot == "px4" else "ardupilot"
    gps, gps_names = _find(params, GPS_PARAM_NAMES[ap])
    imu, imu_names = _find(params, (imu_param_names(ap, imu_instance),))
    note = None
    if gps_names is None:
        note = (f"the log has no {GPS_PARAM_NAMES[ap][-1][0][:-2]}_X|Y|Z: the antenna taken "
                "at the body origin (0, 0, 0)")
    return ConfiguredLever(gps - imu, ap, gps_names, imu_names, note)


def lever_nominal(configured: ConfiguredLever) -> dict[str, float]:
    """``gps_lever_x|y|z`` -> the configured value (m): the fit's nominal."""
    return {n: float(v) for n, v in zip(GPS_LEVER_PARAMS, configured.lever_m)}


def gps_lever_block(configured: ConfiguredLever, values: Mapping[str, float],
                    assessment, free: list[str]) -> dict[str, Any]:
    """The result's ``gps_lever`` block.

    Parameters
    ----------
    configured : ConfiguredLever
    values : mapping
        Every common parameter's value at the estimate
        (:meth:`fprlog.model.joint.JointProblem.full_parameters`).
    assessment : fprlog.calibrate.identify.Assessment
        Identifiability, reasons and sigmas.
    free : list of str
        The final problem's free parameters (a lever axis not among them was held).

    Returns
    -------
    dict
        ``configured`` ({x, y, z} m, the GPS and IMU parameter names, the note),
        ``parameters``: per axis ``gps_lever_<a>`` -> {configured, estimate, sigma, unit,
        identifiable, held[, reason]}; ``estimate`` and ``sigma`` null where not
        identifiable (the fit then keeps the configured value).
    """
    out: dict[str, Any] = {}
    for name, conf in zip(GPS_LEVER_PARAMS, configured.lever_m):
        ok = bool(assessment.identifiable.get(name, False))
        sig = assessment.sigma.get(name, {}).get("sigma") if ok else None
        entry: dict[str, Any] = {"configured": float(conf),
                                 "estimate": float(values[name]) if ok else None,
                                 "sigma": None if sig is None else float(sig), "unit": "m",
                                 "identifiable": ok, "held": name not in free}
        if not ok:
            entry["reason"] = (assessment.reasons.get(name, "not determined by this flight")
                               + ": held at the configured value")
        out[name] = entry
    return {"autopilot": configured.autopilot,
            "configured": {"lever_m": [float(v) for v in configured.lever_m],
                           "gps_params": list(configured.gps_params or []),
                           "imu_params": list(configured.imu_params or []),
                           "note": configured.note},
            "parameters": out}
