"""The kinematic model and the output-error problem (see ``docs/model.md``).

Modules: :mod:`~fprlog.model.kernels` (numba simulation and residual kernels),
:mod:`~fprlog.model.channels` (output channels, noise estimates),
:mod:`~fprlog.model.parameters` (names, instrument ranges),
:mod:`~fprlog.model.segment` (the data of a time window),
:mod:`~fprlog.model.problem` (:class:`~fprlog.model.problem.OutputErrorProblem`),
:mod:`~fprlog.model.joint` (several segments as one problem, robust reweighting),
:mod:`~fprlog.model.uncertainty` (covariance, identifiability); fitting is the optimizer
plugins' (:func:`fprlog.optimizers.minimize`) and the identifiability rule the calibration's
(:func:`fprlog.calibrate.identify.identify`); segments from the
simulator are made by :mod:`fprlog.sim.simdata` (the model never imports the simulator).
Nothing is imported here, so that ``import fprlog.model.uncertainty`` does not load numba.
"""

__all__: list[str] = []
