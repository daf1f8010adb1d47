"""The one place the batch code calls the calibration: options, identifiers, the run itself.

A batch carries its calibration settings as a plain JSON-ready dictionary (the
fields of :class:`fprlog.calibrate.CalibrationOptions`), so that a job can be
pickled to any worker, hashed for resumability and stored beside its result.
If the calibration API changes, only this module changes.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import hashlib
import json
from typing import Any, Mapping

__all__ = ["THREAD_ENV", "options_dict", "options_hash", "calibration_options",
           "calibrate_file", "identifiers"]

#: environment that keeps a worker process to one thread (numba, OpenMP, BLAS)
THREAD_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
              "MKL_NUM_THREADS": "1"}


def calibration_options(settings: Mapping[str, Any] | None):
    """A :class:`~fprlog.calibrate.CalibrationOptions` from a settings dictionary.

    Raises
    ------
    ValueError
        A key that is not a CalibrationOptions field.
    """
    from fprlog.calibrate import CalibrationOptions

    settings = dict(settings or {})
    known = {f.name for f in dataclasses.fields(CalibrationOptions)}
    unknown = sorted(set(settings) - known)
    if unknown:
        raise ValueError(f"unknown calibration options {unknown}; known: {sorted(known)}")
    if isinstance(settings.get("segments"), list):
        settings["segments"] = [tuple(w) for w in settings["segments"]]
    if isinstance(settings.get("rest_options"), dict):
        from fprlog.rest import RestOptions

        settings["rest_options"] = RestOptions(**settings["rest_options"])
    return CalibrationOptions(**settings)


def options_dict(settings: Mapping[str, Any] | None) -> dict[str, Any]:
    """Every calibration option (defaults filled in) as JSON-ready values."""
    opts = dataclasses.asdict(calibration_options(settings))
    return json.loads(json.dumps(opts, sort_keys=True, default=list))


def options_hash(settings: Mapping[str, Any] | None) -> str:
    """SHA-256 (hex, first 16 digits) of the full options and the fprlog version.

    Two runs share cached results only when every calibration option and the
    fprlog version agree.
    """
    from fprlog import __version__

    text = json.dumps({"fprlog": __version__, "options": options_dict(settings)},
                      sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _flight_time(meta: Mapping[str, Any]) -> str | None:
    t = meta.get("start_wall_time")
    try:
        t = float(t)
    except (TypeError, ValueError):
        return None
    if not t > 0:
        return None
    return dt.datetime.fromtimestamp(t, dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def identifiers(flog) -> dict[str, Any]:
    """Who flew a log: vehicle type, autopilot, firmware, system id, vehicle id, date.

    ``system_id`` is the MAVLink system id (the tlog sender, ULog
    ``vehicle_status``, or the ``SYSID_THISMAV`` / ``MAV_SYS_ID`` parameter).
    ``vehicle_id`` identifies one airframe across logs: the board serial
    (``BRD_SERIAL_NUM`` when set), else ``sysid-N`` from the system id, else None.
    ``flight_time`` is the log's start in UTC (ISO 8601) when the log knows it.
    """
    meta, params = flog.meta, flog.params
    sysid = meta.get("system_id")
    if sysid is None:
        sysid = next((params[k] for k in ("SYSID_THISMAV", "MAV_SYS_ID") if k in params), None)
    sysid = int(sysid) if sysid is not None else None
    serial = params.get("BRD_SERIAL_NUM")
    if serial:
        vid = f"serial-{int(serial)}"
    else:
        vid = f"sysid-{sysid}" if sysid is not None else None
    return {"vehicle": meta.get("vehicle_type"), "vehicle_class": meta.get("vehicle_class"),
            "autopilot": meta.get("autopilot"), "firmware": meta.get("firmware"),
            "system_id": sysid, "vehicle_id": vid, "flight_time": _flight_time(meta)}


def calibrate_file(path: str, settings: Mapping[str, Any] | None, *,
                   html: bool = False) -> tuple[dict[str, Any], dict[str, Any], str | None]:
    """Calibrate one log: (``fprlog.calibration/1`` report, identifiers, HTML text or None).

    The HTML report (:func:`fprlog.report.html.render_html`) is built from the
    run's own prepared flight and UKF result, so it needs no second read.

    Raises
    ------
    FprlogError
        As :func:`fprlog.calibrate.calibrate` (unreadable log, not calibratable).
    """
    from fprlog.calibrate import calibrate

    cal = calibrate(path, calibration_options(settings))
    text = None
    if html:
        from fprlog.calibrate.histories import histories_of
        from fprlog.report.html import render_html

        hist = histories_of(cal)
        text = render_html(cal.report, hist)
    return cal.report, identifiers(cal.log), text
