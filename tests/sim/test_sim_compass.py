"""The simulated compass (fprlog/sim/compass.py): hidden errors drawn from their own stream,
the truth's model and ArduPilot correction, and the round trip simulate -> write -> read for
every writer and both engines."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fprlog.compass_calibration import apply_ardupilot
from fprlog.flightlog import MAG_COLUMNS
from fprlog.io import read_log
from fprlog.rotations import euler2dcm
from fprlog.sim.compass import (CompassErrors, earth_field_ned, own_engine_throttle,
                                resolve_compass)
from fprlog.sim.flight import simulate_flight
from fprlog.sim.writers import write_log

WRITERS = [("tlog", {}), ("tlog", {"imu_message": "highres"}), ("bin", {}), ("ulg", {})]
SOURCES = {"tlog": "RAW_IMU", "highres": "HIGHRES_IMU", "bin": "MAG[0]", "ulg": "sensor_mag[0]"}


@pytest.fixture(scope="module")
def flights():
    kw = dict(seed=21, noise="mems", duration_s=40.0)
    return {p: simulate_flight(p, compass="random", **kw) for p in ("plane", "copter")}


def _model(flight, times: np.ndarray) -> np.ndarray:
    """A C_bn m_n + b + c thr (mGauss) from the truth file, at the trajectory's samples."""
    mag = flight.truth["mag"]
    tr = flight.trajectory
    j = np.searchsorted(tr.time, times - 1e-9)
    assert np.allclose(tr.time[j], times, atol=1e-6)
    load = flight.log.extra["motor_load"]
    thr = np.interp(times, load.time, load["throttle"])
    c_bn = np.transpose(euler2dcm(tr.euler[j]), (0, 2, 1))
    m_b = np.einsum("nij,j->ni", c_bn, mag["field_ned_mgauss"])
    return (m_b @ np.asarray(mag["A"]).T + mag["b_mgauss"]
            + thr[:, None] * np.asarray(mag["c_mgauss_per_throttle"]))


def test_errors_come_from_their_own_stream():
    """The same seed draws the same errors; adding a compass moves no other stream."""
    a, b = resolve_compass(8, "random"), resolve_compass(8, "random")
    assert a == b and a != resolve_compass(9, "random")
    assert np.all(np.abs(a.b) <= 250.0) and np.all(np.abs(a.c) <= 40.0)
    assert np.allclose(a.a, a.a.T) and np.all(np.abs(np.diag(a.a) - 1.0) <= 0.06)
    with_c = simulate_flight("plane", seed=4, duration_s=20.0, compass="random")
    without = simulate_flight("plane", seed=4, duration_s=20.0)
    assert without.log.mag == [] and "mag" not in without.truth
    others = dict(with_c.log.streams())
    assert set(others) - dict(without.log.streams()).keys() == {"mag[0]", "motor_load"}
    for k, s in without.log.streams():
        s2 = others[k]
        np.testing.assert_array_equal(s.time, s2.time)
        for c in s.columns:
            np.testing.assert_array_equal(s[c], s2[c])
    assert {k: v for k, v in with_c.truth.items() if k != "mag"} == without.truth


def test_resolve_options_and_errors():
    assert resolve_compass(1, None) is None and resolve_compass(1, False) is None
    perfect = resolve_compass(1, "none")
    np.testing.assert_array_equal(perfect.b, 0.0)
    assert perfect.in_effect["COMPASS_DIA_X"] == 1.0 and perfect.in_effect["COMPASS_MOTCT"] == 0
    given = resolve_compass(1, {"hard_iron_mgauss": (10.0, 20.0, 30.0), "in_effect": "exact"})
    np.testing.assert_array_equal(given.b, [10.0, 20.0, 30.0])
    np.testing.assert_array_equal(given.a, resolve_compass(1, "random").a)   # others drawn
    assert given.in_effect == given.correction()
    with pytest.raises(ValueError, match="unknown compass error"):
        resolve_compass(1, {"hard_iron": (1, 2, 3)})
    with pytest.raises(ValueError, match="symmetric"):
        CompassErrors(soft_iron=((1, 0.1, 0), (0, 1, 0), (0, 0, 1)))
    with pytest.raises(ValueError, match="in_effect"):
        resolve_compass(1, {"in_effect": "half"})


def test_truth_block_and_its_ardupilot_correction(flights):
    """The truth's ArduPilot parameters turn the noise-free model back into the Earth's
    field in the body frame; the field is the WMM's (or the documented fixed one)."""
    f = flights["plane"]
    mag = f.truth["mag"]
    assert set(mag) >= {"A", "b_mgauss", "c_mgauss_per_throttle", "field_ned_mgauss",
                        "ardupilot", "in_effect", "noise_mgauss", "throttle_model"}
    ap = mag["ardupilot"]
    np.testing.assert_allclose([ap[f"COMPASS_OFS_{a}"] for a in "XYZ"], -np.array(mag["b_mgauss"]))
    t = f.log.mag[0].time
    load = f.log.extra["motor_load"]
    corrected = apply_ardupilot(_model(f, t), ap, 0, load={"throttle": np.interp(
        t, load.time, load["throttle"])})
    j = np.searchsorted(f.trajectory.time, t - 1e-9)
    c_bn = np.transpose(euler2dcm(f.trajectory.euler[j]), (0, 2, 1))
    np.testing.assert_allclose(corrected, np.einsum("nij,j->ni", c_bn, mag["field_ned_mgauss"]),
                               atol=1e-9)
    ref = f.truth["reference"]
    field, _ = earth_field_ned(ref["lat_deg"], ref["lon_deg"], ref["height_m"])
    np.testing.assert_allclose(mag["field_ned_mgauss"], field)
    assert 200.0 < np.linalg.norm(field) < 700.0


def test_own_engine_throttle_is_plausible(flights):
    thr = {p: f.log.extra["motor_load"]["throttle"] for p, f in flights.items()}
    assert 0.3 < np.median(thr["plane"]) < 0.7 and np.ptp(thr["plane"]) > 0.2
    assert abs(np.median(thr["copter"]) - 0.45) < 0.05
    level = own_engine_throttle(np.array([[0.0, 0.0, -9.8]]), None, "quadrotor", 9.8)
    assert level[0] == pytest.approx(0.45)


@pytest.mark.parametrize("profile", ["plane", "copter"])
@pytest.mark.parametrize("fmt,kw", WRITERS)
def test_round_trip_every_writer(flights, tmp_path, profile, fmt, kw):
    """simulate -> write -> read: the raw field read is A C_bn m_n + b + c thr within the
    noise (1.5 mGauss per axis; int16 rounding of the field, offsets and motor offset in
    the ArduPilot formats), the in-flight calibration undone."""
    f = flights[profile]
    path, tpath = write_log(f, tmp_path / f"{profile}.{fmt}", fmt, **kw)
    flog = read_log(path)
    assert len(flog.mag) == 1
    s = flog.mag[0]
    assert s.source == SOURCES[kw.get("imu_message", fmt)] and len(s) == len(f.log.mag[0])
    assert s.notes["undone"] is True and s.notes["saturated"] == s.notes["spikes"] == 0
    r = s.stack(MAG_COLUMNS) - _model(f, s.time)
    rms, mean = np.sqrt(np.mean(r ** 2, axis=0)), np.abs(np.mean(r, axis=0))
    assert np.all(rms < 1.8) and np.all(rms > 1.2), rms
    assert np.all(mean < 0.6), mean
    if fmt != "ulg":       # ArduPilot formats carry the COMPASS_* in effect
        cal = s.notes["calibration_in_effect"]
        assert cal == pytest.approx(f.truth["mag"]["in_effect"], rel=1e-6, abs=1e-6)
    else:
        assert s.notes["calibration_in_effect"]["CAL_MAG0_XOFF"] == pytest.approx(
            -f.truth["mag"]["in_effect"]["COMPASS_OFS_X"] / 1000.0, rel=1e-6)
    assert "throttle" in flog.extra["motor_load"]
    assert json.loads(tpath.read_text())["mag"]["b_mgauss"] == f.truth["mag"]["b_mgauss"]


def test_the_logged_field_is_the_corrected_one(flights, tmp_path):
    """What the DataFlash log holds is not the raw field: the stale calibration was applied."""
    f = flights["copter"]
    from fprlog.io.dataflash import DataFlashReader
    import pymavlink.DFReader as dfr

    path, _ = write_log(f, tmp_path / "c.bin")
    r = dfr.DFReader_binary(str(path))
    rows = []
    while (m := r.recv_match(type="MAG")) is not None:
        rows.append((m.MagX, m.MagY, m.MagZ))
    logged = np.array(rows, float)
    raw = DataFlashReader().read(path).mag[0].stack(MAG_COLUMNS)
    assert np.median(np.abs(logged - raw)) > 20.0        # the hard iron, mostly corrected


def test_rest_periods_have_the_compass_with_motors_off():
    f = simulate_flight("copter", seed=2, duration_s=20.0, rest_s=(15.0, 0.0), compass="random")
    s, load = f.log.mag[0], f.log.extra["motor_load"]
    assert len(s) == len(f.log.imu[0])
    w = f.truth["rest_windows"][0]
    rest = (load.time >= w[0]) & (load.time <= w[1])
    assert rest.sum() > 100 and np.all(load["throttle"][rest] == 0.0)
    assert np.all(load["throttle"][load.time > w[1] + 31.0] > 0.0)


def test_jsbsim_engine_compass_round_trip(tmp_path):
    pytest.importorskip("jsbsim")
    from fprlog.sim.jsbsim_engine import simulate_jsbsim_flight

    f = simulate_jsbsim_flight("c172p", seed=5, duration_s=12.0, compass="random")
    assert f.truth["mag"]["throttle_model"] == "JSBSim fcs/throttle-cmd-norm"
    assert f.truth["mag"]["b_mgauss"] == list(resolve_compass(5, "random").hard_iron_mgauss)
    thr = f.log.extra["motor_load"]["throttle"]
    assert 0.0 < thr.min() and thr.max() <= 1.0
    flog = read_log(write_log(f, tmp_path / "j.tlog")[0])
    r = flog.mag[0].stack(MAG_COLUMNS) - _model(f, flog.mag[0].time)
    assert np.all(np.sqrt(np.mean(r ** 2, axis=0)) < 1.8)
