"""Honest sigmas: 2-sigma coverage of the gyro biases over noisy simulated flights.

The study (``benchmarks/bench_sigma_coverage.py``, results in docs/model.md) runs 50
flights; CI runs a few with a looser check.
"""

import numpy as np
import pytest

from fprlog.model.simdata import sigma_trial


def _study(n, seed0):
    out = [sigma_trial("m3", seed0 + k, n_segments=2) for k in range(n)]
    return (np.abs([o["z_colored"] for o in out]), np.abs([o["z_white"] for o in out]),
            np.array([o["sigma"] for o in out]), np.array([o["sigma_white"] for o in out]))


def test_colored_sigmas_quick():
    """Three flights: the coloured-residual sigmas are several times the white ones and
    their normalised errors are of order one, the white ones far beyond."""
    zc, zw, sc, sw = _study(3, 1000)
    assert np.all(sc > 2 * sw)
    assert np.mean(zc <= 2) > np.mean(zw <= 2)
    assert np.median(zc) < 3.0 < np.median(zw)


@pytest.mark.slow
def test_colored_sigmas_cover_the_truth_over_50_flights():
    zc, zw, _, _ = _study(50, 1000)
    coverage = np.mean(zc <= 2)
    print(f"2-sigma coverage of gyro biases: colored {coverage:.1%}, white {np.mean(zw <= 2):.1%}")
    assert 0.85 <= coverage <= 0.99
