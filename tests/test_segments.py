"""Tests of fprlog.segments: airborne detection, splitting, excitation, maneuvers, selection."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fprlog.errors import InsufficientDataError
from fprlog.flightlog import FlightLog, Stream
from fprlog.prepare import PreparedFlight, prepare
from fprlog.segments import (PARAM_NAMES, PRIOR_SIGMA, AirborneConfig, FoundSegment,
                             classify_maneuver, detect_airborne, excitation, find_segments,
                             parse_segment_spec, require_usable)
from fprlog.segments.excitation import sensitivities
from fprlog.segments.kinematics import rates_from_euler
from fprlog.segments.selection import log_cues
from fprlog.segments.splitting import (overrange_gaps, split_interval, split_intervals,
                                       subtract_gaps)
from fprlog.sim.flight import simulate_flight
from fprlog.sim.sensors import ERROR_RANGES
from fprlog.sim.sensors import PARAM_NAMES as SIM_PARAM_NAMES

G = 9.80665


@pytest.fixture(scope="module")
def study():
    """The source study's three maneuvers (study noise), prepared, keyed by name."""
    return {k: prepare(simulate_flight(k, seed=3).log) for k in ("m1", "m2", "m3")}


@pytest.fixture(scope="module")
def copter():
    return prepare(simulate_flight("copter", seed=5, noise="mems").log)


@pytest.fixture(scope="module")
def plane():
    return prepare(simulate_flight("plane", seed=5, noise="mems").log)


# ----------------------------------------------------------------------------- splitting

def test_split_interval_equal_pieces_within_length():
    pieces = split_interval(10.0, 190.0, 30.0)
    assert len(pieces) == 6 and all(abs(b - a - 30.0) < 1e-9 for a, b in pieces)
    pieces = split_interval(0.0, 95.0, 30.0)
    assert len(pieces) == 4
    assert all(15.0 <= b - a <= 30.0 for a, b in pieces)
    assert pieces[0][0] == 0.0 and pieces[-1][1] == 95.0
    assert all(p[1] == q[0] for p, q in zip(pieces, pieces[1:]))
    with pytest.raises(ValueError):
        split_interval(0.0, 10.0, 0.0)


def test_subtract_gaps_and_split_never_straddle_a_gap():
    assert subtract_gaps((0.0, 100.0), [(20.0, 22.0), (50.0, 51.0)]) == \
        [(0.0, 20.0), (22.0, 50.0), (51.0, 100.0)]
    assert subtract_gaps((0.0, 10.0), [(-5.0, 3.0), (8.0, 20.0)]) == [(3.0, 8.0)]
    pieces = split_intervals([(0.0, 100.0)], [(40.0, 41.0)], 25.0)
    for a, b in pieces:
        assert not (a < 41.0 and b > 40.0)
    assert sum(b - a for a, b in pieces) == pytest.approx(99.0)


def test_overrange_gaps_group_and_pad():
    t = np.arange(0, 60, 0.02)
    gyro = np.zeros((t.size, 3))
    accel = np.tile([0.0, 0.0, -G], (t.size, 1))
    accel[(t > 30.0) & (t < 30.5), 0] = 100.0          # an impact
    gyro[(t > 31.0) & (t < 31.2), 1] = 35.0            # a saturated tumble just after
    gaps = overrange_gaps(t, gyro, accel, pad_s=1.0)
    assert len(gaps) == 1
    assert gaps[0][0] == pytest.approx(29.02, abs=0.03)
    assert gaps[0][1] == pytest.approx(32.18, abs=0.03)
    assert overrange_gaps(t, gyro * 0, np.tile([0.0, 0.0, -G], (t.size, 1))) == []


def test_parse_segment_spec():
    assert parse_segment_spec(" AUTO ") == "auto"
    assert parse_segment_spec("10:40, 60.5:90") == [(10.0, 40.0), (60.5, 90.0)]
    for bad in ("10-40", "40:10", "", "a:b"):
        with pytest.raises(ValueError):
            parse_segment_spec(bad)


# ---------------------------------------------------------------------- airborne detection

def _ground_air_ground(*, quiet_ground=True, t_end=200.0, take_off=40.0, land=160.0, seed=0):
    """A synthetic multirotor hop: ground, climb to 20 m, fly and hover, descend, ground.

    Returns GPS times, NED positions, velocities, IMU times and specific force. On the
    ground the IMU only has sensor noise (when ``quiet_ground``); with the motors running
    (2 s before take-off to 2 s after landing) it vibrates at 0.6 m/s^2.
    """
    rng = np.random.default_rng(seed)
    tg = np.arange(0.0, t_end, 0.2)
    climb = np.clip((tg - take_off) / 10.0, 0, 1) * np.clip((land - tg) / 10.0, 0, 1)
    h = 20.0 * climb
    north = np.where((tg > 70) & (tg < 110), 6.0 * (tg - 70), np.where(tg >= 110, 240.0, 0.0))
    pos = np.column_stack([north, np.zeros_like(tg), -h]) + 0.3 * rng.standard_normal((tg.size, 3))
    vel = np.column_stack([np.gradient(north, tg), np.zeros_like(tg), -np.gradient(h, tg)])
    vel += 0.05 * rng.standard_normal(vel.shape)
    ti = np.arange(0.0, t_end, 0.02)
    running = (ti > take_off - 2.0) & (ti < land + 2.0)
    level = np.where(running, 0.6, 0.01 if quiet_ground else 0.6)
    accel = np.tile([0.0, 0.0, -G], (ti.size, 1))
    accel += level[:, None] * rng.standard_normal((ti.size, 3))
    return tg, pos, vel, ti, accel


def test_ground_air_ground_detected_with_vibration_cue():
    tg, pos, vel, ti, accel = _ground_air_ground()
    det = detect_airborne(tg, pos, vel, t_imu=ti, accel=accel, vehicle="multirotor")
    assert len(det.intervals) == 1
    a, b = det.intervals[0]
    assert 39.0 <= a <= 42.0          # lift-off at 40 s
    assert 158.0 <= b <= 166.0        # touch-down at 160 s, at rest soon after
    assert "vibration" in det.cues
    assert det.ground_level == pytest.approx(0.0, abs=0.3)
    # the 20 s hover at 20 m (110-150 s) stays airborne
    assert det.airborne[(det.time > 115) & (det.time < 145)].all()


def test_armed_state_bounds_the_flight_when_vibration_cannot():
    tg, pos, vel, ti, accel = _ground_air_ground(quiet_ground=False)
    armed = (np.array([0.0, 35.0, 165.0]), np.array([0, 1, 0]))
    det = detect_airborne(tg, pos, vel, t_imu=ti, accel=accel, armed=armed, vehicle="multirotor")
    assert len(det.intervals) == 1
    a, b = det.intervals[0]
    assert 39.0 <= a <= 42.0 and 158.0 <= b <= 166.0
    assert "armed" in det.cues


def test_without_any_ground_phase_a_hovering_start_is_airborne():
    """Like the simulator: hover from the first sample, IMU as noisy throughout."""
    tg, pos, vel, ti, accel = _ground_air_ground(quiet_ground=False, take_off=-20.0, land=400.0)
    pos[:, 2] -= 15.0
    det = detect_airborne(tg, pos, vel, t_imu=ti, accel=accel, vehicle="multirotor")
    assert det.intervals == [(pytest.approx(tg[0], abs=0.2), pytest.approx(tg[-1], abs=0.2))]


def test_fixed_wing_taxi_is_not_flight():
    tg = np.arange(0.0, 150.0, 0.2)
    speed = np.where(tg < 30, 0.0, np.where(tg < 60, 5.0, np.minimum(5 + 2 * (tg - 60), 25.0)))
    h = np.clip((tg - 70.0) * 3.0, 0.0, 150.0)                # rotation at 70 s
    north = np.cumsum(speed) * 0.2
    pos = np.column_stack([north, np.zeros_like(tg), -h])
    vel = np.column_stack([speed, np.zeros_like(tg), -np.gradient(h, tg)])
    det = detect_airborne(tg, pos, vel, vehicle="fixed_wing")
    assert len(det.intervals) == 1
    a, _ = det.intervals[0]
    assert 62.0 <= a <= 71.0        # not during the 5 m/s taxi (30-60 s)
    det_rotor = detect_airborne(tg, pos, vel, vehicle="multirotor")
    assert det_rotor.intervals[0][0] < 35.0   # the same track read as a multirotor flies at 5 m/s


def test_short_hops_dropped_and_brief_touchdowns_merged():
    tg = np.arange(0.0, 200.0, 0.2)
    up = ((tg > 20) & (tg < 23)) | ((tg > 60) & (tg < 100)) | ((tg > 102) & (tg < 150))
    h = np.where(up, 10.0, 0.0)
    pos = np.column_stack([np.zeros_like(tg), np.zeros_like(tg), -h])
    vel = np.zeros((tg.size, 3))
    cfg = AirborneConfig(min_airborne_s=5.0, min_ground_s=5.0)
    det = detect_airborne(tg, pos, vel, vehicle="fixed_wing", config=cfg)
    assert len(det.intervals) == 1                        # 3 s hop gone, 2 s touch-down bridged
    assert det.intervals[0][0] == pytest.approx(60.0, abs=0.5)
    assert det.intervals[0][1] == pytest.approx(150.0, abs=0.5)


@pytest.mark.parametrize("name", ["plane", "copter"])
def test_simulated_flights_are_airborne_throughout(name, plane, copter):
    flight = {"plane": plane, "copter": copter}[name]
    cues = log_cues(flight.log)
    det = detect_airborne(flight.t_gps, flight.pos_ned, flight.vel_ned, t_imu=flight.t_imu,
                          accel=flight.accel, vehicle=cues["vehicle"])
    assert len(det.intervals) == 1
    a, b = det.intervals[0]
    assert a == pytest.approx(flight.t_gps[0], abs=0.2)
    assert b == pytest.approx(flight.t_gps[-1], abs=0.2)


def test_log_cues_read_armed_throttle_and_vehicle():
    log = FlightLog("x", "sim", meta={"vehicle_type": "quadrotor", "vehicle_class": "multirotor"})
    log.extra["heartbeat"] = Stream("heartbeat", [0.0, 1.0], {"armed": np.array([0, 1])})
    log.extra["rcout"] = Stream("rcout", [0.0, 1.0, 2.0], {"throttle": np.array([0.0, 0.1, 0.5])})
    cues = log_cues(log)
    assert cues["vehicle"] == "multirotor"
    assert cues["armed"][1].tolist() == [0.0, 1.0]
    assert cues["throttle"][1].tolist() == [0.0, 0.1, 0.5]
    assert log_cues(FlightLog("y", "sim")) == {"armed": None, "throttle": None, "vehicle": None}


# -------------------------------------------------------------------------- excitation

def test_param_names_and_priors_match_the_simulator():
    assert PARAM_NAMES == SIM_PARAM_NAMES
    for fam, rng in ERROR_RANGES["mems"].items():
        assert PRIOR_SIGMA[fam] == pytest.approx(rng)


def _strapdown(t, gyro, accel, dcm0, g):
    """Plain first-order strapdown integration: attitude, velocity, position (NED)."""
    R = Rotation.from_matrix(dcm0)
    v, p = np.zeros(3), np.zeros(3)
    Rs, vs, ps = [R], [v], [p]
    for k in range(t.size - 1):
        dt = t[k + 1] - t[k]
        w = 0.5 * (gyro[k] + gyro[k + 1])
        f = 0.5 * (accel[k] + accel[k + 1])
        Rn = R * Rotation.from_rotvec(w * dt)
        fn = 0.5 * (R.apply(f) + Rn.apply(f))
        vn = v + (fn + [0.0, 0.0, g]) * dt
        p = p + 0.5 * (v + vn) * dt
        R, v = Rn, vn
        Rs.append(R), vs.append(v), ps.append(p)
    return Rotation.concatenate(Rs), np.array(vs), np.array(ps)


@pytest.mark.parametrize("col, delta", [(0, 2e-4), (4, 5e-3), (8, 0.05), (11, 5e-3)])
def test_sensitivities_match_nonlinear_integration(col, delta):
    """The linear error model predicts what a parameter change does to the integrated states."""
    sf = simulate_flight("m3", seed=1, noise=0.0, errors="none", imu_rate=50.0, duration_s=20.0)
    tr = sf.trajectory
    t, w, f = tr.time, tr.gyro, tr.accel
    s_att, s_vel, s_pos = sensitivities(t, w, f, tr.dcm)
    fam, ax = divmod(col, 3)
    w2, f2 = w.copy(), f.copy()
    if fam == 0:
        w2[:, ax] -= delta                       # corrected rate = measured - bias
    elif fam == 1:
        w2[:, ax] -= delta * w[:, ax]
    elif fam == 2:
        f2[:, ax] -= delta
    else:
        f2[:, ax] -= delta * f[:, ax]
    R1, v1, p1 = _strapdown(t, w, f, tr.dcm[0], tr.gravity)
    R2, v2, p2 = _strapdown(t, w2, f2, tr.dcm[0], tr.gravity)
    att = (R2 * R1.inv()).as_rotvec()
    outputs = [(v2 - v1, s_vel), (p2 - p1, s_pos)]
    if fam < 2:
        outputs.append((att, s_att))
    else:                                   # accelerometer errors leave the attitude alone
        assert np.max(np.abs(att)) < 1e-12 and np.max(np.abs(s_att[:, :, col])) == 0.0
    for got, pred in outputs:
        want = pred[:, :, col] * delta
        scale = np.max(np.abs(want))
        assert scale > 0
        assert np.max(np.abs(got - want)) < 0.03 * scale


def test_excitation_orders_the_study_maneuvers(study):
    ex = {k: excitation(f) for k, f in study.items()}
    pitch = [ex[k].score["gyro_gain_y"] for k in ("m1", "m2", "m3")]
    roll = [ex[k].score["gyro_gain_x"] for k in ("m1", "m2", "m3")]
    assert pitch[0] < pitch[1] < pitch[2]
    assert roll[2] > 0.8 and max(roll[:2]) < 0.2
    both = [0.5 * (p + r) for p, r in zip(pitch, roll)]
    assert both[0] < both[1] < both[2]
    # M1 cannot identify the gains that M3 can
    assert all(ex["m1"].score[f"gyro_gain_{a}"] < 0.15 for a in "xyz")
    assert all(ex["m3"].score[f"gyro_gain_{a}"] > 0.5 for a in "xyz")
    # level flight: f_z ~ -g is constant, the z-accelerometer gain hides behind its bias
    assert ex["m1"].score["accel_gain_z"] < 0.3
    assert ex["m3"].score["accel_gain_z"] > ex["m1"].score["accel_gain_z"] + 0.3
    # gyro biases show in any flight that observes its attitude
    for k in ex:
        assert all(ex[k].score[f"gyro_bias_{a}"] > 0.9 for a in "xyz")
        assert all(0.0 <= v <= 1.0 for v in ex[k].score.values())


def test_excitation_sigma_scale_and_subsets(study):
    ex = excitation(study["m3"])
    for p in PARAM_NAMES:
        prior = PRIOR_SIGMA[p[:-2]]
        assert ex.sigma[p] == pytest.approx((1.0 - ex.score[p]) * prior, rel=1e-9)
    # with the biases known, the gains alone are determined at least as well
    gains = [p for p in PARAM_NAMES if "gain" in p]
    ex_g = excitation(study["m3"], params=gains)
    assert set(ex_g.score) == set(gains)
    assert all(ex_g.score[p] >= ex.score[p] - 1e-9 for p in gains)
    # fewer outputs, less information
    ex_pos = excitation(study["m3"], outputs=("position",))
    assert all(ex_pos.score[p] <= ex.score[p] + 1e-9 for p in PARAM_NAMES)
    with pytest.raises(ValueError):
        excitation(study["m3"], params=["gyro_bias_w"])
    with pytest.raises(ValueError):
        excitation(study["m3"], outputs=("gps",))


def test_excitation_not_fooled_by_gyro_noise_and_discounts_it(study):
    """Study-level gyro noise (0.07 rad/s) is no excitation; declaring it lowers every score."""
    m1 = study["m1"]
    ex = excitation(m1)
    assert max(ex.score[f"gyro_gain_{a}"] for a in "xyz") < 0.15
    noisy = excitation(study["m3"], imu_noise=(0.07, 0.12))
    clean = excitation(study["m3"])
    assert all(noisy.score[p] <= clean.score[p] + 1e-9 for p in PARAM_NAMES)
    assert noisy.score["gyro_gain_y"] < clean.score["gyro_gain_y"] - 0.2


def test_rates_from_euler_invert_the_kinematics():
    sf = simulate_flight("m3", seed=2, noise=0.0, errors="none", duration_s=30.0)
    tr = sf.trajectory
    eu = tr.euler.copy()
    eu[:, 2] = np.unwrap(eu[:, 2])
    rates = rates_from_euler(tr.time, eu)
    inner = slice(5, -5)
    assert np.max(np.abs(rates[inner] - tr.gyro[inner])) < 0.01 * np.max(np.abs(tr.gyro))


# -------------------------------------------------------------------------- maneuvers

def test_study_maneuvers_classified(study):
    assert classify_maneuver(study["m1"], "fixed_wing")[0] == "level"
    assert classify_maneuver(study["m2"], "fixed_wing")[0] == "longitudinal"
    kind, feats = classify_maneuver(study["m3"], "fixed_wing")
    assert kind == "lateral-directional"
    assert feats["roll_max"] > np.radians(20) and feats["roll_min"] < -np.radians(20)


def test_copter_hover_segments_are_hover(copter):
    segs = find_segments(copter, length=15.0, min_length=10.0)
    t0 = copter.t_imu[0]
    first = [s for s in segs if s.t_start == pytest.approx(t0, abs=0.3)][0]
    last = segs[-1]
    assert first.kind == "hover" and last.kind == "hover"    # 0-15 s and the final hover
    moving = [s for s in segs if s.features["speed_mean"] > 2.5]
    assert moving and all(s.kind != "hover" for s in moving)
    # the +360 deg pedal turn at 130-138 s of the profile
    yaw = [s for s in segs if s.t_start - t0 <= 132.0 <= s.t_end - t0]
    assert yaw[0].kind == "turn"


def test_plane_mission_kinds(plane):
    segs = find_segments(plane)
    kinds = {s.kind for s in segs}
    assert {"climb", "turn", "lateral-directional", "longitudinal"} <= kinds
    assert "hover" not in kinds


# -------------------------------------------------------------------------- selection

def test_auto_segments_have_the_configured_length(plane):
    segs = find_segments(plane, length=30.0)
    assert len(segs) == 10
    assert all(s.duration == pytest.approx(30.0, abs=0.01) for s in segs)
    assert all(s.used for s in segs)
    segs = find_segments(plane, length=45.0, min_length=20.0)
    assert len(segs) == 7 and all(22.5 <= s.duration <= 45.0 for s in segs)
    assert sum(s.duration for s in segs) == pytest.approx(300.0, abs=0.1)
    with pytest.raises(ValueError):
        find_segments(plane, length=10.0, min_length=20.0)


def _drop(flight: PreparedFlight, t0: float, t1: float, what: str) -> PreparedFlight:
    """A copy of ``flight`` without its IMU or GPS samples in [t0, t1]."""
    f = flight.window(flight.t_imu[0], flight.t_imu[-1])
    if what == "imu":
        keep = (f.t_imu < t0) | (f.t_imu > t1)
        f.t_imu, f.gyro, f.accel = f.t_imu[keep], f.gyro[keep], f.accel[keep]
    else:
        keep = (f.t_gps < t0) | (f.t_gps > t1)
        f.t_gps, f.pos_ned, f.vel_ned = f.t_gps[keep], f.pos_ned[keep], f.vel_ned[keep]
        f.gps_h_acc, f.gps_v_acc, f.gps_s_acc = (a[keep] for a in (f.gps_h_acc, f.gps_v_acc,
                                                                   f.gps_s_acc))
    return f


@pytest.mark.parametrize("what, gap", [("imu", (100.0, 100.5)), ("gps", (150.0, 154.0))])
def test_segments_avoid_data_gaps(plane, what, gap):
    t0 = plane.t_imu[0]
    a, b = t0 + gap[0], t0 + gap[1]
    f = _drop(plane, a, b, what)
    segs = find_segments(f, length=30.0)
    assert all(s.t_end <= a + 0.1 or s.t_start >= b - 0.1 for s in segs)
    assert any(abs(s.t_end - a) < 0.3 for s in segs) and any(abs(s.t_start - b) < 0.3 for s in segs)


def test_lone_sample_between_imu_gaps_makes_no_segment(plane):
    f = plane.window(plane.t_imu[0], plane.t_imu[-1])
    tk = f.t_imu[5000]
    keep = (f.t_imu <= tk - 0.5) | (f.t_imu == tk) | (f.t_imu >= tk + 0.5)
    f.t_imu, f.gyro, f.accel = f.t_imu[keep], f.gyro[keep], f.accel[keep]
    segs = find_segments(f, length=30.0)
    assert not [s for s in segs if s.t_start - 0.4 < tk < s.t_end + 0.4]
    assert sum(s.used for s in segs) == 11          # 100 s + 199 s of flight around it


def test_selection_by_score_and_rank(study, plane):
    gyro_gains = [f"gyro_gain_{a}" for a in "xyz"]
    segs = find_segments(study["m1"], length=60.0, params=gyro_gains, min_score=0.2)
    assert len(segs) == 1 and not segs[0].used
    assert segs[0].reason.startswith("too little excitation")
    with pytest.raises(InsufficientDataError, match="too little excitation"):
        require_usable(segs, "m1.tlog")
    segs = find_segments(plane, length=30.0, max_segments=3)
    used = [s for s in segs if s.used]
    assert len(used) == 3
    best_unused = max(s.mean_score for s in segs if not s.used)
    assert min(s.mean_score for s in used) >= best_unused
    assert all("rank" in s.reason for s in segs)
    assert require_usable(segs) == used


def test_explicit_windows(plane):
    t0 = plane.t_imu[0]
    segs = find_segments(plane, segments=[(t0 + 10, t0 + 40), (t0 - 50, t0 + 5),
                                          (t0 + 1000, t0 + 1010)])
    assert segs[0].used and segs[0].reason == "requested"
    assert (segs[0].t_start, segs[0].t_end) == (t0 + 10, t0 + 40)
    assert segs[1].used and segs[1].t_start == t0 and "clipped" in segs[1].reason
    assert not segs[2].used and "no IMU data" in segs[2].reason
    f = _drop(plane, t0 + 20, t0 + 20.5, "imu")
    seg = find_segments(f, segments=f"{t0 + 10}:{t0 + 40}")[0]
    assert not seg.used and "IMU gap" in seg.reason


def test_segment_as_dict_is_the_json_entry(plane):
    seg = find_segments(plane, length=30.0)[3]
    d = json.loads(json.dumps(seg.as_dict()))
    assert {"t_start", "t_end", "kind", "excitation", "used", "reason"} <= set(d)
    assert set(d["excitation"]) == set(PARAM_NAMES)
    assert d["t_end"] - d["t_start"] == pytest.approx(d["duration_s"])
    assert d["kind"] == seg.kind and d["used"] is True


def test_require_usable_without_flight():
    with pytest.raises(InsufficientDataError, match="no airborne flight"):
        require_usable([], "bench.bin")
    short = FoundSegment(0.0, 5.0, "level", {}, False, "too short: 5.0 s < 10 s")
    with pytest.raises(InsufficientDataError, match="too short"):
        require_usable([short])


# -------------------------------------------------------------------------- real logs

@pytest.mark.realdata
def test_real_dkla_log171_airborne(real_log):
    from fprlog.io import read_log

    flight = prepare(read_log(real_log("dkla_log171.bin")))
    cues = log_cues(flight.log)
    det = detect_airborne(flight.t_gps, flight.pos_ned, flight.vel_ned, t_imu=flight.t_imu,
                          accel=flight.accel, vehicle=cues["vehicle"])
    assert len(det.intervals) == 1
    a, b = det.intervals[0]
    # EV NOT_LANDED at boot 82.8 s; the copter flips over at ~237 s and is at rest by ~242 s
    assert 82.0 <= a <= 86.0 and 236.0 <= b <= 244.0
    # SOURCES.md: ~70 s moving up to 12 m/s, all of it inside the airborne interval
    speed = np.hypot(flight.vel_ned[:, 0], flight.vel_ned[:, 1])
    dt = np.diff(flight.t_gps, append=flight.t_gps[-1])
    moving = speed > 2.0
    inside = (flight.t_gps >= a) & (flight.t_gps <= b)
    assert 60.0 <= np.sum(dt[moving & inside]) <= 80.0
    assert np.sum(dt[moving & ~inside]) < 1.0
    segs = find_segments(flight)
    impact = [s for s in segs if s.t_start < 238.5 < s.t_end]
    assert not impact                       # no segment straddles the crash's over-range IMU
    assert sum(s.used for s in segs) >= 5


@pytest.mark.realdata
def test_real_uob_airborne(real_log):
    from fprlog.io import read_log

    flight = prepare(read_log(real_log("uob_2023-07-06_10-12-18.bin")))
    segs = find_segments(flight)
    det = detect_airborne(flight.t_gps, flight.pos_ned, flight.vel_ned, t_imu=flight.t_imu,
                          accel=flight.accel, vehicle=log_cues(flight.log)["vehicle"])
    assert len(det.intervals) == 1
    a, b = det.intervals[0]
    # the autopilot's own land detector: EV NOT_LANDED at 1052.1 s, LAND_COMPLETE_MAYBE 1124.2 s
    assert abs(a - 1052.1) < 1.5 and abs(b - 1124.2) < 2.0
    assert segs[0].t_start == pytest.approx(a) and segs[-1].t_end == pytest.approx(b)
    assert all(s.used for s in segs)


def test_an_armed_state_that_never_says_armed_is_no_cue():
    """A generator whose heartbeat never sets the armed flag (the shared independent flights)
    must not make the whole flight 'ground'."""
    from fprlog.flightlog import FlightLog, Stream
    from fprlog.segments.selection import log_cues

    log = FlightLog("x.tlog", "tlog")
    log.extra["vehicle_state"] = Stream("vehicle_state", np.array([0.0]),
                                        {"armed": np.array([0.0]), "landed": np.array([np.nan])})
    assert log_cues(log)["armed"] is None
    log.extra["vehicle_state"] = Stream("vehicle_state", np.array([0.0, 5.0]),
                                        {"armed": np.array([0.0, 1.0]),
                                         "landed": np.array([np.nan, np.nan])})
    assert log_cues(log)["armed"] is not None
