"""Honest sigmas: 2-sigma coverage of the gyro biases over noisy simulated flights.

The study (``benchmarks/bench_sigma_coverage.py``, results in
benchmarks/results/bench_sigma_coverage.md) runs 50 flights: 98.0 % of the 150 gyro and of
the 150 accelerometer biases within 2 sigmas (3 outside). CI runs 8 with fewer IMU replays:
23 of 24 each (``python benchmarks/bench_test_flights.py --only coverage``,
benchmarks/results/bench_test_flights.md). Both bound the share outside 2 sigmas at twice
the recorded one.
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
    assert np.sum(gyro["z_colored"] > 2) <= 2                  # recorded: 1 of 24
    assert coverage["z_white"] < 0.3
    assert coverage["z_colored"] > coverage["z_residual"] + 0.15
    assert 0.35 < np.median(gyro["z_colored"]) < 1.3 < np.median(gyro["z_residual"])
    assert np.sum(z["z_colored"][:, 3:] > 2) <= 2              # accelerometer biases too


@pytest.mark.slow
def test_error_model_sigmas_cover_the_truth_over_50_flights():
    z = _study(50, 1000)
    gyro = z["z_colored"][:, :3]
    coverage = np.mean(gyro <= 2)
    others = {k: np.mean(z[k][:, :3] <= 2) for k in ("z_residual", "z_white")}
    print(f"2-sigma coverage of gyro biases: error model {coverage:.1%}, residual colour "
          f"{others['z_residual']:.1%}, white {others['z_white']:.1%}")
    assert 0.96 <= coverage <= 0.99                 # recorded 98.0 %: 3 of 150 outside
    assert 0.5 < np.median(gyro) < 0.9
    assert np.mean(z["z_colored"][:, 3:] <= 2) >= 0.96
