"""Fault detection (fprlog.faults) on simulated flights with faults injected (fprlog.sim.faults)."""

import copy

import numpy as np
import pytest

from fprlog.faults import (detect_faults, drop_faulty_gps, excluded_spans, has_yaw_reset,
                           realign_attitude)
from fprlog.prepare import prepare
from fprlog.sim import simulate_flight
from fprlog.sim import faults as inj


@pytest.fixture(scope="module")
def flight():
    return simulate_flight("plane", seed=31, noise="mems", errors="random", imu_rate=50.0,
                           gps_rate=5.0, att_rate=5.0, airspeed_rate=5.0, duration_s=150.0)


def _faults(log):
    return detect_faults(prepare(log))


def _t0(flight):
    return float(flight.log.imu[0].time[0])


def test_clean_flight_has_no_faults(flight):
    assert _faults(flight.log) == []


def test_gps_glitches_found_and_their_fixes_dropped(flight):
    b = _t0(flight)
    log = inj.gps_glitch(flight.log, b + 40, 3.0, (35.0, 10.0, 0.0))
    log = inj.gps_glitch(log, b + 90.1, 0.2, (0.0, -40.0, 5.0))
    faults = _faults(log)
    assert [f.kind for f in faults] == ["gps_glitch", "gps_glitch"]
    assert abs(faults[0].t_start - (b + 40)) < 0.21 and abs(faults[0].t_end - (b + 42.8)) < 0.21
    assert "37 m" in faults[0].message and "15 fixes" in faults[0].message
    prep = prepare(log)
    clean = drop_faulty_gps(prep, faults)
    assert prep.t_gps.size - clean.t_gps.size == 16
    assert clean.pos_ned.shape[0] == clean.vel_ned.shape[0] == clean.t_gps.size


def test_gps_step_and_dropout_are_excluded_spans(flight):
    b = _t0(flight)
    log = inj.gps_glitch(flight.log, b + 60, 200.0, (25.0, 0.0, 0.0))   # never comes back
    log = inj.gps_dropout(log, b + 110, 4.0)
    faults = _faults(log)
    assert [f.kind for f in faults] == ["gps_step", "gps_dropout"]
    spans = excluded_spans(faults)
    assert spans[0][0] < b + 60 <= spans[0][1]
    assert spans[1][0] < b + 110 and spans[1][1] >= b + 114


@pytest.mark.parametrize("angle, step", [("yaw", 12.0), ("roll", -8.0)])
@pytest.mark.parametrize("realigns", [True, False])
def test_attitude_reset_found_at_its_time(flight, angle, step, realigns):
    t = _t0(flight) + 70.05
    faults = _faults(inj.attitude_reset(flight.log, t, np.radians(step), angle, realigns))
    assert [f.kind for f in faults] == ["attitude_reset"]
    f = faults[0]
    assert f.t_start < t < f.t_end and f.stream == f"attitude.{angle}"
    assert f.message.startswith(f"fault: {angle} reset of {step:+.0f}")
    assert abs(np.degrees(f.step) - step) < 0.1
    # a yaw reset is taken out of the logged yaw, a roll or pitch reset cuts the segments
    assert f.exclude == (angle != "yaw") and has_yaw_reset(faults) == (angle == "yaw")


def test_yaw_reset_realigned_to_the_heading_after_it(flight):
    clean = prepare(flight.log)
    bad = prepare(inj.attitude_reset(flight.log, _t0(flight) + 70.05, np.radians(12.0)))
    fixed = realign_attitude(bad, detect_faults(bad))
    err = np.degrees((fixed.euler - clean.euler + np.pi) % (2 * np.pi) - np.pi)
    assert np.abs(err[:, 0:2]).max() == 0.0 and np.abs(err[:, 2]).max() < 0.1
    assert np.abs(np.degrees(bad.euler[0, 2] - clean.euler[0, 2])) > 11.0


def test_fast_rotation_and_imu_gap_are_not_resets(flight):
    """A roll rate that the attitude rate samples coarsely, and an attitude jump across an
    IMU gap (the gyro did not see it), are not taken for resets."""
    log = copy.deepcopy(flight.log)
    imu, att = log.imu[0], log.attitude
    t = _t0(flight) + 100.0
    # an aileron roll (360 deg in 1 s, 565 deg/s at its peak) in the gyro and the attitude,
    # the attitude 4 deg off during it (stamp jitter)
    def turned(tt):
        return np.pi * (1.0 - np.cos(np.pi * np.clip(tt - t, 0.0, 1.0)))

    rate = np.gradient(turned(imu.time), imu.time)
    imu.columns["gyro_x"] = imu["gyro_x"] + rate
    ramp = turned(att.time)
    jitter = np.where((att.time > t) & (att.time < t + 1.0), np.radians(4.0), 0.0)
    att.columns["roll"] = (att["roll"] + ramp + jitter + np.pi) % (2 * np.pi) - np.pi
    assert [f.kind for f in _faults(log)] == []
    gap = (log.imu[0].time > t + 20.0) & (log.imu[0].time < t + 22.0)
    log.imu[0] = log.imu[0].select(~gap)
    log = inj.attitude_reset(log, t + 21.0, np.radians(10.0))
    assert not any(f.kind == "attitude_reset" for f in _faults(log))


def test_small_attitude_step_is_not_a_reset(flight):
    assert _faults(inj.attitude_reset(flight.log, _t0(flight) + 70.05, np.radians(1.0))) == []


def test_imu_clipping_found(flight):
    gx = np.abs(flight.log.imu[0]["gyro_x"])
    limit = float(np.quantile(gx, 0.995))
    faults = _faults(inj.imu_clipping(flight.log, limit, ("gyro_x",)))
    assert faults and {f.kind for f in faults} == {"imu_clipping"}
    clipped = flight.log.imu[0].time[gx >= limit]
    spans = excluded_spans(faults)
    assert all(any(a <= t <= b for a, b in spans) for t in clipped)


@pytest.mark.parametrize("mode, kind", [("frozen", "imu_frozen"), ("zero", "imu_frozen"),
                                        ("nan", "imu_nan"), ("stopped", "imu_stopped")])
def test_dead_imu_found(flight, mode, kind):
    t = _t0(flight) + 120
    faults = _faults(inj.imu_death(flight.log, t, mode))
    kinds = {f.kind for f in faults}
    assert kind in kinds and "attitude_reset" not in kinds
    f = next(f for f in faults if f.kind == kind)
    assert abs(f.t_start - t) < 0.05
    if mode == "zero":
        assert "reads zero" in f.message


def test_dead_imu_names_the_live_one(flight):
    log = inj.imu_death(flight.log, _t0(flight) + 120, "frozen")
    log.imu.append(flight.log.imu[0])
    f = next(f for f in _faults(log) if f.kind == "imu_frozen")
    assert "--imu 1" in f.message


def test_a_gap_of_the_whole_log_is_no_gps_fault():
    # rest periods with 30 s logging gaps (fprlog.sim.rest): no sample of any stream there,
    # and a 100 m climb plus 750 m of flight the GPS velocity cannot explain across each gap
    f = simulate_flight("plane", seed=31, noise="mems", duration_s=60.0, rest_s=(40.0, 40.0))
    assert _faults(f.log) == []
    t0 = f.truth["rest"]["flight_window"][0]
    faults = _faults(inj.gps_dropout(f.log, t0 + 20.0, 4.0))      # a real dropout still is one
    assert [x.kind for x in faults] == ["gps_dropout"]
    assert abs(faults[0].t_start - (t0 + 20.0)) < 0.3
