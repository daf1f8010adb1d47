"""fprlog: in-flight IMU calibration from autopilot logs.

Output-error flight path reconstruction: a kinematic rigid-body model driven by
the measured gyro and accelerometer signals, corrected by unknown per-axis gains
and biases (measured = gain * true + bias), is fitted to the logged GPS, attitude
and airspeed.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
