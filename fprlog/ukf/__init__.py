"""The UKF baseline: filterpy's Unscented Kalman Filter and RTS smoother on the FPR problem.

A second, independent estimator beside the output-error fit (the filter
approach of Teixeira et al., "Flight path reconstruction using the unscented
Kalman filter", 2005): navigation states augmented with the IMU parameters as
random walks, the IMU driving a strapdown process model, GPS / attitude /
airspeed as measurements at their own rates, the Rauch-Tung-Striebel smoother
for the parameter estimates, and normalised-innovation statistics as a
consistency check. See ``docs/ukf.md``.

Modules: :mod:`.engine` (filterpy UKF with vectorised sigma points),
:mod:`.strapdown` (state layout, IMU pre-integration, process model),
:mod:`.noise` (noise levels from the data), :mod:`.measurements`,
:mod:`.consistency` (NIS) and :mod:`.run` (:func:`run_ukf`).
"""

from .consistency import NisStats
from .engine import BatchUKF
from .run import DEFAULT_PARAMS, UkfOptions, UkfResult, run_ukf

__all__ = ["run_ukf", "UkfOptions", "UkfResult", "NisStats", "BatchUKF", "DEFAULT_PARAMS"]
