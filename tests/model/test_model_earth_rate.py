"""The navigation form on a rotating Earth: Earth rate and Coriolis in the kernel.

A strapdown IMU that sits still, or moves at constant velocity over the ground,
senses the Earth's rotation (7.29e-5 rad/s) and, when moving, must supply the
Coriolis acceleration ``2 Omega x v``. With the Earth rate in the segment the model
keeps such a vehicle's attitude and velocity constant; without it the attitude
drifts by ``|Omega| t`` (Titterton & Weston 2004, sec. 3.4.2).
"""

import numpy as np
import pytest

from fprlog.geodesy import WGS84_OMEGA_E, earth_rate_ned
from fprlog.model.problem import OutputErrorProblem
from fprlog.model.segment import MeasurementGroup, Segment

G = 9.79
T_S = 60.0
RATE_HZ = 50.0


def _rot_z(yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _constant_motion(lat_deg, vel_ned, yaw, earth_rotation):
    """A level vehicle at constant NED velocity: the IMU it carries and the true outputs."""
    omega = earth_rate_ned(lat_deg)
    c_nb = _rot_z(yaw)
    t = np.arange(int(T_S * RATE_HZ) + 1) / RATE_HZ
    v = np.asarray(vel_ned, float)
    gyro = np.tile(c_nb.T @ omega, (t.size, 1))
    # 0 = C f + g - 2 Omega x v  ->  f = C^T (2 Omega x v - g)
    accel = np.tile(c_nb.T @ (2.0 * np.cross(omega, v) - np.array([0.0, 0.0, G])), (t.size, 1))
    t_out = t[::10]
    pos = t_out[:, None] * v[None, :]
    groups = [MeasurementGroup("gps", t_out, {"pos_n": pos[:, 0], "pos_e": pos[:, 1],
                                              "pos_d": pos[:, 2]}, {"pos_n": 1.0, "pos_e": 1.0,
                                                                    "pos_d": 1.0}),
              MeasurementGroup("attitude", t_out, {"roll": np.zeros(t_out.size),
                                                   "pitch": np.zeros(t_out.size),
                                                   "yaw": np.full(t_out.size, yaw)},
                               {"roll": 1e-3, "pitch": 1e-3, "yaw": 1e-3})]
    x0 = np.array([*v, 0.0, 0.0, yaw, 0.0, 0.0, 0.0])
    seg = Segment(t, gyro, accel, G, x0, groups, label="still",
                  earth_rate_ned=omega if earth_rotation else np.zeros(3))
    return OutputErrorProblem(seg, estimate=["gyro_bias_x"])


@pytest.mark.parametrize("lat_deg", [-19.87, 0.0, 37.6, 78.0])
@pytest.mark.parametrize("vel_ned, yaw", [((0.0, 0.0, 0.0), 0.0), ((40.0, -25.0, -3.0), 1.1)])
def test_earth_rate_and_coriolis_keep_constant_motion_constant(lat_deg, vel_ned, yaw):
    """Position error (m) and attitude error (rad) after 60 s below rounding-level bounds."""
    prob = _constant_motion(lat_deg, vel_ned, yaw, earth_rotation=True)
    err = prob.predict(prob.x_nominal) - prob.measurements()
    for name, s in zip(prob.output_names, prob.output_slices):
        e = err[s]
        if name == "yaw":
            e = (e + np.pi) % (2 * np.pi) - np.pi
        bound = 1e-6 if name in ("roll", "pitch", "yaw") else 1e-4
        assert np.max(np.abs(e)) < bound, (name, np.max(np.abs(e)))


def test_without_earth_rate_the_attitude_drifts_by_the_earth_rate():
    """Flat-earth model on a rotating-Earth IMU: tilt grows as |Omega_horizontal| t (rad)."""
    lat = 37.6
    prob = _constant_motion(lat, (0.0, 0.0, 0.0), 0.0, earth_rotation=False)
    err = prob.predict(prob.x_nominal) - prob.measurements()
    roll = err[prob.output_slices[prob.output_names.index("roll")]]
    expected = WGS84_OMEGA_E * np.cos(np.radians(lat)) * T_S
    assert abs(abs(roll[-1]) - expected) < 0.02 * expected


@pytest.mark.parametrize("lat_deg, expected", [
    (0.0, (7.292115e-5, 0.0, 0.0)),
    (90.0, (0.0, 0.0, -7.292115e-5)),
    (-30.0, (7.292115e-5 * np.sqrt(3) / 2, 0.0, 7.292115e-5 / 2)),
])
def test_earth_rate_ned_reference_values(lat_deg, expected):
    """Reference table, tolerance 1e-12 rad/s."""
    np.testing.assert_allclose(earth_rate_ned(lat_deg), expected, atol=1e-12)
