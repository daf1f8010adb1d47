"""The kernel's GPS outputs at the antenna, against a direct numpy computation:
``p_ant = p + C r``, ``v_ant = v + C (omega x r)``, ground speed and course of ``v_ant``;
other groups' outputs stay at the IMU."""

import numpy as np

from fprlog.model.parameters import GPS_LEVER_PARAMS
from fprlog.model.problem import OutputErrorProblem
from fprlog.model.segment import MeasurementGroup
from fprlog.rotations import euler2dcm
from fprlog.sim.flight import simulate_flight
from fprlog.sim.simdata import nav_segments

LEVER = np.array([0.3, 0.05, -0.2])
GPS_CHANNELS = ("pos_n", "pos_e", "pos_d", "vel_n", "vel_e", "vel_d", "ground_speed", "course")


def _problem_pair():
    """Noise-free, error-free 40 s of the turning plane with the exact initial state, one
    segment with a GPS group of every GPS channel and a non-GPS group with a position; the
    model predicted with the lever arm 0 and LEVER."""
    flight = simulate_flight("plane", seed=3, noise=0.0, errors="none", aux_noise=0.0,
                             duration_s=40.0)
    seg = nav_segments(flight, 1, exact_initial_state=True)[0]
    t = seg.t[5:-5:10]                                  # on IMU samples, inside the segment
    zeros = np.zeros(t.size)
    seg.groups = [MeasurementGroup("gps", t, {ch: zeros for ch in GPS_CHANNELS}),
                  MeasurementGroup("attitude", t + 0.01, {"pos_n": zeros[:], "yaw": zeros[:]})]
    out = []
    for lever in (np.zeros(3), LEVER):
        prob = OutputErrorProblem([seg], estimate=[],
                                  nominal=dict(zip(GPS_LEVER_PARAMS, lever.tolist())))
        y = prob.predict(np.zeros(0))
        rows = prob.output_rows()           # (channel, times, rows): the GPS group first
        gps = {ch: y[s] for ch, _, s in rows[:len(GPS_CHANNELS)]}
        out.append((gps, [y[s] for _, _, s in rows[len(GPS_CHANNELS):]]))
    return flight, t, out


def test_antenna_outputs_match_numpy():
    flight, t, ((imu, _), (ant, _)) = _problem_pair()
    tr = flight.trajectory
    i = np.searchsorted(tr.time, t - 1e-9)
    assert np.allclose(tr.time[i], t)
    c = euler2dcm(tr.euler[i])
    dp = np.einsum("nij,j->ni", c, LEVER)
    dv = np.einsum("nij,nj->ni", c, np.cross(tr.gyro[i], LEVER))   # Earth-relative rate
    for k, ch in enumerate(("pos_n", "pos_e", "pos_d")):
        assert np.allclose(ant[ch] - imu[ch], dp[:, k], atol=2e-6)
    for k, ch in enumerate(("vel_n", "vel_e", "vel_d")):
        assert np.allclose(ant[ch] - imu[ch], dv[:, k], atol=2e-6)
    vn, ve = imu["vel_n"] + dv[:, 0], imu["vel_e"] + dv[:, 1]
    assert np.allclose(ant["ground_speed"], np.hypot(vn, ve), atol=2e-6)
    assert np.allclose(ant["course"], np.arctan2(ve, vn), atol=1e-7)
    # the lever arm matters here (tens of centimetres, centimetres per second)
    assert np.max(np.abs(dp)) > 0.2 and np.max(np.abs(dv)) > 0.01


def test_other_groups_stay_at_the_imu():
    _, _, ((_, imu_other), (_, ant_other)) = _problem_pair()
    assert len(ant_other) == 2
    for a, b in zip(ant_other, imu_other):
        assert np.array_equal(a, b)
