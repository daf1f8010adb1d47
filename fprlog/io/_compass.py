"""The compass streams' shared rules: the autopilots' in-flight correction and its undo, the
screening of the samples, and the motor-load stream.

Units: the field in milligauss (mGauss, :data:`fprlog.flightlog.MAG_UNIT`); throttle 0..1;
current in A.

ArduPilot (``AP_Compass_Backend::correct_field``) corrects each rotated raw sample before
anything sees it, and every logged field (MAVLink RAW_IMU / SCALED_IMU2 / SCALED_IMU3
``xmag..``, ``compass.get_field(i)``; DataFlash MAG ``MagX..``) is the corrected one::

    corrected = M (s (raw + OFS)) + MO,        MO = MOT * thr_or_current

with OFS = ``COMPASS_OFS_X|Y|Z`` (mGauss), s = ``COMPASS_SCALE`` (applied only inside
[1/1.5, 1.5], ``Compass::have_scale_factor``), M the symmetric matrix of the diagonal
``COMPASS_DIA_X|Y|Z`` (all zero means identity) and off-diagonal ``COMPASS_ODI_X|Y|Z``
(M[0,1], M[0,2], M[1,2]), MOT = ``COMPASS_MOT_X|Y|Z`` per unit of throttle (0..1,
``COMPASS_MOTCT`` 1) or per amp of battery current (``COMPASS_MOTCT`` 2); the second and
third compass use ``COMPASS_OFS2_*``, ``DIA2_*``, ``ODI2_*``, ``MOT2_*``, ``SCALE2`` and
``..3``. :func:`undo_ardupilot` inverts it: raw = M^-1 (corrected - MO) / s - OFS.
DataFlash MAG logs MO itself (``MOX..`` / ``MOfsX..``); a tlog needs the throttle or the
current at each sample (:func:`motor_load_stream`, interpolated).

PX4 logs the raw field in ``sensor_mag`` (gauss); its calibration (``CAL_MAG{n}_XOFF``..
offsets gauss, ``XSCALE``.. diagonal, ``XODIAG``.. off-diagonal) is applied only when
``vehicle_magnetometer`` is made, so ``sensor_mag`` needs no undo. Its HIGHRES_IMU
``xmag..`` (gauss) is that corrected field: corrected = S (raw - OFF) (:func:`undo_px4`).
"""

from __future__ import annotations

import numpy as np

from fprlog.flightlog import MAG_COLUMNS, Repairs, Stream
from fprlog.io._mavlink_common import interpolate_at

__all__ = [
    "MGAUSS_PER_GAUSS",
    "SATURATION_MGAUSS",
    "ardupilot_state_index",
    "ardupilot_calibration",
    "ardupilot_matrix",
    "undo_ardupilot",
    "px4_calibration",
    "undo_px4",
    "px4_rotation",
    "mag_stream",
    "motor_load_stream",
    "MOTOR_LOAD",
    "load_at",
    "INT16_LIMIT",
]

MGAUSS_PER_GAUSS = 1000.0
#: a field component beyond this (mGauss) is a saturated or broken sensor: the widest full
#: scale among the magnetometers ArduPilot and PX4 drive is the IST8310's +-1600 uT
SATURATION_MGAUSS = 16000.0
#: the limit of the int16 fields MAVLink and DataFlash carry the field in (mGauss)
INT16_LIMIT = 32767.0
#: a sample whose field length leaves the running median of :data:`_SPIKE_WINDOW` samples by
#: more than this fraction of it (and :data:`_SPIKE_FLOOR_MGAUSS`) is a spike
_SPIKE_FRACTION = 0.5
_SPIKE_FLOOR_MGAUSS = 100.0
_SPIKE_WINDOW = 9
#: ArduPilot's COMPASS_SCALE is used only inside [1 / 1.5, 1.5] (COMPASS_MAX_SCALE_FACTOR)
_SCALE_LIMITS = (1.0 / 1.5, 1.5)
#: the motor load is not interpolated across a gap longer than this (s)
_LOAD_MAX_GAP_S = 2.0
#: the key of the motor-load stream in ``FlightLog.extra``
MOTOR_LOAD = "motor_load"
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


def px4_rotation(params: dict[str, float], slot: int | None) -> tuple[np.ndarray | None, str]:
    """The rotation (3x3, sensor -> body FRD) PX4 applies to ``sensor_mag`` of calibration
    slot ``slot`` in ``vehicle_magnetometer``: ``CAL_MAG{slot}_ROT`` (an external compass's,
    the enum of :data:`_PX4_ROTATIONS`), or for an internal one (ROT -1) the board's,
    ``SENS_BOARD_X|Y|Z_OFF`` (deg) after ``SENS_BOARD_ROT``; (None, why) when it cannot be
    told (no parameters, a custom rotation)."""
    from fprlog.rotations import euler2dcm

    def dcm(rpy_deg) -> np.ndarray:
        return euler2dcm(np.radians(np.asarray(rpy_deg, dtype=float)))[0]

    rot = params.get(f"CAL_MAG{slot}_ROT") if slot is not None else None
    if rot is None:
        return None, "no CAL_MAG{n}_ROT for this compass: left in the sensor frame"
    rot = int(rot)
    if rot >= 0:
        if rot >= len(_PX4_ROTATIONS):
            return None, f"CAL_MAG{slot}_ROT {rot} (custom) not applied: left in the sensor frame"
        return dcm(_PX4_ROTATIONS[rot]), f"CAL_MAG{slot}_ROT {rot} (external)"
    board = int(params.get("SENS_BOARD_ROT", 0))
    if board >= len(_PX4_ROTATIONS):
        return None, f"SENS_BOARD_ROT {board} not applied: left in the sensor frame"
    trim = [params.get(f"SENS_BOARD_{a}_OFF", 0.0) for a in "XYZ"]
    return dcm(trim) @ dcm(_PX4_ROTATIONS[board]), (
        f"internal: SENS_BOARD_ROT {board}, SENS_BOARD_X|Y|Z_OFF {trim} deg")


def _running_median(x: np.ndarray, width: int) -> np.ndarray:
    if len(x) < width:
        return np.full(len(x), np.median(x)) if len(x) else x
    h = width // 2
    pad = np.concatenate([np.full(h, x[0]), x, np.full(h, x[-1])])
    return np.median(np.lib.stride_tricks.sliding_window_view(pad, width), axis=1)


def mag_stream(time: np.ndarray, raw: np.ndarray, *, source: str, instance: int,
               logged: np.ndarray | None = None, int16: bool = False,
               unhealthy: np.ndarray | None = None,
               repairs: Repairs | None = None, notes: dict | None = None,
               carry: dict[str, np.ndarray] | None = None) -> Stream | None:
    """A ``mag`` stream of the raw field ``raw`` (n, 3) (mGauss) at ``time`` (s), screened.

    Dropped, counted in ``repairs.invalid_values`` and in ``notes``: samples whose time or
    field is not finite; ``unhealthy`` ones (the autopilot's health flag 0, DataFlash MAG
    Health); samples whose logged field is exactly (0, 0, 0) (``not_sent``: what
    ArduPilot sends without a compass); ``saturated`` ones (a logged component at the int16
    limit when ``int16``, or a raw one beyond :data:`SATURATION_MGAUSS`); ``spikes`` (the field
    length off the running median of 9 samples by more than half of it and 100 mGauss).
    Returns None when no sample is left or none was ever sent.

    ``logged`` is the field as logged (same units; default ``raw``); ``carry`` further columns
    (e.g. ``wall_time``) kept beside the field.
    """
    repairs = repairs if repairs is not None else Repairs()
    notes = dict(notes or {})
    t = np.asarray(time, dtype=np.float64)
    raw = np.asarray(raw, dtype=np.float64).reshape(-1, 3)
    logged = raw if logged is None else np.asarray(logged, dtype=np.float64).reshape(-1, 3)
    finite = np.isfinite(t) & np.isfinite(raw).all(axis=1)
    zero = np.all(logged == 0.0, axis=1)
    if not len(t) or zero.all():
        return None
    limit = INT16_LIMIT if int16 else np.inf
    sat = finite & ~zero & ((np.abs(logged) >= limit).any(axis=1)
                            | (np.abs(raw) > SATURATION_MGAUSS).any(axis=1))
    sick = np.zeros(len(t), bool) if unhealthy is None else np.asarray(unhealthy, bool) & ~zero
    sat &= ~sick
    ok = finite & ~zero & ~sat & ~sick
    spike = np.zeros(len(t), bool)
    if ok.sum() >= _SPIKE_WINDOW:
        length = np.linalg.norm(raw[ok], axis=1)
        med = _running_median(length, _SPIKE_WINDOW)
        spike[np.flatnonzero(ok)] = np.abs(length - med) > np.maximum(_SPIKE_FRACTION * med,
                                                                       _SPIKE_FLOOR_MGAUSS)
    ok &= ~spike
    counts = {"not_finite": int((~finite).sum()), "not_sent": int((finite & zero).sum()),
              "saturated": int(sat.sum()), "spikes": int(spike.sum())}
    if unhealthy is not None:
        counts["unhealthy"] = int(sick.sum())
    notes.update(counts)
    for what, n in counts.items():
        if n:
            repairs.invalid_values += n
            repairs.notes.append(f"{n} {what.replace('_', ' ')} compass samples dropped")
    if not ok.any():
        return None
    cols = {c: raw[ok, i] for i, c in enumerate(MAG_COLUMNS)}
    for k, v in (carry or {}).items():
        cols[k] = np.asarray(v)[ok]
    return Stream("mag", t[ok], cols, source=source, instance=instance, repairs=repairs,
                  notes=notes)


def motor_load_stream(time: np.ndarray, columns: dict[str, np.ndarray], *, source: str,
                      notes: dict | None = None) -> Stream | None:
    """``extra["motor_load"]``: the ``throttle`` (0..1) and/or ``current`` (A) columns given
    that hold any finite value (others omitted), at ``time`` (s); None when none does."""
    t = np.asarray(time, dtype=np.float64)
    cols = {k: np.asarray(v, dtype=np.float64) for k, v in columns.items()
            if len(v) and np.isfinite(np.asarray(v, dtype=np.float64)).any()}
    if not len(t) or not any(k in cols for k in ("throttle", "current")):
        return None
    ok = np.isfinite(t)
    return Stream(MOTOR_LOAD, t[ok], {k: v[ok] for k, v in cols.items()}, source=source,
                  notes=dict(notes or {}))


def load_at(load: Stream | None, t: np.ndarray) -> dict[str, np.ndarray]:
    """The motor-load columns interpolated at ``t`` (s) (edge values held outside the
    stream's span; NaN across a gap longer than 2 s): {} without a stream."""
    if load is None or not len(load):
        return {}
    out = {}
    for k in ("throttle", "current"):
        if k in load:
            v = np.asarray(load[k], dtype=np.float64)
            ok = np.isfinite(v)
            if not ok.any():
                continue
            tt = np.clip(t, load.time[ok][0], load.time[ok][-1])
            out[k] = interpolate_at(tt, load.time[ok], v[ok], _LOAD_MAX_GAP_S)
    return out
