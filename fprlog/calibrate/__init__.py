"""``fprlog calibrate``: from a log file to a calibration, in the order it happens.

==============  ===================================================================
module          what happens there
==============  ===================================================================
``options``     what the user asked (:class:`CalibrationOptions`, ``--params``,
                ``--outputs``)
``checks``      can this log give a calibration at all (the exit-3 reasons)
``problem``     the IMU at the model's rate, the outputs, the joint problem over the
                chosen segments
``identify``    the one identifiability rule and the uncertainty it decides on
``imus``        every further IMU instance against the same flight, the differences
                between the IMUs with their correlated sigma
``references``  the rest windows (and their update of the estimate), the UKF baseline
``result``      :class:`Calibration`, everything a calibration produced
``pipeline``    :func:`calibrate`: read -> prepare -> segments -> fit ->
                identifiability -> imus -> rest -> ukf -> onboard -> report
==============  ===================================================================

Stages (each timed; the times go into the report's ``timing``):

1. **read** the log (:func:`fprlog.io.read_log`) and check that it can give a
   calibration at all: an IMU fast enough to integrate (>= ``min_imu_rate_hz``),
   a GPS 3D fix, enough time with both;
2. **prepare** it (:func:`fprlog.prepare.prepare`), find faults
   (:mod:`fprlog.faults`), block-average the IMU down to at most ``max_imu_rate_hz``
   (the model is integrated on the IMU clock);
3. **segments**: airborne pieces short enough for open-loop integration, scored
   and chosen (:func:`fprlog.segments.find_segments`);
4. **fit**: one :class:`fprlog.model.joint.JointProblem` over the used segments (sensor
   parameters, GPS time offset and wind common to all; initial states and the
   attitude estimate's roll / pitch / yaw offsets per segment), fitted by the chosen
   optimizer with Huber reweighting (:func:`fprlog.model.joint.robust_fit`);
5. **identifiability**: the sensor parameters the flight cannot determine are held
   at nominal and the fit repeated (:func:`fprlog.calibrate.identify.identify`); the
   1-sigma of the rest
   combines the coloured output errors, the IMU's own noise and the held
   parameters' ranges (:func:`uncertainty`);
   **imus** (``all_imus``): every further IMU instance fitted over the same segments by
   the same estimator (:func:`fprlog.calibrate.imus.calibrate_imus`);
6. **rest**: the rest windows' gyro-bias reading (:func:`fprlog.rest.rest_reference`)
   and, by default, its update of the estimate (:func:`fprlog.calibrate.references.use_rest`);
7. **ukf**: the filter baseline (:func:`fprlog.ukf.run_ukf`) on the best segments
   (at most ``ukf_max_s`` seconds of them);
8. **onboard**: the autopilot's own bias estimates over the used segments
   (:func:`fprlog.onboard.onboard_summary`);
9. **report**: the ``fprlog.calibration/1`` dictionary
   (:func:`fprlog.calibrate.summary.build_report`).

Logs that cannot be calibrated raise :class:`~fprlog.errors.InsufficientDataError`
or :class:`~fprlog.errors.MissingStreamError` (exit code 3) with one line saying
what is missing and what would fix it.
"""

from fprlog.calibrate.checks import IMU_RATE_TOLERANCE, check_duration, check_imu_rate
from fprlog.calibrate.identify import (EFFECTIVE_NOTE, REL_SIGMA_MAX, Assessment, screen,
                                       uncertainty)
from fprlog.calibrate.options import (OUTPUTS, PARAM_PRESETS, STAGES, CalibrationOptions,
                                      parse_outputs, parse_params)
from fprlog.calibrate.pipeline import calibrate, calibrate_log
from fprlog.calibrate.problem import build_problem, decimate_imu
from fprlog.calibrate.result import Calibration

__all__ = ["CalibrationOptions", "Calibration", "calibrate", "calibrate_log", "parse_params",
           "parse_outputs", "PARAM_PRESETS", "OUTPUTS", "STAGES", "REL_SIGMA_MAX",
           "EFFECTIVE_NOTE", "IMU_RATE_TOLERANCE", "Assessment", "screen",
           "uncertainty", "build_problem", "decimate_imu", "check_imu_rate", "check_duration"]
