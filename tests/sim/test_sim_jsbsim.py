"""The JSBSim engine (fprlog/sim/jsbsim_engine.py, fprlog/sim/autopilot.py, ``--engine jsbsim``).

The strapdown check integrates the truth IMU on a rotating WGS-84 Earth with the
same J2 gravity JSBSim uses (written out here, independent of the engine), so it
tests that the gyro is the inertial rate and the accelerometer the specific force.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys

import numpy as np
import pytest

from fprlog.cli import main
from fprlog.geodesy import ned2geodetic, normal_gravity
from fprlog.sim.autopilot import (COPTER_MANOEUVRE_CLASSES, MANOEUVRE_CLASSES, Manoeuvre,
                                  make_schedule)

jsbsim = pytest.importorskip("jsbsim")

from fprlog.sim.jsbsim_engine import INSTALL_HINT, simulate_jsbsim_flight  # noqa: E402

# WGS-84 and JSBSim's J2 gravitation (FGInertial::GetGravityJ2), SI
OMEGA_E = 7.292115e-5
A_E = 6378137.0
F_E = 1.0 / 298.257223563
E2 = F_E * (2.0 - F_E)
GM = 3.986004418e14
J2 = 1.08262982e-3


def _skew(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _expm(w):
    th = np.linalg.norm(w)
    K = _skew(w)
    if th < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + math.sin(th) / th * K + (1.0 - math.cos(th)) / th**2 * K @ K


def _dcm(e):
    cr, sr, cp, sp = math.cos(e[0]), math.sin(e[0]), math.cos(e[1]), math.sin(e[1])
    cy, sy = math.cos(e[2]), math.sin(e[2])
    return np.array([[cp * cy, sr * sp * cy - cr * sy, cr * sp * cy + sr * sy],
                     [cp * sy, sr * sp * sy + cr * cy, cr * sp * sy - sr * cy],
                     [-sp, sr * cp, cr * cp]])


def _euler(R):
    return np.array([math.atan2(R[2, 1], R[2, 2]), -math.asin(R[2, 0]),
                     math.atan2(R[1, 0], R[0, 0])])


def _gravity_ned(lat, lon, h):
    """J2 gravitation + centrifugal acceleration (m/s^2) in the geodetic NED frame."""
    s, c = math.sin(lat), math.cos(lat)
    n = A_E / math.sqrt(1.0 - E2 * s * s)
    r = np.array([(n + h) * c * math.cos(lon), (n + h) * c * math.sin(lon), (n * (1 - E2) + h) * s])
    rm = np.linalg.norm(r)
    s2 = (r[2] / rm) ** 2
    pre = 1.5 * J2 * (A_E / rm) ** 2
    g = -GM / rm**2 * r / rm * np.array([1 + pre * (1 - 5 * s2), 1 + pre * (1 - 5 * s2),
                                         1 + pre * (3 - 5 * s2)])
    w = np.array([0.0, 0.0, OMEGA_E])
    g = g - np.cross(w, np.cross(w, r))
    so, co = math.sin(lon), math.cos(lon)
    c_en = np.array([[-s * co, -s * so, c], [-so, co, 0.0], [-c * co, -c * so, -s]])
    return c_en @ g


def _nav_rates(lat, h, v):
    """Earth rate and transport rate (rad/s, NED) at latitude lat (rad), height h, velocity v."""
    s, c = math.sin(lat), math.cos(lat)
    rn = A_E / math.sqrt(1.0 - E2 * s * s)
    rm = A_E * (1.0 - E2) / (1.0 - E2 * s * s) ** 1.5
    w_ie = OMEGA_E * np.array([c, 0.0, -s])
    w_en = np.array([v[1] / (rn + h), -v[0] / (rm + h), -v[1] * math.tan(lat) / (rn + h)])
    return w_ie, w_en, rn, rm


def _deriv(P, v, R, f_b):
    lat, _, h = P
    w_ie, w_en, rn, rm = _nav_rates(lat, h, v)
    vdot = R @ f_b + _gravity_ned(*P) - np.cross(2.0 * w_ie + w_en, v)
    pdot = np.array([v[0] / (rm + h), v[1] / ((rn + h) * math.cos(lat)), -v[2]])
    return pdot, vdot, w_ie + w_en


def strapdown(t, P0, v0, e0, gyro, accel):
    """Midpoint (RK2) strapdown navigation in geodetic NED; attitude by exponential map.

    P0 = (lat rad, lon rad, h m); gyro (n,3) rad/s inertial; accel (n,3) m/s^2 specific force.
    Returns velocity (n,3) m/s and Euler angles (n,3) rad.
    """
    P, v, R = np.array(P0, float), np.array(v0, float), _dcm(e0)
    vs, es = [v.copy()], [_euler(R)]
    for k in range(len(t) - 1):
        dt = t[k + 1] - t[k]
        gm, fm = 0.5 * (gyro[k] + gyro[k + 1]), 0.5 * (accel[k] + accel[k + 1])
        pd1, vd1, wi1 = _deriv(P, v, R, accel[k])
        Rm = _expm(-0.5 * dt * wi1) @ R @ _expm(0.5 * dt * gyro[k])
        pd2, vd2, wi2 = _deriv(P + 0.5 * dt * pd1, v + 0.5 * dt * vd1, Rm, fm)
        P, v = P + dt * pd2, v + dt * vd2
        R = _expm(-dt * wi2) @ R @ _expm(dt * gm)
        vs.append(v.copy())
        es.append(_euler(R))
    return np.array(vs), np.array(es)


def _geodetic(traj):
    lat0, lon0, h0 = traj.ref
    lat, lon, h = ned2geodetic(traj.pos_ned[:, 0], traj.pos_ned[:, 1], traj.pos_ned[:, 2],
                               lat0, lon0, h0)
    return np.radians(lat), np.radians(lon), h


@pytest.fixture(scope="module")
def turning_flight():
    """12 s of c172p in light turbulence, a 35 deg banked turn from 2 s, no errors.

    The IMU is sampled at every JSBSim step (500 Hz) so that the strapdown sees the same
    derivative samples JSBSim's integrator used (its turbulence has content up to Nyquist).
    """
    sched = [Manoeuvre("level", 0.0, 2.0), Manoeuvre("turn_left", 2.0, 12.0, math.radians(-35))]
    return simulate_jsbsim_flight("c172p", seed=5, duration_s=12.0, turbulence="light",
                                  imu_rate=500.0, sim_rate_min=500.0, errors="none", noise=0.0,
                                  schedule=sched)


def test_truth_imu_integrated_reproduces_jsbsim_motion(turning_flight):
    tr = turning_flight.trajectory
    t = tr.time - tr.time[0]
    assert np.degrees(np.abs(tr.euler[:, 0])).max() > 30.0          # the turn was flown
    lat, lon, h = _geodetic(tr)
    w = (t >= 1.5) & (t <= 9.5)                           # 8 s: roll-in and the banked turn
    vel, eul = strapdown(t[w], (lat[w][0], lon[w][0], h[w][0]), tr.vel_ned[w][0],
                         tr.euler[w][0], tr.gyro[w], tr.accel[w])
    dv = np.abs(vel - tr.vel_ned[w]).max()
    de = np.degrees(eul - tr.euler[w])
    de[:, 2] = (de[:, 2] + 180.0) % 360.0 - 180.0
    # without the Earth-rate terms the 8 s would miss by ~5 cm/s and 0.03 deg
    assert dv < 3e-3, dv                                  # m/s
    assert np.abs(de).max() < 2e-3, np.abs(de).max()      # deg


def test_gyro_is_the_inertial_rate(turning_flight):
    """pi, qi, ri minus JSBSim's p, q, r (relative to the Earth-fixed frame) = C_bn^T w_ie."""
    tr = turning_flight.trajectory
    lat, _, h = _geodetic(tr)
    diff = tr.gyro - turning_flight.extras["earth_relative_rates"]
    for k in range(0, len(tr), 997):
        w_ie, w_en, _, _ = _nav_rates(lat[k], h[k], tr.vel_ned[k])
        np.testing.assert_allclose(diff[k], tr.dcm[k].T @ w_ie, atol=2e-9)
        assert np.linalg.norm(w_en) > 5e-6      # the transport rate is not in that difference
    assert np.linalg.norm(diff, axis=1).min() > 5e-5


def test_specific_force_in_steady_flight_is_local_gravity():
    sched = [Manoeuvre("level", 0.0, 20.0)]
    f = simulate_jsbsim_flight("c172p", seed=2, duration_s=20.0, turbulence="none",
                               wind_ned=(0.0, 0.0, 0.0), imu_rate=100.0, errors="none",
                               noise=0.0, schedule=sched)
    tr = f.trajectory
    fmag = np.linalg.norm(tr.accel, axis=1)
    g_local = float(normal_gravity(tr.ref[0], tr.ref[2]))
    assert 9.78 < g_local < 9.80
    assert abs(fmag.mean() - g_local) < 0.01 and abs(fmag.mean() - 9.80665) > 0.004
    theta = tr.euler[:, 1].mean()                       # level: f_x = g sin(theta), f_y ~ 0
    assert abs(tr.accel[:, 0].mean() - g_local * math.sin(theta)) < 0.01
    assert abs(tr.accel[:, 1].mean()) < 0.05
    # the NED balance: mean(C f) = mean(dv/dt) - g + (2 w_ie + w_en) x v, to 2e-3 m/s^2
    lat, lon, h = _geodetic(tr)
    cf = np.einsum("nij,nj->ni", tr.dcm, tr.accel)
    rhs = []
    for k in range(len(tr)):
        w_ie, w_en, _, _ = _nav_rates(lat[k], h[k], tr.vel_ned[k])
        rhs.append(-_gravity_ned(lat[k], lon[k], h[k]) + np.cross(2 * w_ie + w_en, tr.vel_ned[k]))
    dvdt = (tr.vel_ned[-1] - tr.vel_ned[0]) / (tr.time[-1] - tr.time[0])
    resid = cf.mean(axis=0) - (dvdt + np.mean(rhs, axis=0))
    assert np.abs(resid).max() < 2e-3, resid


def test_same_seed_same_flight_and_bytes(tmp_path):
    kw = dict(seed=9, duration_s=12.0, turbulence="moderate")
    a = simulate_jsbsim_flight("c172p", **kw)
    b = simulate_jsbsim_flight("c172p", **kw)
    c = simulate_jsbsim_flight("c172p", seed=10, duration_s=12.0, turbulence="moderate")
    for name in ("gyro_x", "accel_z"):
        np.testing.assert_array_equal(a.log.imu[0][name], b.log.imu[0][name])
        assert not np.array_equal(a.log.imu[0][name], c.log.imu[0][name])
    np.testing.assert_array_equal(a.log.gps[0]["lat"], b.log.gps[0]["lat"])
    assert a.truth == b.truth
    assert a.truth["parameters"] != c.truth["parameters"]
    from fprlog.sim.writers import write_log

    digests = [hashlib.sha256(write_log(f, tmp_path / f"{i}.tlog")[0].read_bytes()).hexdigest()
               for i, f in enumerate((a, b))]
    assert digests[0] == digests[1]


@pytest.mark.parametrize("vehicle, classes", [("fixed_wing", MANOEUVRE_CLASSES),
                                              ("quadrotor", COPTER_MANOEUVRE_CLASSES)])
def test_schedule_covers_every_manoeuvre_class(vehicle, classes):
    for seed in range(5):
        sched = make_schedule(np.random.default_rng(seed), 180.0, vehicle=vehicle)
        kinds = {m.kind for m in sched}
        assert set(classes) <= kinds, set(classes) - kinds
        assert sched[0].kind == "level" and sched[-1].t_end == 180.0
        assert all(a.t_end == b.t_start for a, b in zip(sched, sched[1:]))
        assert all(m.t_end > m.t_start for m in sched)
        turns = [abs(math.degrees(m.value)) for m in sched if m.kind.startswith("turn")]
        if vehicle == "fixed_wing":
            assert all(30.0 <= b <= 40.0 for b in turns)
    other = make_schedule(np.random.default_rng(99), 180.0)
    first = make_schedule(np.random.default_rng(0), 180.0)
    assert [m.kind for m in other] != [m.kind for m in first]


def test_every_manoeuvre_class_is_flown():
    order = ["elevator_doublet", "turn_left", "aileron_doublet", "turn_right", "rudder_doublet",
             "climb", "descent", "speed_up", "speed_down"]
    values = {"elevator_doublet": 0.12, "aileron_doublet": 0.18, "rudder_doublet": 0.25,
              "turn_left": math.radians(-35), "turn_right": math.radians(35), "climb": 2.5,
              "descent": -3.0, "speed_up": 6.0, "speed_down": -8.0}
    lengths = {"turn_left": 8.0, "turn_right": 8.0, "climb": 8.0, "descent": 8.0,
               "speed_up": 8.0, "speed_down": 8.0}
    sched, t = [Manoeuvre("level", 0.0, 3.0)], 3.0
    for kind in order:
        d = lengths.get(kind, 2.0)
        sched.append(Manoeuvre(kind, t, t + d, values[kind], 1.0 if "doublet" in kind else 0.0))
        sched.append(Manoeuvre("level", t + d, t + d + 3.0))
        t += d + 3.0
    f = simulate_jsbsim_flight("c172p", seed=4, duration_s=t, turbulence="none",
                               wind_ned=(0.0, 0.0, 0.0), schedule=sched)
    tr = f.trajectory
    tt = tr.time - tr.time[0]
    assert [m["kind"] for m in f.truth["manoeuvres"]] == [m.kind for m in sched]

    def during(kind, pad=0.0):
        m = next(m for m in sched if m.kind == kind)
        return (tt >= m.t_start) & (tt <= m.t_end + pad)

    bank = np.degrees(tr.euler[:, 0])
    assert bank[during("turn_left")].min() < -30.0 and bank[during("turn_right")].max() > 30.0
    assert np.abs(tr.gyro[during("elevator_doublet", 1.0), 1]).max() > 0.08
    assert np.abs(tr.gyro[during("aileron_doublet", 1.0), 0]).max() > 0.1
    assert np.degrees(np.abs(tr.beta[during("rudder_doublet", 1.0)])).max() > 2.0
    climb = -tr.vel_ned[:, 2]
    assert climb[during("climb")].max() > 2.0 and climb[during("descent")].min() < -2.5
    assert np.ptp(tr.airspeed[during("speed_up", 3.0)]) > 4.0
    assert np.ptp(tr.airspeed[during("speed_down", 3.0)]) > 5.0


def test_quadrotor_flies_its_schedule():
    f = simulate_jsbsim_flight("F450", seed=3, duration_s=25.0, turbulence="light")
    assert f.truth["vehicle"] == "quadrotor" and f.log.airspeed is None
    assert f.truth["generator"].startswith("fprlog jsbsim engine (JSBSim ")
    tr = f.trajectory
    assert np.all(np.isfinite(tr.accel)) and -tr.pos_ned[:, 2].min() > -20.0
    # hover-like: mean specific force ~ 1 g up the body z axis
    assert 8.5 < -tr.accel[:, 2].mean() < 11.0


def _cli(tmp_path, name, *extra):
    out = tmp_path / name
    code = main(["simulate", str(out), "--engine", "jsbsim", "--aircraft", "c172p", "--seed", "6",
                 "--duration", "15", *extra])
    return code, out


@pytest.mark.parametrize("name, extra, source", [
    ("f.tlog", [], "RAW_IMU"),
    ("f.bin", ["--imu-rate", "200", "--turbulence", "moderate", "--gps-latency", "0.15"], "IMU"),
    ("f.ulg", ["--imu-rate", "100", "--turbulence", "none"], "sensor_combined"),
])
def test_cli_writes_logs_that_inspect_and_readers_read(tmp_path, capsys, name, extra, source):
    from fprlog.io import read_log

    code, out = _cli(tmp_path, name, *extra)
    assert code == 0, capsys.readouterr().err
    assert "JSBSim c172p" in capsys.readouterr().out
    truth = json.loads(out.with_name("f.truth.json").read_text())
    assert truth["engine"] == "jsbsim" and truth["aircraft"] == "c172p"
    assert truth["earth_model"] == "JSBSim: rotating WGS-84 Earth"
    assert set(truth["parameters"]) >= {"gyro_bias_x", "accel_gain_z"}
    assert 9.78 < truth["gravity_mps2"] < 9.80
    rate = float(extra[extra.index("--imu-rate") + 1]) if "--imu-rate" in extra else 50.0
    assert truth["rates_hz"]["imu"] == rate and truth["imu_samples"] == int(15 * rate) + 1
    assert main(["inspect", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    imu = next(s for s in info["streams"] if s["kind"] == "imu")
    assert imu["count"] == truth["imu_samples"] and imu["rate_hz"] == pytest.approx(rate, rel=1e-3)
    assert info["vehicle_type"] == "fixed_wing"
    log = read_log(out)
    assert log.imu[0].source.startswith(source)
    assert len(log.gps[0]) == 76 and log.airspeed is not None
    assert 35.0 < np.median(log.airspeed["airspeed"]) < 65.0
    h = log.gps[0]["height"]
    assert abs(np.median(h) - (584.0 + 400.0)) < 30.0                 # MSL, about 400 m AGL
    acc = log.imu[0].stack(("accel_x", "accel_y", "accel_z"))
    assert 8.0 < np.median(np.linalg.norm(acc, axis=1)) < 15.0     # 1 g, more in turns


def test_cli_usage_errors(tmp_path, capsys):
    assert main(["simulate", str(tmp_path / "x.tlog"), "--engine", "jsbsim", "--aircraft",
                 "glider", "--seed", "1"]) == 2
    assert main(["simulate", str(tmp_path / "x.tlog"), "--engine", "jsbsim", "--profile", "m1",
                 "--seed", "1"]) == 2
    assert main(["simulate", str(tmp_path / "x.tlog"), "--seed", "1"]) == 2
    assert main(["simulate", str(tmp_path / "x.tlog"), "--profile", "m1", "--seed", "1",
                 "--turbulence", "light"]) == 2
    err = capsys.readouterr().err
    assert "glider" in err and "--profile" in err and "Traceback" not in err
    assert not list(tmp_path.iterdir())


def test_without_jsbsim_the_cli_says_install_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "jsbsim", None)        # import jsbsim -> ImportError
    assert main(["simulate", str(tmp_path / "x.tlog"), "--engine", "jsbsim", "--seed", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].endswith(INSTALL_HINT)
    assert "pip install -e '.[jsbsim]'" in err[0]       # fprlog is installed from its clone
    assert not list(tmp_path.iterdir())


def test_engine_module_is_not_imported_by_the_estimation_path():
    import subprocess

    code = ("import sys, fprlog.calibrate, fprlog.prepare, fprlog.io; "
            "print('fprlog.sim.jsbsim_engine' in sys.modules, 'jsbsim' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
