"""The result of a calibration as a dictionary, schema ``fprlog.calibration/1`` (ARCHITECTURE.md).

Top-level keys (all present; ``ukf`` and ``onboard`` may be null):

=================  ==============================================================
``schema``         ``"fprlog.calibration/1"``
``fprlog_version`` the version that wrote it
``log``            path, format, sha256, duration_s, vehicle, firmware, imu
                   (instance used), imu_rate_hz (as integrated), corrupt_packets
``segments``       one entry per segment found: t_start, t_end, duration_s, kind,
                   excitation (0..1 per parameter), expected_sigma, used, reason
``method``         optimizer name, options, and what it did (nfev, nit, rounds,
                   success, message, elapsed_s), the outputs fitted, the
                   robust-loss settings and the ``estimator`` (output-error or gls)
``parameters``     name -> {value, sigma, unit, identifiable[, reason]} for the
                   sensor parameters asked for (SI: rad/s, m/s^2, 1; an identified
                   one also has ``crlb``, the flight's Cramer-Rao bound under the full
                   error model, and ``efficiency`` = crlb / the flight's own sigma),
                   plus the
                   common nuisance parameters ``gps_time_offset`` (s) and
                   ``wind_n|e`` (m/s) when estimated; a parameter the flight cannot
                   determine has identifiable = false, its nominal value and sigma
                   null; a nuisance parameter whose 1-sigma exceeds
                   ``REL_SIGMA_MAX`` x its range (the sensor parameters' rule) has
                   identifiable = false, its estimate and sigma null (it is fitted,
                   never held)
``ukf``            :meth:`fprlog.ukf.UkfResult.as_json` (``parameters`` of the same
                   shape, consistency, noise, segments), or null when not run
``onboard``        :func:`fprlog.onboard.onboard_summary` (``source``, ``parameters``
                   name -> {value, std, unit}, ``cores``), or null
``fit``            per observed output channel: rmse (channel unit, over every
                   used segment), unit, samples, rejected (outliers given weight 0)
``measurements``   which logged streams were fitted (``used``: gps, attitude,
                   airspeed with their source messages and channels) and which were
                   not and why (``not_used``: the autopilot's fused estimates)
``error_model``    per slow output error (attitude and GPS channels): its level found
                   in the residuals as a factor of the prior sigma
``references``     references that come from no filter: ``rest``
                   (:func:`fprlog.calibrate.compare.rest_block`),
                   the rest windows' gyro-bias reading with the window times, or null
                   when the log has no rest window
``air_data``       the airspeed sensor's pressure scale and offset with the
                   autopilot parameter that carries them, the wind, the vanes
                   (:func:`fprlog.calibrate.air_data.air_data_block`), or null
                   without airspeed or vanes in the fit
``gps_lever``      the GPS antenna's position relative to the IMU (m, body axes): the
                   configured one (the log's GPS_POS1_* / GPS1_POS_* less INS_POS1_*,
                   PX4 EKF2_GPS_POS_* less EKF2_IMU_POS_*) and per axis configured,
                   estimate, sigma, identifiable, held, reason
                   (:func:`fprlog.calibrate.gps_lever.gps_lever_block`)
``magnetometer``   one entry per compass calibrated
                   (:mod:`fprlog.calibrate.compass`): instance, source, samples,
                   load, attitude, reference_field (WMM, declination,
                   inclination), parameters (soft_iron_*, hard_iron_*, motor_*
                   with value, sigma, unit, identifiable), before / after (field
                   residual RMS, heading error, intensity), baselines, the
                   ArduPilot and PX4 parameters and the logged ones; null
                   without a compass
``imu_noise``      the IMU's noise measured in the longest rest window
                   (:meth:`fprlog.imu_noise.MeasuredImuNoise.as_json`: per axis the
                   Allan deviation, random walk, bias instability and its tau, with
                   the rule and status of each; the temperature slopes), and ``used``:
                   the white-noise sigma per sample the error model used per axis, its
                   source (``"measured: rest 42 s"`` or ``"assumed: ..."``) and the
                   flight's own high-frequency level; null when rest detection is off
``imus``           with more than one IMU calibrated (:mod:`fprlog.calibrate.imus`):
                   one block per instance, the primary first: instance, source,
                   primary, parameters (the top-level ``parameters``' schema; the
                   primary's are the top-level ones), and for each further one its
                   fit (as ``fit``) and ``differences`` to the primary (name ->
                   value, sigma, sigma_independent, sigma_output_errors,
                   expected_from_positions, z, correlated), or ``skipped`` (why);
                   absent otherwise
``warnings``       list of one-line strings
``timing``         seconds per stage (:data:`fprlog.calibrate.STAGES`) and ``total``
=================  ==============================================================

:func:`build_report` assembles it from a calibration's pieces; checking a dictionary
against this shape and writing it are :mod:`fprlog.report.json_report`'s.
"""

from __future__ import annotations

import hashlib
import math
import os
from typing import Any, Mapping, Sequence

import numpy as np

from fprlog import __version__
from fprlog.calibrate.identify import nuisance_entry
from fprlog.io.vehicle import vehicle_class
from fprlog.model.channels import CHANNEL_UNITS
from fprlog.plan.advice import add_plan_advice

__all__ = ["SCHEMA", "TOP_LEVEL_KEYS", "OPTIONAL_KEYS", "build_report", "sha256_of",
           "to_jsonable", "measurement_sources", "unit_of", "log_damage_notes", "imus_block"]

SCHEMA = "fprlog.calibration/1"
TOP_LEVEL_KEYS = ("schema", "fprlog_version", "log", "segments", "method", "parameters", "ukf",
                  "onboard", "fit", "warnings", "timing")
#: keys a report may have beyond TOP_LEVEL_KEYS (added in version 0.1: older reports lack them)
OPTIONAL_KEYS = ("measurements", "error_model", "references", "air_data", "magnetometer",
                 "imu_noise", "imus", "gps_lever")
_UNITS = {"gyro_bias": "rad/s", "accel_bias": "m/s^2", "gyro_gain": "1", "accel_gain": "1",
          "gyro_drift": "rad/s/s"}
_NUISANCE = {"gps_time_offset": "s", "wind_n": "m/s", "wind_e": "m/s", "wind_d": "m/s"}


def sha256_of(path: str | os.PathLike) -> str | None:
    """SHA-256 of a file (hex), or None when it cannot be read."""
    h = hashlib.sha256()
    try:
        with open(path, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
    except OSError:
        return None
    return h.hexdigest()


def to_jsonable(obj: Any) -> Any:
    """Numpy scalars and arrays to Python; NaN and inf to None; tuples to lists."""
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [to_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if math.isfinite(f) else None
    return obj


def unit_of(name: str) -> str:
    """SI unit of a reported parameter."""
    return _NUISANCE.get(name) or _UNITS.get(name[:-2], "")


def _bound_entry(assessment, name: str, sigma: float) -> dict[str, float]:
    """``crlb`` (the flight's Cramer-Rao bound under the full error model) and
    ``efficiency`` (crlb / the flight's own sigma, before any rest-window update) of a
    parameter, where the bound was computed."""
    bound = getattr(assessment, "crlb", {}).get(name)
    if bound is None:
        return {}
    return {"crlb": float(bound), "efficiency": float(bound / sigma) if sigma > 0 else None}


def _parameters(problem, x, assessment, params: Sequence[str]) -> dict[str, Any]:
    values = problem.full_parameters(x)
    sig = assessment.sigma
    out: dict[str, Any] = {}
    for n in params:
        ok = bool(assessment.identifiable.get(n, False)) and n in sig
        entry = {"value": float(values[n]), "sigma": None,
                 "unit": unit_of(n), "identifiable": ok}
        if ok:
            entry["sigma"] = float(sig[n]["sigma"])
            entry["sigma_output_noise"] = float(sig[n]["sigma_output_noise"])
            entry["sigma_imu_noise"] = float(sig[n]["sigma_imu_noise"])
            entry["sigma_held_parameters"] = float(sig[n]["sigma_held"])
            entry.update(_bound_entry(assessment, n,
                                      float(sig[n].get("sigma_flight_only", sig[n]["sigma"]))))
            source = getattr(assessment, "sources", {}).get(n)
            if source:
                entry["from"] = source
                if source == "rest windows":
                    entry["note"] = assessment.reasons.get(n, "")
        else:
            entry["reason"] = assessment.reasons.get(n, "held at nominal")
            if n in getattr(assessment, "effective", ()) and n in sig:
                entry["value"] = 0.0
                entry["effective_value"] = float(values[n])
                entry["effective_sigma"] = float(sig[n]["sigma"])
        out[n] = entry
    for n in _NUISANCE:
        if n in sig:
            out[n] = nuisance_entry(n, float(values[n]), float(sig[n]["sigma"]), problem,
                                    unit_of(n))
    return out


def _fit(problem, x, fit) -> dict[str, Any]:
    raw = problem.raw_residuals_batch(np.asarray(x, float)[None, :])[0]
    sig = problem.sigmas()
    err = np.where(problem.valid, raw * np.where(np.isfinite(sig), sig, 0.0), 0.0)
    acc: dict[str, dict[str, float]] = {}
    for ch, s in zip(problem.channels, problem.output_slices):
        v = problem.valid[s]
        used = v & (problem.row_weight[s] > 0)
        a = acc.setdefault(ch, {"sq": 0.0, "n": 0, "rejected": 0})
        a["sq"] += float(np.sum(err[s][used] ** 2))
        a["n"] += int(np.count_nonzero(used))
        a["rejected"] += int(np.count_nonzero(v & (problem.row_weight[s] == 0)))
    return {ch: {"rmse": math.sqrt(a["sq"] / a["n"]) if a["n"] else None,
                 "unit": CHANNEL_UNITS.get(ch, ""), "samples": a["n"],
                 "rejected": a["rejected"]} for ch, a in acc.items()}


def _method(method: str, options: Mapping[str, Any], fit, outputs, problem) -> dict[str, Any]:
    from fprlog.model.joint import HUBER_K, REJECT_Z

    res = fit.results
    return {"name": method, "options": dict(options),
            "nfev": int(sum(r.nfev for r in res)), "nit": int(sum(r.nit for r in res)),
            "rounds": len(res), "success": bool(res[-1].success), "message": res[-1].message,
            "elapsed_s": float(sum(r.elapsed_s for r in res)), "outputs": list(outputs),
            "robust": {"loss": "huber", "k": HUBER_K, "reject_beyond": REJECT_Z,
                       "fits": len(res), "downweighted": int(fit.downweighted),
                       "rejected": int(sum(fit.rejected.values()))},
            "free_parameters": len(problem.param_names),
            "residuals": int(sum(np.count_nonzero(problem.valid[s])
                                 for s in problem.output_slices))}


def build_report(*, log, prepared, segments, problem, x, fit, assessment, params: Sequence[str],
                 method: str, method_options: Mapping[str, Any], ukf,
                 onboard, warnings: list[str], timing: Mapping[str, float], options,
                 outputs: Sequence[str], imu_decimation: int = 1, rest=None,
                 fusion=None, compass: list | None = None,
                 imu_noise=None, imus: list | None = None) -> dict[str, Any]:
    """Assemble the ``fprlog.calibration/1`` dictionary from a calibration's pieces.

    Adds the warnings that follow from the pieces: outliers rejected,
    parameters held at nominal, disagreement with the onboard estimator, UKF
    consistency. ``timing`` is copied (with ``total``) when this is called, so the
    report stage itself is timed by the caller.
    """
    from fprlog.calibrate.air_data import air_data_block, air_data_warnings
    from fprlog.calibrate.compare import (comparison_warnings, rest_block, rest_warnings,
                                          ukf_warnings)

    parameters = _parameters(problem, x, assessment, params)
    add_plan_advice(parameters, vehicle_class(log.meta.get("vehicle_type")))
    if fusion is not None:
        parameters.update(fusion.drift)
    fit_block = _fit(problem, x, fit)
    warns = list(warnings)
    rejected = {ch: f["rejected"] for ch, f in fit_block.items() if f["rejected"]}
    if rejected:
        warns.append("outliers rejected (robust fit, beyond "
                     f"{_reject()} robust sigmas): " + ", ".join(f"{ch} {n}" for ch, n in
                                                               rejected.items()))
    for n, p in parameters.items():
        if not p["identifiable"]:
            how = "estimated" if n in _NUISANCE else "held"
            warns.append(f"{n} not identifiable from this flight, {how} at {p['value']:g}: "
                         f"{p.get('reason', '')}")
    warns += [f"log: {note}" for note in log_damage_notes(log)]
    if ukf is not None:
        warns += [w for w in ukf.warnings if w not in warns]
    warns += comparison_warnings(parameters, onboard)
    # against the estimate shown and, the UKF running on the flight alone, the flight's own
    warns += ukf_warnings(parameters, ukf.parameters if ukf else None,
                          fusion.flight_only if fusion else None)
    air = air_data_block(log=log, prepared=prepared, problem=problem, x=x,
                         assessment=assessment, fit_block=fit_block,
                         windows=[(s.t_start, s.t_end) for s in segments if s.used])
    warns += air_data_warnings(air)
    rest_json = rest_block(rest, fusion, parameters, options)
    warns += rest_warnings(rest_json)
    dt_imu = float(np.median(np.diff(prepared.t_imu)))
    report = {
        "schema": SCHEMA,
        "fprlog_version": __version__,
        "log": {"path": str(log.path), "format": log.format, "sha256": sha256_of(log.path),
                "duration_s": float(log.duration), "vehicle": log.meta.get("vehicle_type"),
                "firmware": log.meta.get("firmware"), "imu": int(options.imu),
                "imu_rate_hz": 1.0 / dt_imu, "imu_decimation": int(imu_decimation),
                "corrupt_packets": int(log.corrupt_packets)},
        "segments": [s.as_dict() for s in segments],
        "method": {**_method(method, method_options, fit, outputs, problem),
                   "estimator": getattr(assessment, "estimator", "output-error")},
        "parameters": parameters,
        "ukf": ukf.as_json() if ukf is not None else None,
        "onboard": onboard,
        "fit": fit_block,
        "measurements": measurement_sources(log, outputs),
        "references": {"rest": rest_json},
        "air_data": air,
        "magnetometer": compass or None,
        "imu_noise": imu_noise_block(imu_noise, assessment),
        "gps_lever": _gps_lever(log, prepared.imu_instance, problem, x, assessment),
        "error_model": [{"channel": lv.name, "scale_of_prior": lv.scale,
                         "variance_factor": lv.estimate, "variance_factor_sd": lv.sd}
                        for lv in getattr(assessment, "error_levels", [])],
        "warnings": warns,
        "timing": {**{k: float(v) for k, v in timing.items()}},
    }
    if imus:
        report["imus"] = imus_block(log, options.imu, parameters, imus, params)
    return to_jsonable(report)


def imu_noise_block(imu_noise, assessment) -> dict[str, Any] | None:
    """The report's ``imu_noise`` block: the measurement and what the error model used."""
    if imu_noise is None:
        return None
    from fprlog.imu_noise import IMU_AXES

    out = imu_noise.as_json()
    used = getattr(assessment, "imu_sigma", None)
    if used is not None:
        flight = assessment.imu_sigma_flight
        out["used"] = {a: {"sigma_per_sample": float(v),
                           "flight_sigma_per_sample": float(flight[i]),
                           "unit": "rad/s" if a.startswith("gyro") else "m/s^2",
                           "source": src}
                       for i, (a, v, src) in enumerate(zip(IMU_AXES, used,
                                                           assessment.imu_sigma_source))}
    return out


def imus_block(log, primary: int, parameters: dict[str, Any], imus: list,
               params: Sequence[str]) -> list[dict[str, Any]]:
    """The ``imus`` list: the primary's block (the top-level ``parameters``), then one per
    :class:`fprlog.calibrate.imus.ImuFit`."""
    out: list[dict[str, Any]] = [{"instance": int(primary),
                                  "source": log.imu[primary].source or f"imu[{primary}]",
                                  "primary": True, "parameters": parameters}]
    for f in imus:
        block: dict[str, Any] = {"instance": int(f.instance), "source": f.source,
                                 "primary": False}
        if f.skipped:
            block["skipped"] = f.skipped
        else:
            block["parameters"] = _parameters(f.problem, f.x, f.assessment, params)
            block["fit"] = _fit(f.problem, f.x, f.fit)
            block["differences"] = {
                d.name: {"value": d.value, "sigma": d.sigma,
                         "sigma_independent": d.sigma_independent,
                         "sigma_output_errors": d.sigma_output_errors,
                         "expected_from_positions": d.expected_from_positions,
                         "z": d.z, "unit": unit_of(d.name), "correlated": d.correlated}
                for d in f.differences}
        out.append(block)
    return out


#: streams that autopilots log as their own filter's output, never fitted as measurements
_ESTIMATES = {"global_position": "the autopilot's fused position / velocity estimate (EKF "
                                 "output in ArduPilot's GLOBAL_POSITION_INT, PX4's "
                                 "vehicle_global_position): an estimate, not a measurement"}


def measurement_sources(log, outputs: Sequence[str]) -> dict[str, Any]:
    """Which logged streams the fit used as measurements, and what it left out and why.

    The GPS receiver's own solution (position, and velocity where the message carries
    it: DataFlash ``GPS.VZ``, ULog ``vel_d_m_s``; MAVLink ``GPS_RAW_INT`` has no
    vertical velocity), the logged attitude (itself an estimate: fitted with per-segment
    roll and pitch offsets and a slow error) and the airspeed sensor. The autopilot's
    fused position and velocity are never used: they already hold the IMU being
    calibrated.
    """
    gps = log.gps[0] if log.gps else None
    used: dict[str, Any] = {}
    if gps is not None:
        vd = "vel_d" in gps and bool(np.any(np.isfinite(np.asarray(gps["vel_d"], float))))
        chans = ["position"] + (["horizontal velocity"] if "velocity" in outputs else [])
        if vd and "velocity" in outputs:
            chans.append("vertical velocity")
        used["gps"] = {"source": gps.source, "channels": chans,
                       "vertical": "GPS height and vertical velocity" if vd and
                       "velocity" in outputs else "GPS height only (the message has no "
                       "vertical velocity)"}
    if "attitude" in outputs and log.attitude is not None:
        used["attitude"] = {"source": log.attitude.source,
                            "note": "the autopilot's attitude estimate, fitted with per-segment "
                                    "roll, pitch and yaw offsets and a slow error"}
    if "airspeed" in outputs and log.airspeed is not None:
        used["airspeed"] = {"source": log.airspeed.source,
                            "kind": log.airspeed.notes.get("airspeed_kind", "true")}
    if "flow_angles" in outputs and "flow_angles" in log.extra:
        used["flow_angles"] = {"source": log.extra["flow_angles"].source}
    not_used = {name: _ESTIMATES[name] for name in log.extra if name in _ESTIMATES}
    return {"used": used, "not_used": not_used}


def log_damage_notes(log) -> list[str]:
    """The reader's notes on damage to the file itself (a truncated log, bad bytes, records
    that could not be decoded), which the calibration should not pass over in silence."""
    words = ("truncat", "ends inside", "index ends", "bad bytes", "could not be unpacked",
             "not a record", "corrupt")
    return [n for n in getattr(log, "notes", []) or [] if any(w in n.lower() for w in words)]


def _gps_lever(log, imu_instance: int, problem, x, assessment) -> dict[str, Any]:
    """The ``gps_lever`` block (:func:`fprlog.calibrate.gps_lever.gps_lever_block`)."""
    from fprlog.calibrate.gps_lever import configured_lever, gps_lever_block

    conf = configured_lever(log.params, "px4" if log.format == "ulog" else "ardupilot",
                            imu_instance)
    return gps_lever_block(conf, problem.full_parameters(x), assessment,
                           list(problem.param_names))


def _reject() -> float:
    from fprlog.model.joint import REJECT_Z

    return REJECT_Z
