"""Filter consistency: normalised innovation squared (NIS) statistics per measurement kind.

For an update with innovation y (m components) and predicted innovation
covariance S, NIS = y' S^-1 y, which for a consistent filter is chi-square
distributed with m degrees of freedom (Bar-Shalom, Li and Kirubarajan,
*Estimation with Applications to Tracking and Navigation*, 2001, sec. 5.4).
fprlog reports per kind:

* ``mean_square``: mean of NIS / m, the mean square of the whitened innovation
  components; 1 for a consistent filter, well above 1 when the noise levels are
  too optimistic (or the model is wrong), well below 1 when too pessimistic;
* ``frac_in_95``: the fraction of updates whose NIS is below the chi-square 95 %
  point for its m (0.95 expected);
* ``n``, ``rejected`` (updates gated out as outliers) and ``dof`` (median m).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.stats import chi2

__all__ = ["NisStats", "NisRecorder"]


@dataclass
class NisStats:
    """NIS summary of one measurement kind (see the module docstring)."""

    kind: str
    n: int
    dof: int
    mean_square: float
    frac_in_95: float
    rejected: int = 0

    @property
    def consistent(self) -> bool:
        """Mean square within [0.5, 2], the band fprlog calls consistent."""
        return 0.5 <= self.mean_square <= 2.0

    def as_dict(self) -> dict:
        return {"n": self.n, "dof": self.dof, "mean_square": self.mean_square,
                "frac_in_95": self.frac_in_95, "rejected": self.rejected,
                "consistent": self.consistent}


@dataclass
class NisRecorder:
    """Collects NIS values during a filter run."""

    values: dict[str, list[tuple[float, int, float]]] = field(default_factory=dict)
    rejected: dict[str, int] = field(default_factory=dict)

    def add(self, kind: str, t: float, y: np.ndarray, S: np.ndarray) -> float:
        """Record one innovation; return its NIS."""
        nis = float(y @ np.linalg.solve(S, y))
        self.values.setdefault(kind, []).append((t, y.size, nis))
        return nis

    def reject(self, kind: str) -> None:
        self.rejected[kind] = self.rejected.get(kind, 0) + 1

    def series(self, kind: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Times (s), degrees of freedom and NIS of one kind's accepted updates."""
        rows = self.values.get(kind, [])
        if not rows:
            return np.zeros(0), np.zeros(0, int), np.zeros(0)
        t, m, v = zip(*rows)
        return np.array(t), np.array(m, int), np.array(v)

    def stats(self) -> dict[str, NisStats]:
        """Summary per kind."""
        out = {}
        for kind in sorted(set(self.values) | set(self.rejected)):
            _, m, v = self.series(kind)
            if v.size:
                ms = float(np.mean(v / m))
                frac = float(np.mean(v <= chi2.ppf(0.95, m)))
                dof = int(np.median(m))
            else:
                ms, frac, dof = float("nan"), float("nan"), 0
            out[kind] = NisStats(kind, int(v.size), dof, ms, frac, self.rejected.get(kind, 0))
        return out
