"""Which compass samples the fit may use, beyond what the reader dropped.

The readers (:mod:`fprlog.io._compass`) drop the samples that were never sent (all zero),
are not finite, sit at the message's int16 limit or beyond any chip's full scale, and the
gross spikes (the field's length off its running median by half); their counts are in
``Stream.notes``. This screen adds what needs the whole series:

* **Saturation**: an axis sitting at its extreme value, at least :data:`STUCK_MIN_MGAUSS`,
  for :data:`STUCK_RUN` samples or more in a row (a chip at full scale reads its limit,
  e.g. +-4.9 gauss, while the other axes move).
* **Spikes** smaller than the reader's: a sample whose second difference on any axis
  exceeds :data:`SPIKE_Z` robust sigmas of the second differences
  (:func:`fprlog.noise.robust_sigma`), and its two neighbours, which the jump disturbs too.
* **Dropouts**: the gaps longer than five median sample intervals (listed: nothing is left
  in them to remove).

Units: mGauss, s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fprlog.noise import robust_sigma

__all__ = ["SampleScreen", "screen_samples", "SPIKE_Z", "STUCK_RUN", "STUCK_MIN_MGAUSS"]

#: second differences beyond this many robust sigmas mark a spike
SPIKE_Z = 8.0
#: repeated extreme values in a row that mark an axis as stuck at full scale
STUCK_RUN = 5
#: only an extreme at least this large (mGauss) can be a full scale (the smallest in use,
#: HMC5883L's +-1.3 gauss range; the Earth's field and a hard iron seldom reach it)
STUCK_MIN_MGAUSS = 1000.0


@dataclass
class SampleScreen:
    """The outcome of :func:`screen_samples`.

    Attributes
    ----------
    good : ndarray of bool (n,)
        Samples the fit may use.
    saturated, spikes : int
        Samples kept out for each reason.
    gaps : list of (float, float)
        Dropouts: gaps longer than five median sample intervals (s, log time base).
    rate_hz : float
        Median sample rate.
    """

    good: np.ndarray
    saturated: int
    spikes: int
    gaps: list[tuple[float, float]] = field(default_factory=list)
    rate_hz: float = float("nan")

    def as_json(self) -> dict:
        """The result's ``samples`` entry."""
        return {"total": int(self.good.size), "used": int(np.count_nonzero(self.good)),
                "saturated": self.saturated, "spikes": self.spikes,
                "dropouts": len(self.gaps),
                "gaps": [[float(a), float(b)] for a, b in self.gaps], "rate_hz": self.rate_hz}


def _stuck(col: np.ndarray) -> np.ndarray:
    """Samples in runs of at least :data:`STUCK_RUN` equal values at the column's extreme."""
    out = np.zeros(col.size, bool)
    for extreme in (col.max(), col.min()):
        if abs(extreme) < STUCK_MIN_MGAUSS:
            continue
        at = (col == extreme).astype(np.int8)
        edges = np.flatnonzero(np.diff(np.concatenate([[0], at, [0]])))
        for a, b in zip(edges[::2], edges[1::2]):
            if b - a >= STUCK_RUN:
                out[a:b] = True
    return out


def screen_samples(time: np.ndarray, field_mgauss: np.ndarray) -> SampleScreen:
    """Flag saturation and spikes, list the dropouts, in one compass's samples.

    Parameters
    ----------
    time : ndarray (n,)
        Sample times (s), increasing.
    field_mgauss : ndarray (n, 3)
        The raw field (mGauss, body axes), finite (as the readers return it).

    Returns
    -------
    SampleScreen
    """
    t = np.asarray(time, float)
    m = np.asarray(field_mgauss, float)
    n = t.size
    saturated = np.zeros(n, bool)
    if n:
        for k in range(3):
            saturated |= _stuck(m[:, k])
    spikes = np.zeros(n, bool)
    idx = np.flatnonzero(~saturated)
    if idx.size >= 10:
        x = m[idx]
        d2 = x[2:] - 2.0 * x[1:-1] + x[:-2]
        s = np.maximum(robust_sigma(d2), 1e-9)
        z = np.max(np.abs(d2) / s, axis=1)
        # a spike of height S leaves -2S at itself and S at each neighbour: its centre is
        # the local maximum
        peak = (z >= np.r_[0.0, z[:-1]]) & (z >= np.r_[z[1:], 0.0])
        centre = np.flatnonzero((z > SPIKE_Z) & peak) + 1
        for off in (-1, 0, 1):
            spikes[idx[np.clip(centre + off, 0, idx.size - 1)]] = True
    dt = np.diff(t)
    med = float(np.median(dt)) if dt.size else float("nan")
    gaps = [(float(t[i]), float(t[i + 1])) for i in np.flatnonzero(dt > 5.0 * med)] \
        if dt.size else []
    return SampleScreen(~saturated & ~spikes, int(np.count_nonzero(saturated)),
                        int(np.count_nonzero(spikes)), gaps,
                        1.0 / med if dt.size and med > 0 else float("nan"))
