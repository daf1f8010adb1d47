"""The source study's performance indices I1, I1,%, I2, I3, I4 and I4,% (sec. 3.3).

Given the estimates of R realizations of one algorithm on one scenario:

* **I1** (eq. 3.14's neighbourhood): split the valid box ``truth +- range`` into
  ``20^n`` cells (5 % per axis); I1 is the mean of the estimates in the most
  populated cell (the mode). Estimates outside the box count in the edge cell.
* **I1,%**: ``|I1 - truth| / (2 range) * 100`` per parameter. Eq. 3.14 puts 100 %
  at ``truth +- range``, but the study's tables divide by the full width
  ``2 range`` (a gyro bias of 0.16552 deg/s with range 0.6 is printed as
  13.793 %, table 6.1), and its own 2-D example gives ``[13; 7.83]`` for
  ``I1 = [0.13; 0.0783]`` in the box ``[0, 1]^2``. fprlog reproduces the tables.
* **I2**: the smallest infinity-norm distance of any realization from the truth,
  in the same percentages. The study printed it on a 5 % grid of hypercube
  "frontiers" and 0 % when no estimate lay inside the box (sec. 6.1.3, tables
  6.31-6.34); :func:`i2_study_grid` gives that reading.
* **I3**: mean model simulations per realization; for population methods also per
  individual (the study's rule for the genetic algorithms).
* **I4**: Euclidean distance of I1 from truth in parameter units; **I4,%** the
  same in the percentages (the study's main index).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["StudyIndices", "mode_estimate", "percent_error", "i2_percent", "i2_study_grid",
           "study_indices"]

#: cells per axis of the I1 grid (5 % resolution)
CELLS = 20


def _box(lower, upper) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    if lo.shape != hi.shape or np.any(hi <= lo):
        raise ValueError("lower and upper must have the same shape and upper > lower")
    return lo, hi


def mode_estimate(estimates: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                  cells: int = CELLS) -> tuple[np.ndarray, int]:
    """I1: the mean of the estimates in the most populated of ``cells^n`` cells.

    Parameters
    ----------
    estimates : ndarray (R, n)
        One estimate per realization (parameter units).
    lower, upper : ndarray (n,)
        The valid box, truth -+ instrument range.
    cells : int
        Cells per axis (the study: 20).

    Returns
    -------
    I1 : ndarray (n,)
    count : int
        Estimates in that cell. Ties go to the lexicographically first cell.
    """
    est = np.atleast_2d(np.asarray(estimates, float))
    lo, hi = _box(lower, upper)
    idx = np.clip(np.floor((est - lo) / (hi - lo) * cells), 0, cells - 1).astype(np.int64)
    _, inverse, counts = np.unique(idx, axis=0, return_inverse=True, return_counts=True)
    best = int(np.argmax(counts))
    return est[inverse.reshape(-1) == best].mean(axis=0), int(counts[best])


def percent_error(estimate: np.ndarray, truth: np.ndarray, lower: np.ndarray,
                  upper: np.ndarray) -> np.ndarray:
    """``|estimate - truth| / (upper - lower) * 100`` per parameter (the tables' I1,%)."""
    lo, hi = _box(lower, upper)
    return 100.0 * np.abs(np.asarray(estimate, float) - np.asarray(truth, float)) / (hi - lo)


def i2_percent(estimates: np.ndarray, truth: np.ndarray, lower: np.ndarray,
               upper: np.ndarray) -> float:
    """I2: the least infinity-norm distance (%) of any realization from the truth."""
    pct = percent_error(np.atleast_2d(estimates), truth, lower, upper)
    return float(np.min(np.max(pct, axis=1)))


def i2_study_grid(i2: float, step: float = 5.0) -> float:
    """I2 as the study printed it: the 5 % frontier that contains the best estimate.

    The frontiers are hypercubes ``truth +- k step % of the width``; the study
    printed 0 % when even the best estimate lay outside the box (half-width
    50 % of the full width; sec. 6.1.3). Returns NaN for that case, which is
    clearer than the study's 0.
    """
    if not np.isfinite(i2) or i2 > 50.0 + 1e-9:
        return float("nan")
    return float(step * np.ceil(i2 / step - 1e-9))


@dataclass(frozen=True)
class StudyIndices:
    """The indices of one algorithm on one scenario.

    Attributes
    ----------
    I1 : ndarray (n,)
        Mode estimate, parameter units.
    I1_pct : ndarray (n,)
        Its error per parameter, % of the full width.
    I2 : float
        Best realization's infinity-norm error, %.
    I3 : float
        Mean simulations per realization.
    I3_per_individual : float or None
        Mean simulations per individual (population methods).
    I4 : float
        ``||I1 - truth||_2`` in parameter units.
    I4_pct : float
        ``||I1_pct||_2``, %.
    mode_count : int
        Realizations in I1's cell.
    realizations : int
    """

    I1: np.ndarray
    I1_pct: np.ndarray
    I2: float
    I3: float
    I3_per_individual: float | None
    I4: float
    I4_pct: float
    mode_count: int
    realizations: int

    def as_dict(self) -> dict:
        d = asdict(self)
        d["I1"] = self.I1.tolist()
        d["I1_pct"] = self.I1_pct.tolist()
        return d


def study_indices(estimates: np.ndarray, truth: np.ndarray, lower: np.ndarray,
                  upper: np.ndarray, nfev, nfev_per_individual=None,
                  cells: int = CELLS) -> StudyIndices:
    """All indices of sec. 3.3 from the realizations of one scenario.

    Parameters
    ----------
    estimates : ndarray (R, n)
    truth, lower, upper : ndarray (n,)
        True parameters and the valid box (truth -+ instrument range).
    nfev : sequence of int, length R
        Simulations of each realization.
    nfev_per_individual : sequence of float, optional
        Per individual, for population methods.
    cells : int
        Cells per axis for I1.
    """
    est = np.atleast_2d(np.asarray(estimates, float))
    truth = np.asarray(truth, float)
    i1, count = mode_estimate(est, lower, upper, cells)
    i1_pct = percent_error(i1, truth, lower, upper)
    per_ind = None
    if nfev_per_individual is not None:
        vals = [v for v in nfev_per_individual if v is not None]
        per_ind = float(np.mean(vals)) if vals else None
    return StudyIndices(I1=i1, I1_pct=i1_pct, I2=i2_percent(est, truth, lower, upper),
                        I3=float(np.mean(nfev)), I3_per_individual=per_ind,
                        I4=float(np.linalg.norm(i1 - truth)),
                        I4_pct=float(np.linalg.norm(i1_pct)), mode_count=count,
                        realizations=int(est.shape[0]))
