"""Calibration export: fprlog's estimates as ArduPilot or PX4 parameter files.

The logged IMU data are already corrected by the calibration in effect during
the flight, so fprlog estimates the *residual* error of those corrected data
(``logged = gain * true + bias`` per body axis) and this module folds it into
the old parameters to give new ones.

How the firmware corrects a raw sample (the formulas this module inverts):

* ArduPilot, ``AP_InertialSensor_Backend::_rotate_and_correct_accel`` and
  ``_rotate_and_correct_gyro`` (libraries/AP_InertialSensor/AP_InertialSensor_Backend.cpp):
  after the driver's chip rotation, ``accel -= INS_ACCOFFS; accel *= INS_ACCSCAL``
  (per axis), then ``accel.rotate(AHRS_ORIENTATION)``; ``gyro -= INS_GYROFFS``, then
  the same rotation. So, with R the board rotation (body = R board),

      accel_body = R ((raw - ACCOFFS) * ACCSCAL),   gyro_body = R (raw - GYROFFS).

  ArduPilot has no gyro scale parameter. Temperature calibration (INS_TCAL*),
  when enabled, is subtracted before the offsets and is left as it is.
* PX4, ``calibration::Accelerometer::Correct`` and ``calibration::Gyroscope::Correct``
  (src/lib/sensor_calibration/Accelerometer.hpp, Gyroscope.hpp):
  ``_rotation * ((data - _thermal_offset - _offset).emult(_scale))`` and
  ``_rotation * (data - _thermal_offset - _offset)``, with ``_offset`` =
  CAL_ACC{n}_[XYZ]OFF, ``_scale`` = CAL_ACC{n}_[XYZ]SCALE, CAL_GYRO{n}_[XYZ]OFF and
  ``_rotation`` from CAL_ACC{n}_ROT (-1: the board's SENS_BOARD_ROT with the
  SENS_BOARD_[XYZ]_OFF trims). Same form; no gyro scale either.

Folding the estimate in (per board axis j, for a rotation that maps axes onto
axes; ``k_board = |R|^T k`` and ``b`` the body-frame estimates):

    new ACCOFFS = old ACCOFFS + (R^T b_accel) / old ACCSCAL
    new ACCSCAL = old ACCSCAL / k_board
    new GYROFFS = old GYROFFS + R^T b_gyro

which is PX4's own ``BiasCorrectedSensorOffset`` for the offsets. Then
``R((raw - new OFFS) * new SCAL) = (logged - b) / k = true``. The offsets hold
for any board rotation; a gain goes into a scale only when R maps each body
axis onto one board axis (the 90-degree rotations), otherwise it is skipped with
the reason. Gyro gains have no parameter in either firmware and are reported
in the header only. Only identifiable parameters change anything.

Rotations are the MAV_SENSOR_ORIENTATION / ``enum Rotation`` values both
firmwares share (their roll, pitch, yaw are read from pymavlink's enum names;
the matrix is Rz(yaw) Ry(pitch) Rx(roll), as ArduPilot's ``Vector3::rotate``
and PX4's ``get_rot_matrix``).

The airspeed sensor (:mod:`fprlog.calibrate.air_data`): ArduPilot computes the indicated
airspeed as ``sqrt(ARSPD_RATIO * dp)``, so a fitted pressure scale ``s = IAS^2 / EAS^2``
gives ``new ARSPD_RATIO = old / s``; PX4 multiplies its indicated airspeed by
``ASPD_SCALE_1`` (CAS = scale x IAS), so ``new ASPD_SCALE_1 = 1 / sqrt(s)`` for the
logged indicated airspeed (before the scale). Written only when the pressure scale is
identifiable; the header puts the logged value and the autopilot's own in-flight
estimate (ArduPilot ``AIRSPEED_AUTOCAL``, PX4 ``airspeed_wind``) beside the new one.
A log without ``ARSPD_RATIO`` gives no new value (the ratio in use is unknown): the
header says what to set instead, ``ARSPD_RATIO = ratio in use / s`` with ArduPilot's
default :data:`ARSPD_RATIO_DEFAULT` worked out, and for PX4 ``ASPD_SCALE_1 = old /
sqrt(s)`` where the airspeed was logged after a scale (with PX4's default 1).

The GPS antenna's lever arm (:mod:`fprlog.calibrate.gps_lever`, the report's
``gps_lever``): the antenna relative to the IMU, so the antenna's position parameter is
``new GPS_POS = IMU_POS + lever`` (ArduPilot ``GPS_POS1_X|Y|Z`` or, where the log uses
the 4.6 names, ``GPS1_POS_X|Y|Z``, less ``INS_POS1_*``; PX4 ``EKF2_GPS_POS_X|Y|Z`` less
``EKF2_IMU_POS_*``), written for the identifiable axes and as comments (the configured
value kept) for the others.

ArduPilot re-measures the gyro offsets at every boot unless ``INS_GYR_CAL`` is 0
(default 1, "start-up only"; ``AP_InertialSensor::init``), so new ``INS_GYROFFS``
values would be replaced at the next boot: they are written as comments
(:attr:`ParamsExport.commented`) unless the log's ``INS_GYR_CAL`` is 0.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from fprlog import __version__
from fprlog.atomic import atomic_write_text
from fprlog.errors import CalibrationExportError, FprlogError

__all__ = [
    "AUTOPILOTS",
    "ARSPD_RATIO_DEFAULT",
    "ImuCalibration",
    "ParamsExport",
    "CalibrationExportError",
    "param_names",
    "rotation_matrix",
    "calibration_in_effect",
    "firmware_correct",
    "firmware_uncorrect",
    "plan_export",
    "format_params",
    "read_params",
    "write_params",
]

AUTOPILOTS = ("ardupilot", "px4")
#: ArduPilot's default ARSPD_RATIO (AP_Airspeed), named when the log has none
ARSPD_RATIO_DEFAULT = 1.9936
#: ArduPilot's default INS_GYR_CAL: 1, gyro offsets measured at every start-up
INS_GYR_CAL_DEFAULT = 1
_AX = ("x", "y", "z")
#: largest off-axis element for which a rotation counts as axis-aligned
_AXIS_TOL = 1e-6


@dataclass
class ImuCalibration:
    """One IMU instance's calibration in the firmware's own terms.

    Attributes
    ----------
    autopilot : str
        ``ardupilot`` or ``px4``.
    instance : int
        IMU instance (0-based).
    gyro_offset, accel_offset : ndarray (3,)
        rad/s and m/s^2, in the board (sensor) frame.
    accel_scale : ndarray (3,)
        Dimensionless.
    rotation : ndarray (3, 3) or None
        Board -> body rotation (body = R board); None when the log's rotation is
        one fprlog cannot represent (custom rotations).
    rotation_label : str
        Where the rotation came from, e.g. ``"AHRS_ORIENTATION=2 (YAW_90)"``.
    names : dict
        ``gyro_offset``, ``accel_offset``, ``accel_scale`` -> three parameter names.
    missing : list of str
        Parameter names absent from the log (their defaults, 0 or 1, were used).
    """

    autopilot: str
    instance: int
    gyro_offset: np.ndarray
    accel_offset: np.ndarray
    accel_scale: np.ndarray
    rotation: np.ndarray | None
    rotation_label: str
    names: dict[str, tuple[str, str, str]]
    missing: list[str] = field(default_factory=list)

    def values(self) -> dict[str, float]:
        """Parameter name -> value."""
        out: dict[str, float] = {}
        for kind in ("gyro_offset", "accel_offset", "accel_scale"):
            for name, v in zip(self.names[kind], getattr(self, kind)):
                out[name] = float(v)
        return out


@dataclass
class ParamsExport:
    """What :func:`plan_export` decided to write.

    Attributes
    ----------
    old, new : ImuCalibration
        In effect during the flight, and with the estimate folded in.
    values : dict of str -> float
        The parameters to write (name -> new value), in file order.
    commented : dict of str -> float
        New values computed but written as comments only, the reason in ``notes``
        (ArduPilot's gyro offsets when the firmware re-measures them at boot).
    skipped : dict of str -> str
        Estimated parameters not written, with the reason.
    estimates : dict of str -> dict
        The estimates used (the JSON report's ``parameters`` entries).
    notes : list of str
        Anything the user should know about the export.
    air_data : list of str
        The airspeed calibration's lines for the header (estimate, old and new value,
        the autopilot's own in-flight estimate), empty without one.
    """

    old: ImuCalibration
    new: ImuCalibration
    values: dict[str, float]
    skipped: dict[str, str]
    estimates: dict[str, dict[str, Any]]
    notes: list[str] = field(default_factory=list)
    air_data: list[str] = field(default_factory=list)
    commented: dict[str, float] = field(default_factory=dict)


def param_names(autopilot: str, instance: int) -> dict[str, tuple[str, str, str]]:
    """The calibration parameter names of one IMU instance (0-based).

    ArduPilot: ``INS_GYROFFS_X``, ``INS_ACCOFFS_X``, ``INS_ACCSCAL_X`` for the first
    IMU, ``INS_GYR2OFFS_X``, ``INS_ACC2OFFS_X``, ``INS_ACC2SCAL_X`` for the second,
    ``INS_GYR3OFFS_X``... for the third. PX4: ``CAL_GYRO{n}_XOFF``,
    ``CAL_ACC{n}_XOFF``, ``CAL_ACC{n}_XSCALE`` (n = 0..3).

    Raises
    ------
    CalibrationExportError
        Unknown autopilot or an instance the firmware has no parameters for.
    """
    autopilot = autopilot.lower()
    if autopilot == "ardupilot":
        if not 0 <= instance <= 2:
            raise CalibrationExportError(f"ArduPilot has INS_ calibration parameters for IMU "
                                         f"instances 0-2, not {instance}")
        n = "" if instance == 0 else str(instance + 1)
        gyro = "INS_GYROFFS" if instance == 0 else f"INS_GYR{n}OFFS"
        return {"gyro_offset": tuple(f"{gyro}_{a.upper()}" for a in _AX),
                "accel_offset": tuple(f"INS_ACC{n}OFFS_{a.upper()}" for a in _AX),
                "accel_scale": tuple(f"INS_ACC{n}SCAL_{a.upper()}" for a in _AX)}
    if autopilot == "px4":
        if not 0 <= instance <= 3:
            raise CalibrationExportError(f"PX4 has CAL_ calibration slots 0-3, not {instance}")
        return {"gyro_offset": tuple(f"CAL_GYRO{instance}_{a.upper()}OFF" for a in _AX),
                "accel_offset": tuple(f"CAL_ACC{instance}_{a.upper()}OFF" for a in _AX),
                "accel_scale": tuple(f"CAL_ACC{instance}_{a.upper()}SCALE" for a in _AX)}
    raise CalibrationExportError(f"unknown autopilot {autopilot!r}; choose one of {AUTOPILOTS}")


def _euler_dcm(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rz(yaw) Ry(pitch) Rx(roll) for angles in degrees."""
    r, p, y = np.radians([roll, pitch, yaw])
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    m = rz @ ry @ rx
    return np.where(np.abs(m) < 1e-12, 0.0, m)


def rotation_matrix(code: int) -> tuple[np.ndarray | None, str]:
    """Board -> body matrix of a MAV_SENSOR_ORIENTATION / ArduPilot ``Rotation`` code.

    Returns
    -------
    (R or None, name)
        None for custom rotations and for ``ROLL_90_PITCH_68_YAW_293``, whose name
        rounds its angles.
    """
    from pymavlink.dialects.v20 import common

    entry = common.enums["MAV_SENSOR_ORIENTATION"].get(int(code))
    if entry is None or not entry.name.startswith("MAV_SENSOR_ROTATION_"):
        return None, f"unknown rotation {code}"
    name = entry.name.removeprefix("MAV_SENSOR_ROTATION_")
    if name == "CUSTOM" or "68" in name:
        return None, name
    angles = {"ROLL": 0.0, "PITCH": 0.0, "YAW": 0.0}
    for axis, deg in re.findall(r"(ROLL|PITCH|YAW)_(\d+)", name):
        angles[axis] = float(deg)
    return _euler_dcm(angles["ROLL"], angles["PITCH"], angles["YAW"]), name


def _px4_rotation(params: Mapping[str, float], instance: int) -> tuple[np.ndarray | None, str]:
    rot = params.get(f"CAL_ACC{instance}_ROT", -1.0)
    if rot is not None and int(rot) >= 0:
        m, name = rotation_matrix(int(rot))
        return m, f"CAL_ACC{instance}_ROT={int(rot)} ({name})"
    code = int(params.get("SENS_BOARD_ROT", 0))
    m, name = rotation_matrix(code)
    trims = [float(params.get(f"SENS_BOARD_{a}_OFF", 0.0)) for a in "XYZ"]
    label = f"SENS_BOARD_ROT={code} ({name})"
    if m is not None and any(trims):
        m = _euler_dcm(*trims) @ m
        label += ", SENS_BOARD_X/Y/Z_OFF=" + "/".join(f"{t:g}" for t in trims) + " deg"
    return m, label


def calibration_in_effect(params: Mapping[str, float], autopilot: str,
                          instance: int = 0) -> ImuCalibration:
    """The calibration the log's parameters say was applied to IMU ``instance``.

    Parameters
    ----------
    params : mapping of str -> float
        ``FlightLog.params`` (last value logged).
    autopilot : {"ardupilot", "px4"}
    instance : int
        IMU instance (0-based).

    Returns
    -------
    ImuCalibration
        Missing parameters take the firmware defaults (offset 0, scale 1; a logged
        scale of 0, ArduPilot's "never calibrated", also counts as 1) and are listed.
    """
    autopilot = autopilot.lower()
    names = param_names(autopilot, instance)
    missing: list[str] = []

    def get(name: str, default: float) -> float:
        v = params.get(name)
        if v is None or not math.isfinite(float(v)):
            missing.append(name)
            return default
        return float(v)

    gyro = np.array([get(n, 0.0) for n in names["gyro_offset"]])
    acc_o = np.array([get(n, 0.0) for n in names["accel_offset"]])
    acc_s = np.array([get(n, 1.0) for n in names["accel_scale"]])
    acc_s = np.where(acc_s == 0.0, 1.0, acc_s)
    if autopilot == "ardupilot":
        code = int(params.get("AHRS_ORIENTATION", 0))
        rot, rname = rotation_matrix(code)
        label = f"AHRS_ORIENTATION={code} ({rname})"
    else:
        rot, label = _px4_rotation(params, instance)
    return ImuCalibration(autopilot, instance, gyro, acc_o, acc_s, rot, label, names, missing)


def _require_rotation(cal: ImuCalibration) -> np.ndarray:
    if cal.rotation is None:
        raise CalibrationExportError(f"board rotation {cal.rotation_label} is not one fprlog can "
                                     "represent (custom rotation)")
    return cal.rotation


def firmware_correct(raw_gyro: np.ndarray, raw_accel: np.ndarray, cal: ImuCalibration
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Apply a calibration to raw samples as the firmware does (see the module docstring).

    Parameters
    ----------
    raw_gyro, raw_accel : ndarray (n, 3)
        Board-frame raw samples (rad/s, m/s^2).
    cal : ImuCalibration

    Returns
    -------
    (gyro_body, accel_body) : ndarray (n, 3)
        ``R (raw - GYROFFS)`` and ``R ((raw - ACCOFFS) * ACCSCAL)``.
    """
    r = _require_rotation(cal)
    g = (np.asarray(raw_gyro, float) - cal.gyro_offset) @ r.T
    a = ((np.asarray(raw_accel, float) - cal.accel_offset) * cal.accel_scale) @ r.T
    return g, a


def firmware_uncorrect(gyro_body: np.ndarray, accel_body: np.ndarray, cal: ImuCalibration
                       ) -> tuple[np.ndarray, np.ndarray]:
    """The raw board-frame samples that :func:`firmware_correct` maps to these body samples."""
    r = _require_rotation(cal)
    g = np.asarray(gyro_body, float) @ r + cal.gyro_offset
    a = (np.asarray(accel_body, float) @ r) / cal.accel_scale + cal.accel_offset
    return g, a


def _estimates(parameters: Mapping[str, Mapping[str, Any]]) -> tuple[np.ndarray, ...]:
    """Body-frame bias and gain vectors (nominal where not identifiable) and their flags."""
    def vec(kind: str, nominal: float):
        vals, ok = np.full(3, nominal), np.zeros(3, bool)
        for i, a in enumerate(_AX):
            p = parameters.get(f"{kind}_{a}")
            if p and p.get("identifiable") and p.get("value") is not None:
                vals[i], ok[i] = float(p["value"]), True
        return vals, ok

    return (*vec("gyro_bias", 0.0), *vec("accel_bias", 0.0), *vec("gyro_gain", 1.0),
            *vec("accel_gain", 1.0))


def _air_data_export(air_data: Mapping[str, Any] | None, autopilot: str
                     ) -> tuple[dict[str, float], list[str]]:
    """The airspeed-ratio parameter to write (ArduPilot ``ARSPD_RATIO``, PX4
    ``ASPD_SCALE_1``) from the report's ``air_data`` (:mod:`fprlog.calibrate.air_data`),
    and the header lines saying where it came from (or, with no ratio in the log, what to
    set)."""
    asp = (air_data or {}).get("airspeed") or {}
    ratio, gain = asp.get("ratio"), asp.get("pressure_scale")
    if not gain:
        return {}, []
    lines = [f"airspeed sensor ({asp.get('source')}, {asp.get('kind')}): pressure scale "
             f"IAS^2/EAS^2 = {_fmt(gain['value'])}"
             + (f" +- {_fmt(gain['sigma'])}" if gain.get("sigma") is not None else "")
             + f"; air density from {asp['density']['source']} "
             f"(+-{100 * asp['density']['sigma_rel']:.1f} % assumed)"]
    if not ratio:
        return {}, lines + _ratio_advice(gain, autopilot)
    name = ratio["parameter"]
    onboard = ratio.get("onboard")
    if not ratio.get("identifiable") or ratio.get("estimate") is None:
        lines.append(f"not written: {name}: {ratio.get('reason') or 'not identifiable'}")
        return {}, lines
    new = float(ratio["estimate"])
    old = ratio.get("logged")
    lines.append(f"{name}: logged {_fmt(old) if old is not None else 'not in the log'} -> "
                 f"{_fmt(new)}" + (f" +- {_fmt(ratio['sigma_with_density'])} (with the "
                                   f"density's error)" if ratio.get("sigma_with_density")
                                   is not None else ""))
    if old is None and autopilot == "px4":
        lines.append(f"{name} = 1 / sqrt(pressure scale) holds for an indicated airspeed logged "
                     f"before the scale (ULog airspeed); one logged after a scale (calibrated "
                     f"airspeed) needs old / sqrt(pressure scale) = old x {_fmt(new)}")
    if onboard:
        lines.append(f"the autopilot's own in-flight estimate ({onboard['source']}, "
                     f"{onboard['what']}): {_fmt(onboard['value'])}")
    return {name: new}, lines


def _ratio_advice(gain: Mapping[str, Any], autopilot: str) -> list[str]:
    """What to set when the log does not hold the ratio in use (nothing can be written)."""
    if autopilot == "px4":
        return []       # ratio_parameter always gives PX4's ASPD_SCALE_1
    if not gain.get("identifiable"):
        return [f"not written: ARSPD_RATIO: not in the log, and the pressure scale is not "
                f"identifiable ({gain.get('reason') or 'see the report'})"]
    s = float(gain["value"])
    return [f"not written: ARSPD_RATIO: not in the log, so the ratio in use is unknown; set "
            f"ARSPD_RATIO = ratio in use / {s:.4f} = ratio in use x {1.0 / s:.4f} (the "
            f"indicated airspeed reads {100.0 * (math.sqrt(s) - 1.0):+.1f} %)",
            f"  with ArduPilot's default ARSPD_RATIO {ARSPD_RATIO_DEFAULT} that is "
            f"ARSPD_RATIO,{ARSPD_RATIO_DEFAULT / s:.4f}"]


def _gyro_offsets_note(params: Mapping[str, float], names: tuple[str, ...]) -> tuple[bool, str]:
    """Whether ArduPilot keeps written gyro offsets (INS_GYR_CAL 0), and the note saying so."""
    logged = params.get("INS_GYR_CAL")
    value = INS_GYR_CAL_DEFAULT if logged is None else int(logged)
    said = (f"INS_GYR_CAL={value} "
            f"({'logged' if logged is not None else 'ArduPilot default, not in the log'})")
    listed = ", ".join(names)
    if value == 0:
        return True, (f"{said}: ArduPilot does not re-measure the gyro offsets at boot, so the "
                      f"new {listed} take effect")
    return False, (f"{said}: ArduPilot re-measures the gyro offsets at every boot and would "
                   f"replace {listed}, so they are comments only (a bias found in flight is then "
                   f"what the boot calibration missed, e.g. the vehicle moved or warmed up while "
                   f"it ran); to keep offsets of your own set INS_GYR_CAL=0 and uncomment them")


def plan_export(parameters: Mapping[str, Mapping[str, Any]], params: Mapping[str, float],
                autopilot: str, instance: int = 0, *,
                air_data: Mapping[str, Any] | None = None,
                magnetometer: list | None = None,
                gps_lever: Mapping[str, Any] | None = None) -> ParamsExport:
    """Fold the estimates into the calibration in effect: the parameters to write.

    Parameters
    ----------
    parameters : mapping
        The JSON report's ``parameters`` (name -> {value, sigma, unit,
        identifiable}), body-frame estimates of the logged IMU's residual errors.
    params : mapping of str -> float
        The log's parameters (``FlightLog.params``).
    autopilot : {"ardupilot", "px4"}
    instance : int
        The IMU instance the estimate is for.
    air_data : mapping, optional
        The report's ``air_data``: an identifiable airspeed pressure scale adds
        ``ARSPD_RATIO`` (ArduPilot) or ``ASPD_SCALE_1`` (PX4) to the file.
    magnetometer : list, optional
        The report's ``magnetometer``: each compass's parameters
        (:func:`fprlog.report.magnetometer.compass_export`).
    gps_lever : mapping, optional
        The report's ``gps_lever``: the antenna's position parameters
        (:func:`_lever_export`).

    Returns
    -------
    ParamsExport

    Raises
    ------
    CalibrationExportError
        Unknown autopilot or instance, a custom board rotation, or nothing
        identifiable to write.
    """
    old = calibration_in_effect(params, autopilot, instance)
    r = _require_rotation(old)
    bg, okg, ba, oka, kg, okkg, ka, okka = _estimates(parameters)
    absr = np.abs(r)
    aligned = bool(np.all((absr < _AXIS_TOL) | (np.abs(absr - 1.0) < _AXIS_TOL)))
    # board axis j takes its correction from the body axes i with R[i, j] != 0
    uses = absr > _AXIS_TOL
    new_go = old.gyro_offset + r.T @ bg
    new_ao = old.accel_offset + (r.T @ ba) / old.accel_scale
    k_board = absr.T @ ka if aligned else np.ones(3)
    new_as = old.accel_scale / k_board
    new = ImuCalibration(old.autopilot, instance, new_go, new_ao, new_as, r, old.rotation_label,
                         old.names, [])
    values: dict[str, float] = {}
    skipped: dict[str, str] = {}
    for j in range(3):
        if np.all(okg[uses[:, j]]):
            values[old.names["gyro_offset"][j]] = float(new_go[j])
        if np.all(oka[uses[:, j]]):
            values[old.names["accel_offset"][j]] = float(new_ao[j])
        if aligned and np.all(okka[uses[:, j]]):
            values[old.names["accel_scale"][j]] = float(new_as[j])
    for i, a in enumerate(_AX):
        if okkg[i]:
            skipped[f"gyro_gain_{a}"] = (f"{old.autopilot} has no gyro scale parameter "
                                         f"(estimate {kg[i]:.5f})")
        if okka[i] and not aligned:
            skipped[f"accel_gain_{a}"] = (f"board rotation {old.rotation_label} does not map "
                                          "body axes onto sensor axes: a per-axis gain has no "
                                          "per-axis scale")
        for kind, ok in (("gyro_bias", okg), ("accel_bias", oka), ("accel_gain", okka)):
            if not ok[i] and f"{kind}_{a}" in parameters:
                skipped[f"{kind}_{a}"] = "not identifiable from this flight"
    order = [n for kind in ("gyro_offset", "accel_offset", "accel_scale") for n in old.names[kind]]
    values = {n: values[n] for n in order if n in values}
    notes = []
    commented: dict[str, float] = {}
    gyro_names = [n for n in old.names["gyro_offset"] if n in values]
    if gyro_names and old.autopilot == "ardupilot":
        kept, note = _gyro_offsets_note(params, tuple(gyro_names))
        notes.append(note)
        if not kept:
            commented = {n: values.pop(n) for n in gyro_names}
    air_values, air_lines = _air_data_export(air_data, old.autopilot)
    values.update(air_values)
    from fprlog.report.magnetometer import compass_export
    mag_values, mag_lines = compass_export(magnetometer, autopilot)
    values.update(mag_values)
    lever_values, lever_commented, lever_lines = _lever_export(gps_lever, params, autopilot)
    values.update(lever_values)
    commented.update(lever_commented)
    if not values and not commented:
        raise CalibrationExportError("no identifiable gyro or accelerometer bias, "
                                     "accelerometer gain or airspeed ratio in the estimate: "
                                     "nothing to write")
    if old.missing:
        notes.append("not in the log, firmware default used: " + ", ".join(old.missing))
    if autopilot.lower() == "px4":
        dev = params.get(f"CAL_ACC{instance}_ID")
        notes.append(f"PX4: IMU instance {instance} taken as calibration slot {instance}"
                     + (f" (CAL_ACC{instance}_ID={int(dev)})" if dev is not None else "")
                     + "; check it is the sensor the log's sensor_combined came from")
    if any(float(params.get(f"INS_TCAL{i}_ENABLE", 0) or 0) for i in (1, 2, 3)):
        notes.append("temperature calibration (INS_TCAL) is enabled: it is applied before the "
                     "offsets and is left unchanged")
    est = {k: dict(v) for k, v in parameters.items() if k[:-2] in
           ("gyro_bias", "gyro_gain", "accel_bias", "accel_gain")}
    return ParamsExport(old, new, values, skipped, est, notes + mag_lines + lever_lines,
                        air_lines, commented)


def _lever_export(gps_lever: Mapping[str, Any] | None, params: Mapping[str, float],
                  autopilot: str) -> tuple[dict[str, float], dict[str, float], list[str]]:
    """The GPS antenna's position parameters from the report's ``gps_lever``: those to
    write (identifiable axes, ``IMU_POS + estimate``), those written as comments (the
    others, at the configured value) and the header lines."""
    if not gps_lever:
        return {}, {}, []
    conf = gps_lever.get("configured") or {}
    if autopilot.lower() == "px4":
        gps_names = [f"EKF2_GPS_POS_{a}" for a in "XYZ"]
        imu_names = [f"EKF2_IMU_POS_{a}" for a in "XYZ"]
    else:
        gps_names = (list(conf.get("gps_params") or [])
                     or [f"GPS_POS1_{a}" for a in "XYZ"])
        imu_names = (list(conf.get("imu_params") or [])
                     or [f"INS_POS1_{a}" for a in "XYZ"])
    values: dict[str, float] = {}
    commented: dict[str, float] = {}
    lines = ["GPS antenna relative to the IMU (m, body axes), configured -> estimated:"]
    for a, gname, iname in zip("xyz", gps_names, imu_names):
        p = gps_lever["parameters"][f"gps_lever_{a}"]
        imu_pos = float(params.get(iname, 0.0))
        if p.get("identifiable") and p.get("estimate") is not None:
            values[gname] = imu_pos + float(p["estimate"])
            lines.append(f"  gps_lever_{a} = {_fmt(p['configured'])} -> {_fmt(p['estimate'])}"
                         + (f" +- {_fmt(p['sigma'])}" if p.get("sigma") is not None else ""))
        else:
            commented[gname] = imu_pos + float(p["configured"])
            lines.append(f"  gps_lever_{a} = {_fmt(p['configured'])} kept (commented out: "
                         f"{p.get('reason') or 'not identifiable'})")
    if conf.get("note"):
        lines.append(f"  {conf['note']}")
    return values, commented, lines


def _fmt(v: float) -> str:
    return f"{v:.9g}"


def _header(export: ParamsExport, flight: Mapping[str, Any], generated: str) -> list[str]:
    old = export.old
    lines = [
        f"fprlog {__version__} in-flight IMU calibration: {old.autopilot} IMU instance "
        f"{old.instance}",
        f"flight: {flight.get('path', '?')}",
        f"  sha256 {flight.get('sha256') or '?'}",
        f"  flight date {flight.get('date') or 'unknown'}; vehicle {flight.get('vehicle') or '?'}; "
        f"firmware {flight.get('firmware') or '?'}",
        f"generated {generated} by fprlog {__version__}"
        + (f", method {flight['method']}" if flight.get("method") else ""),
        "estimated (body frame, logged IMU = gain * true + bias), 1-sigma:",
    ]
    for name, p in export.estimates.items():
        ident = p.get("identifiable")
        val, sig = p.get("value"), p.get("sigma")
        sig_s = f" +- {_fmt(sig)}" if ident and sig is not None else ""
        state = "" if ident else "  (not identifiable: nominal, not written)"
        lines.append(f"  {name} = {_fmt(val) if val is not None else '?'}{sig_s} "
                     f"{p.get('unit', '')}{state}")
    lines.append(f"board rotation: {old.rotation_label}")
    lines.append("firmware correction: body = R ((raw - ACC_OFFSET) * ACC_SCALE), "
                 "gyro body = R (raw - GYRO_OFFSET)")
    lines.append("new ACC_OFFSET = old + R^T b_accel / old ACC_SCALE; new ACC_SCALE = "
                 "old / accel_gain; new GYRO_OFFSET = old + R^T b_gyro")
    lines.append("calibration in effect during the flight:")
    for name, v in old.values().items():
        lines.append(f"  {name} = {_fmt(v)}")
    for name, why in export.skipped.items():
        lines.append(f"not written: {name}: {why}")
    lines.extend(export.air_data)
    lines.extend(export.notes)
    return lines


def format_params(export: ParamsExport, flight: Mapping[str, Any] | None = None, *,
                  generated: str | None = None) -> str:
    """The parameter file text: a ``#`` header, then one parameter a line.

    ArduPilot: ``NAME,VALUE`` (the Mission Planner / MAVProxy ``.param`` form).
    PX4: QGroundControl's ``.params`` form, ``1<TAB>1<TAB>NAME<TAB>VALUE<TAB>9``
    (vehicle 1, component 1, MAV_PARAM_TYPE_REAL32).

    Parameters
    ----------
    export : ParamsExport
    flight : mapping, optional
        ``path``, ``sha256``, ``date``, ``vehicle``, ``firmware``, ``method`` of the
        flight the estimate came from (for the header).
    generated : str, optional
        Generation time stamp; default now (UTC, ISO 8601).
    """
    generated = generated or _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    lines = ["# " + line if line else "#" for line in _header(export, flight or {}, generated)]
    if export.old.autopilot == "px4":
        lines += ["#", "# Vehicle-Id Component-Id Name Value Type"]
        lines += [f"# 1\t1\t{n}\t{_fmt(v)}\t9" for n, v in export.commented.items()]
        lines += [f"1\t1\t{n}\t{_fmt(v)}\t9" for n, v in export.values.items()]
    else:
        lines += [f"# {n},{_fmt(v)}" for n, v in export.commented.items()]
        lines += [f"{n},{_fmt(v)}" for n, v in export.values.items()]
    return "\n".join(lines) + "\n"


def read_params(text: str) -> dict[str, float]:
    """Parse an ArduPilot ``.param`` (``NAME,VALUE`` or ``NAME VALUE``) or QGC ``.params`` text.

    Raises
    ------
    ValueError
        On a line that is neither.
    """
    out: dict[str, float] = {}
    for k, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        parts = line.split("\t") if "\t" in line else re.split(r"[,\s]+", line)
        if len(parts) == 5:
            out[parts[2]] = float(parts[3])
        elif len(parts) == 2:
            out[parts[0]] = float(parts[1])
        else:
            raise ValueError(f"line {k}: not a parameter line: {raw!r}")
    return out


def write_params(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (temp file in the same folder, then replace).

    Raises
    ------
    FprlogError
        The folder does not exist or cannot be written.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise FprlogError("directory does not exist", path.parent)
    try:
        atomic_write_text(path, text)
    except OSError as exc:
        raise FprlogError(f"cannot write: {exc.strerror or exc}", path) from exc
    return path
