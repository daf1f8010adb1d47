"""Rest windows: detection, the gyro bias they read, its coloured-noise sigma."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fprlog.flightlog import FlightLog, Stream
from fprlog.geodesy import earth_rate_ned, normal_gravity
from fprlog.io import read_log
from fprlog.rest import (RestOptions, find_rest_windows, mean_standard_error,
                         rest_reference)

LAT = 47.4
ATT_REST = (math.radians(2.0), math.radians(-1.0), math.radians(30.0))
BIAS = np.array([0.004, -0.0025, 0.0015])          # rad/s


def _c_nb(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch),
                              math.sin(pitch), math.cos(yaw), math.sin(yaw))
    return np.array([[cp * cy, sr * sp * cy - cr * sy, cr * sp * cy + sr * sy],
                     [cp * sy, sr * sp * sy + cr * cy, cr * sp * sy - sr * cy],
                     [-sp, sr * cp, cr * cp]]).T


def _ar1(rng: np.random.Generator, n: int, sigma: float, phi: float) -> np.ndarray:
    e = rng.normal(0.0, sigma * math.sqrt(1 - phi * phi), n)
    out = np.empty(n)
    out[0] = rng.normal(0.0, sigma)
    for k in range(1, n):
        out[k] = phi * out[k - 1] + e[k]
    return out


def synthetic_log(seed: int = 0, *, rate: float = 100.0, rests=((0.0, 40.0), (100.0, 130.0)),
                  end: float = 130.0, state: list | None = None,
                  first_still_height: float = 400.0) -> FlightLog:
    """Rests at ATT_REST with gyro = BIAS + Earth rate + AR(1) noise; a moving flight between."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, end, 1.0 / rate)
    at_rest = np.zeros(t.size, bool)
    for a, b in rests:
        at_rest |= (t >= a) & (t < b)
    g = float(normal_gravity(LAT, 400.0))
    c = _c_nb(*ATT_REST)
    gyro = np.empty((t.size, 3))
    accel = np.empty((t.size, 3))
    gyro[:] = BIAS + c @ earth_rate_ned(LAT)
    accel[:] = c @ np.array([0.0, 0.0, -g])
    move = ~at_rest
    w = 2 * np.pi * 0.2
    gyro[move] += 0.3 * np.column_stack([np.sin(w * t[move]), np.cos(w * t[move]),
                                         np.sin(0.5 * w * t[move])])
    accel[move] += 2.0 * np.column_stack([np.cos(w * t[move]), np.sin(w * t[move]),
                                          np.sin(2 * w * t[move])])
    for i in range(3):
        gyro[:, i] += _ar1(rng, t.size, 0.003, 0.9)
        accel[:, i] += rng.normal(0.0, 0.01, t.size)
    log = FlightLog("synthetic.bin", "sim")
    log.imu.append(Stream("imu", t, {f"gyro_{a}": gyro[:, i] for i, a in enumerate("xyz")}
                          | {f"accel_{a}": accel[:, i] for i, a in enumerate("xyz")},
                          source="sim"))
    ta = t[::10]
    rest_a = at_rest[::10]
    att = {"roll": np.where(rest_a, ATT_REST[0], 0.3 * np.sin(w * ta)),
           "pitch": np.where(rest_a, ATT_REST[1], 0.2 * np.cos(w * ta)),
           "yaw": np.where(rest_a, ATT_REST[2], ATT_REST[2] + 0.5 * np.sin(0.3 * w * ta))}
    log.attitude = Stream("attitude", ta, att, source="sim")
    tg = t[::20]
    speed = np.where(at_rest[::20], 0.05, 15.0)
    height = np.where(tg < 40.0, first_still_height, 400.0)
    log.gps.append(Stream("gps", tg, {"lat": np.full(tg.size, LAT), "lon": np.full(tg.size, 8.5),
                                      "height": height, "vel_n": speed,
                                      "vel_e": np.zeros(tg.size), "vel_d": np.zeros(tg.size),
                                      "fix_type": np.full(tg.size, 3)}, source="sim"))
    if state is not None:
        st_t, armed, landed = zip(*state)
        log.extra["vehicle_state"] = Stream("vehicle_state", np.array(st_t, float),
                                            {"armed": np.array(armed, float),
                                             "landed": np.array(landed, float)})
    return log


def test_windows_found_and_trimmed():
    wins = find_rest_windows(synthetic_log())
    assert len(wins) == 2
    (a0, b0), (a1, b1) = wins
    o = RestOptions()
    assert a0 == pytest.approx(o.edge_s, abs=0.02) and b0 == pytest.approx(40.0 - o.edge_s, abs=1.0)
    assert a1 == pytest.approx(100.0 + o.edge_s, abs=1.0) and b1 <= 130.0 - o.edge_s + 0.02


def test_rest_gyro_bias_is_mean_minus_earth_rate_within_its_sigma():
    ref = rest_reference(synthetic_log(1), flight=(45.0, 95.0))
    assert [w.kind for w in ref.windows] == ["before flight", "after flight"]
    for w in ref.windows:
        err = (w.gyro_bias - BIAS) / w.gyro_sigma
        assert np.all(np.abs(err) < 4.0), err
        # the Earth rate subtracted is the one at the logged attitude
        assert np.allclose(w.earth_rate_body, _c_nb(*ATT_REST) @ earth_rate_ned(LAT), atol=1e-9)
    p = ref.parameters
    for i, n in enumerate(("gyro_bias_x", "gyro_bias_y", "gyro_bias_z")):
        assert abs(p[n]["value"] - BIAS[i]) < 4 * p[n]["sigma"]
    assert ref.drift is not None and not ref.drift.significant.any()
    # level within 2.2 deg: the z effective bias is |f| - g's complement, here ~0
    assert abs(p["accel_bias_z_effective"]["value"]) < 4 * p["accel_bias_z_effective"]["sigma"]


def test_sigma_of_coloured_noise_covers_the_mean():
    """AR(1) with phi = 0.9 (tau_int = 19): the white-noise formula would be 4.4x too small."""
    rng = np.random.default_rng(7)
    inside = []
    ratio = []
    for _ in range(300):
        x = _ar1(rng, 2000, 1.0, 0.9)
        se = mean_standard_error(x)
        inside.append(abs(x.mean()) <= 2 * se)
        ratio.append(se / (x.std() / math.sqrt(x.size)))
    assert 0.90 <= np.mean(inside) <= 0.99
    assert 3.5 < np.median(ratio) < 5.0


@pytest.mark.parametrize("values, expected", [
    (np.r_[np.zeros(50), np.ones(50)] * 1e-3, 1e-3 / math.sqrt(12)),   # two levels, 1 LSB
    (np.zeros(100), math.inf),                                        # step unknown
])
def test_quantised_series_floor(values, expected):
    assert mean_standard_error(values) >= expected * 0.999


def test_armed_and_flying_is_not_rest():
    log = synthetic_log(2, state=[(0.0, 1.0, 0.0), (200.0, 0.0, 1.0)])
    assert find_rest_windows(log) == []
    log = synthetic_log(2, state=[(0.0, 0.0, 1.0), (42.0, 1.0, 0.0), (99.0, 0.0, 1.0)])
    assert len(find_rest_windows(log)) == 2


def test_a_still_hover_high_above_the_ground_is_not_rest():
    """Still for 40 s but 30 m above where the vehicle later stands: a hover, not rest."""
    wins = find_rest_windows(synthetic_log(5, first_still_height=430.0))
    assert len(wins) == 1 and wins[0][0] > 99.0


def test_low_rate_log_uses_longer_blocks():
    assert len(find_rest_windows(synthetic_log(3, rate=3.0))) == 2


def test_no_rest_gives_none():
    log = synthetic_log(4, rests=())
    assert find_rest_windows(log) == [] and rest_reference(log) is None


def test_uob_post_landing_window(real_log):
    """ArduCopter 4.3.6: disarmed after landing from ~1126 s; the IMU logs its temperature."""
    log = read_log(real_log("uob_2023-07-06_10-12-18.bin"))
    ref = rest_reference(log, flight=(1052.8, 1123.5))
    assert len(ref.windows) == 1
    w = ref.windows[0]
    assert w.kind == "after flight" and w.duration >= 15.0
    assert 1126.0 <= w.t_start <= 1129.0 and w.t_end >= 1142.5
    # rest reading vs the onboard EKF3 core 0 over its own ground time, within 0.03 deg/s
    deg = np.degrees(w.gyro_bias)
    assert np.all(np.abs(deg - np.array([0.060, 0.040, -0.011])) < 0.005), deg
    assert np.all(np.degrees(w.gyro_sigma) < 0.01)
    assert ref.temperature is not None and abs(ref.temperature["change_c"]) < 1.0


def test_dkla_pre_flight_window(real_log):
    log = read_log(real_log("dkla_log171.bin"))
    ref = rest_reference(log, flight=(85.0, 240.0))
    assert [w.kind for w in ref.windows] == ["before flight"]
    assert ref.windows[0].duration > 30.0


def test_windows_that_disagree_widen_the_sigma():
    """Two windows 10 sigmas apart give a sigma widened by the Birge ratio (the square root
    of the reduced chi-square), so that the combined reading covers both; windows that agree
    keep the inverse-variance sigma."""
    from fprlog.rest import RestWindow, _bias_at

    def win(t0, b):
        return RestWindow(t0, t0 + 20, "rest", 100, np.full(3, b), np.full(3, 1e-5),
                          np.zeros(3), None, None, 0.0)

    agree = _bias_at([win(0, 0.0), win(50, 1e-5)], None, 25.0)
    apart = _bias_at([win(0, 0.0), win(50, 1e-4)], None, 25.0)
    assert np.allclose(agree[1], 1e-5 / math.sqrt(2))          # chi2/dof = 0.5: unchanged
    assert np.allclose(apart[0], 5e-5)
    assert np.allclose(apart[1], 5e-5, rtol=1e-9)            # sigma = half the spread
