"""The GPS wind-triangle baseline: pressure scale and wind from the GPS velocity alone."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from fprlog.wind_triangle import wind_triangle


def _flight(turn_rate_dps: float, *, scale: float = 1.12, wind=(3.0, -2.0), seed: int = 4,
            duration: float = 180.0):
    """A 20 m/s true-airspeed flight turning at ``turn_rate_dps`` in a constant wind: GPS
    velocity at 5 Hz (0.1 m/s noise), the pitot's reading sqrt(scale) TAS (0.2 m/s noise)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration, 0.2)
    psi = np.radians(turn_rate_dps) * t
    air = 20.0 * np.column_stack([np.cos(psi), np.sin(psi), np.zeros(t.size)])
    v = air + np.array([wind[0], wind[1], 0.0])
    y = np.sqrt(scale) * 20.0 + 0.2 * rng.standard_normal(t.size)
    return SimpleNamespace(airspeed_true=y, t_airspeed=t, t_gps=t,
                           vel_ned=v + 0.1 * rng.standard_normal(v.shape),
                           pos_ned=np.cumsum(v, axis=0) * 0.2)


def test_turning_flight_gives_the_scale_and_the_wind_within_three_sigma():
    tri = wind_triangle(_flight(6.0))                                 # three full turns
    assert tri.heading_change_deg == pytest.approx(1080.0, abs=20.0)   # deg
    assert abs(tri.pressure_scale - 1.12) <= 3 * tri.pressure_scale_sigma
    assert tri.pressure_scale_sigma < 0.005
    assert abs(tri.wind_n - 3.0) <= 3 * tri.wind_n_sigma and tri.wind_n_sigma < 0.1   # m/s
    assert abs(tri.wind_e + 2.0) <= 3 * tri.wind_e_sigma


def test_a_straight_leg_cannot_separate_scale_and_wind():
    """Without heading changes the along-track wind trades with the scale: a wide sigma."""
    turning, straight = wind_triangle(_flight(6.0)), wind_triangle(_flight(0.0))
    assert straight.pressure_scale_sigma > 20 * turning.pressure_scale_sigma
    assert straight.heading_change_deg < 60.0        # the course's noise alone, deg
    assert 0.6 <= straight.pressure_scale <= 1.4     # held to its bounds, not run off


def test_no_estimate_without_airspeed_or_enough_samples():
    f = _flight(6.0)
    assert wind_triangle(SimpleNamespace(**{**vars(f), "airspeed_true": None})) is None
    assert wind_triangle(f, windows=[(0.0, 2.0)]) is None


@pytest.mark.realdata
def test_arduplane_sitl_telemetry_log_gets_a_ratio_without_its_imu(real_log):
    """arduplane_sitl_vtol.tlog: RAW_IMU at 4 Hz is too slow to integrate, VFR_HUD airspeed
    and GPS velocity suffice. ArduPlane 3.10's SITL pitot reads the true airspeed, so
    against equivalent airspeed (at the logged 35 degC board temperature) the pressure
    scale comes out near EAS2TAS^2 = 1.15."""
    from fprlog.io import read_log
    from fprlog.prepare import prepare

    p = prepare(read_log(str(real_log("arduplane_sitl_vtol.tlog"))))
    tri = wind_triangle(p)
    f2 = float(np.median(p.airspeed_density.eas2tas) ** 2)
    assert tri.samples > 200 and tri.heading_change_deg > 720.0
    assert abs(tri.pressure_scale - f2) < 0.03
    assert np.hypot(tri.wind_n, tri.wind_e) < 0.5                  # SITL wind 0, m/s


def test_climb_rate_from_a_noisy_gps_height_does_not_bias_the_scale():
    """GPS_RAW_INT has no vertical velocity: the climb rate comes from the height, whose 0.8 m
    of noise at 5 Hz once made a climb rate noisy enough to pull the scale down by 1.3 %."""
    rng = np.random.default_rng(9)
    f = _flight(6.0)
    f.vel_ned = f.vel_ned.copy()
    f.vel_ned[:, 2] = np.nan
    f.pos_ned = f.pos_ned.copy()
    f.pos_ned[:, 2] = 0.8 * rng.standard_normal(f.pos_ned.shape[0])      # level, noisy, m
    tri = wind_triangle(f)
    assert abs(tri.pressure_scale - 1.12) < 0.003                          # 0.3 %, 1
