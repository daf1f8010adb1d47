"""The simulated GPS measures its antenna (fprlog/sim/antenna.py): own engine, JSBSim, the
rest windows, the parameters declaring it, the ULog writer's names and ``fprlog simulate``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fprlog.cli import main
from fprlog.geodesy import geodetic2ned
from fprlog.io import read_log
from fprlog.rotations import euler2dcm
from fprlog.sim.antenna import antenna_motion, lever_params
from fprlog.sim.flight import simulate_flight
from fprlog.sim.writers import write_log

LEVER = np.array([0.3, 0.05, -0.2])


def test_antenna_motion_is_rotated_offset_and_rate_cross_offset():
    euler = np.array([[0.0, 0.0, np.pi / 2], [np.pi / 2, 0.0, 0.0]])
    rate = np.array([[0.0, 0.0, 0.1], [0.2, 0.0, 0.0]])
    p, v = antenna_motion(np.zeros((2, 3)), np.zeros((2, 3)), euler, rate, LEVER)
    # yaw 90 deg: body x points east, body y south (omega x r = (-0.005, 0.03, 0) in body)
    assert np.allclose(p[0], [-0.05, 0.3, -0.2]) and np.allclose(v[0], [-0.03, -0.005, 0.0])
    # roll 90 deg: body y points down, body z west (omega x r = (0, 0.04, 0.01) in body)
    assert np.allclose(p[1], [0.3, 0.2, 0.05]) and np.allclose(v[1], [0.0, -0.01, 0.04])
    same = antenna_motion(p, v, euler, rate, np.zeros(3))
    assert same[0] is p and same[1] is v


def _gps_ned(flight):
    g = flight.log.gps[0]
    ref = flight.trajectory.ref
    return g.time, np.column_stack(geodetic2ned(g["lat"], g["lon"], g["height"], *ref)), \
        np.column_stack([g["vel_n"], g["vel_e"], g["vel_d"]])


def _at(traj, t):
    i = np.searchsorted(traj.time, t - 1e-9)
    assert np.allclose(traj.time[i], t)
    return i


def _check_antenna(flight, rate):
    t, pos, vel = _gps_ned(flight)
    tr = flight.trajectory
    i = _at(tr, t)
    c = euler2dcm(tr.euler[i])
    assert np.allclose(pos, tr.pos_ned[i] + c @ LEVER, atol=1e-6)
    assert np.allclose(vel, tr.vel_ned[i] + np.einsum("nij,nj->ni", c, np.cross(rate[i], LEVER)),
                       atol=1e-6)


def test_own_engine_gps_at_the_antenna_and_the_parameters():
    flight = simulate_flight("plane", seed=2, duration_s=30.0, aux_noise=0.0, gps_lever=LEVER)
    _check_antenna(flight, flight.trajectory.gyro)           # the own engine's Earth-relative rate
    assert flight.truth["gps_lever_m"] == LEVER.tolist() and flight.truth["gps_lever_declared"]
    assert flight.log.params["GPS_POS1_X"] == 0.3 and flight.log.params["GPS_POS1_Z"] == -0.2
    hidden = simulate_flight("plane", seed=2, duration_s=30.0, gps_lever=LEVER,
                             gps_lever_declared=False)
    assert "GPS_POS1_X" not in hidden.log.params and not hidden.truth["gps_lever_declared"]
    plain = simulate_flight("plane", seed=2, duration_s=30.0)
    assert "gps_lever_m" not in plain.truth and "GPS_POS1_X" not in plain.log.params
    assert lever_params(np.zeros(3), True) == {}


def test_rest_windows_gps_at_the_antenna():
    flight = simulate_flight("plane", seed=3, duration_s=20.0, aux_noise=0.0, gps_lever=LEVER,
                             rest_s=(20.0, 0.0))
    t, pos, vel = _gps_ned(flight)
    a, b = flight.truth["rest_windows"][0]
    m = (t >= a) & (t <= b)
    att = flight.log.attitude
    ma = (att.time >= a) & (att.time <= b)
    euler = np.median(np.column_stack([att["roll"], att["pitch"], att["yaw"]])[ma], axis=0)
    c = euler2dcm(euler)
    ground = pos[m] - c @ LEVER                    # the IMU's point: the same at every fix
    assert np.ptp(ground, axis=0).max() < 1e-6 and np.abs(vel[m]).max() == 0.0
    assert np.linalg.norm(pos[m][0] - ground[0]) == pytest.approx(np.linalg.norm(LEVER))


def test_jsbsim_gps_at_the_antenna():
    pytest.importorskip("jsbsim")
    from fprlog.sim.jsbsim_engine import simulate_jsbsim_flight

    flight = simulate_jsbsim_flight("c172p", seed=5, duration_s=10.0, aux_noise=0.0,
                                    turbulence="none", gps_lever=LEVER)
    _check_antenna(flight, flight.extras["earth_relative_rates"])
    assert flight.truth["gps_lever_m"] == LEVER.tolist()
    assert flight.log.params["GPS_POS1_Y"] == 0.05


def test_ulog_writer_declares_the_px4_names(tmp_path):
    flight = simulate_flight("copter", seed=1, duration_s=10.0, gps_lever=LEVER)
    log_path, _ = write_log(flight, tmp_path / "f.ulg", "ulg")
    params = read_log(str(log_path)).params
    assert params["EKF2_GPS_POS_X"] == pytest.approx(0.3)
    assert params["EKF2_GPS_POS_Z"] == pytest.approx(-0.2)


def test_simulate_command_option(tmp_path, capsys):
    out = tmp_path / "f.bin"
    assert main(["simulate", str(out), "--profile", "copter", "--seed", "2", "--duration", "10",
                 "--gps-lever", "0.1,-0.05,-0.2", "--gps-lever-undeclared"]) == 0
    truth = json.loads((tmp_path / "f.truth.json").read_text())
    assert truth["gps_lever_m"] == [0.1, -0.05, -0.2] and truth["gps_lever_declared"] is False
    assert "GPS_POS1_X" not in read_log(str(out)).params
    assert ("GPS antenna: hidden offset (0.100, -0.050, -0.200) m from the IMU (body x, y, z), "
            "left out of the log's parameters") in capsys.readouterr().out
    assert main(["simulate", str(tmp_path / "g.bin"), "--profile", "copter",
                 "--gps-lever", "0.1,0.2"]) == 2
