"""Honest sigmas: 2-sigma coverage of the gyro biases over noisy simulated flights.

The study (``benchmarks/bench_sigma_coverage.py``, results in
benchmarks/results/bench_sigma_coverage.md) runs 50 flights; CI runs 8 with fewer IMU
replays and a looser check.
"""

import numpy as np
import pytest

from fprlog.sim.simdata import ACCEL_BIASES, GYRO_BIASES, sigma_trial


def _study(n, seed0, replays=None):
    out = [sigma_trial("m3", seed0 + k, n_segments=2, names=GYRO_BIASES + ACCEL_BIASES,
                       replays=replays) for k in range(n)]
    return {key: np.abs([o[key] for o in out]) for key in ("z_colored", "z_residual", "z_white")}


def test_error_model_sigmas_quick():
    """Eight flights: the error-model sigmas cover the gyro biases far better than the
    white ones and than the residual-colour correction, without being inflated."""
    z = _study(8, 1000, replays=40)
    gyro = {k: v[:, :3] for k, v in z.items()}
    coverage = {k: float(np.mean(v <= 2)) for k, v in gyro.items()}
    assert coverage["z_colored"] > 0.75
    assert coverage["z_white"] < 0.3
    assert coverage["z_colored"] > coverage["z_residual"] + 0.15
    assert 0.35 < np.median(gyro["z_colored"]) < 1.3 < np.median(gyro["z_residual"])
    assert np.mean(z["z_colored"][:, 3:] <= 2) > 0.75        # accelerometer biases too


@pytest.mark.slow
def test_error_model_sigmas_cover_the_truth_over_50_flights():
    z = _study(50, 1000)
    gyro = z["z_colored"][:, :3]
    coverage = np.mean(gyro <= 2)
    others = {k: np.mean(z[k][:, :3] <= 2) for k in ("z_residual", "z_white")}
    print(f"2-sigma coverage of gyro biases: error model {coverage:.1%}, residual colour "
          f"{others['z_residual']:.1%}, white {others['z_white']:.1%}")
    assert 0.85 <= coverage <= 0.99
    assert 0.5 < np.median(gyro) < 0.9
    assert np.mean(z["z_colored"][:, 3:] <= 2) >= 0.85
