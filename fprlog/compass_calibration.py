"""ArduPilot's and PX4's compass calibration parameters: what they apply, and its inverse.

Units: the field in milligauss (mGauss, :data:`fprlog.flightlog.MAG_UNIT`), PX4's offsets in
gauss, throttle 0..1, current A.

ArduPilot (``AP_Compass_Backend::correct_field``) corrects each rotated raw sample before
anything sees it, and every field it logs or sends (MAVLink RAW_IMU / SCALED_IMU2 /
SCALED_IMU3 ``xmag..``, ``compass.get_field(i)``; DataFlash MAG ``MagX..``) is the corrected
one::

    corrected = M (s (raw + OFS)) + MO,        MO = MOT * thr_or_current

with OFS = ``COMPASS_OFS_X|Y|Z`` (mGauss), s = ``COMPASS_SCALE`` (applied only inside
[1/1.5, 1.5], ``Compass::have_scale_factor``), M the symmetric matrix of the diagonal
``COMPASS_DIA_X|Y|Z`` (all zero means identity) and off-diagonal ``COMPASS_ODI_X|Y|Z``
(M[0,1], M[0,2], M[1,2]), MOT = ``COMPASS_MOT_X|Y|Z`` per unit of throttle (0..1,
``COMPASS_MOTCT`` 1) or per amp of battery current (``COMPASS_MOTCT`` 2); the second and
third compass use ``COMPASS_OFS2_*``, ``DIA2_*``, ``ODI2_*``, ``MOT2_*``, ``SCALE2`` and
``..3``. :func:`apply_ardupilot` computes it, :func:`undo_ardupilot` inverts it: raw =
M^-1 (corrected - MO) / s - OFS; :func:`ardupilot_correction` gives the parameters that
correct a sensor ``raw = A m + b + c thr`` exactly (OFS = -b, M = A^-1, MOT = -M c).

PX4's ``vehicle_magnetometer = R S (raw - OFF)`` (``CAL_MAG{n}_XOFF``.. gauss, S of
``XSCALE``.. and ``XODIAG``.., R :func:`px4_rotation`); :func:`undo_px4` inverts S and OFF.
"""

from __future__ import annotations

import numpy as np

from fprlog.rotations import euler2dcm

__all__ = [
    "MGAUSS_PER_GAUSS",
    "ardupilot_state_index",
    "ardupilot_calibration",
    "ardupilot_matrix",
    "apply_ardupilot",
    "undo_ardupilot",
    "ardupilot_correction",
    "px4_calibration",
    "undo_px4",
    "px4_rotation",
]


MGAUSS_PER_GAUSS = 1000.0
#: ArduPilot's COMPASS_SCALE is used only inside [1 / 1.5, 1.5] (COMPASS_MAX_SCALE_FACTOR)
_SCALE_LIMITS = (1.0 / 1.5, 1.5)
_MOTCT = {1: "throttle", 2: "current"}


def _suffix(index: int) -> str:
    return "" if index == 0 else str(index + 1)


def ardupilot_state_index(params: dict[str, float], index: int) -> int:
    """The parameter set (0-based: COMPASS_OFS, OFS2, OFS3...) of the compass logged as
    instance ``index``: ArduPilot logs and sends compasses in priority order
    (``COMPASS_PRIO{index+1}_ID``), its parameters follow the device
    (``COMPASS_DEV_ID``, ``DEV_ID2``..); ``index`` itself without priority parameters or when
    the priority's device id is not found."""
    prio = params.get(f"COMPASS_PRIO{index + 1}_ID")
    if not prio:
        return index
    for k in range(8):
        if params.get(f"COMPASS_DEV_ID{_suffix(k)}") == prio:
            return k
    return index


def ardupilot_calibration(params: dict[str, float], index: int) -> dict[str, float]:
    """The logged ArduPilot parameters of compass ``index`` (0-based) that its correction
    applies: ``COMPASS_OFS|DIA|ODI|MOT{n}_X|Y|Z``, ``COMPASS_SCALE{n}``, ``COMPASS_MOTCT``
    (n empty for the first compass, 2, 3), those present in ``params``; {} when none."""
    n = _suffix(index)
    keys = [f"COMPASS_{g}{n}_{a}" for g in ("OFS", "DIA", "ODI", "MOT") for a in "XYZ"]
    keys += [f"COMPASS_SCALE{n}", "COMPASS_MOTCT"]
    return {k: float(params[k]) for k in keys if k in params}


def _vec(cal: dict[str, float], group: str, index: int, default: float) -> np.ndarray:
    n = _suffix(index)
    return np.array([cal.get(f"COMPASS_{group}{n}_{a}", default) for a in "XYZ"], dtype=float)


def ardupilot_matrix(cal: dict[str, float], index: int) -> np.ndarray:
    """ArduPilot's soft-iron matrix M (3x3, symmetric) of compass ``index`` from ``cal``
    (:func:`ardupilot_calibration`): diagonal DIA (identity when all zero or absent, as
    ``correct_field`` sets it), off-diagonal ODI_X = M[0,1], ODI_Y = M[0,2], ODI_Z = M[1,2]."""
    dia = _vec(cal, "DIA", index, 0.0)
    if not np.any(dia):
        dia = np.ones(3)
    odi = _vec(cal, "ODI", index, 0.0)
    return np.array([[dia[0], odi[0], odi[1]],
                     [odi[0], dia[1], odi[2]],
                     [odi[1], odi[2], dia[2]]])


def undo_ardupilot(corrected: np.ndarray, cal: dict[str, float], index: int, *,
                   motor_offset: np.ndarray | None = None,
                   load: dict[str, np.ndarray] | None = None,
                   offsets: np.ndarray | None = None) -> tuple[np.ndarray, list[str]]:
    """The raw field (n, 3) (mGauss) under ArduPilot's corrected one: raw = M^-1 (corrected -
    MO) / s - OFS (see the module docstring).

    Parameters
    ----------
    corrected : ndarray, shape (n, 3)
        The logged field (mGauss).
    cal : dict
        :func:`ardupilot_calibration` of this compass.
    index : int
        Compass instance (0-based).
    motor_offset : ndarray, shape (n, 3), optional
        MO as logged (DataFlash MAG MOX..); when absent it is MOT times ``load[kind]`` at
        each sample, kind by ``COMPASS_MOTCT``.
    load : dict, optional
        ``throttle`` (0..1) and/or ``current`` (A) at each sample.
    offsets : ndarray, shape (n, 3), optional
        OFS per sample (DataFlash MAG OfsX.., when they changed in flight); default the
        ``COMPASS_OFS`` parameters.

    Returns
    -------
    raw : ndarray, shape (n, 3)
    notes : list of str
        What could not be undone (e.g. no throttle logged for the motor compensation).
    """
    notes: list[str] = []
    y = np.asarray(corrected, dtype=np.float64)
    if motor_offset is not None:
        y = y - np.nan_to_num(np.asarray(motor_offset, dtype=np.float64))
    else:
        mot = _vec(cal, "MOT", index, 0.0)
        kind = _MOTCT.get(int(cal.get("COMPASS_MOTCT", 0)))
        if kind is not None and np.any(mot):
            x = None if load is None else load.get(kind)
            if x is None or not np.isfinite(x).any():
                notes.append(f"motor compensation (COMPASS_MOTCT {int(cal['COMPASS_MOTCT'])}, "
                             f"per unit of {kind}) not undone: the log has no {kind}")
            else:
                y = y - np.nan_to_num(np.asarray(x, dtype=np.float64))[:, None] * mot
    y = np.linalg.solve(ardupilot_matrix(cal, index), y.T).T
    scale = cal.get(f"COMPASS_SCALE{_suffix(index)}", 0.0)
    if _SCALE_LIMITS[0] <= scale <= _SCALE_LIMITS[1]:
        y = y / scale
    ofs = _vec(cal, "OFS", index, 0.0) if offsets is None else np.asarray(offsets, dtype=float)
    return y - ofs, notes


def px4_calibration(params: dict[str, float], index: int) -> dict[str, float]:
    """The logged PX4 parameters ``CAL_MAG{index}_*`` (offsets gauss, scales, off-diagonals,
    ID, ROT, PRIO, power compensation...), those present in ``params``; {} when none."""
    prefix = f"CAL_MAG{index}_"
    return {k: float(v) for k, v in sorted(params.items()) if k.startswith(prefix)}


def undo_px4(corrected_mgauss: np.ndarray, cal: dict[str, float], index: int) -> np.ndarray:
    """The raw field (n, 3) (mGauss) under PX4's corrected one: raw = S^-1 corrected + OFF,
    S the symmetric matrix of ``CAL_MAG{n}_X|Y|ZSCALE`` (diagonal, 1 when absent or 0) and
    ``X|Y|ZODIAG`` (S[0,1], S[0,2], S[1,2]), OFF = ``X|Y|ZOFF`` (gauss)."""
    p = f"CAL_MAG{index}_"
    dia = [cal.get(f"{p}{a}SCALE", 1.0) or 1.0 for a in "XYZ"]
    odi = [cal.get(f"{p}{a}ODIAG", 0.0) for a in "XYZ"]
    s = np.array([[dia[0], odi[0], odi[1]], [odi[0], dia[1], odi[2]], [odi[1], odi[2], dia[2]]])
    off = np.array([cal.get(f"{p}{a}OFF", 0.0) for a in "XYZ"]) * MGAUSS_PER_GAUSS
    return np.linalg.solve(s, np.asarray(corrected_mgauss, dtype=np.float64).T).T + off


#: PX4's (and MAVLink's MAV_SENSOR_ORIENTATION) rotations 0..41: (roll, pitch, yaw) in deg
_PX4_ROTATIONS = (
    [(0, 0, 45 * k) for k in range(8)] + [(180, 0, 45 * k) for k in range(4)] + [(0, 180, 0)]
    + [(180, 0, 45 * k) for k in range(5, 8)] + [(90, 0, 45 * k) for k in range(4)]
    + [(270, 0, 45 * k) for k in range(4)]
    + [(0, 90, 0), (0, 270, 0), (0, 180, 90), (0, 180, 270), (90, 90, 0), (180, 90, 0),
       (270, 90, 0), (90, 180, 0), (270, 180, 0), (90, 270, 0), (180, 270, 0), (270, 270, 0),
       (90, 180, 90), (90, 0, 270), (90, 68, 293), (0, 315, 0), (90, 315, 0), (270, 0, 180)])


def px4_rotation(params: dict[str, float], slot: int | None, prefix: str = "CAL_MAG"
                 ) -> tuple[np.ndarray | None, str]:
    """The rotation (3x3, sensor -> body FRD) PX4 applies to ``sensor_mag`` of calibration
    slot ``slot`` in ``vehicle_magnetometer``: ``CAL_MAG{slot}_ROT`` (an external compass's,
    the enum of :data:`_PX4_ROTATIONS`), or for an internal one (ROT -1) the board's,
    ``SENS_BOARD_X|Y|Z_OFF`` (deg) after ``SENS_BOARD_ROT``; (None, why) when it cannot be
    told (no parameters, a custom rotation). ``prefix`` ``CAL_GYRO`` / ``CAL_ACC``: the same
    rule for ``sensor_gyro`` / ``sensor_accel`` (PX4 >= 1.12's ``calibration::Gyroscope``,
    ``Accelerometer``)."""
    def dcm(rpy_deg) -> np.ndarray:
        return euler2dcm(np.radians(np.asarray(rpy_deg, dtype=float)))[0]

    rot = params.get(f"{prefix}{slot}_ROT") if slot is not None else None
    if rot is None:
        return None, f"no {prefix}{{n}}_ROT for this sensor: left in the sensor frame"
    rot = int(rot)
    if rot >= 0:
        if rot >= len(_PX4_ROTATIONS):
            return None, f"{prefix}{slot}_ROT {rot} (custom) not applied: left in the sensor frame"
        return dcm(_PX4_ROTATIONS[rot]), f"{prefix}{slot}_ROT {rot} (external)"
    board = int(params.get("SENS_BOARD_ROT", 0))
    if board >= len(_PX4_ROTATIONS):
        return None, f"SENS_BOARD_ROT {board} not applied: left in the sensor frame"
    trim = [params.get(f"SENS_BOARD_{a}_OFF", 0.0) for a in "XYZ"]
    return dcm(trim) @ dcm(_PX4_ROTATIONS[board]), (
        f"internal: SENS_BOARD_ROT {board}, SENS_BOARD_X|Y|Z_OFF {trim} deg")


def apply_ardupilot(raw: np.ndarray, cal: dict[str, float], index: int, *,
                    load: dict[str, np.ndarray] | None = None) -> np.ndarray:
    """ArduPilot's corrected field (n, 3) (mGauss) of the raw one: M (s (raw + OFS)) + MOT *
    ``load[kind]`` (kind by ``COMPASS_MOTCT``; no motor term without it), the inverse of
    :func:`undo_ardupilot`."""
    y = np.asarray(raw, dtype=np.float64) + _vec(cal, "OFS", index, 0.0)
    scale = cal.get(f"COMPASS_SCALE{_suffix(index)}", 0.0)
    if _SCALE_LIMITS[0] <= scale <= _SCALE_LIMITS[1]:
        y = y * scale
    y = y @ ardupilot_matrix(cal, index).T
    kind = _MOTCT.get(int(cal.get("COMPASS_MOTCT", 0)))
    if kind is not None and load is not None and kind in load:
        y = y + np.asarray(load[kind], dtype=np.float64)[:, None] * _vec(cal, "MOT", index, 0.0)
    return y


def ardupilot_correction(soft_iron: np.ndarray, hard_iron_mgauss: np.ndarray,
                         motor_mgauss: np.ndarray, index: int = 0,
                         motct: int = 1) -> dict[str, float]:
    """The ArduPilot parameters that turn a sensor ``raw = A m + b + c load`` back into ``m``:
    OFS = -b, M = A^-1 (DIA its diagonal, ODI its [0,1], [0,2], [1,2]), MOT = -M c,
    COMPASS_MOTCT ``motct`` (1: ``c`` per unit of throttle, 2: per amp).

    Raises
    ------
    ValueError
        ``soft_iron`` not symmetric (ArduPilot's M is).
    """
    a = np.asarray(soft_iron, dtype=np.float64)
    if not np.allclose(a, a.T, rtol=0.0, atol=1e-12):
        raise ValueError("soft_iron must be symmetric (ArduPilot's correction matrix is)")
    m = np.linalg.inv(a)
    mot = -m @ np.asarray(motor_mgauss, dtype=np.float64)
    n = _suffix(index)
    out: dict[str, float] = {}
    for group, v in (("OFS", -np.asarray(hard_iron_mgauss, dtype=np.float64)),
                     ("DIA", np.diag(m)), ("ODI", np.array([m[0, 1], m[0, 2], m[1, 2]])),
                     ("MOT", mot)):
        for i, ax in enumerate("XYZ"):
            out[f"COMPASS_{group}{n}_{ax}"] = float(v[i])
    out["COMPASS_MOTCT"] = float(motct)
    return out
