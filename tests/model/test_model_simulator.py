"""The model against the independent simulator: noise-free flights, exact truth.

IMU rate 50 Hz for fixed wings (a usual logged rate): the 4th-order integration
error is then ~1e-5 m in position over a minute (table in docs/model.md), below
1e-6 of the signals, while 20 Hz leaves ~3e-4 m. The multirotor's attitude steps
are faster and need 100 Hz for the same margin (ArduCopter logs 400 Hz). The fixed
wings fly a perfect pitot (``pitot="none"``: indicated airspeed without scale or offset
error), since the kinematics are under test here, not the air-data calibration.
"""

import numpy as np
import pytest

from fprlog.optimizers import minimize
from fprlog.model.parameters import IMU_PARAMS
from fprlog.model.problem import OutputErrorProblem
from fprlog.sim.aiding import GpsNoise
from fprlog.sim.flight import simulate_flight
from fprlog.sim.simdata import body_segment, nav_segments

RATE = 50.0
#: multirotor attitude steps are faster: 100 Hz keeps their integration error < 1e-6
COPTER_RATE = 100.0


def _truth(flight):
    p = flight.errors.as_params()
    return np.array([p[n] for n in IMU_PARAMS])


def _relative_errors(problem, theta):
    """RMS model error of each channel over the size of the signal it belongs to.

    The scale is the RMS magnitude of the channel's vector (position or velocity,
    all axes together), 1 rad for angles: a hover's east position may be ~0 while
    the flight covers tens of metres.
    """
    from fprlog.model.channels import CHANNEL_UNITS

    y = problem.predict(theta)
    ym = problem.measurements()
    power = {}
    for name, s in zip(problem.output_names, problem.output_slices):
        unit = CHANNEL_UNITS[name]
        power[unit] = power.get(unit, 0.0) + np.mean(ym[s] ** 2)
    out = {}
    for name, s in zip(problem.output_names, problem.output_slices):
        d = y[s] - ym[s]
        if name in ("roll", "yaw", "course"):
            d = (d + np.pi) % (2 * np.pi) - np.pi
        unit = CHANNEL_UNITS[name]
        scale = 1.0 if unit == "rad" else np.sqrt(power[unit])
        out[name] = np.sqrt(np.mean(d**2)) / scale
    return out


@pytest.fixture(scope="module")
def plane_flight():
    return simulate_flight("plane", seed=3, noise=0.0, aux_noise=0.0, imu_rate=RATE,
                           duration_s=60.0, errors="random", pitot="none")


@pytest.fixture(scope="module")
def copter_flight():
    return simulate_flight("copter", seed=4, noise=0.0, aux_noise=0.0, imu_rate=COPTER_RATE,
                           duration_s=40.0, errors="random")


@pytest.mark.parametrize("which", ["plane_flight", "copter_flight"])
def test_nav_form_true_parameters_fit_noise_free_flight(which, request):
    flight = request.getfixturevalue(which)
    (seg,) = nav_segments(flight, exact_initial_state=True, attitude_sigma=0.01)
    prob = OutputErrorProblem(seg, form="nav", sigma={"pitot_airspeed": 0.1})
    rel = _relative_errors(prob, _truth(flight))
    assert set(rel) >= {"pos_n", "pos_e", "pos_d", "vel_n", "vel_e", "roll", "pitch", "yaw"}
    assert max(rel.values()) < 1e-6, rel
    # and the nominal (uncorrected) sensors do not fit: the check can fail
    assert max(_relative_errors(prob, prob.x_nominal).values()) > 1e-4


def test_body_form_true_parameters_fit_noise_free_flight():
    # the study's body form is a flat, non-rotating Earth model
    flight = simulate_flight("m3", seed=5, noise=0.0, aux_noise=0.0, imu_rate=RATE,
                             errors="random", earth_rotation=False)
    seg = body_segment(flight, outputs=("pos_n", "pos_e", "pos_d", "airspeed", "alpha", "beta",
                                        "roll", "pitch", "yaw", "vel_u", "vel_v", "vel_w"))
    prob = OutputErrorProblem(seg, form="body", ranges="study", sigma={
        "pos_n": 1, "pos_e": 1, "pos_d": 1, "airspeed": 0.1, "alpha": 0.01, "beta": 0.01,
        "roll": 0.01, "pitch": 0.01, "yaw": 0.01, "vel_u": 0.1, "vel_v": 0.1, "vel_w": 0.1})
    rel = _relative_errors(prob, _truth(flight))
    assert max(rel.values()) < 1e-6, rel


@pytest.fixture(scope="module")
def m3_flight():
    return simulate_flight("m3", seed=3, noise=0.0, aux_noise=0.0, imu_rate=RATE,
                           errors="random", pitot="none")


def test_gauss_newton_returns_twelve_parameters(m3_flight):
    """M3 excites all 12 (the first minute of ``plane`` leaves gyro_gain_x almost unseen,
    and a multirotor's thrust-only specific force never shows accel_gain_x|y)."""
    (seg,) = nav_segments(m3_flight, exact_initial_state=True, attitude_sigma=0.01)
    prob = OutputErrorProblem(seg, form="nav", sigma={"pitot_airspeed": 0.1})
    truth = _truth(m3_flight)
    rng = np.random.default_rng(0)
    # plain Gauss-Newton from 5 % of the MEMS ranges away ...
    start = truth + rng.uniform(-0.05, 0.05, truth.size) * prob.scale
    x = minimize(prob, start, method="gauss-newton", options={"max_iter": 10}).x
    assert np.max(np.abs(x - truth)) < 1e-6
    assert np.max(np.abs(start - truth)) > 1e-3
    # ... and the bounded Levenberg-Marquardt fit from anywhere in half the ranges
    start = truth + rng.uniform(-0.5, 0.5, truth.size) * prob.scale
    x = minimize(prob, start, method="levenberg-marquardt", options={"max_iter": 60}).x
    assert np.max(np.abs(x - truth)) < 1e-6


def test_gps_latency_is_recovered_as_time_offset():
    flight = simulate_flight("m3", seed=6, noise=0.0, aux_noise=0.0, imu_rate=RATE,
                             errors="random", gps=GpsNoise(latency=0.12), pitot="none")
    (seg,) = nav_segments(flight, exact_initial_state=True, attitude_sigma=0.01)
    names = list(IMU_PARAMS) + ["gps_time_offset"]
    prob = OutputErrorProblem(seg, form="nav", estimate=names, sigma={"pitot_airspeed": 0.1})
    truth = np.append(_truth(flight), 0.12)
    start = truth.copy()
    start[-1] = 0.0
    x = minimize(prob, start, method="gauss-newton", options={"max_iter": 10}).x
    assert x[-1] == pytest.approx(0.12, abs=1e-6)
    assert np.max(np.abs(x[:-1] - truth[:-1])) < 1e-6


def test_wind_is_recovered_from_airspeed():
    wind = (4.0, -3.0, 0.0)
    flight = simulate_flight("m3", seed=7, noise=0.0, aux_noise=0.0, imu_rate=RATE,
                             errors="none", wind_ned=wind, pitot="none")
    (seg,) = nav_segments(flight, exact_initial_state=True, attitude_sigma=0.01)
    prob = OutputErrorProblem(seg, form="nav", estimate=["wind_n", "wind_e"],
                              sigma={"pitot_airspeed": 0.1})
    x = minimize(prob, np.zeros(2), method="gauss-newton", options={"max_iter": 10}).x
    np.testing.assert_allclose(x, wind[:2], atol=1e-6)
