"""The multirotor calibration profile ``copter_cal`` (fprlog.sim.profiles)."""

import numpy as np
import pytest

from fprlog.sim.profiles import make_profile, vertical_pumps


def test_vertical_pumps_peak_acceleration_and_no_net_height():
    sig = vertical_pumps([2.0], speed=2.5, rise=1.8, hold=1.5)
    t = np.linspace(0.0, 20.0, 20001)
    v, a = sig.derivatives(t, 1)
    assert np.abs(a).max() == pytest.approx(35 / 16 * 2.5 / 1.8, rel=1e-4)   # 3.04 m/s^2
    assert v.min() == pytest.approx(-2.5) and v.max() == pytest.approx(2.5)  # climb, descend
    height = np.cumsum(v) * (t[1] - t[0])
    assert abs(height[-1]) < 1e-3 and height.min() < -8.0                 # 8 m up and back
    assert v[t > 2.0 + 4 * 1.8 + 3 * 1.5 + 1e-6].max() == 0.0             # 11.7 s long


def test_copter_cal_is_the_copter_flight_plus_vertical_pumps():
    t = np.arange(0.0, 240.0, 0.02)
    hover = make_profile("copter", seed=47).evaluate(t)
    cal = make_profile("copter_cal", seed=47).evaluate(t)
    # same horizontal flight and heading: the pumps only change the vertical motion
    np.testing.assert_allclose(cal.vel_ned[:, :2], hover.vel_ned[:, :2], atol=1e-12)
    np.testing.assert_allclose(np.unwrap(cal.euler[:, 2]), np.unwrap(hover.euler[:, 2]),
                               atol=1e-12)
    assert np.abs(cal.accel[:, :2]).max() < 1e-9                  # still an ideal rotorcraft
    assert np.degrees(np.abs(cal.euler[:, :2])).max() < 35        # flyable
    # every 30 s window (a segment) swings the z specific force by +-3 m/s^2 about -g;
    # the hover flight stays within ~1 m/s^2 of it most of the time
    for a in np.arange(0.0, 210.0, 10.0):
        w = (t >= a) & (t < a + 30.0)
        fz = cal.accel[w, 2]
        assert fz.max() > -9.8 + 2.5 and fz.min() < -9.8 - 2.5, a
        assert np.std(fz) > 2.5 * np.std(hover.accel[w, 2]), a
