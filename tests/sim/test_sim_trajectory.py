"""The simulator's trajectories are kinematically exact (fprlog/sim/trajectory.py, profiles.py)."""

from __future__ import annotations

import numpy as np
import pytest

from fprlog.rotations import euler2dcm
from fprlog.sim.profiles import PROFILE_NAMES, make_profile
from fprlog.sim.signals import Transition, doublet, ramp, step
from fprlog.sim.trajectory import STUDY_GRAVITY


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def _study_rhs(x, imu, g):
    """The source study's 9-state kinematic model (SEED_DIGEST eqs. 3.1-3.8)."""
    u, v, w, phi, th, psi = x[:6]
    p, q, r, ax, ay, az = imu
    sph, cph, sth, cth = np.sin(phi), np.cos(phi), np.sin(th), np.cos(th)
    du = ax - (q * w - r * v) - g * sth
    dv = ay - (r * u - p * w) + g * cth * sph
    dw = az - (p * v - q * u) + g * cth * cph
    dphi = p + (q * sph + r * cph) * np.tan(th)
    dth = q * cph - r * sph
    dpsi = (q * sph + r * cph) / cth
    R = euler2dcm(np.array([[phi, th, psi]]))[0]
    return np.concatenate([[du, dv, dw, dphi, dth, dpsi], R @ np.array([u, v, w])])


def test_signal_derivatives_are_exact():
    sig = step(1.0, 2.0, 3.0) + ramp(0.5, 1.5, -2.0, hold=1.0) + doublet(4.0, 1.0, 0.5, 0.3)
    t = np.linspace(-1.0, 8.0, 2001)
    d = sig.derivatives(t, 3)
    h = 1e-5
    for k in range(3):
        num = (sig.derivatives(t + h, 3)[k] - sig.derivatives(t - h, 3)[k]) / (2 * h)
        # the 4th derivative jumps at the joints: the difference quotient errs by ~h * jump there
        assert np.max(np.abs(num - d[k + 1])) < 1e-3 * max(1.0, np.max(np.abs(d[k + 1])))
    # the step settles at its amplitude, the held ramp changes by rate * (duration + hold)
    assert step(1.0, 2.0, 3.0)(np.array([3.0, 10.0])) == pytest.approx([3.0, 3.0])
    assert ramp(0.0, 1.5, -2.0, hold=1.0)(np.array([20.0])) == pytest.approx([-5.0])
    with pytest.raises(ValueError):
        Transition(0.0, 0.0, 1.0)


def test_round_trip_rk4_reproduces_attitude_velocity_position_over_3_minutes():
    """RK4 (dt = 0.01 s) of the study's model driven by the exact IMU signals."""
    prof = make_profile("plane", seed=3, duration_s=180.0)
    dt, n = 0.01, 18000
    t_all = np.arange(2 * n + 1) * (dt / 2)
    gyro, accel = prof.imu(t_all)
    imu = np.hstack([gyro, accel])
    truth = prof.evaluate(np.arange(n + 1) * dt)
    x = np.concatenate([truth.vel_body[0], truth.euler[0], truth.pos_ned[0]])
    g = prof.gravity
    states = [x]
    for k in range(n):
        i = 2 * k
        k1 = _study_rhs(x, imu[i], g)
        k2 = _study_rhs(x + 0.5 * dt * k1, imu[i + 1], g)
        k3 = _study_rhs(x + 0.5 * dt * k2, imu[i + 1], g)
        k4 = _study_rhs(x + dt * k3, imu[i + 2], g)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        states.append(x)
    X = np.array(states)
    att_err = np.degrees(np.abs(_wrap(X[:, 3:6] - truth.euler)))
    vel_ned = np.einsum("nij,nj->ni", euler2dcm(X[:, 3:6]), X[:, :3])
    assert att_err.max() < 0.01
    assert np.abs(X[:, :3] - truth.vel_body).max() < 1e-3
    assert np.abs(vel_ned - truth.vel_ned).max() < 1e-3
    assert np.abs(X[:, 6:9] - truth.pos_ned).max() < 0.05
    # the flight did move: the check above is not trivially satisfied
    assert np.ptp(truth.euler[:, 0]) > np.radians(40) and np.ptp(truth.pos_ned[:, 0]) > 1000


@pytest.mark.parametrize("name", ["m1", "m2", "m3"])
def test_study_body_velocity_equations_hold(name):
    prof = make_profile(name, seed=0)
    t = prof.sample_times()
    tr, h = prof.evaluate(t), 1e-4
    ev = {k: prof.evaluate(t + k * h) for k in (-2, -1, 1, 2)}

    def ddt(attr, wrap=lambda x: x):
        """4th-order central difference."""
        f = {k: getattr(e, attr) for k, e in ev.items()}
        return (8 * wrap(f[1] - f[-1]) - wrap(f[2] - f[-2])) / (12 * h)

    du, deul, dpos = ddt("vel_body"), ddt("euler", _wrap), ddt("pos_ned")
    rhs = np.array([_study_rhs(np.concatenate([tr.vel_body[i], tr.euler[i], [0, 0, 0]]),
                               np.concatenate([tr.gyro[i], tr.accel[i]]), tr.gravity)
                    for i in range(len(t))])
    assert np.abs(du - rhs[:, :3]).max() < 1e-6
    assert np.abs(deul - rhs[:, 3:6]).max() < 1e-7
    assert np.abs(dpos - rhs[:, 6:9]).max() < 1e-5
    assert tr.gravity == STUDY_GRAVITY
    assert 1090 <= len(t) <= 1110
    assert np.allclose(tr.airspeed.mean(), 50.0, atol=2.0)


def test_study_maneuvers_have_the_study_shapes():
    rates = {}
    for name in ("m1", "m2", "m3"):
        tr = make_profile(name, seed=0).evaluate(make_profile(name).sample_times())
        rates[name] = np.degrees(np.abs(tr.gyro).max(axis=0))
        if name == "m3":
            roll = np.degrees(tr.euler[:, 0])
            # negative roll first, positive later
            assert roll[:500].min() < -20 and roll[:500].max() < 5 and roll[550:].max() > 20
            assert np.argmin(tr.euler[:, 1]) < np.argmax(tr.euler[:, 1])
    assert rates["m1"].max() < 2.0                       # almost no excitation
    assert rates["m2"][1] > 20.0 and rates["m2"][0] < 2.0  # longitudinal only
    assert rates["m3"][0] > 10.0 and rates["m3"][2] > 3.0  # lateral-directional too


def test_position_quadrature_consistent_and_derivatives_exact():
    prof = make_profile("copter", seed=2)
    t = np.sort(np.random.default_rng(0).uniform(0, prof.duration_s, 500))
    whole = prof.position_ned(t)
    parts = np.vstack([prof.position_ned(t[:200]), prof.position_ned(t[200:])])
    assert np.abs(whole - parts).max() < 1e-9
    tr, h = prof.evaluate(t), 1e-4
    acc = (prof.evaluate(t + h).vel_ned - prof.evaluate(t - h).vel_ned) / (2 * h)
    assert np.abs(acc - tr.accel_ned).max() < 1e-6
    f = np.einsum("nji,nj->ni", tr.dcm, tr.accel_ned - [0, 0, tr.gravity])
    assert np.abs(f - tr.accel).max() < 1e-12
    # ideal rotorcraft: thrust along body z only
    assert np.abs(tr.accel[:, :2]).max() < 1e-9
    assert tr.accel[:, 2].max() < -5.0


@pytest.mark.parametrize("name", ["plane", "copter"])
def test_long_profiles_excite_every_axis(name):
    prof = make_profile(name, seed=0)
    assert prof.duration_s >= 180
    tr = prof.evaluate(prof.sample_times(10.0))
    assert np.all(np.std(tr.gyro, axis=0) > np.radians(2.0))
    yaw = np.unwrap(tr.euler[:, 2])
    assert np.ptp(yaw) > np.radians(270)                    # many headings: biases separable
    assert np.ptp(tr.pos_ned[:, 2]) > 15                     # climbs and descents
    assert np.degrees(np.abs(tr.euler[:, :2])).max() < 60    # a flyable vehicle
    if name == "plane":
        assert np.std(tr.accel[:, 0]) > 0.3 and np.std(tr.accel[:, 1]) > 0.1


def test_make_profile_names_seeds_wind_and_errors():
    assert set(PROFILE_NAMES) == {"m1", "m2", "m3", "plane", "copter", "copter_cal"}
    a = make_profile("PLANE", seed=5).evaluate(np.linspace(0, 60, 50))
    b = make_profile("plane", seed=5).evaluate(np.linspace(0, 60, 50))
    c = make_profile("plane", seed=6).evaluate(np.linspace(0, 60, 50))
    assert np.array_equal(a.gyro, b.gyro) and not np.allclose(a.gyro, c.gyro)
    w = make_profile("m1", seed=0, wind_ned=(5.0, 0.0, 0.0))
    tw = w.evaluate(np.array([0.0, 10.0]))
    assert np.allclose(tw.airspeed, np.linalg.norm(tw.vel_ned - [5.0, 0, 0], axis=1))
    assert make_profile("m2", duration_s=20.0).sample_times(10.0)[-1] == pytest.approx(20.0)
    with pytest.raises(ValueError, match="unknown profile"):
        make_profile("glider")
    with pytest.raises(ValueError):
        make_profile("m1", duration_s=-1.0)
