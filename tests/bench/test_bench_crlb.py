"""The known-trajectory Cramér-Rao bound of the study's scenarios."""

import numpy as np
import pytest

from fprlog.bench.crlb import crlb_covariance, crlb_i4_pct, imu_fisher_information, study_bound


def _signals(n=400, seed=3):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 20, n)
    gyro = np.column_stack([0.3 * np.sin(t), 0.1 * np.cos(0.5 * t), 0.05 + 0 * t])
    accel = np.column_stack([0.5 + 0 * t, rng.normal(0, 0.2, n), -9.8 + np.sin(t)])
    return gyro, accel


def test_bias_only_information_is_n_over_sigma_squared():
    gyro, accel = _signals()
    sigma = np.array([0.07] * 3 + [0.12] * 3)
    names = ["gyro_bias_x", "gyro_bias_y", "gyro_bias_z", "accel_bias_x", "accel_bias_y",
             "accel_bias_z"]
    F = imu_fisher_information(names, gyro, accel, sigma)
    np.testing.assert_allclose(F, np.diag(400 / sigma**2))


def test_bound_matches_monte_carlo_least_squares_of_gain_and_bias():
    # measured = k s + Delta + w: least squares is efficient, its covariance is the bound
    gyro, accel = _signals()
    sigma = np.array([0.07, 0.07, 0.07, 0.12, 0.12, 0.12])
    names = ["gyro_gain_x", "gyro_bias_x", "accel_gain_z", "accel_bias_z"]
    C = crlb_covariance(imu_fisher_information(names, gyro, accel, sigma))
    rng = np.random.default_rng(11)
    est = []
    for _ in range(600):
        row = []
        for s, sg in ((gyro[:, 0], 0.07), (accel[:, 2], 0.12)):
            m = s + sg * rng.standard_normal(s.size)
            X = np.column_stack([s, np.ones_like(s)])
            row += list(np.linalg.lstsq(X, m, rcond=None)[0] - [1.0, 0.0])
        est.append(row)
    emp = np.cov(np.array(est).T)
    np.testing.assert_allclose(np.sqrt(np.diag(emp)), np.sqrt(np.diag(C)), rtol=0.1)
    assert abs(C[0, 2]) < 1e-12      # different axes are independent


def test_i4_pct_of_the_bound():
    C = np.diag([0.01**2, 0.02**2])
    assert crlb_i4_pct(C, [-0.05, -0.1], [0.05, 0.1]) == pytest.approx(100 * np.hypot(0.1, 0.1))


def test_study_bound_scales_with_noise_and_vanishes_without_it():
    b1, b2, b0 = study_bound(4, 1.0), study_bound(4, 2.0), study_bound(4, 0.0)
    assert b0.i4_pct == 0.0
    assert b2.i4_pct == pytest.approx(2 * b1.i4_pct)
    # six biases, 1101 samples: sigma / sqrt(N) per axis
    np.testing.assert_allclose(b1.sigma[:3], 0.07 / np.sqrt(1101), rtol=1e-9)
    np.testing.assert_allclose(b1.sigma[3:], 0.12 / np.sqrt(1101), rtol=1e-9)
    assert study_bound(5, 1.0).i4_pct > b1.i4_pct   # gains are much harder


def test_non_imu_parameters_are_refused():
    gyro, accel = _signals()
    with pytest.raises(ValueError, match="gyro/accel"):
        imu_fisher_information(["seg0.roll"], gyro, accel, np.ones(6))
