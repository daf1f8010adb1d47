"""What every report shows, as display rows: a ``fprlog.calibration/1`` result (and its
histories) -> rows of text in display units (:mod:`fprlog.report.units`), numbers beside
them where a renderer aligns columns. The renderers (:mod:`fprlog.report.text`,
:mod:`fprlog.report.markdown`, :mod:`fprlog.report.html`) only lay these out; the figures
are :mod:`fprlog.report.plots`'.

One module per part of the report:

=================  ===================================================================
``summary``        the log, the key numbers (verdict), the method and its options, the
                   log's health, the library versions
``parameters``     the sensor parameters (estimate, 1-sigma, UKF, onboard, rest
                   windows), the not-identifiable notes, the nuisance parameters, the
                   fit RMSEs, the rest windows' lines, the split of the warnings
``air_data``       the airspeed sensor, its ratio parameter, the wind, the vanes
``gps_lever``      the GPS antenna's position relative to the IMU, configured and estimated
``segments``       the segments, their excitation, the outputs' captions
``imus``           every IMU instance side by side, their differences with sigmas
=================  ===================================================================

A new part (a sensor family, say the compass) is a new module here with its rows, a
figure function in :mod:`fprlog.report.plots` and a block in each renderer's layout.
"""
