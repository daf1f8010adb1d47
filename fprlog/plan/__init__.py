"""Calibration flight planning: ``fprlog plan`` (docs/plan.md).

The modules, bottom to top: :mod:`~fprlog.plan.library` (the manoeuvre blocks a mission can
fly and the engine schedule each stands for), :mod:`~fprlog.plan.mission` (blocks <-> mission
items, the QGC WPL 110 ``.waypoints`` and QGroundControl ``.plan`` files),
:mod:`~fprlog.plan.predict` (the predicted 1-sigma of a flight: the one place the bound is
computed), :mod:`~fprlog.plan.design` (the greedy choice of blocks) and
:mod:`~fprlog.plan.advice` (the precomputed table ``calibrate`` names a block from). The
package imports nothing here, so that :mod:`~fprlog.plan.advice` stays light.
"""
