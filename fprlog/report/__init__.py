"""Reports of a calibration: JSON (schema ``fprlog.calibration/1``), terminal text, HTML with
plots, Markdown for CI, and the autopilot's parameter files.

One way through: a result -> display rows (``rows/``, a module per part of the report) in
display units (``units``) and figures (``plots``: matplotlib, inline data URIs) -> the
renderers ``text`` (the calibrate command's table), ``markdown`` and ``html`` (jinja2
templates in ``templates/``, environment in ``templating``), which only lay them out.
``json_report`` checks and writes the JSON; ``params_export`` writes the ArduPilot / PX4
calibration parameters. What they render is made in the calibrate layer: the JSON
dictionary (:mod:`fprlog.calibrate.summary`), the estimate vs UKF vs onboard warnings
(:mod:`fprlog.calibrate.compare`) and the time histories (:mod:`fprlog.calibrate.histories`).
"""
