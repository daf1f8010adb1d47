"""The faulty flights of tests/test_calibrate_faults.py and tests/test_calibrate_faults_imu.py,
built in one place (the tests and ``benchmarks/bench_test_flights.py``, which records their
errors, use the same flights).

The flight: a simulated 150 s plane flight, random errors in all twelve sensor parameters,
MEMS noise, 50 Hz IMU, GPS and attitude 5 Hz.
"""

from __future__ import annotations

import numpy as np

from fprlog.flightlog import FlightLog
from fprlog.sim import faults as inj
from fprlog.sim import simulate_flight
from fprlog.sim.flight import SimulatedFlight

#: the GPS-and-yaw case: a 12 deg EKF yaw realignment at this time (s after the first IMU sample)
RESET_T = 70.05
#: the IMU cases: a 4 s GPS dropout at 20 s, gyro_x flat-topped at 0.4 rad/s, the IMU frozen
#: from 130 s (s after the first IMU sample; rad/s)
DROP_T, DROP_S = 20.0, 4.0
CLIP = 0.4
DEATH_T = 130.0


def plane_150s() -> SimulatedFlight:
    """The clean flight (seed 31)."""
    return simulate_flight("plane", seed=31, noise="mems", errors="random", imu_rate=50.0,
                           gps_rate=5.0, att_rate=5.0, airspeed_rate=5.0, duration_s=150.0)


def boot(f: SimulatedFlight) -> float:
    """The first IMU sample's time (s), the origin of the fault times."""
    return float(f.log.imu[0].time[0])


def gps_and_yaw_faults(f: SimulatedFlight) -> FlightLog:
    """Two GPS glitches (37 m for 3 s at 40 s, 40 m for 0.2 s at 90.1 s) and a 12 deg yaw
    realignment at :data:`RESET_T`."""
    b = boot(f)
    bad = inj.gps_glitch(f.log, b + 40, 3.0, (35.0, 10.0, 0.0))
    bad = inj.gps_glitch(bad, b + 90.1, 0.2, (0.0, -40.0, 5.0))
    return inj.attitude_reset(bad, b + RESET_T, np.radians(12.0))


def wrong_reset(f: SimulatedFlight) -> FlightLog:
    """A 12 deg yaw reset that takes a right heading off (``realigns=False``)."""
    return inj.attitude_reset(f.log, boot(f) + RESET_T, np.radians(12.0), realigns=False)


def imu_faults(f: SimulatedFlight) -> dict[str, FlightLog]:
    """The IMU frozen from :data:`DEATH_T` and, on top: ``imu`` gyro_x clipped at
    :data:`CLIP`, ``gps`` a GPS dropout, ``all`` both."""
    b = boot(f)
    dead = inj.imu_death(f.log, b + DEATH_T, "frozen")
    logs = {"imu": inj.imu_clipping(dead, CLIP, ("gyro_x",)),
            "gps": inj.gps_dropout(dead, b + DROP_T, DROP_S)}
    logs["all"] = inj.gps_dropout(logs["imu"], b + DROP_T, DROP_S)
    return logs
