"""The UKF's GPS velocity noise: the receiver's, the option's, or the data's own."""

from types import SimpleNamespace

import numpy as np
import pytest

from fprlog.ukf.measurements import build_measurements
from fprlog.ukf.run import UkfOptions


def _flight(s_acc=None, noise=0.08, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 120.0, 0.2)
    vel = np.column_stack([20 * np.cos(0.05 * t), 20 * np.sin(0.05 * t), 0.5 * np.sin(0.2 * t)])
    pos = np.cumsum(vel, axis=0) * 0.2
    noisy = vel + noise * rng.standard_normal(vel.shape)
    return SimpleNamespace(t_gps=t, pos_ned=pos, vel_ned=noisy,
                           gps_h_acc=None, gps_v_acc=None,
                           gps_s_acc=None if s_acc is None else np.full(t.size, s_acc),
                           euler=None, airspeed=None)


def _vel_sigma(prep, **opts):
    meas, noise = build_measurements(prep, ("gps_vel",), UkfOptions(**opts), (0.0, 200.0))
    return np.sqrt(np.diag(meas[0].R)), noise["gps_vel"]["source"]


def test_without_s_acc_the_velocity_noise_comes_from_the_data():
    sig, src = _vel_sigma(_flight(noise=0.08))
    assert sig == pytest.approx([0.08] * 3, rel=0.15)
    assert "high-frequency" in src
    sig, _ = _vel_sigma(_flight(noise=0.3))
    assert sig == pytest.approx([0.3] * 3, rel=0.15)


def test_the_receiver_and_the_option_win_over_the_data():
    sig, src = _vel_sigma(_flight(s_acc=0.5))
    assert sig == pytest.approx([0.5, 0.5, 0.75]) and src == "receiver s_acc"
    sig, src = _vel_sigma(_flight(), gps_vel_sigma=0.3)
    assert sig == pytest.approx([0.3, 0.3, 0.45]) and src == "option gps_vel_sigma"
