"""A compass correction in ArduPilot's and PX4's parameter forms, both ways.

fprlog's form (:mod:`fprlog.magnetometer.fit`): ``raw = A h + b + c u`` (mGauss), so the
true body field is ``h = A^-1 (raw - b - c u)``.

* ArduPilot (:mod:`fprlog.compass_calibration`, ``AP_Compass_Backend::correct_field``):
  ``corrected = M (raw + OFS) + MOT u``, so ``OFS = -b``, ``M = A^-1``, ``MOT = -M c``;
  ``COMPASS_SCALE`` is written 1 (``M`` carries the scale). The second and third compass
  use ``COMPASS_OFS2_X``, ``COMPASS_DIA3_X`` and so on; ``COMPASS_MOTCT`` is one for all.
* PX4 (``calibration::Magnetometer::Correct``): ``corrected = S ((raw + COMP u) - OFF)``
  in gauss, ``S`` from ``CAL_MAG{n}_X|Y|ZSCALE`` and ``_X|Y|ZODIAG`` (xy, xz, yz), ``OFF``
  from ``_X|Y|ZOFF``, ``COMP`` from ``_X|Y|ZCOMP`` (gauss per unit throttle, or gauss per kA
  with ``CAL_MAG_COMP_TYP`` 2). So ``S = A^-1``, ``OFF = b / 1000``, ``COMP = -c / 1000``
  (throttle) or ``-c`` (current, mGauss/A = G/kA). The sensor's rotation (``CAL_MAG{n}_ROT``)
  is taken as the identity: with another, the values are in body axes.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

__all__ = ["ardupilot_names", "px4_names", "to_ardupilot", "to_px4", "from_calibration"]

_AX = "XYZ"


def ardupilot_names(instance: int) -> dict[str, list[str]]:
    """The parameter names of compass ``instance`` (0-based)."""
    s = "" if instance == 0 else str(instance + 1)
    return {"ofs": [f"COMPASS_OFS{s}_{a}" for a in _AX],
            "dia": [f"COMPASS_DIA{s}_{a}" for a in _AX],
            "odi": [f"COMPASS_ODI{s}_{a}" for a in _AX],
            "mot": [f"COMPASS_MOT{s}_{a}" for a in _AX],
            "scale": [f"COMPASS_SCALE{s}"]}


def px4_names(instance: int) -> dict[str, list[str]]:
    """The ``CAL_MAG{n}_*`` names of compass ``instance``."""
    p = f"CAL_MAG{instance}_"
    return {"off": [f"{p}{a}OFF" for a in _AX], "scale": [f"{p}{a}SCALE" for a in _AX],
            "odiag": [f"{p}{a}ODIAG" for a in _AX], "comp": [f"{p}{a}COMP" for a in _AX]}


def to_ardupilot(A: np.ndarray, b: np.ndarray, c: np.ndarray | None, instance: int,
                 load: str | None) -> dict[str, float]:
    """ArduPilot's parameters for ``raw = A h + b + c u``
    (:func:`fprlog.compass_calibration.ardupilot_correction`), with ``COMPASS_SCALE{n}`` 1
    (``M`` carries the scale); without a load no ``COMPASS_MOT*`` and no ``COMPASS_MOTCT``."""
    from fprlog.compass_calibration import ardupilot_correction

    S = 0.5 * (np.asarray(A, float) + np.asarray(A, float).T)
    motor = np.zeros(3) if c is None or not load else np.asarray(c, float)
    out = ardupilot_correction(S, np.asarray(b, float), motor, instance,
                               1 if load == "throttle" else 2)
    if c is None or not load:
        out = {k: v for k, v in out.items() if "_MOT" not in k}
    out[ardupilot_names(instance)["scale"][0]] = 1.0
    return out


def to_px4(A: np.ndarray, b: np.ndarray, c: np.ndarray | None, instance: int,
           load: str | None) -> dict[str, float]:
    """PX4's parameters (gauss) for ``raw = A h + b + c u`` (see the module)."""
    S = np.linalg.inv(A)
    S = 0.5 * (S + S.T)
    nm = px4_names(instance)
    out = {**dict(zip(nm["off"], np.asarray(b, float) / 1000.0)),
           **dict(zip(nm["scale"], np.diag(S))),
           **dict(zip(nm["odiag"], (S[0, 1], S[0, 2], S[1, 2])))}
    if c is not None and load:
        f = 1000.0 if load == "throttle" else 1.0
        out.update(zip(nm["comp"], -np.asarray(c, float) / f))
        out["CAL_MAG_COMP_TYP"] = 1.0 if load == "throttle" else 2.0
    return {k: float(v) for k, v in out.items()}


def from_calibration(values: Mapping[str, float], instance: int
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, str | None] | None:
    """``(A, b, c, load)`` of a logged calibration (``Stream.notes["calibration_in_effect"]``:
    ArduPilot ``COMPASS_*`` or PX4 ``CAL_MAG{n}_*``), or None when it holds neither.

    The readers' undo (:func:`fprlog.compass_calibration.undo_ardupilot`, ``undo_px4``) is
    affine in the corrected field, ``raw = A corrected + b + c u``; applied to the zero
    field, the unit vectors and a unit load it gives ``b``, the columns of ``A`` and ``c``.
    """
    from fprlog.compass_calibration import undo_ardupilot, undo_px4

    v = {k: float(x) for k, x in values.items()}
    basis = np.vstack([np.zeros(3), np.eye(3), np.zeros(3)])
    if any(k.startswith("COMPASS_") for k in v):
        load = {1: "throttle", 2: "current"}.get(int(v.get("COMPASS_MOTCT", 0)))
        u = np.array([0.0, 0.0, 0.0, 0.0, 1.0])
        raw, _ = undo_ardupilot(basis, v, instance, load={load: u} if load else None)
    elif any(k.startswith(f"CAL_MAG{instance}_") for k in v):
        load = None
        raw = undo_px4(basis, v, instance)
    else:
        return None
    b = raw[0]
    A = (raw[1:4] - b).T
    c = raw[4] - b
    return A, b, c, load
