"""Kernel pieces: the branch-free atan2 of the vectorised output pass."""

import numpy as np
import pytest
from numba import njit

from fprlog.model.kernels import _atan2_real


@njit(error_model="numpy")
def _atan2_loop(y, x):
    out = np.empty(y.size)
    for i in range(y.size):
        out[i] = _atan2_real(y[i], x[i])
    return out


def _ulps(a, b):
    return np.abs(a - b) / np.spacing(np.maximum(np.abs(b), np.finfo(float).tiny))


def test_atan2_real_matches_libm_within_two_ulp_on_random_inputs():
    rng = np.random.default_rng(7)
    y = rng.normal(size=200_000) * 10.0 ** rng.uniform(-8, 8, 200_000)
    x = rng.normal(size=200_000) * 10.0 ** rng.uniform(-8, 8, 200_000)
    assert _ulps(_atan2_loop(y, x), np.arctan2(y, x)).max() <= 2.0


@pytest.mark.parametrize("y, x, expected", [
    (0.0, 1.0, 0.0), (1.0, 1.0, np.pi / 4), (1.0, 0.0, np.pi / 2), (1.0, -1.0, 3 * np.pi / 4),
    (0.0, -1.0, np.pi), (-1.0, -1.0, -3 * np.pi / 4), (-1.0, 0.0, -np.pi / 2),
    (-1.0, 1.0, -np.pi / 4), (0.0, 0.0, 0.0), (0.66, 1.0, np.arctan(0.66)),
    (1.0, 0.66, np.arctan2(1.0, 0.66)), (1e-300, 1.0, 1e-300),
])
def test_atan2_real_axes_diagonals_and_branch_edges(y, x, expected):
    # tolerance: 2 ulp of the expected angle (rad)
    got = _atan2_loop(np.array([y]), np.array([x]))[0]
    assert abs(got - expected) <= 2 * np.spacing(max(abs(expected), np.finfo(float).tiny))


def _air_segment(t, airspeed):
    """A short level segment with the airspeed observed both as ``airspeed`` (V_T) and as
    the pitot channel, at the same times."""
    from fprlog.model.segment import MeasurementGroup, Segment

    n = t.size
    gyro, accel = np.zeros((n, 3)), np.tile([0.0, 0.0, -9.81], (n, 1))
    gps = MeasurementGroup("gps", t, {"pos_n": 20.0 * t, "pos_e": 0 * t, "pos_d": 0 * t})
    air = MeasurementGroup("air", t, {"airspeed": airspeed, "pitot_airspeed": airspeed})
    x0 = np.array([20.0, 0, 0, 0, 0, 0, 0, 0, 0])
    return Segment(t, gyro, accel, 9.81, x0, [gps, air], label="air")


@pytest.mark.parametrize("gain, bias", [(1.0, 0.0), (1.16, 0.0), (0.86, 4.0), (1.1, -7.5)])
def test_pitot_channel_is_linear_in_pressure(gain, bias):
    """The pitot channel's model value is sqrt(gain V_T^2 + bias) of the airspeed channel's
    V_T (tolerance 1e-9 m/s)."""
    from fprlog.model.problem import OutputErrorProblem

    t = np.linspace(0.0, 10.0, 101)
    seg = _air_segment(t, np.full(t.size, 20.0))
    prob = OutputErrorProblem(seg, estimate=["out.pitot_airspeed.gain", "out.pitot_airspeed.bias",
                                             "wind_n", "wind_e"])
    theta = np.array([gain, bias, 3.0, -2.0])
    y = prob.predict(theta)
    rows = {ch: sl for ch, _, sl in prob.output_rows()}
    vt = y[rows["airspeed"]]
    assert np.allclose(y[rows["pitot_airspeed"]], np.sqrt(gain * vt ** 2 + bias), atol=1e-9)
    assert np.allclose(vt, np.hypot(20.0 - 3.0, 2.0), atol=1e-6)


def _nav_problem():
    from fprlog.model.parameters import IMU_PARAMS
    from fprlog.model.problem import OutputErrorProblem
    from fprlog.sim.flight import simulate_flight
    from fprlog.sim.simdata import nav_segments

    flight = simulate_flight("m3", seed=3, noise="mems", imu_rate=50, errors="random")
    prob = OutputErrorProblem(nav_segments(flight, 3), form="nav",
                              estimate=list(IMU_PARAMS) + ["wind_n", "seg1.roll"])
    return prob, prob.x_nominal + 0.1 * prob.scale


def test_every_path_through_the_problem_uses_the_one_compiled_signature():
    """Residuals, batches, Jacobians and IMU replays all call :func:`sweep` with
    :data:`SIGNATURE`'s types: a second signature would cost a second compile."""
    from fprlog.model.kernels import SIGNATURE, sweep

    prob, theta = _nav_problem()
    prob.residuals(theta)
    prob.residuals_batch(np.tile(theta, (5, 1)))
    prob.residuals_and_jacobian(theta)
    prob.residuals_and_jacobian(theta, central=False)
    prob.imu_replays(theta, 2)
    assert sweep.signatures == [SIGNATURE]


def test_threads_give_the_same_residuals_bit_for_bit_as_one_thread():
    """Segments and trajectory blocks on threads write disjoint rows: the result cannot
    depend on the number of threads (nor on alignment: no fast-math)."""
    from fprlog.threads import single_threaded

    prob, theta = _nav_problem()
    thetas = theta + np.outer(np.linspace(-1, 1, 7), 0.05 * prob.scale)
    many = prob.residuals_batch(thetas)
    r_many, J_many = prob.residuals_and_jacobian(theta)
    with single_threaded():
        one = prob.residuals_batch(thetas)
        r_one, J_one = prob.residuals_and_jacobian(theta)
    np.testing.assert_array_equal(many, one)
    np.testing.assert_array_equal(J_many, J_one)
    np.testing.assert_array_equal(r_many, r_one)


def test_a_first_run_compiles_the_kernel_in_another_process_and_loads_it(tmp_path):
    """``fprlog.jit.compile_elsewhere`` fills an empty cache from a child process; the
    waiting ``compile_sweep`` then loads the kernel (a cache hit, no compile here)."""
    import os
    import subprocess
    import sys

    code = ("from fprlog.jit import compile_elsewhere\n"
            "from fprlog.model.kernels import compile_sweep, sweep\n"
            "job = compile_elsewhere(['fprlog.model.kernels:compile_sweep'])\n"
            "compile_sweep(job); job[0].wait(); assert job[0].returncode == 0\n"
            "st = sweep.stats; print(sum(st.cache_hits.values()), sum(st.cache_misses.values()),"
            " compile_elsewhere([]))")
    env = {**os.environ, "FPRLOG_CACHE_DIR": str(tmp_path / "cache")}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["1", "0", "[]"]
