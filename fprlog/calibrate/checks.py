"""Can this log give a calibration at all: the checks whose failure is exit code 3.

Each raises :class:`~fprlog.errors.InsufficientDataError` or
:class:`~fprlog.errors.MissingStreamError` with one line saying what is missing and what
would fix it.
"""

from __future__ import annotations

from fprlog.errors import InsufficientDataError, MissingStreamError
from fprlog.flightlog import FlightLog
from fprlog.prepare import PreparedFlight, prepare

__all__ = ["check_imu_rate", "prepare_or_refuse", "check_duration", "IMU_RATE_TOLERANCE"]

#: an IMU passes the rate check when its median rate is at most this fraction below the
#: rate needed: time stamps rounded to the logger's tick and clock drift make a stream
#: logged at exactly that rate measure a little under it (a 20 Hz one 19.9-19.99 Hz)
IMU_RATE_TOLERANCE = 0.05

def check_imu_rate(log: FlightLog, imu: int, min_rate_hz: float, *,
                   tolerance: float = IMU_RATE_TOLERANCE) -> None:
    """Raise InsufficientDataError when the IMU is logged too slowly to integrate.

    The IMU's median sample rate must be at least ``min_rate_hz * (1 - tolerance)``
    (Hz): a stream logged at the nominal ``min_rate_hz`` passes although its time
    stamps make it measure a little under it (:data:`IMU_RATE_TOLERANCE`).
    """
    if not log.imu:
        raise MissingStreamError("no IMU stream (gyro and accelerometer) in the log: "
                                 "log the raw IMU (ArduPilot IMU / RAW_IMU, PX4 sensor_combined)",
                                 log.path)
    if not 0 <= imu < len(log.imu):
        raise MissingStreamError(f"IMU instance {imu} not in the log (it has {len(log.imu)}: "
                                 f"0..{len(log.imu) - 1}); choose another with --imu", log.path)
    s = log.imu[imu]
    rate = s.median_rate_hz
    if rate < min_rate_hz * (1.0 - tolerance):
        hint = ("raise the telemetry rate of RAW_IMU (ArduPilot SRn_RAW_SENS) or use the "
                "autopilot's onboard log" if log.format == "tlog"
                else "log the IMU at a higher rate")
        raise InsufficientDataError(
            f"IMU {s.source or imu} is logged at {rate:.1f} Hz, too slow to integrate: "
            f"need >= {min_rate_hz:g} Hz ({hint})", log.path)


def prepare_or_refuse(log: FlightLog, imu: int) -> PreparedFlight:
    """:func:`fprlog.prepare.prepare`, its missing-GPS-fix error saying what would fix it."""
    try:
        return prepare(log, imu=imu)
    except MissingStreamError as exc:
        reason = exc.reason
        if "fix" in reason:
            reason += ": calibration needs GPS positions with a 3D fix in flight (fly with a " \
                      "GPS lock, or use a log that records the GPS)"
        raise MissingStreamError(reason, log.path) from exc


def check_duration(prep: PreparedFlight, min_s: float) -> None:
    """Raise InsufficientDataError when IMU and GPS overlap for less than ``min_s`` seconds."""
    lo = max(prep.t_imu[0], prep.t_gps[0])
    hi = min(prep.t_imu[-1], prep.t_gps[-1])
    span = max(hi - lo, 0.0)
    if span < min_s:
        raise InsufficientDataError(
            f"too short: IMU and GPS overlap for {span:.1f} s; need at least {min_s:g} s of "
            "flight (a few steady stretches of >= 10 s with turns and attitude changes)",
            prep.log.path)
