"""What the model is given: the IMU at the model's rate, the outputs the log has, the joint
problem over the chosen windows, and the optimizer's options."""

from __future__ import annotations

import dataclasses
from typing import Any, Sequence

import numpy as np

from fprlog.calibrate.gps_lever import configured_lever, lever_nominal
from fprlog.calibrate.options import OUTPUTS
from fprlog.errors import MissingStreamError
from fprlog.model.joint import JointProblem
from fprlog.model.parameters import GPS_LEVER_PARAMS
from fprlog.model.problem import ATTITUDE_ERROR
from fprlog.model.segment import (GPS_GROUP, VANE_CHANNELS, Segment, airspeed_channel,
                                  segment_from_prepared)
from fprlog.prepare import PreparedFlight

__all__ = ["decimate_imu", "used_outputs", "air_data_params", "air_data_calibration",
           "WIND_DRIFT_SPAN_S", "build_problem", "method_options"]

def decimate_imu(prep: PreparedFlight, max_rate_hz: float) -> tuple[PreparedFlight, int]:
    """Block-average the IMU by the smallest integer factor that brings it to <= max_rate_hz.

    Averaging ``k`` consecutive samples is the rate / specific-force average over
    the block (what a delta-angle / delta-velocity logger gives), stamped at the
    block's mean time. Returns the new flight and the factor (1: unchanged).
    """
    dt = float(np.median(np.diff(prep.t_imu)))
    k = int(np.ceil((1.0 / dt) / max_rate_hz - 1e-9)) if dt > 0 else 1
    if k <= 1:
        return prep, 1
    n = (prep.t_imu.size // k) * k

    def avg(a: np.ndarray) -> np.ndarray:
        return a[:n].reshape(n // k, k, *a.shape[1:]).mean(axis=1)

    t = avg(prep.t_imu)
    keep = np.concatenate([[True], np.diff(t) > 0])
    return dataclasses.replace(prep, t_imu=t[keep], gyro=avg(prep.gyro)[keep],
                               accel=avg(prep.accel)[keep]), k


def used_outputs(prep: PreparedFlight, outputs: str | Sequence[str]) -> tuple[str, ...]:
    """The outputs to fit: those the log has (``"auto"``) or those asked for, which it must have.

    Raises
    ------
    MissingStreamError
        An output asked for that the log does not have (exit code 3).
    """
    have = ["position"]
    if prep.vel_ned is not None:
        have.append("velocity")
    if prep.euler is not None:
        have.append("attitude")
    if prep.airspeed is not None and prep.vel_ned is not None:
        have.append("airspeed")
    if prep.t_vane is not None and prep.vel_ned is not None:
        have.append("flow_angles")
    if outputs == "auto":
        return tuple(have)
    missing = [o for o in outputs if o not in have]
    if missing:
        raise MissingStreamError(f"--outputs asks for {', '.join(missing)}, which the log "
                                 f"does not have (it has {', '.join(have)})", prep.log.path)
    return tuple(o for o in OUTPUTS if o in outputs)


#: flights whose used segments span at least this long (s) fit a drifting wind
WIND_DRIFT_SPAN_S = 600.0


def air_data_params(prep: PreparedFlight, outputs: Sequence[str],
                    span_s: float = 0.0) -> list[str]:
    """The air-data parameters fitted with ``outputs``: with airspeed, the horizontal wind
    ``wind_n``, ``wind_e`` (m/s; constant over a flight whose segments span less than
    :data:`WIND_DRIFT_SPAN_S`, ``span_s``, else at the middle of the span, with a linear
    drift ``wind_n_rate``, ``wind_e_rate`` (m/s^2), constant within each segment: over
    tens of minutes the wind changes by metres per second) and, for an airspeed sensor
    (indicated airspeed, the ``pitot_airspeed`` channel), its pressure scale
    ``out.pitot_airspeed.gain`` (1) and zero offset ``out.pitot_airspeed.bias``
    (m^2/s^2); with ``flow_angles``, each logged vane's ``out.alpha|beta.gain`` (1) and
    ``.bias`` (rad). A true airspeed (a simulator's, the study's CSV) keeps gain 1 and bias
    0: the wind is its only parameter."""
    out: list[str] = []
    if "airspeed" in outputs and prep.airspeed is not None:
        out += ["wind_n", "wind_e"]
        if span_s >= WIND_DRIFT_SPAN_S:
            out += ["wind_n_rate", "wind_e_rate"]
        if airspeed_channel(prep) == "pitot_airspeed":
            out += ["out.pitot_airspeed.gain", "out.pitot_airspeed.bias"]
    if "flow_angles" in outputs and prep.vane is not None:
        for k, ch in enumerate(VANE_CHANNELS):
            if np.count_nonzero(np.isfinite(prep.vane[:, k])) >= 2:
                out += [f"out.{ch}.gain", f"out.{ch}.bias"]
    return out


def air_data_calibration(names: Sequence[str]) -> list[str]:
    """The air-data sensor parameters among ``names``: gains and biases of the airspeed
    sensor and the vanes. The pipeline has the identifiability rule hold the pitot's zero
    offset like an IMU parameter (at 0, where the autopilot's start-up zeroing leaves it,
    its range then entering the pressure scale's sigma as a consider parameter: over a
    narrow speed range offset and scale trade one for one) and decide on the others without
    holding them (:func:`fprlog.calibrate.identify.assess_nuisance`): a pressure scale
    held at 1 while the sensor reads 8 % high would push that error into the wind, the
    trajectory and the IMU. The wind is a nuisance the fit needs wherever airspeed is
    fitted."""
    return [n for n in names if n.startswith("out.") and n.split(".")[1] in
            ("pitot_airspeed",) + VANE_CHANNELS]


def build_problem(prep: PreparedFlight, windows: Sequence[tuple[float, float]],
                  params: Sequence[str], outputs: Sequence[str],
                  gps_time_offset: float | None, *, yaw_reset: bool = False,
                  earth_rotation: bool = True) -> JointProblem:
    """The joint problem over ``windows``: common sensor parameters, per-segment states.

    Common: ``params``, ``gps_time_offset`` (unless given), the GPS antenna's lever arm
    ``gps_lever_x|y|z`` about the value the log configures
    (:func:`fprlog.calibrate.gps_lever.configured_lever`; the identifiability rule holds the
    axes the flight does not determine there) and the air-data parameters
    (:func:`air_data_params`: wind, airspeed-sensor and vane gains and biases). Per
    segment: the nine initial states and, with attitude, the roll, pitch and yaw offsets of the logged attitude
    (``out.roll.bias``, ``out.pitch.bias``, ``out.yaw.bias``): an EKF's attitude
    error is slowly varying (its heading error, from the magnetometer or from GPS
    course alignment, a degree or more), so a constant per segment absorbs it and
    leaves the attitude to inform the rotations, while the GPS velocity gives the
    heading. Without the yaw offsets the slow heading error of a JSBSim flight
    (1 deg, 30 s) left 1.3 m of north position misfit and 0.3 m/s of velocity
    misfit, three times the GPS noise. After a detected yaw reset (``yaw_reset``),
    which :func:`fprlog.faults.realign_attitude` has taken out of the logged yaw, the
    yaw offset is one for all segments instead (``out.yaw.bias`` common): the realigned
    heading is right only if the realignment was, and a common offset at its bound
    says when it was not (:func:`fprlog.faults.yaw_offset_warnings`).

    The per-segment offsets have a prior: zero mean and the 1-sigma of the slow
    attitude error the uncertainty model assumes
    (:data:`fprlog.model.problem.ATTITUDE_ERROR`: 0.2 deg roll and pitch, 1 deg yaw). A
    segment without turns or speed changes leaves its heading to the logged yaw alone,
    and an offset free of any prior then trades against the initial yaw without bound:
    on the 3-minute simulated plane flight three of six yaw offsets went to the 5.7 deg
    bound (16 deg with the bound widened) and the fit crept along that valley for tens
    of iterations.
    """
    segs = [_with_climb_rate(segment_from_prepared(
                prep, a, b, use_velocity="velocity" in outputs, use_attitude="attitude" in outputs,
                use_airspeed="airspeed" in outputs, use_vanes="flow_angles" in outputs,
                label=f"seg{k}",
                earth_rotation=earth_rotation))
            for k, (a, b) in enumerate(windows)]
    common = list(params)
    fixed: dict[str, float] = {}
    if gps_time_offset is None:
        common.append("gps_time_offset")
    else:
        fixed["gps_time_offset"] = float(gps_time_offset)
    common += list(GPS_LEVER_PARAMS)
    lever = lever_nominal(configured_lever(prep.log.params,
                                           "px4" if prep.log.format == "ulog" else "ardupilot",
                                           prep.imu_instance))
    span = max(b for _, b in windows) - min(a for a, _ in windows) if windows else 0.0
    common += air_data_params(prep, outputs, span)
    local = ["out.roll.bias", "out.pitch.bias"] if "attitude" in outputs else []
    if local and yaw_reset:
        common.append("out.yaw.bias")
    elif local:
        local.append("out.yaw.bias")
    priors = {n: ATTITUDE_ERROR[n.split(".")[1]] for n in local}
    return JointProblem(segs, common, local=local, fixed=fixed, priors=priors, nominal=lever)


def _with_climb_rate(seg: Segment, span_s: float = 5.0) -> Segment:
    """Nominal initial vertical velocity from the GPS height when the log has no vel_d.

    MAVLink's GPS_RAW_INT (a tlog) has no vertical velocity, and the nominal
    initial ``vel_d`` would be 0 m/s: the centre of its +-5 m/s bounds
    (:func:`fprlog.model.parameters.nuisance_spec`). A segment that starts in a
    climb faster than 5 m/s then has its true initial state out of bounds, and the
    fit makes up the difference with the accelerometer's z bias and gain (on the
    simulated 3-minute plane flight: a segment starting in a 6 deg climb at
    -5.4 m/s; z bias 0.10 m/s^2 and z gain 0.008 off, 3.3 sigmas). The slope at
    the segment start of a quadratic through the first ``span_s`` seconds of GPS
    height (at least 5 fixes) is within about 0.3 m/s of the truth for 0.5 m of
    white height noise at 5 Hz: well inside the bounds, and the fit does the rest.
    """
    gps = next((g for g in seg.groups if g.name == GPS_GROUP), None)
    if gps is None or "vel_d" in gps.values or "pos_d" not in gps.values:
        return seg
    d = np.asarray(gps.values["pos_d"], float)
    ok = np.isfinite(d)
    t, d = gps.time[ok] - seg.t[0], d[ok]
    if t.size < 5:
        return seg
    use = t <= max(span_s, t[4])
    state = seg.initial_state.copy()
    state[2] = float(np.polyfit(t[use], d[use], 2)[1])       # d(pos_d)/dt at the start
    return dataclasses.replace(seg, initial_state=state)


def method_options(method: str, user: dict[str, Any]) -> dict[str, Any]:
    """Looser stopping tolerances for the derivative methods (the estimate is noise-limited)."""
    from fprlog.optimizers import get

    opt = get(method)
    known = opt.options() if hasattr(opt, "options") else {}
    ours = {"ftol": 1e-7, "xtol": 1e-7, "max_iter": 40}
    return {**{k: v for k, v in ours.items() if k in known}, **user}
