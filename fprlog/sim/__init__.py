"""Synthetic flights with known truth, and writers of real log files for them.

* :mod:`fprlog.sim.trajectory` -- :class:`Trajectory`, :class:`Profile` (kinematically exact
  true motion); :mod:`fprlog.sim.profiles` -- :func:`make_profile` (m1, m2, m3, plane, copter,
  copter_cal);
* :mod:`fprlog.sim.sensors` -- :class:`SensorErrors`, :func:`apply_errors` (measured =
  gain * true + bias), IMU noise and bias drift;
* :mod:`fprlog.sim.aiding` -- GPS, attitude-estimate and air-data noise models;
* :mod:`fprlog.sim.airdata` -- the air-data sensors with hidden errors: a pitot logging the
  indicated airspeed (scale and zero offset), flow-angle vanes (bias and scale, when asked),
  a barometer;
* :mod:`fprlog.sim.flight` -- :func:`simulate_flight` -> :class:`SimulatedFlight`
  (an in-memory FlightLog and its truth);
* :mod:`fprlog.sim.writers` -- :func:`write_log`: tlog, DataFlash .bin, PX4 ULog .ulg, the
  study's CSV, each with ``<name>.truth.json`` (:mod:`fprlog.sim.writers.formats`: which
  format holds which sensor);
* :mod:`fprlog.sim.samples` -- regenerates ``sample_logs/``;
* :mod:`fprlog.sim.jsbsim_engine` -- :func:`~fprlog.sim.jsbsim_engine.simulate_jsbsim_flight`:
  the independent engine, JSBSim 6-DoF physics on a rotating WGS-84 Earth flown by the PID
  autopilot and seeded manoeuvre schedules of :mod:`fprlog.sim.autopilot` (optional
  dependency ``jsbsim``, imported lazily; not imported here).

The own simulator is flat-earth with constant gravity (the source study's model).
"""

from fprlog.sim.flight import SimulatedFlight, simulate_flight
from fprlog.sim.sensors import ImuNoise, SensorErrors, apply_errors
from fprlog.sim.profiles import PROFILE_NAMES, make_profile
from fprlog.sim.trajectory import Profile, Trajectory

__all__ = ["Trajectory", "Profile", "make_profile", "PROFILE_NAMES", "SensorErrors", "ImuNoise",
           "apply_errors", "SimulatedFlight", "simulate_flight"]
