"""The calibration pipeline, top to bottom in the order it runs: read -> prepare -> segments
-> noise -> fit -> identifiability -> imus -> rest -> ukf -> onboard -> compass -> report
(:data:`STAGES`)."""

from __future__ import annotations

import dataclasses
import logging
import subprocess
import time
from contextlib import contextmanager
from typing import Any, Callable, Iterator

import numpy as np

from fprlog.calibrate.checks import check_duration, check_imu_rate, prepare_or_refuse
from fprlog.calibrate.efficient import efficient_estimate
from fprlog.calibrate.identify import assess_nuisance, identify
from fprlog.calibrate.options import CalibrationOptions
from fprlog.calibrate.problem import (air_data_calibration, build_problem, decimate_imu,
                                     method_options, used_outputs)
from fprlog.calibrate.references import run_ukf_baseline, use_rest
from fprlog.calibrate.result import Calibration
from fprlog.faults import (detect_faults, drop_faulty_gps, excluded_spans, has_yaw_reset,
                           realign_attitude, yaw_offset_warnings)
from fprlog.flightlog import FlightLog
from fprlog.model.joint import robust_fit
from fprlog.rest import rest_reference
from fprlog.threads import single_blas_thread

__all__ = ["calibrate", "calibrate_log", "StageClock", "ProgressCallback"]

_logger = logging.getLogger(__name__)

ProgressCallback = Callable[[str], Any]


class StageClock:
    """Stage timer that also reports each stage to an optional progress callback."""

    def __init__(self, progress: ProgressCallback | None) -> None:
        self.timing: dict[str, float] = {}
        self.progress = progress

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        if self.progress is not None:
            self.progress(name)
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.timing[name] = round(time.perf_counter() - t0, 4)
            _logger.info("stage %s: %.2f s", name, self.timing[name])

    def note(self, text: str) -> None:
        """How far along the running stage is, to a progress object with ``detail``."""
        detail = getattr(self.progress, "detail", None)
        if detail is not None:
            detail(text)


def calibrate_log(log: FlightLog, options: CalibrationOptions | None = None, *,
                  progress: ProgressCallback | None = None,
                  clock: StageClock | None = None,
                  kernel_job: list[subprocess.Popen] | None = None) -> Calibration:
    """Calibrate from an already read FlightLog (see :func:`calibrate`); ``kernel_job``,
    children compiling the kernels (:func:`fprlog.jit.compile_elsewhere`), are waited for
    where each kernel is first needed."""
    from fprlog.optimizers import DEFAULT_METHOD
    from fprlog.calibrate.summary import build_report
    from fprlog.segments import find_segments, require_usable

    o = options or CalibrationOptions()
    clock = clock or StageClock(progress)
    method = o.method or DEFAULT_METHOD
    params = tuple(o.params)
    warnings: list[str] = []
    check_imu_rate(log, o.imu, o.min_imu_rate_hz)
    with clock.stage("prepare"):
        prep = prepare_or_refuse(log, o.imu)
        faults = detect_faults(prep) if o.detect_faults else []
        warnings += [f.message for f in faults]
        unaligned = drop_faulty_gps(prep, faults)
        prep = realign_attitude(unaligned, faults)
        check_duration(prep, o.min_flight_s)
        prep, factor = decimate_imu(prep, o.max_imu_rate_hz)
        if factor > 1:
            _logger.info("IMU block-averaged by %d to %.1f Hz", factor,
                         1.0 / float(np.median(np.diff(prep.t_imu))))
        outputs = used_outputs(prep, o.outputs)
    with clock.stage("segments"):
        segs = find_segments(prep, segments=o.segments, length=o.segment_length,
                             min_length=min(o.min_segment_length, o.segment_length),
                             params=params, outputs=outputs,
                             max_segments=o.max_segments if o.segments == "auto" else None,
                             exclude=excluded_spans(faults))
        used = require_usable(segs, log.path)
        windows = [(s.t_start, s.t_end) for s in used]
        capped = [s for s in segs if not s.used and "max_segments" in (s.reason or "")]
        if capped:
            warnings.append(f"{len(capped)} usable segment(s) dropped by max_segments="
                            f"{o.max_segments} ({sum(s.duration for s in capped):.0f} s of "
                            f"flight): the estimate uses {len(used)}")
    imu_noise = None
    with clock.stage("noise"):
        if o.rest:
            from fprlog.imu_noise import measure_imu_noise

            imu_noise = measure_imu_noise(log, o.imu, options=o.rest_options)
    with clock.stage("fit"):
        from fprlog.model.kernels import compile_sweep

        compile_sweep(kernel_job)
        problem = build_problem(prep, windows, params, outputs, o.gps_time_offset,
                                yaw_reset=has_yaw_reset(faults),
                                earth_rotation=o.earth_rotation)
        mopts = method_options(method, o.method_options)
        fit = robust_fit(problem, problem.x_nominal, method=method, rng=o.seed, options=mopts,
                         rounds=o.robust_rounds, callback=lambda k: clock.note(
                             f"{len(windows)} segment(s), robust round {k + 1} of at most "
                             f"{o.robust_rounds + 1}"))
        x = fit.x
        if yaw_offset_warnings(problem, x, faults):
            # the heading kept from the last yaw realignment is off: try the one before
            alt = dataclasses.replace(prep, euler=realign_attitude(unaligned, faults,
                                                                   "first").euler)
            alt_problem = build_problem(alt, windows, params, outputs, o.gps_time_offset,
                                        yaw_reset=True, earth_rotation=o.earth_rotation)
            alt_fit = robust_fit(alt_problem, alt_problem.x_nominal, method=method, rng=o.seed,
                                 options=mopts, rounds=o.robust_rounds)
            if not yaw_offset_warnings(alt_problem, alt_fit.x, faults):
                warnings.append("fault: the logged heading before the first yaw reset fits "
                                "the GPS, the one after it does not: realigned to it")
                prep, problem, fit, x = alt, alt_problem, alt_fit, alt_fit.x
    with clock.stage("identifiability"):
        air = air_data_calibration(problem.common)
        held_air = tuple(n for n in air if n == "out.pitot_airspeed.bias")
        # the GPS lever arm obeys the sensor parameters' rule: held at the configured value
        lever = tuple(n for n in problem.common if n.startswith("gps_lever_"))
        problem, x, a = identify(problem, x, fit, params + held_air + lever, prep, method,
                                 mopts, o, log.path, imu_noise=imu_noise)
        assess_nuisance(problem, x, a, [n for n in air if n not in held_air])
        free = [n for n in params if a.identifiable[n]]
        from fprlog.model.whitening import compile_kernels as compile_whitening

        compile_whitening(kernel_job)
        x, a = efficient_estimate(problem, x, a, prep, method, mopts, o)
        warnings += yaw_offset_warnings(problem, x, faults)
    with clock.stage("imus"):
        from fprlog.calibrate.imus import calibrate_imus

        imus, imu_warnings = (calibrate_imus(log, prep, windows, (problem, x, a), params,
                                             outputs, method, mopts, o,
                                             yaw_reset=has_yaw_reset(faults))
                              if o.all_imus else ([], []))
        warnings += imu_warnings
    rest, fusion = None, None
    with clock.stage("rest"):
        flight = (min(w[0] for w in windows), max(w[1] for w in windows))
        if o.rest:
            rest = rest_reference(log, o.imu, flight=flight, options=o.rest_options)
        if rest is not None and o.rest_fit:
            problem, x, a, fusion = use_rest(problem, x, a, rest, flight, fit, prep, method,
                                              mopts, o)
        elif o.bias_drift:
            warnings.append("--bias-drift: " + ("no rest window found" if rest is None else
                                                "needs --rest-fit") + ", no drift estimated")
    ukf_res = None
    with clock.stage("ukf"):
        if o.ukf:
            ukf_res = run_ukf_baseline(prep, used, free, o.ukf_max_s, warnings, clock.note,
                               earth_rotation=o.earth_rotation)
    with clock.stage("onboard"):
        from fprlog.onboard import onboard_summary

        onboard = onboard_summary(log, windows, o.imu)
    with clock.stage("compass"):
        from fprlog.calibrate.compass import calibrate_compasses
        from fprlog.magnetometer.fit import compile_kalman

        if log.mag:
            compile_kalman(kernel_job)

        compass, compass_traces, compass_warnings = calibrate_compasses(log, prep, problem, x,
                                                                        a)
        warnings += compass_warnings
    with clock.stage("report"):
        report = build_report(log=log, prepared=prep, segments=segs, problem=problem, x=x,
                              fit=fit, assessment=a, params=params,
                              method=method, method_options=mopts, ukf=ukf_res,
                              onboard=onboard, warnings=warnings, timing=clock.timing,
                              options=o, outputs=outputs, imu_decimation=factor,
                              rest=rest, fusion=fusion, compass=compass,
                              imu_noise=imu_noise, imus=imus)
    return Calibration(report, log, prep, segs, problem, x, fit, a, ukf_res, clock.timing,
                       rest, fusion, compass_traces, imus)


def calibrate(path: str, options: CalibrationOptions | None = None, *,
              progress: ProgressCallback | None = None) -> Calibration:
    """Read a log and calibrate its IMU.

    Parameters
    ----------
    path : str
        The log file (tlog, DataFlash .bin/.log, ULog, CSV).
    options : CalibrationOptions, optional
    progress : callable, optional
        Called with each stage name (:data:`STAGES`) as it starts.

    Returns
    -------
    Calibration
        ``report`` is the ``fprlog.calibration/1`` dictionary.

    Raises
    ------
    LogFormatError
        The file cannot be read (exit code 2).
    MissingStreamError, InsufficientDataError
        The log cannot give a calibration; the message says why and what would fix it
        (exit code 3).
    """
    from fprlog.io import read_log
    from fprlog.jit import compile_elsewhere
    from fprlog.magnetometer.fit import kalman_is_cached
    from fprlog.model.kernels import sweep_is_cached
    from fprlog.model.whitening import kernels_are_cached as whitening_is_cached

    clock = StageClock(progress)
    # a first run compiles the kernels on the other core while the log is read and fitted
    job = compile_elsewhere([call for call, cached in (
        ("fprlog.model.kernels:compile_sweep", sweep_is_cached()),
        ("fprlog.magnetometer.fit:compile_kalman", kalman_is_cached()),
        ("fprlog.model.whitening:compile_kernels", whitening_is_cached())) if not cached])
    try:
        with clock.stage("read"):
            log = read_log(path)
        return calibrate_log(log, options, clock=clock, kernel_job=job)
    finally:
        for j in job:
            if j.poll() is None:
                j.kill()
                j.wait()


#: the least-squares steps are small dense problems, and a multithreaded BLAS competing
#: with numba's threads is several times slower
calibrate_log = single_blas_thread()(calibrate_log)
