"""Reading a calibration result back: :func:`validate_report` checks a dictionary against the
``fprlog.calibration/1`` shape (its keys are described in :mod:`fprlog.calibrate.summary`,
which builds it); :func:`write_report` writes one atomically (temporary file in the target
folder, then ``os.replace``)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Mapping

from fprlog.atomic import atomic_write_text
from fprlog.calibrate.summary import (OPTIONAL_KEYS, SCHEMA, TOP_LEVEL_KEYS, sha256_of,
                                      to_jsonable, unit_of)

__all__ = ["SCHEMA", "TOP_LEVEL_KEYS", "OPTIONAL_KEYS", "validate_report", "write_report",
           "sha256_of", "to_jsonable"]


def _need(obj: Mapping, key: str, kind, where: str, errors: list[str], nullable=False) -> Any:
    if key not in obj:
        errors.append(f"{where}: missing key {key!r}")
        return None
    v = obj[key]
    if v is None and nullable:
        return None
    if not isinstance(v, kind) or (kind is not bool and isinstance(v, bool) and
                                   bool not in (kind if isinstance(kind, tuple) else (kind,))):
        errors.append(f"{where}.{key}: expected {getattr(kind, '__name__', kind)}, "
                      f"got {type(v).__name__}")
        return None
    return v


def _check_param_block(block: Mapping, where: str, errors: list[str], *, sigma_key="sigma",
                       identifiable=True) -> None:
    for name, p in block.items():
        w = f"{where}.{name}"
        if not isinstance(p, Mapping):
            errors.append(f"{w}: expected an object")
            continue
        _need(p, "value", (int, float), w, errors)
        _need(p, sigma_key, (int, float), w, errors, nullable=True)
        _need(p, "unit", str, w, errors)
        if identifiable:
            ok = _need(p, "identifiable", bool, w, errors)
            if ok is False and p.get(sigma_key) is not None and where == "parameters":
                errors.append(f"{w}: not identifiable but has a sigma")


def validate_report(report: Mapping[str, Any]) -> list[str]:
    """Problems with a report's shape (empty when it follows ``fprlog.calibration/1``).

    Checks every top-level key, the types of the ``log``, ``segments``,
    ``method``, ``parameters``, ``ukf``, ``onboard``, ``fit``, ``magnetometer``, ``warnings``
    and ``timing`` entries, SI units of the sensor parameters, and that the whole
    dictionary survives a strict JSON round trip (no NaN).
    """
    errors: list[str] = []
    if not isinstance(report, Mapping):
        return ["report: expected an object"]
    for k in TOP_LEVEL_KEYS:
        if k not in report:
            errors.append(f"missing top-level key {k!r}")
    extra = set(report) - set(TOP_LEVEL_KEYS) - set(OPTIONAL_KEYS)
    if extra:
        errors.append(f"unknown top-level keys {sorted(extra)}")
    if report.get("schema") != SCHEMA:
        errors.append(f"schema: expected {SCHEMA!r}, got {report.get('schema')!r}")
    _need(report, "fprlog_version", str, "report", errors)
    lg = _need(report, "log", Mapping, "report", errors) or {}
    for key, kind, nullable in (("path", str, False), ("format", str, False),
                                ("sha256", str, True), ("duration_s", (int, float), False),
                                ("vehicle", str, True), ("firmware", str, True)):
        _need(lg, key, kind, "log", errors, nullable)
    for i, s in enumerate(_need(report, "segments", list, "report", errors) or []):
        w = f"segments[{i}]"
        for key, kind in (("t_start", (int, float)), ("t_end", (int, float)), ("kind", str),
                          ("excitation", Mapping), ("used", bool)):
            _need(s, key, kind, w, errors)
    m = _need(report, "method", Mapping, "report", errors) or {}
    _need(m, "name", str, "method", errors)
    _need(m, "options", Mapping, "method", errors)
    params = _need(report, "parameters", Mapping, "report", errors) or {}
    _check_param_block(params, "parameters", errors)
    for n, p in params.items():
        want = unit_of(n)
        if want and isinstance(p, Mapping) and p.get("unit") != want:
            errors.append(f"parameters.{n}.unit: expected {want!r} (SI), got {p.get('unit')!r}")
    ukf = _need(report, "ukf", Mapping, "report", errors, nullable=True)
    if ukf is not None:
        _check_param_block(_need(ukf, "parameters", Mapping, "ukf", errors) or {},
                           "ukf.parameters", errors)
    onb = _need(report, "onboard", Mapping, "report", errors, nullable=True)
    if onb is not None:
        _need(onb, "source", str, "onboard", errors)
        _check_param_block(_need(onb, "parameters", Mapping, "onboard", errors) or {},
                           "onboard.parameters", errors, sigma_key="std", identifiable=False)
    for ch, f in (_need(report, "fit", Mapping, "report", errors) or {}).items():
        if not isinstance(f, Mapping):
            errors.append(f"fit.{ch}: expected an object")
            continue
        _need(f, "rmse", (int, float), f"fit.{ch}", errors, nullable=True)
        _need(f, "unit", str, f"fit.{ch}", errors)
    _check_magnetometer(report, errors)
    for i, w in enumerate(_need(report, "warnings", list, "report", errors) or []):
        if not isinstance(w, str):
            errors.append(f"warnings[{i}]: expected a string")
    for k, v in (_need(report, "timing", Mapping, "report", errors) or {}).items():
        if not isinstance(v, (int, float)) or isinstance(v, bool) or v < 0:
            errors.append(f"timing.{k}: expected seconds >= 0")
    try:
        json.dumps(report, allow_nan=False)
    except (TypeError, ValueError) as exc:
        errors.append(f"not strict JSON: {exc}")
    return errors


def _check_magnetometer(report: Mapping[str, Any], errors: list[str]) -> None:
    """The ``magnetometer`` list (:mod:`fprlog.calibrate.compass`), when present."""
    if report.get("magnetometer") is None:
        return
    mags = _need(report, "magnetometer", list, "report", errors) or []
    for i, m in enumerate(mags):
        w = f"magnetometer[{i}]"
        if not isinstance(m, Mapping):
            errors.append(f"{w}: expected an object")
            continue
        _need(m, "instance", int, w, errors)
        _need(m, "source", str, w, errors)
        params = _need(m, "parameters", Mapping, w, errors) or {}
        _check_param_block(params, f"{w}.parameters", errors)
        for n, p in params.items():
            if isinstance(p, Mapping) and p.get("identifiable") is False and \
                    p.get("sigma") is not None:
                errors.append(f"{w}.parameters.{n}: not identifiable but has a sigma")
        ref = _need(m, "reference_field", Mapping, w, errors) or {}
        for key in ("declination_deg", "inclination_deg", "total_mgauss"):
            _need(ref, key, (int, float), f"{w}.reference_field", errors)
        for part in ("before", "after"):
            blk = _need(m, part, Mapping, w, errors) or {}
            for key in ("field_rms_mgauss", "heading_error_max_deg"):
                _need(blk, key, (int, float), f"{w}.{part}", errors, nullable=True)
        _need(m, "baselines", Mapping, w, errors)
        _need(m, "ardupilot", Mapping, w, errors)
        _need(m, "px4", Mapping, w, errors)


def write_report(report: Mapping[str, Any], path: str | os.PathLike) -> Path:
    """Write ``report`` as indented JSON, atomically (temporary file, then ``os.replace``).

    Raises
    ------
    OSError
        The folder does not exist or is not writable (nothing is left behind).
    """
    path = Path(path)
    text = json.dumps(report, indent=2, allow_nan=False) + "\n"
    atomic_write_text(path, text)
    return path
