"""Reports of a calibration: JSON (schema ``fprlog.calibration/1``), terminal text, HTML with
plots, Markdown for CI, and the autopilot's parameter files.

Modules: ``json_report`` and ``text`` (the calibrate command's outputs), ``plots``
(matplotlib figures as inline data URIs), ``html`` and ``markdown`` (the post-flight
reports, jinja2 templates in ``templates/``), ``params_export`` (ArduPilot / PX4
calibration parameters). What they render is made in the calibrate layer: the JSON
dictionary (:mod:`fprlog.calibrate.summary`), the estimate vs UKF vs onboard warnings
(:mod:`fprlog.calibrate.compare`) and the time histories (:mod:`fprlog.calibrate.histories`).
"""
