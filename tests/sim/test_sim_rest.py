"""Rest periods on the ground and the gyro-bias ramp (fprlog/sim/rest.py, both engines).

The default flights (no rest, no ramp) are compared with fingerprints taken before the
feature existed (tests/sim/_fingerprint.py), less the air data that issue 22 changed.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fprlog.cli import main
from fprlog.faults import detect_faults
from fprlog.geodesy import earth_rate_ned, normal_gravity
from fprlog.prepare import prepare
from fprlog.rotations import euler2dcm
from fprlog.sim.flight import simulate_flight
from fprlog.sim.rest import REST_GAP_S

from _fingerprint import (CASES, DATA, fingerprint, simulate,  # noqa: I001 (tests/sim on path)
                          without_air_data)

GYRO = ("gyro_x", "gyro_y", "gyro_z")
ACCEL = ("accel_x", "accel_y", "accel_z")


def _close(a, b, path=""):
    if isinstance(a, dict):
        assert isinstance(b, dict) and sorted(a) == sorted(b), path
        for k in a:
            _close(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _close(x, y, f"{path}[{i}]")
    elif isinstance(a, float) or isinstance(b, float):
        assert a is not None and b is not None, path
        assert math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12), (path, a, b)
    else:
        assert a == b, (path, a, b)


@pytest.mark.parametrize("name", list(CASES))
def test_default_flights_unchanged(name):
    engine, kw = CASES[name]
    if engine == "jsbsim":
        pytest.importorskip("jsbsim")
    ref = json.loads(DATA.read_text(encoding="utf-8"))[name]
    _close(without_air_data(fingerprint(simulate(engine, kw))), without_air_data(ref), name)


@pytest.fixture(scope="module")
def rested():
    kw = dict(seed=4, noise="mems", duration_s=40.0)
    return (simulate_flight("plane", rest_s=(60.0, 30.0), **kw), simulate_flight("plane", **kw))


def _window(stream, w):
    return (stream.time >= w[0] - 1e-9) & (stream.time <= w[1] + 1e-9)


def _check_rest_imu(flight, gravity_of, lat_of):
    """Per window: mean gyro - gain x body Earth rate = the true bias within 4 standard
    errors; |(mean accel - bias) / gain| = local gravity within 4 standard errors."""
    imu, truth, err = flight.log.imu[0], flight.truth, flight.errors
    noise = truth["imu_noise"]
    assert len(truth["rest_windows"]) == len(truth["rest_gyro_bias"]) >= 1
    for w, rb in zip(truth["rest_windows"], truth["rest_gyro_bias"]):
        m = _window(imu, w)
        n = int(m.sum())
        c_nb = euler2dcm(np.array(rb["euler_rad"]))[0]
        omega_b = c_nb.T @ earth_rate_ned(lat_of(rb))         # independent of the engine
        gyro = imu.stack(GYRO)[m]
        bias = np.array([rb[f"gyro_bias_{a}"] for a in "xyz"])
        se = noise["gyro_sigma"] / math.sqrt(n)
        assert np.all(np.abs(gyro.mean(axis=0) - err.gyro_gain * omega_b - bias) < 4 * se + 1e-12)
        assert np.allclose(rb["earth_rate_body_radps"], omega_b, atol=1e-15)
        accel = (imu.stack(ACCEL)[m].mean(axis=0) - rb["accel_bias_mean"]) / err.accel_gain
        se_a = noise["accel_sigma"] / math.sqrt(n) / np.min(err.accel_gain)
        assert abs(np.linalg.norm(accel) - gravity_of(rb)) < 4 * se_a + 1e-12
        # a still vehicle: ground attitude a degree or two off level, heading constant
        assert abs(rb["euler_rad"][0]) <= math.radians(1.5) + 1e-12
        assert abs(rb["euler_rad"][1]) <= math.radians(2.0) + 1e-12


def test_rest_gyro_mean_is_bias_and_specific_force_is_gravity(rested):
    f, _ = rested
    _check_rest_imu(f, lambda rb: f.truth["gravity_mps2"],
                    lambda rb: f.truth["reference"]["lat_deg"])


def test_rest_windows_gaps_and_the_flight_unchanged(rested):
    f, plain = rested
    b, dur, t = 10.0, 40.0, f.truth
    pre1, f0 = b + 60.0, b + 60.0 + REST_GAP_S
    post0 = f0 + dur + REST_GAP_S
    assert t["rest_windows"] == [[b, pre1], [post0, post0 + 30.0]]
    assert t["rest"]["flight_window"] == [f0, f0 + dur] and t["boot_time_s"] == f0
    assert t["imu_samples"] == len(f.log.imu[0]) == len(plain.log.imu[0]) + 50 * 90 + 2
    for name, s in f.log.streams():                   # no sample of any stream in the gaps
        gap = ((s.time > pre1 + 1e-9) & (s.time < f0 - 1e-9)) | \
              ((s.time > f0 + dur + 1e-9) & (s.time < post0 - 1e-9))
        assert not gap.any(), name
    for name, s in plain.log.streams():               # the flight: the same samples, shifted
        r = dict(f.log.streams())[name]
        m = _window(r, [f0, f0 + dur])
        np.testing.assert_allclose(r.time[m], s.time + (f0 - b), atol=1e-9)
        for c in s.columns:
            assert np.array_equal(r[c][m], s[c]), (name, c)
    # GPS at rest: zero velocity plus noise, the ground below the flight's first point
    gps = f.log.gps[0]
    m = _window(gps, t["rest_windows"][0])
    assert np.all(np.abs(gps.stack(("vel_n", "vel_e", "vel_d"))[m]) < 5 * 0.12)
    assert abs(np.mean(gps["height"][m]) - t["home_height_m"]) < 6.0
    assert abs(np.mean(gps["lat"][m]) - plain.log.gps[0]["lat"][0]) < 1e-4
    att = f.log.attitude
    m = _window(att, t["rest_windows"][0])
    assert abs(np.mean(att["yaw"][m]) - plain.log.attitude["yaw"][0]) < math.radians(4.0)
    assert len(f.trajectory) == len(f.log.imu[0])
    assert len(f.extras["att_rates"]) == len(f.extras["global_position"]) == len(att)


def test_drift_continues_through_rest_and_ramp_is_linear():
    ramp = (2e-5, -1e-5, 0.0)
    f = simulate_flight("copter", seed=2, noise="mems", duration_s=30.0, bias_drift=True,
                        rest_s=(30.0, 30.0), gyro_bias_ramp=ramp)
    t, err = f.truth, f.errors
    r = t["gyro_bias_ramp"]
    f0 = t["rest"]["flight_window"][0]
    assert r["rate"] == list(ramp) and r["t_ref_s"] == f0
    _check_rest_imu(f, lambda rb: t["gravity_mps2"], lambda rb: t["reference"]["lat_deg"])
    walk = 1e-4 * math.sqrt(30.0 + 30.0)                # random-walk spread over rest + gap
    for w, rb in zip(t["rest_windows"], t["rest_gyro_bias"]):
        mid = 0.5 * (w[0] + w[1])
        lin = err.gyro_bias + np.array(ramp) * (mid - f0)
        got = np.array([rb[f"gyro_bias_{a}"] for a in "xyz"])
        assert np.all(np.abs(got - lin) < 5 * walk)
    assert np.allclose(r["bias_at_log_start"], t["rest_gyro_bias"][0]["start"], atol=1e-15)
    assert np.allclose(r["bias_at_log_end"], t["rest_gyro_bias"][1]["end"], atol=1e-15)
    # the ramp without rest: the gyro is the plain flight's plus ramp x (t - t0)
    plain = simulate_flight("m1", seed=1)
    ramped = simulate_flight("m1", seed=1, gyro_bias_ramp=1e-4)
    imu_t = plain.log.imu[0].time
    dt = imu_t - imu_t[0]
    for c in GYRO:
        np.testing.assert_allclose(ramped.log.imu[0][c], plain.log.imu[0][c] + 1e-4 * dt,
                                   rtol=0, atol=1e-15)
    assert "rest_windows" not in ramped.truth
    assert ramped.truth["gyro_bias_ramp"]["rate"] == [1e-4] * 3


def test_no_faults_and_no_segment_across_the_gaps(rested):
    from fprlog.timestamps import data_gaps, gap_threshold

    f, _ = rested
    prep = prepare(f.log)
    assert detect_faults(prep) == []
    gaps = data_gaps(prep.t_imu, gap_threshold(prep.t_imu, 3.0, 0.1))
    assert [(round(a, 6), round(b, 6)) for a, b in gaps] == [(70.0, 100.0), (140.0, 170.0)]


@pytest.mark.parametrize("bad", [(-1.0, 0.0), (1.0,), (float("nan"), 1.0)])
def test_bad_rest_and_ramp_raise(bad):
    with pytest.raises(ValueError):
        simulate_flight("m1", seed=0, rest_s=bad)
    with pytest.raises(ValueError):
        simulate_flight("m1", seed=0, gyro_bias_ramp=(1.0, 2.0))


def test_cli_rest_flag_writes_windows_and_a_disarmed_rest(tmp_path, capsys):
    from fprlog.io.registry import read_log

    out = tmp_path / "r.tlog"
    assert main(["simulate", str(out), "--profile", "m1", "--seed", "1", "--rest-s", "20,10",
                 "--gyro-bias-ramp", "1e-5,0,0"]) == 0
    truth = json.loads(out.with_name("r.truth.json").read_text())
    assert truth["rest_windows"] == [[10.0, 30.0], [145.0, 155.0]]
    assert truth["gyro_bias_ramp"]["rate"] == [1e-5, 0.0, 0.0]
    assert "rest on the ground" in capsys.readouterr().out
    log = read_log(out)
    assert log.imu[0].time[0] == pytest.approx(10.0)
    assert log.imu[0].time[-1] == pytest.approx(155.0)
    state = log.extra.get("vehicle_state")
    if state is not None:                               # readers that give the armed state
        assert list(state.time) == [10.0, 60.0, 145.0] and list(state["armed"]) == [0, 1, 0]
    assert main(["simulate", str(tmp_path / "x.tlog"), "--profile", "m1", "--seed", "1",
                 "--rest-s", "5"]) == 2
    assert "--rest-s" in capsys.readouterr().err


def test_jsbsim_rest():
    pytest.importorskip("jsbsim")
    from fprlog.sim.jsbsim_engine import simulate_jsbsim_flight

    kw = dict(seed=6, duration_s=10.0, turbulence="none")
    f = simulate_jsbsim_flight("c172p", rest_s=(20.0, 20.0), **kw)
    plain = simulate_jsbsim_flight("c172p", **kw)
    home = f.truth["home_height_m"]
    _check_rest_imu(f, lambda rb: float(normal_gravity(rb["position"]["lat_deg"], home)),
                    lambda rb: rb["position"]["lat_deg"])
    f0 = 10.0 + 20.0 + REST_GAP_S
    post0 = f0 + 10.0 + REST_GAP_S
    assert f.truth["rest_windows"] == [[10.0, 30.0], [post0, post0 + 20.0]]
    m = _window(f.log.imu[0], f.truth["rest"]["flight_window"])
    for c in GYRO + ACCEL:
        assert np.array_equal(f.log.imu[0][c][m], plain.log.imu[0][c])
    pre = f.truth["rest_gyro_bias"][0]
    assert pre["position"]["height_m"] == pytest.approx(home, abs=1e-6)
    assert abs(pre["euler_rad"][2] - plain.trajectory.euler[0, 2]) < 1e-12
    assert np.allclose(f.trajectory.gyro[:10], pre["earth_rate_body_radps"], atol=1e-15)
