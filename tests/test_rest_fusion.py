"""The rest windows' update of a joint estimate: the linear least-squares combination."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fprlog.rest import RestReference, RestWindow
from fprlog.rest_fusion import (DRIFT_NAMES, REST_STABILITY, REST_STABILITY_BASE,
                                TEMPERATURE_COEFFICIENT, fuse_rest, stability_sigma)

NAMES = ["gyro_bias_x", "gyro_bias_y", "gyro_bias_z", "gyro_gain_x", "seg0.pos_n"]


def _window(t0: float, t1: float, bias, sigma=1e-5, kind="rest") -> RestWindow:
    return RestWindow(t0, t1, kind, 1000, np.asarray(bias, float), np.full(3, sigma),
                      np.zeros(3), None, None, 1.0)


def _reference(windows, t_ref, temperature=None) -> RestReference:
    b = np.mean([w.gyro_bias for w in windows], axis=0)
    s = windows[0].gyro_sigma / math.sqrt(len(windows))
    params = {n: {"value": float(b[i]), "sigma": float(s[i]), "unit": "rad/s"}
              for i, n in enumerate(NAMES[:3])}
    return RestReference(list(windows), params, t_ref, None, temperature)


def _flight(seed=0):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(5, 5))
    cov = A @ A.T * 1e-7 + np.eye(5) * 1e-8
    x = rng.normal(size=5) * 1e-3
    return x, cov


def test_update_is_the_weighted_least_squares_combination():
    x, P = _flight()
    rest = _reference([_window(0, 20, [1e-3, -2e-3, 5e-4], 2e-5)], 10.0)
    out = fuse_rest(NAMES, x, P, rest, flight=(30.0, 90.0), stability=3e-5)
    # by hand: minimise |x' - x|^2_P^-1 + |m - H x'|^2_R^-1
    H = np.zeros((3, 5))
    H[:, :3] = np.eye(3)
    R = np.eye(3) * (2e-5 ** 2 + 3e-5 ** 2)
    m = np.array([1e-3, -2e-3, 5e-4])
    info = np.linalg.inv(P) + H.T @ np.linalg.inv(R) @ H
    x_hand = np.linalg.solve(info, np.linalg.solve(P, x) + H.T @ np.linalg.solve(R, m))
    assert np.allclose(out.x, x_hand, rtol=1e-6, atol=1e-12)
    assert np.allclose(out.cov, np.linalg.inv(info), rtol=1e-6, atol=1e-18)
    assert out.used == NAMES[:3]
    assert out.flight_only["gyro_bias_x"]["value"] == x[0]
    assert out.drift == {}


def test_held_bias_is_not_updated():
    x, P = _flight(1)
    names = ["gyro_bias_x", "gyro_gain_x", "gyro_bias_z", "q", "seg0.pos_n"]
    rest = _reference([_window(0, 20, [1e-3, 1e-3, 1e-3])], 10.0)
    out = fuse_rest(names, x, P, rest, flight=(30.0, 90.0))
    assert out.used == ["gyro_bias_x", "gyro_bias_z"]
    assert "gyro_bias_y" not in out.flight_only


def test_drift_from_windows_before_and_after():
    d = np.array([2e-6, -1e-6, 0.0])                 # rad/s per s
    b_mid = np.array([1e-3, 2e-3, -1e-3])
    t_f = 150.0
    wins = [_window(0, 40, b_mid + d * (20 - t_f), 5e-6, "before flight"),
            _window(260, 300, b_mid + d * (280 - t_f), 5e-6, "after flight")]
    x, P = _flight(2)
    P = P * 100.0                                     # a flight that knows little
    out = fuse_rest(NAMES, x, P, _reference(wins, t_f), flight=(50.0, 250.0), drift=True,
                    bias_scale=0.05, stability=1e-6)
    for i, n in enumerate(DRIFT_NAMES):
        e = out.drift[n]
        assert e["identifiable"] and e["unit"] == "rad/s/s"
        assert abs(e["value"] - d[i]) < 4 * e["sigma"]
    assert np.allclose(out.x[:3], b_mid, atol=5e-6)


def test_drift_needs_both_sides():
    wins = [_window(0, 40, [0, 0, 0], 5e-6, "before flight")]
    x, P = _flight(3)
    out = fuse_rest(NAMES, x, P, _reference(wins, 150.0), flight=(50.0, 250.0), drift=True)
    assert all(not e["identifiable"] and "before and after" in e["reason"]
               for e in out.drift.values())


def test_drift_too_uncertain_is_held():
    wins = [_window(0, 10, [0, 0, 0], 1e-3, "before flight"),
            _window(12, 22, [0, 0, 0], 1e-3, "after flight")]
    x, P = _flight(4)
    out = fuse_rest(NAMES, x, P, _reference(wins, 11.0), flight=(10.5, 11.5), drift=True,
                    bias_scale=1e-4)
    assert all(not e["identifiable"] and e["sigma"] is None for e in out.drift.values())


@pytest.mark.parametrize("change_c, expected", [
    (None, REST_STABILITY),
    (0.0, REST_STABILITY_BASE),
    (3.0, math.hypot(REST_STABILITY_BASE, 3.0 * TEMPERATURE_COEFFICIENT)),
])
def test_stability_follows_the_temperature_change(change_c, expected):
    temp = None if change_c is None else {"rest_c": 30.0, "flight_c": 30.0 + change_c,
                                          "change_c": change_c}
    rest = _reference([_window(0, 20, [0, 0, 0])], 10.0, temp)
    assert stability_sigma(rest) == pytest.approx(expected, rel=1e-12)   # rad/s
