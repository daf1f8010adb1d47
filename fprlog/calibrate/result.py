"""The result of a calibration: :class:`Calibration`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fprlog.flightlog import FlightLog
from fprlog.model.joint import JointProblem, RobustFit
from fprlog.prepare import PreparedFlight
from fprlog.rest import RestReference
from fprlog.rest_fusion import RestFusion

__all__ = ["Calibration"]


@dataclass
class Calibration:
    """Everything a calibration produced; ``report`` is the JSON-ready result."""

    report: dict[str, Any]
    log: FlightLog
    prepared: PreparedFlight
    segments: list[Any]
    problem: JointProblem
    x: np.ndarray
    fit: RobustFit
    assessment: Any
    ukf: Any
    timing: dict[str, float]
    rest: RestReference | None = None
    fusion: RestFusion | None = None
