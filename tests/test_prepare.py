"""prepare: timestamp cleaning, gaps, interpolation, GPS -> NED and PreparedFlight."""

from __future__ import annotations

import numpy as np
import pytest

from fprlog.errors import InsufficientDataError, MissingStreamError
from fprlog.flightlog import FlightLog, Stream
from fprlog.geodesy import ned2geodetic, normal_gravity
from fprlog.prepare import (clean_timestamps, drop_invalid, find_gaps, gap_threshold,
                            gps_to_ned, interpolate, prepare, select_3d_fix)

REF = (47.397742, 8.545594, 488.0)  # lat deg, lon deg, h m


def _stream(t, kind="imu", **cols):
    t = np.asarray(t, dtype=float)
    return Stream(kind, t, {k: np.asarray(v, dtype=float) for k, v in cols.items()})


def test_clean_drops_duplicates_backward_and_nonfinite():
    t = [0.0, 1.0, 1.0, 2.0, 1.5, 3.0, np.nan, 4.0, 4.0, 2.5, 5.0]
    s = _stream(t, x=np.arange(11))
    out = clean_timestamps(s)
    np.testing.assert_array_equal(out.time, [0, 1, 2, 3, 4, 5])
    np.testing.assert_array_equal(out["x"], [0, 1, 3, 5, 7, 10])
    r = out.repairs
    assert (r.duplicate_timestamps, r.backward_timestamps, r.invalid_values) == (2, 2, 1)
    assert s.repairs.duplicate_timestamps == 0 and len(s) == 11  # input untouched
    again = clean_timestamps(out)
    assert len(again) == 6 and again.repairs.total_dropped() == 5  # idempotent, counts kept


def test_clean_records_gaps():
    t = np.concatenate([np.arange(0, 1.0, 0.1), np.arange(3.0, 4.0, 0.1)])
    out = clean_timestamps(_stream(t, x=t))
    assert len(out.repairs.gaps) == 1
    start, length = out.repairs.gaps[0]
    assert start == pytest.approx(0.9) and length == pytest.approx(2.1)
    assert gap_threshold(t) == pytest.approx(0.5)
    assert find_gaps(t, 5.0) == [] and len(find_gaps(t, 0.05)) == len(t) - 1


def test_clean_empty_stream():
    out = clean_timestamps(_stream([], x=[]))
    assert len(out) == 0 and out.repairs.total_dropped() == 0


def test_drop_invalid_counts():
    s = _stream([0, 1, 2, 3], a=[1, np.nan, 3, 4], b=[1, 2, np.inf, 4])
    out = drop_invalid(s, ("a", "b"))
    np.testing.assert_array_equal(out.time, [0, 3])
    assert out.repairs.invalid_values == 2


def test_interpolate_linear_and_outside_is_nan():
    s = _stream([0.0, 1.0, 2.0], kind="gps", x=[0.0, 10.0, 30.0], y=[1.0, 1.0, 1.0])
    got = interpolate(s, [-0.5, 0.0, 0.25, 1.5, 2.0, 2.5], ("x", "y"))
    np.testing.assert_allclose(got[:, 0], [np.nan, 0.0, 2.5, 20.0, 30.0, np.nan])
    assert got.shape == (6, 2) and np.isnan(got[0, 1])


def test_interpolate_unwraps_angles():
    s = _stream([0.0, 1.0], kind="attitude", yaw=[np.radians(170), np.radians(-170)])
    mid = interpolate(s, [0.5], ("yaw",), angles=("yaw",))[0, 0]
    assert abs(abs(mid) - np.pi) < 1e-12  # through 180 deg, not through 0
    naive = interpolate(s, [0.5], ("yaw",))[0, 0]
    assert abs(naive) < 1e-12
    q = interpolate(s, [0.25], ("yaw",), angles=("yaw",))[0, 0]
    assert q == pytest.approx(np.radians(175.0)) and -np.pi <= q < np.pi


def test_interpolate_blanks_long_gaps():
    s = _stream([0.0, 1.0, 10.0, 11.0], kind="gps", x=[0.0, 1.0, 10.0, 11.0])
    got = interpolate(s, [0.5, 1.0, 5.0, 10.5], ("x",), max_gap_s=2.0)[:, 0]
    np.testing.assert_allclose(got, [0.5, 1.0, np.nan, 10.5])


def _gps(n=20, fix=None, seed=0):
    t = np.arange(n) * 0.2
    ned = np.column_stack([15.0 * t, -8.0 * t, -2.0 * t])
    lat, lon, h = ned2geodetic(ned[:, 0], ned[:, 1], ned[:, 2], *REF)
    fix = np.full(n, 3.0) if fix is None else np.asarray(fix, dtype=float)
    nan = np.full(n, np.nan)
    cols = dict(lat=lat, lon=lon, height=h, vel_n=np.full(n, 15.0), vel_e=np.full(n, -8.0),
                vel_d=nan, fix_type=fix, satellites=np.full(n, 12.0), h_acc=np.full(n, 0.8),
                v_acc=np.full(n, 1.2), s_acc=nan)
    return _stream(t, kind="gps", **cols), ned


def test_gps_to_ned_about_first_3d_fix():
    fix = np.full(20, 3.0)
    fix[:3] = [0, 1, 2]
    gps, ned = _gps(fix=fix)
    gps.columns["height"][:3] = -17.0  # junk before the fix
    pos, ref = gps_to_ned(gps)
    assert pos.shape == (17, 3)
    np.testing.assert_allclose(pos, ned[3:] - ned[3], atol=1e-3)  # m, about the 4th sample
    assert ref == pytest.approx((gps["lat"][3], gps["lon"][3], gps["height"][3]))
    kept = select_3d_fix(gps)
    assert len(kept) == 17 and kept.repairs.invalid_values == 3
    assert "3D fix" in kept.repairs.notes[0]


def test_gps_to_ned_with_given_ref():
    gps, ned = _gps()
    pos, ref = gps_to_ned(gps, REF)
    np.testing.assert_allclose(pos, ned, atol=1e-3)  # m
    assert ref == REF


def test_gps_to_ned_without_fix_raises():
    gps, _ = _gps(fix=np.full(20, 2.0))
    with pytest.raises(MissingStreamError, match=r"3D fix.*best fix_type 2"):
        gps_to_ned(gps)


def _imu(n=501, rate=100.0):
    t = np.arange(n) / rate
    rng = np.random.default_rng(3)
    cols = {c: rng.normal(0, 0.01, n) for c in ("gyro_x", "gyro_y", "gyro_z", "accel_x",
                                                "accel_y")}
    cols["accel_z"] = -9.81 + rng.normal(0, 0.01, n)
    return _stream(t, **cols)


def _log(**kw):
    gps, _ = _gps()
    att = _stream(np.arange(0, 5, 0.1), kind="attitude", roll=np.zeros(50), pitch=np.zeros(50),
                  yaw=np.linspace(-3, 3, 50))
    asp = _stream(np.arange(0, 5, 0.5), kind="airspeed", airspeed=np.full(10, 25.0))
    args = dict(path="flight.bin", format="test", imu=[_imu()], gps=[gps], attitude=att,
                airspeed=asp)
    args.update(kw)
    return FlightLog(**args)


def test_prepare_builds_the_model_input():
    imu = _imu()
    imu.time[10] = imu.time[9]  # one repeated stamp
    imu.columns["gyro_x"][20] = np.nan  # one invalid sample
    pf = prepare(_log(imu=[imu]))
    assert pf.t_imu.shape == (499,) and np.all(np.diff(pf.t_imu) > 0)
    assert pf.gyro.shape == (499, 3) and pf.accel.shape == (499, 3)
    assert pf.repairs["imu[0]"].duplicate_timestamps == 1
    assert pf.repairs["imu[0]"].invalid_values == 1
    assert pf.pos_ned.shape == (20, 3) and np.all(pf.pos_ned[0] == 0)
    # tlog-style GPS velocity: horizontal kept, vel_d NaN
    np.testing.assert_allclose(pf.vel_ned[:, :2], [[15.0, -8.0]] * 20)
    assert np.all(np.isnan(pf.vel_ned[:, 2]))
    np.testing.assert_allclose(pf.gps_h_acc, 0.8)
    assert pf.gps_s_acc is None  # all NaN -> None
    assert pf.euler.shape == (50, 3) and pf.airspeed.shape == (10,)
    assert pf.gravity == pytest.approx(float(normal_gravity(pf.ref[0], pf.ref[2])))
    assert pf.imu_instance == 0 and pf.duration == pytest.approx(5.0)


def test_prepare_without_optional_streams():
    gps, _ = _gps()
    for name in ("vel_n", "vel_e", "vel_d"):
        del gps.columns[name]
    pf = prepare(_log(gps=[gps], attitude=None, airspeed=None))
    assert pf.vel_ned is None and pf.euler is None and pf.t_att is None and pf.airspeed is None


def test_window_selects_every_series():
    pf = prepare(_log())
    w = pf.window(1.0, 2.0)
    assert w.t_imu[0] >= 1.0 and w.t_imu[-1] <= 2.0 and w.t_imu.size == 101
    assert np.all((w.t_gps >= 1.0) & (w.t_gps <= 2.0)) and w.pos_ned.shape[0] == w.t_gps.size
    assert w.vel_ned.shape[0] == w.t_gps.size and w.euler.shape[0] == w.t_att.size
    assert w.ref == pf.ref and w.gravity == pf.gravity
    np.testing.assert_array_equal(w.pos_ned, pf.pos_ned[(pf.t_gps >= 1) & (pf.t_gps <= 2)])
    with pytest.raises(InsufficientDataError, match="IMU samples"):
        pf.window(100.0, 200.0)


@pytest.mark.parametrize("kwargs, message", [
    (dict(imu=[]), "no IMU stream"),
    (dict(gps=[]), "no GPS stream"),
])
def test_prepare_missing_streams(kwargs, message):
    with pytest.raises(MissingStreamError, match=message) as err:
        prepare(_log(**kwargs))
    assert "flight.bin" in str(err.value)


def test_prepare_bad_instance_and_no_fix():
    with pytest.raises(MissingStreamError, match="IMU instance 2"):
        prepare(_log(), imu=2)
    gps, _ = _gps(fix=np.ones(20))
    with pytest.raises(MissingStreamError, match="3D fix") as err:
        prepare(_log(gps=[gps]))
    assert "flight.bin" in str(err.value)
