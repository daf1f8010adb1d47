"""The compass stage: each magnetometer calibrated against the reconstructed flight.

It runs after the IMU fit and reads the reconstruction, not the log again: the attitude at
each compass sample is the joint problem's own (:func:`fprlog.calibrate.reconstruction.
model_attitude`, the model's true attitude before the logged attitude's offsets), the
logged attitude only where no segment covers a sample (counted and said). The model
navigates in the NED frame tangent at the flight's reference point; its attitude is turned
into the local NED frame along the track (:func:`fprlog.geodesy.tangent2local_dcm`), where
the field and the logged attitude are. Per compass
(``FlightLog.mag``, the raw field in mGauss with the in-effect calibration undone):

1. the reference field: the WMM at the first GPS fix and the log's date
   (:mod:`fprlog.magnetometer.reference`);
2. the samples screened (:mod:`fprlog.magnetometer.samples`) and thinned to at most
   :data:`MAX_SAMPLES`;
3. the motor load at each sample (``extra["motor_load"]``: throttle, else current; the
   in-effect ``COMPASS_MOTCT`` chooses when both are logged);
4. the attitude-aided fit (:func:`fprlog.magnetometer.fit.fit_compass`) with the
   reconstruction's attitude error (per segment, its prior
   :data:`fprlog.model.problem.ATTITUDE_ERROR` for the tilts and the heading, its level
   found in the data); where the corrected field's inclination differs from the
   model's by more than :data:`INCLINATION_TOL_DEG` the fit is redone with the estimated
   inclination (a local anomaly, or a wrong date);
5. the baselines on the same samples: sphere and bounded ellipsoid fits (no attitude),
   the same linear fit with the logged attitude (MagFit's WMM approach), and the
   calibration in effect during the flight (``notes["calibration_in_effect"]``);
6. the scores of each: the field residual against ``C_bn m_n`` (RMS, mGauss), the heading
   error (deg) and the corrected field's intensity (mean and spread, mGauss).

The result is the report's ``magnetometer`` list (:func:`compass_block`) and the traces the
report plots (:class:`fprlog.calibrate.result.CompassTrace`).
"""

from __future__ import annotations

import logging
import math
from typing import Any, Mapping

import numpy as np

from fprlog.calibrate.result import CompassTrace
from fprlog.flightlog import FlightLog
from fprlog.magnetometer.autopilot import from_calibration, to_ardupilot, to_px4
from fprlog.magnetometer.baselines import ellipsoid_fit, sphere_fit
from fprlog.magnetometer.fit import (FLY_HINTS, MAG_PARAMS, CompassFit, correct, field_body,
                                     fit_compass, heading_deg, pack, plain_fit, unpack)
from fprlog.magnetometer.reference import ReferenceField, field_from_components, wmm_field
from fprlog.magnetometer.samples import screen_samples
from fprlog.model.problem import ATTITUDE_ERROR
from fprlog.rotations import dcm2euler, euler2dcm, wrap_pi

__all__ = ["calibrate_compasses", "MAX_SAMPLES", "INCLINATION_TOL_DEG", "MAGNITUDE_TOL",
           "NO_COMPASS_LOG", "magnitude_warning", "compass_traces"]

_logger = logging.getLogger(__name__)

#: at most this many samples per compass enter the fit (evenly thinned beyond)
MAX_SAMPLES = 30000
#: a corrected field whose inclination is this far from the model's (deg) replaces it
INCLINATION_TOL_DEG = 1.0
#: a logged field intensity this far (fraction) from the model's gets a warning
MAGNITUDE_TOL = 0.3
#: the heading and field scores use the reconstructed samples when there are this many
MIN_SCORED = 100
#: the log line of a log without a compass
NO_COMPASS_LOG = "no magnetometer in the log: compass calibration skipped"
#: a warning says so when more than this share of the samples uses the logged attitude
LOGGED_ATTITUDE_SHARE = 0.05
_UNITS = {**{n: "1" for n in MAG_PARAMS[:6]}, **{n: "mGauss" for n in MAG_PARAMS[6:9]}}


def _load(log: FlightLog, t: np.ndarray, cal: Mapping[str, float]) -> tuple[np.ndarray | None,
                                                                             str | None, str]:
    from fprlog.io._compass import MOTOR_LOAD, load_at

    stream = log.extra.get(MOTOR_LOAD)
    cols = load_at(stream, t)
    prefer = {1: "throttle", 2: "current"}.get(int(cal.get("COMPASS_MOTCT", 0) or 0))
    for kind in ([prefer] if prefer else []) + ["throttle", "current"]:
        v = cols.get(kind)
        if v is not None and np.mean(np.isfinite(v)) > 0.9:
            v = np.where(np.isfinite(v), v, np.nanmedian(v))
            return v, kind, f"{stream.source} {kind}"
    return None, None, "none in the log"


def _attitude(pairs, prep, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Reconstructed attitude at ``t`` (increasing) where a segment covers it, else the
    logged one; and the segment of each sample (the logged attitude's stretches numbered
    after the segments, one each)."""
    from fprlog.calibrate.reconstruction import model_attitude

    eul, which = model_attitude(pairs, t)
    eul = _to_local_level(eul, prep, t)
    outside = which < 0
    if outside.any():
        if prep.t_att is not None:
            eul[outside] = _logged_attitude(prep, t[outside])
        starts = outside & ~np.r_[False, outside[:-1]]
        which[outside] = len(pairs) + np.cumsum(starts)[outside]
    return eul, which


def _gyro_at(prep, t: np.ndarray) -> np.ndarray | None:
    """The IMU's body rates (rad/s) at the compass samples (linear interpolation)."""
    if prep.t_imu is None or prep.t_imu.size < 2:
        return None
    return np.column_stack([np.interp(t, prep.t_imu, prep.gyro[:, k]) for k in range(3)])


def _to_local_level(eul: np.ndarray, prep, t: np.ndarray) -> np.ndarray:
    """The model's attitude, relative to the NED frame tangent at the flight's reference
    point, turned into the local NED frame at the vehicle's position (the GPS track
    interpolated), in which the Earth's field and the logged attitude are given."""
    from fprlog.geodesy import tangent2local_dcm

    gps = prep.log.gps[0] if prep.log.gps else None
    ok = np.all(np.isfinite(eul), axis=1)
    if gps is None or not ok.any():
        return eul
    good = np.isfinite(np.asarray(gps["lat"], float)) & np.isfinite(np.asarray(gps["lon"], float))
    if not good.any():
        return eul
    lat = np.interp(t[ok], gps.time[good], np.asarray(gps["lat"], float)[good])
    lon = np.interp(t[ok], gps.time[good], np.asarray(gps["lon"], float)[good])
    C = tangent2local_dcm(lat, lon, prep.ref[0], prep.ref[1]) @ euler2dcm(eul[ok])
    out = eul.copy()
    out[ok] = dcm2euler(C)
    return out


def _logged_attitude(prep, t: np.ndarray) -> np.ndarray:
    if prep.t_att is None:
        return np.full((t.size, 3), np.nan)
    e = np.unwrap(prep.euler, axis=0)
    out = np.column_stack([np.interp(t, prep.t_att, e[:, k], left=np.nan, right=np.nan)
                           for k in range(3)])
    out[:, 2] = wrap_pi(out[:, 2])
    return out


def _scores(y: np.ndarray, theta: np.ndarray, u: np.ndarray | None, euler: np.ndarray,
            ref: ReferenceField, scored: np.ndarray | None = None) -> dict[str, Any]:
    """Field residual and heading error of a correction on the samples ``scored`` (those
    with the reconstructed attitude, :func:`_scored`; default all), its intensity on all."""
    cor = correct(y, theta, u)
    s = slice(None) if scored is None else scored
    res = cor[s] - field_body(euler[s], ref.ned_mgauss)
    head = wrap_pi(np.radians(heading_deg(cor[s], euler[s], ref.declination_deg))
                   - euler[s, 2])
    mag = np.linalg.norm(cor, axis=1)
    return {"field_rms_mgauss": float(np.sqrt(np.mean(np.sum(res ** 2, axis=1)))),
            "heading_error_rms_deg": float(np.degrees(np.sqrt(np.mean(head ** 2)))),
            "heading_error_max_deg": float(np.degrees(np.max(np.abs(head)))),
            "magnitude_mean_mgauss": float(np.mean(mag)),
            "magnitude_std_mgauss": float(np.std(mag))}


def _scored(inside: np.ndarray) -> np.ndarray:
    """The samples the attitude-referenced scores use: those the reconstruction covers, when
    at least :data:`MIN_SCORED` (else all). The logged attitude outside it is the
    autopilot's heading on the ground or after landing, before or after its in-flight yaw
    alignment (on dkla_log171 the EKF's heading at rest is 12-16 deg off all three
    compasses and drifts 3 deg while they hold still), or after a crash: no reference for
    a compass's heading."""
    return inside if np.count_nonzero(inside) >= MIN_SCORED else np.ones_like(inside)


def magnitude_warning(name: str, mean_mgauss: float, total_mgauss: float, raw_sphere_radius: float,
                      calibrated: bool) -> str | None:
    """A warning when a compass's logged intensity is :data:`MAGNITUDE_TOL` off the model's,
    naming the likely cause: wrong units (off by a power of ten), uncalibrated (the sphere
    of the raw samples has the model's radius, its centre is the hard iron), or a ferrous
    mount or a magnetic anomaly (the sphere's radius is off too)."""
    ratio = mean_mgauss / total_mgauss
    if abs(ratio - 1.0) <= MAGNITUDE_TOL:
        return None
    lead = (f"compass {name}: field intensity as logged {mean_mgauss:.0f} mGauss against the "
            f"model's {total_mgauss:.0f} ({100 * (ratio - 1):+.0f} %)")
    decade = math.log10(ratio) if ratio > 0 else 0.0
    if abs(decade - round(decade)) < 0.1 and round(decade) != 0:
        return lead + (f": {10 ** abs(round(decade)):g} times too "
                       f"{'high' if decade > 0 else 'low'}, likely wrong units (gauss, "
                       "microtesla or nanotesla taken as milligauss)")
    r = raw_sphere_radius / total_mgauss
    if abs(r - 1.0) <= MAGNITUDE_TOL:
        return lead + (": the raw samples lie on a sphere of the model's radius off-centre, "
                       "likely " + ("a stale calibration" if calibrated else "uncalibrated "
                                    "(no calibration in effect)") + ": hard iron")
    return lead + (f": the raw samples' sphere has radius {raw_sphere_radius:.0f} mGauss, "
                   "likely a ferrous mount (soft iron), a magnetic anomaly at the site or a "
                   "sensor scale error")


def _inclination(cor: np.ndarray, euler: np.ndarray) -> tuple[float, float]:
    """Inclination and declination (deg) of the mean corrected field turned into NED."""
    ned = np.einsum("nij,nj->ni", euler2dcm(euler), cor).mean(axis=0)
    return (math.degrees(math.atan2(ned[2], math.hypot(ned[0], ned[1]))),
            math.degrees(math.atan2(ned[1], ned[0])))


def _param_block(fit: CompassFit) -> dict[str, Any]:
    out = {}
    unit_c = "mGauss" if fit.load == "throttle" else "mGauss/A"
    for i, n in enumerate(fit.names()):
        ok = bool(fit.identifiable[n])
        e = {"value": float(fit.theta[i]), "sigma": float(fit.sigma[i]) if ok else None,
             "unit": _UNITS.get(n, unit_c), "identifiable": ok, "held": n in fit.held}
        if ok:
            e["sigma_noise"] = float(fit.sigma_noise[i])
            e["sigma_model"] = float(fit.sigma_attitude[i])
            e["sigma_gyro_calibration"] = float(fit.sigma_gyro[i])
            if np.isfinite(fit.sigma_segments[i]):
                e["sigma_segments"] = float(fit.sigma_segments[i])
        if n in fit.reasons:
            e["reason" if not ok else "note"] = fit.reasons[n]
        if not ok:
            key = "motor" if n.startswith("motor") else n
            if key in FLY_HINTS:
                e["fly"] = FLY_HINTS[key]
        out[n] = e
    return out


def _gyro_sigma(problem, assessment) -> list[float] | None:
    """1-sigma of the gyro bias x y z (rad/s) and gain x y z (1) behind the reconstruction."""
    if assessment is None:
        return None
    from fprlog.model.parameters import RANGE_PRESETS

    ranges = RANGE_PRESETS[getattr(problem, "ranges", "mems")]
    out = []
    for n in [f"gyro_{k}_{a}" for k in ("bias", "gain") for a in "xyz"]:
        s = (assessment.sigma.get(n) or {}).get("sigma")
        out.append(float(s) if s is not None and np.isfinite(s)
                   else ranges.half_width(n) / math.sqrt(3.0))
    return out


def _one(stream, index: int, log: FlightLog, prep, pairs, ref0: ReferenceField,
         gyro_sigma: list[float] | None = None) -> tuple[dict[str, Any], CompassTrace, list[str]]:
    warns: list[str] = []
    name = f"{index} ({stream.source})"
    t_all = np.asarray(stream.time, float)
    y_all = np.column_stack([stream[c] for c in ("mag_x", "mag_y", "mag_z")]).astype(float)
    scr = screen_samples(t_all, y_all)
    keep = np.flatnonzero(scr.good)
    step = max(1, int(math.ceil(keep.size / MAX_SAMPLES)))
    keep = keep[::step]
    t, y = t_all[keep], y_all[keep]
    cal = dict(stream.notes.get("calibration_in_effect") or {})
    u, load_kind, load_source = _load(log, t, cal)
    euler, which = _attitude(pairs, prep, t)
    ok = np.all(np.isfinite(euler), axis=1)
    t, y, euler, which = t[ok], y[ok], euler[ok], which[ok]
    inside = which < len(pairs)
    u = u[ok] if u is not None else None
    if t.size < 100:
        raise ValueError(f"{t.size} compass samples with an attitude: too few to fit")
    sigma = [ATTITUDE_ERROR["roll"], ATTITUDE_ERROR["pitch"], ATTITUDE_ERROR["yaw"]]
    kw = dict(segment=which, attitude_sigma=sigma, gyro=_gyro_at(prep, t),
              gyro_sigma=gyro_sigma)
    ref = ref0
    fit = fit_compass(t, y, euler, ref.ned_mgauss, u, load_kind, **kw)
    inc, dec = _inclination(correct(y, fit.theta, u), euler)
    if abs(inc - ref.inclination_deg) > INCLINATION_TOL_DEG:
        ref = field_from_components(
            ref0, ref0.total_mgauss, inc,
            f"the corrected field's inclination {inc:.2f} deg differs from the model's "
            f"{ref0.inclination_deg:.2f} deg: the estimate is used (a local magnetic anomaly, "
            "or a wrong date); the intensity stays the model's, which a compass cannot tell "
            "from its own scale")
        warns.append(f"compass {name}: {ref.notes[-1]}")
        fit = fit_compass(t, y, euler, ref.ned_mgauss, u, load_kind, **kw)
        inc, dec = _inclination(correct(y, fit.theta, u), euler)
    # baselines
    sph = sphere_fit(y)
    ell = ellipsoid_fit(y, sph)
    logged_eul = _logged_attitude(prep, t)
    has_logged = bool(np.all(np.isfinite(logged_eul)))
    base_theta = plain_fit(y, logged_eul, ref.ned_mgauss, u) if has_logged else None
    onboard = from_calibration(cal, stream.instance) if cal else None
    theta_on = pack(*onboard[:2], onboard[2] if onboard[3] else None) if onboard else \
        pack(np.eye(3), np.zeros(3))
    u_on = u if (onboard and onboard[3] == load_kind) else None
    total = ref.total_mgauss
    sc = _scored(inside)
    before = _scores(y, theta_on, u_on, euler, ref, sc)
    after = _scores(y, fit.theta, u, euler, ref, sc)
    baselines: dict[str, Any] = {
        "sphere": {"method": "sphere fit of the raw samples (hard iron and radius), no "
                             "attitude; scaled to the reference intensity",
                   "hard_iron_mgauss": sph.center.tolist(), "radius_mgauss": sph.radius,
                   "theta": sph.theta(total).tolist(),
                   **_scores(y, sph.theta(total), None, euler, ref, sc)},
        "ellipsoid": {"method": "ArduPilot CompassCalibrator's ellipsoid fit (offsets, "
                                "diagonals, off-diagonals; the sphere's radius), bounded by its "
                                "acceptance box, no attitude; scaled to the reference intensity",
                      "offsets_mgauss": ell.offsets.tolist(),
                      "diagonals": np.diag(ell.M).tolist(),
                      "offdiagonals": [ell.M[0, 1], ell.M[0, 2], ell.M[1, 2]],
                      "at_bounds": ell.at_bounds, "accepted": ell.accepted,
                      "theta": ell.theta(total).tolist(),
                      **_scores(y, ell.theta(total), None, euler, ref, sc)},
    }
    if base_theta is not None:
        baselines["logged_attitude"] = {
            "method": f"ordinary least squares of the same model with the logged attitude "
                      f"({log.attitude.source if log.attitude else 'attitude'}) taken as "
                      "exact: MagFit's WMM approach", "theta": base_theta.tolist(),
            **_scores(y, base_theta, u, euler, ref, sc)}
    baselines["onboard"] = {"method": "the calibration in effect during the flight",
                            "values": cal, "theta": theta_on.tolist(), **before}
    A, b, c = unpack(fit.theta)
    c_out = c if fit.load else None
    logged_mag = correct(y, theta_on, u_on)
    w = magnitude_warning(name, float(np.mean(np.linalg.norm(logged_mag, axis=1))), total,
                          sph.radius, bool(cal))
    if w:
        warns.append(w)
    if after["heading_error_max_deg"] > 5.0:
        warns.append(f"compass {name}: heading error up to {after['heading_error_max_deg']:.1f} "
                     "deg after the correction: interference the model does not hold")
    held = [n for n in fit.names() if n in fit.held]
    if held:
        warns.append(f"compass {name}: " + ", ".join(held) + " not identifiable from this "
                     "flight (held at nominal)")
    loose = [n for n in fit.names() if not fit.identifiable[n] and n not in fit.held]
    if loose:
        warns.append(f"compass {name}: " + ", ".join(loose) + " not determined by this flight "
                     "(1-sigma over the segments above 0.1 of the range), the estimate is used")
    n_logged = int(np.count_nonzero(~inside))
    attitude_note = ("the reconstructed attitude at every sample" if n_logged == 0 else
                     f"the reconstructed attitude; {n_logged} of {t.size} samples outside the "
                     "fitted segments use the logged attitude")
    if n_logged and sc is inside:
        attitude_note += (f"; the field and heading scores use the {int(np.count_nonzero(inside))} "
                          "reconstructed samples")
    if n_logged > LOGGED_ATTITUDE_SHARE * t.size:
        warns.append(f"compass {name}: {attitude_note}")
    block = {
        "instance": int(stream.instance), "source": stream.source,
        "logged_units": stream.notes.get("logged_units"),
        "samples": {**scr.as_json(), "fitted": int(t.size), "thinned_by": step,
                    "reader": {k: stream.notes.get(k) for k in ("not_finite", "not_sent",
                                                                "saturated", "spikes")
                               if stream.notes.get(k) is not None}},
        "load": {"kind": fit.load, "source": load_source,
                 "unit": {"throttle": "1", "current": "A"}.get(fit.load or "", None)},
        "attitude": {"source": attitude_note, "reconstructed_samples": int(np.count_nonzero(inside)),
                     "logged_samples": n_logged, "segments": fit.segments,
                     "error_deg": np.degrees(fit.attitude_sigma_rad).tolist(),
                     "error_level": list(fit.attitude_level[:2]),
                     "walk_deg_per_30s": fit.attitude_level[2]},
        "reference_field": {**ref.as_json(), "estimated_inclination_deg": inc,
                            "estimated_declination_deg": dec,
                            "wmm_inclination_deg": ref0.inclination_deg},
        "noise_mgauss": fit.noise_mgauss,
        "parameters": _param_block(fit),
        "before": before, "after": after,
        "baselines": baselines,
        "ardupilot": to_ardupilot(A, b, c_out, int(stream.instance), fit.load),
        "px4": to_px4(A, b, c_out, int(stream.instance), fit.load),
        "logged": cal,
    }
    order = np.argsort(t)
    trace = CompassTrace(int(stream.instance), stream.source, t[order],
                         np.degrees(euler[order, 2]), y[order], logged_mag[order],
                         correct(y, fit.theta, u)[order],
                         _heading_error(logged_mag, euler, ref)[order],
                         _heading_error(correct(y, fit.theta, u), euler, ref)[order], total,
                         "the reconstructed attitude")
    return block, trace, warns


def _heading_error(cor: np.ndarray, euler: np.ndarray, ref: ReferenceField) -> np.ndarray:
    return np.degrees(wrap_pi(np.radians(heading_deg(cor, euler, ref.declination_deg))
                              - euler[:, 2]))


def calibrate_compasses(log: FlightLog, prep, problem, x: np.ndarray, assessment=None
                        ) -> tuple[list[dict[str, Any]], list[CompassTrace], list[str]]:
    """Calibrate every compass of ``log`` against the reconstruction ``problem`` at ``x``;
    ``assessment`` (:class:`fprlog.calibrate.identify.Assessment`) gives the gyro
    calibration's 1-sigma that the reconstruction's attitude carries (a held gyro
    parameter: its instrument range over sqrt 3, the project's consider rule).

    Returns
    -------
    (list of dict, list of CompassTrace, list of str)
        The ``magnetometer`` blocks (:func:`compass_block`), the traces, and warnings.
        No compass: three empty lists, and one log line says so.
    """
    from fprlog.calibrate.reconstruction import segment_pairs

    if not log.mag:
        _logger.info(NO_COMPASS_LOG)
        return [], [], []
    lat, lon, height = prep.ref
    when = log.meta.get("start_wall_time")
    if when is None and log.gps and "wall_time" in log.gps[0]:
        when = float(np.asarray(log.gps[0]["wall_time"])[0])
    ref = wmm_field(lat, lon, height, when)
    pairs = segment_pairs(problem, x)
    gsig = _gyro_sigma(problem, assessment)
    blocks, traces, warns = [], [], []
    for k, s in enumerate(log.mag):
        try:
            b, tr, w = _one(s, k, log, prep, pairs, ref, gsig)
        except Exception as exc:  # noqa: BLE001 - a compass must not stop the calibration
            _logger.warning("compass %d (%s) not calibrated: %s", k, s.source, exc)
            warns.append(f"compass {k} ({s.source}) not calibrated: {exc}")
            continue
        blocks.append(b)
        traces.append(tr)
        warns += w
    return blocks, traces, warns


def compass_traces(result: Mapping[str, Any], log: FlightLog, prep) -> list[CompassTrace]:
    """The traces of a saved result's ``magnetometer`` blocks: its parameters applied to the
    log's compass samples again, against the logged attitude (the JSON keeps no
    reconstruction, and one-segment refits with the sensor parameters held give a heading
    a few times worse than the autopilot's: 2.5 against 1.2 deg RMS of heading error on the
    shared JSBSim multirotor)."""
    out = []
    for blk in result.get("magnetometer") or []:
        inst = int(blk.get("instance", 0))
        s = next((m for m in log.mag if m.instance == inst and m.source == blk.get("source")),
                 None)
        if s is None:
            continue
        names = list(blk["parameters"])
        theta = pack(np.eye(3), np.zeros(3))
        for i, n in enumerate(MAG_PARAMS):
            if n in names:
                theta[i] = float(blk["parameters"][n]["value"])
        t = np.asarray(s.time, float)
        step = max(1, int(math.ceil(t.size / MAX_SAMPLES)))
        t = t[::step]
        y = np.column_stack([s[c] for c in ("mag_x", "mag_y", "mag_z")]).astype(float)[::step]
        euler = _logged_attitude(prep, t)
        ok = np.all(np.isfinite(euler), axis=1)
        t, y, euler = t[ok], y[ok], euler[ok]
        cal = dict(s.notes.get("calibration_in_effect") or {})
        u, kind, _ = _load(log, t, cal)
        u = u if blk.get("load", {}).get("kind") == kind else None
        ref_j = blk["reference_field"]
        ned = np.array([ref_j["north_mgauss"], ref_j["east_mgauss"], ref_j["down_mgauss"]])
        ref = ReferenceField(ned, ref_j["model"], ref_j["date"], ref_j["date_source"],
                             ref_j["lat_deg"], ref_j["lon_deg"], ref_j["height_m"])
        on = np.asarray((blk.get("baselines", {}).get("onboard") or {}).get(
            "theta", pack(np.eye(3), np.zeros(3))), float)
        logged = correct(y, on, u if np.any(on[9:]) else None)
        cor = correct(y, theta, u)
        out.append(CompassTrace(inst, s.source, t, np.degrees(euler[:, 2]), y, logged, cor,
                                _heading_error(logged, euler, ref),
                                _heading_error(cor, euler, ref), ref.total_mgauss,
                                "the logged attitude"))
    return out
