"""The compass: its reference field, its calibration from the flight, and plain baselines.

* :mod:`~fprlog.magnetometer.reference`: the World Magnetic Model field at the flight's
  place and date (``pygeomag``), or the field estimated from the flight where the local
  field is not the model's.
* :mod:`~fprlog.magnetometer.samples`: dropouts, saturation and spikes kept out of the fit.
* :mod:`~fprlog.magnetometer.fit`: the attitude-aided linear least-squares fit of
  ``measured = A C_bn m_n + b + c u`` (soft iron, hard iron, motor interference), its
  sigmas and identifiability, the heading error.
* :mod:`~fprlog.magnetometer.baselines`: the attitude-free sphere and (bounded) ellipsoid
  fits of the raw samples.
* :mod:`~fprlog.magnetometer.autopilot`: the ArduPilot and PX4 parameter forms of a
  correction, both ways.

Units: milligauss (1 mGauss = 0.1 microtesla = 100 nT) for every field, body FRD axes.
"""
