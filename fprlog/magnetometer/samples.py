"""Which compass samples the fit may use: dropouts, saturation and spikes kept out.

* **Dropouts**: a sample that is NaN or exactly zero on all three axes (a driver that
  lost the chip sends zeros), and the gaps between samples longer than five median
  intervals (counted, not removed: there is nothing to remove).
* **Saturation**: an axis sitting at its extreme value for several samples in a row (a
  chip at full scale reads its limit, often +-4.9 gauss or a power of two, while
  the other axes move), or any sample beyond :data:`SATURATION_MGAUSS`.
* **Spikes**: a sample whose second difference on any axis exceeds
  :data:`SPIKE_Z` robust sigmas of the second differences (``fprlog.noise``), the sample
  in the middle of a jump that comes back.

The rest is the fit's (:mod:`fprlog.magnetometer.fit`); the counts go into the result.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fprlog.noise import robust_sigma

__all__ = ["SampleScreen", "screen_samples", "SATURATION_MGAUSS", "SPIKE_Z"]

#: a field magnitude beyond this is no Earth field (mGauss): 8 gauss, above every MEMS
#: compass's full scale in common use (HMC5883 8.1 G, IST8310 16 G: its limit reads here)
SATURATION_MGAUSS = 8000.0
#: second differences beyond this many robust sigmas mark a spike
SPIKE_Z = 8.0
#: repeated extreme values in a row that mark an axis as stuck at full scale
_STUCK_RUN = 5


@dataclass
class SampleScreen:
    """The outcome of :func:`screen_samples`.

    Attributes
    ----------
    good : ndarray of bool (n,)
        Samples the fit may use.
    dropouts, saturated, spikes : int
        Samples kept out for each reason.
    gaps : list of (float, float)
        Gaps longer than five median sample intervals (s, log time base).
    rate_hz : float
        Median sample rate.
    """

    good: np.ndarray
    dropouts: int
    saturated: int
    spikes: int
    gaps: list[tuple[float, float]] = field(default_factory=list)
    rate_hz: float = float("nan")

    def as_json(self) -> dict:
        """The result's ``samples`` entry."""
        return {"total": int(self.good.size), "used": int(np.count_nonzero(self.good)),
                "dropouts": self.dropouts, "saturated": self.saturated, "spikes": self.spikes,
                "gaps": [[float(a), float(b)] for a, b in self.gaps],
                "rate_hz": self.rate_hz}


def _stuck(col: np.ndarray) -> np.ndarray:
    """Samples in runs of at least :data:`_STUCK_RUN` equal values at the column's extreme."""
    out = np.zeros(col.size, bool)
    finite = col[np.isfinite(col)]
    if finite.size == 0:
        return out
    for extreme in (finite.max(), finite.min()):
        at = col == extreme
        if np.count_nonzero(at) < _STUCK_RUN:
            continue
        edges = np.flatnonzero(np.diff(np.concatenate([[0], at.astype(np.int8), [0]])))
        for a, b in zip(edges[::2], edges[1::2]):
            if b - a >= _STUCK_RUN:
                out[a:b] = True
    return out


def screen_samples(time: np.ndarray, field_mgauss: np.ndarray) -> SampleScreen:
    """Flag dropouts, saturation and spikes in one compass's samples.

    Parameters
    ----------
    time : ndarray (n,)
        Sample times (s).
    field_mgauss : ndarray (n, 3)
        The raw field (mGauss, body axes).

    Returns
    -------
    SampleScreen
    """
    t = np.asarray(time, float)
    m = np.asarray(field_mgauss, float)
    n = t.size
    dropout = ~np.all(np.isfinite(m), axis=1) | np.all(m == 0.0, axis=1)
    mag = np.linalg.norm(np.where(np.isfinite(m), m, 0.0), axis=1)
    saturated = (mag > SATURATION_MGAUSS) & ~dropout
    for k in range(3):
        saturated |= _stuck(np.where(dropout, np.nan, m[:, k])) & ~dropout
    spikes = np.zeros(n, bool)
    ok = ~dropout & ~saturated
    idx = np.flatnonzero(ok)
    if idx.size >= 10:
        x = m[idx]
        d2 = x[2:] - 2.0 * x[1:-1] + x[:-2]
        s = np.maximum(robust_sigma(d2), 1e-9)
        bad = np.any(np.abs(d2) > SPIKE_Z * s, axis=1)
        spikes[idx[1:-1][bad]] = True
    dt = np.diff(t)
    med = float(np.median(dt)) if dt.size else float("nan")
    gaps = [(float(t[i]), float(t[i + 1])) for i in np.flatnonzero(dt > 5.0 * med)] if dt.size else []
    good = ok & ~spikes
    return SampleScreen(good, int(np.count_nonzero(dropout)), int(np.count_nonzero(saturated)),
                        int(np.count_nonzero(spikes)), gaps,
                        1.0 / med if med and np.isfinite(med) and med > 0 else float("nan"))
