"""Noise levels from the data, the process noise of a step, and the NIS statistics."""

from __future__ import annotations

import numpy as np
import pytest

from fprlog.ukf.consistency import NisRecorder
from fprlog.noise import white_noise_sigma
from fprlog.ukf.noise import euler_rate_matrix, step_process_noise
from fprlog.ukf.strapdown import StateLayout


def test_white_noise_sigma_ignores_smooth_signal_and_steps():
    rng = np.random.default_rng(11)
    t = np.arange(0, 120, 0.02)
    signal = 2.0 * np.sin(0.5 * t) + 0.3 * t + np.where(t > 60, 1.0, 0.0)
    sigma = np.array([0.003, 0.03, 0.3])
    x = signal[:, None] + rng.standard_normal((t.size, 3)) * sigma
    est = white_noise_sigma(x)
    np.testing.assert_allclose(est, sigma, rtol=0.05)
    assert np.isnan(white_noise_sigma(np.zeros(3)))


def test_euler_rate_matrix_matches_kinematics():
    phi, theta = 0.3, -0.2
    E = euler_rate_matrix(np.array([phi, theta, 1.0]))
    p, q, r = 0.1, -0.05, 0.2
    rates = E @ [p, q, r]
    assert rates[0] == pytest.approx(p + (q * np.sin(phi) + r * np.cos(phi)) * np.tan(theta))
    assert rates[1] == pytest.approx(q * np.cos(phi) - r * np.sin(phi))
    assert rates[2] == pytest.approx((q * np.sin(phi) + r * np.cos(phi)) / np.cos(theta))


def test_step_process_noise_scales_with_step_and_is_psd():
    layout = StateLayout(("gyro_bias_x", "accel_bias_z"), wind=True)
    x = np.zeros(layout.n)
    x[:3] = [0.2, 0.1, 2.0]
    kw = dict(gyro_psd=np.full(3, 1e-6), accel_psd=np.full(3, 1e-4), att_psd_floor=0.0,
              vel_psd_floor=0.0, param_psd=np.array([1e-10, 1e-8]), wind_psd=1e-3)
    Q1 = step_process_noise(layout, x, 0.05, **kw)
    Q2 = step_process_noise(layout, x, 0.10, **kw)
    np.testing.assert_allclose(Q2[:6, :6], 2 * Q1[:6, :6], rtol=1e-12)
    assert np.all(np.linalg.eigvalsh(Q1) > -1e-18)
    # isotropic accelerometer noise stays isotropic in NED
    np.testing.assert_allclose(Q1[3:6, 3:6], np.eye(3) * 1e-4 * 0.05, rtol=1e-10, atol=1e-18)
    assert Q1[9, 9] == pytest.approx(1e-10 * 0.05)
    assert Q1[12, 12] == pytest.approx(1e-3 * 0.05)


def test_nis_statistics_of_a_consistent_and_an_overconfident_filter():
    rng = np.random.default_rng(4)
    good, bad = NisRecorder(), NisRecorder()
    S = np.diag([1.0, 4.0, 0.25])
    L = np.linalg.cholesky(S)
    for k in range(4000):
        y = L @ rng.standard_normal(3)
        good.add("gps_pos", 0.1 * k, y, S)
        bad.add("gps_pos", 0.1 * k, 2.0 * y, S)
    bad.reject("gps_pos")
    g, b = good.stats()["gps_pos"], bad.stats()["gps_pos"]
    assert g.mean_square == pytest.approx(1.0, abs=0.05)
    assert g.frac_in_95 == pytest.approx(0.95, abs=0.01)
    assert g.consistent and g.dof == 3 and g.n == 4000
    assert b.mean_square == pytest.approx(4.0, abs=0.2)
    assert not b.consistent and b.rejected == 1
    assert b.as_dict()["frac_in_95"] < 0.6
