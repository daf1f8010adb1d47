"""The air-data sensors with hidden errors (fprlog/sim/airdata.py) in both engines."""

from __future__ import annotations

import numpy as np
import pytest

from fprlog.atmosphere import RHO0_KGPM3, isa_density, isa_pressure_temperature
from fprlog.geodesy import ned2geodetic
from fprlog.sim.airdata import (AIR_DATA_CHILD, ARSPD_RATIO, OFFSET_RANGE_PA,
                                PRESSURE_SCALE_RANGE, VANE_BIAS_RANGE_RAD, VANE_SCALE_RANGE,
                                PitotErrors, VaneErrors, resolve_air_data)
from fprlog.sim.flight import simulate_flight


def _eas2(flight, times):
    """The true equivalent airspeed squared (m^2/s^2) at ``times`` from the truth trajectory
    and the ISA density at its ellipsoid height (the own engine's atmosphere)."""
    tr = flight.trajectory
    idx = np.searchsorted(tr.time, times - 1e-9)
    assert np.allclose(tr.time[idx], times, atol=1e-9)
    ref = flight.truth["reference"]
    height = ned2geodetic(tr.pos_ned[idx, 0], tr.pos_ned[idx, 1], tr.pos_ned[idx, 2],
                          ref["lat_deg"], ref["lon_deg"], ref["height_m"])[2]
    return tr.airspeed[idx] ** 2 * isa_density(height) / RHO0_KGPM3


def test_the_pitot_relation_holds_on_the_logged_samples():
    """Noise-free flight: IAS^2 = pressure_scale EAS^2 + ARSPD_RATIO offset_pa, fitted by
    least squares over the flight (the plane climbs and changes speed) to 1e-3."""
    f = simulate_flight("plane", seed=2007, noise=0.0, aux_noise=0.0, duration_s=120.0)
    s = f.log.airspeed
    pit = f.truth["air_data"]["pitot"]
    a = np.column_stack([_eas2(f, s.time), np.ones(len(s))])
    (scale, intercept), *_ = np.linalg.lstsq(a, s["airspeed"] ** 2, rcond=None)
    assert scale == pytest.approx(pit["pressure_scale"], abs=1e-3)
    assert intercept / ARSPD_RATIO == pytest.approx(pit["offset_pa"], abs=1e-3)
    assert abs(pit["pressure_scale"] - 1.0) > 5e-3              # a real error to find
    # every sample, exactly: DiffPress = EAS^2 / ratio_true + offset, IAS = sqrt(ratio dp)
    np.testing.assert_allclose(s["diff_pressure"],
                               _eas2(f, s.time) / pit["ratio_true"] + pit["offset_pa"],
                               rtol=1e-12)
    np.testing.assert_allclose(s["airspeed"], np.sqrt(ARSPD_RATIO * s["diff_pressure"]),
                               rtol=1e-12)
    assert pit["ratio_true"] == pytest.approx(ARSPD_RATIO / pit["pressure_scale"], rel=1e-15)
    assert pit["airspeed_scale"] == pytest.approx(np.sqrt(pit["pressure_scale"]), rel=1e-15)
    assert f.log.params["ARSPD_RATIO"] == ARSPD_RATIO                  # the configured one


def test_pressure_noise_and_explicit_errors():
    kw = dict(seed=3, noise=0.0, duration_s=60.0)
    clean = simulate_flight("plane", aux_noise=0.0, pitot={"pressure_scale": 1.1,
                                                           "offset_pa": 0.0}, **kw)
    noisy = simulate_flight("plane", pitot={"pressure_scale": 1.1, "offset_pa": 0.0}, **kw)
    d = noisy.log.airspeed["diff_pressure"] - clean.log.airspeed["diff_pressure"]
    assert np.std(d) == pytest.approx(3.0, rel=0.1) and abs(np.mean(d)) < 0.5   # Pa
    assert noisy.truth["air_data"]["pitot"]["noise_pa"] == 3.0
    assert clean.truth["air_data"]["pitot"]["noise_pa"] == 0.0
    ratio = clean.log.airspeed["airspeed"] ** 2 / _eas2(clean, clean.log.airspeed.time)
    np.testing.assert_allclose(ratio, 1.1, rtol=1e-12)
    # the IMU, GPS and attitude draws do not depend on the pitot
    other = simulate_flight("plane", aux_noise=0.0, pitot="none", **kw)
    np.testing.assert_array_equal(other.log.imu[0]["gyro_x"], clean.log.imu[0]["gyro_x"])
    np.testing.assert_array_equal(other.log.gps[0]["lat"], clean.log.gps[0]["lat"])
    perfect = other.log.airspeed["airspeed"] ** 2 / _eas2(other, other.log.airspeed.time)
    np.testing.assert_allclose(perfect, 1.0, rtol=1e-12)


def test_hidden_errors_come_from_their_own_stream():
    draws = [resolve_air_data(seed, "random", True) for seed in range(200)]
    ps = np.array([d.pitot.pressure_scale for d in draws])
    off = np.array([d.pitot.offset_pa for d in draws])
    ab = np.array([d.vanes.alpha_bias for d in draws])
    bs = np.array([d.vanes.beta_scale for d in draws])
    lo, hi = PRESSURE_SCALE_RANGE
    assert lo <= ps.min() < lo + 0.02 and hi - 0.02 < ps.max() <= hi
    assert np.abs(off).max() <= OFFSET_RANGE_PA and np.ptp(off) > 3.5
    assert np.abs(ab).max() <= VANE_BIAS_RANGE_RAD and np.ptp(ab) > 1.5 * VANE_BIAS_RANGE_RAD
    assert np.abs(bs - 1.0).max() <= VANE_SCALE_RANGE and len(set(ps)) == 200
    # child AIR_DATA_CHILD of SeedSequence(seed): what the first draw of that stream gives
    u = np.random.default_rng(np.random.SeedSequence(7, spawn_key=(AIR_DATA_CHILD,))).uniform(
        0.0, 1.0, 6)
    assert resolve_air_data(7).pitot.pressure_scale == pytest.approx(lo + (hi - lo) * u[0])
    # a dict sets some errors and keeps the others' draws; "none" is a perfect sensor
    part = resolve_air_data(7, {"offset_pa": 0.5}, {"beta_bias": 0.0})
    full = resolve_air_data(7, "random", True)
    assert part.pitot.pressure_scale == full.pitot.pressure_scale and part.pitot.offset_pa == 0.5
    assert part.vanes.alpha_scale == full.vanes.alpha_scale and part.vanes.beta_bias == 0.0
    assert resolve_air_data(7, "none", "none") == resolve_air_data(
        1, PitotErrors(), VaneErrors())
    assert resolve_air_data(7).vanes is None
    for bad in ({"scale": 1.0}, "some", {"pressure_scale": 0.0}):
        with pytest.raises(ValueError):
            resolve_air_data(7, bad)
    with pytest.raises(ValueError):
        resolve_air_data(7, "random", "maybe")


#: values computed on main at 8cbefa8, before the air-data change (tests/sim, issue 22)
BEFORE = {
    "own_plane_2007": (dict(profile="plane", seed=2007, noise="mems", duration_s=30.0), {
        "gyro_bias_x": 0.01706776609694725, "gyro_gain_z": 1.0157133467585386,
        "accel_bias_y": -0.2588292264974971, "accel_gain_x": 1.0095498112369163},
        {"gyro_x_mid": 0.020924855779467635, "accel_z_last": -9.735506151840847,
         "gps_lat_mid": -35.362179584251294, "gps_vel_n_last": 7.955613931028667,
         "roll_mid": 0.0024879260032989446}),
    "own_m2_5": (dict(profile="m2", seed=5), {
        "gyro_bias_y": -0.014873729193420908, "gyro_gain_x": 1.0024447546285395,
        "accel_bias_z": -0.13376087557018135, "accel_gain_y": 0.9931359905209268},
        {"gyro_x_mid": 0.03866972044002229, "accel_z_last": -9.794963981842544,
         "gps_lat_mid": -19.856270506406123, "gps_vel_n_last": -21.53053535495175,
         "roll_mid": -0.002825178074923251}),
}


def _series(flight):
    imu, gps, att = flight.log.imu[0], flight.log.gps[0], flight.log.attitude
    return {"gyro_x_mid": imu["gyro_x"][len(imu) // 2], "accel_z_last": imu["accel_z"][-1],
            "gps_lat_mid": gps["lat"][len(gps) // 2], "gps_vel_n_last": gps["vel_n"][-1],
            "roll_mid": att["roll"][len(att) // 2]}


@pytest.mark.parametrize("name", list(BEFORE))
def test_same_seed_same_imu_errors_and_noise_as_before(name):
    kw, errors, series = BEFORE[name]
    kw = dict(kw)
    profile = kw.pop("profile")
    for vanes in (False, True):
        f = simulate_flight(profile, vanes=vanes, **kw)
        p = f.errors.as_params()
        assert {k: p[k] for k in errors} == errors
        assert _series(f) == series


def test_same_seed_same_imu_errors_as_before_jsbsim():
    pytest.importorskip("jsbsim")
    from fprlog.sim.jsbsim_engine import simulate_jsbsim_flight

    f = simulate_jsbsim_flight("c172p", seed=5, duration_s=12.0, vanes=True)
    p = f.errors.as_params()
    assert p["gyro_bias_x"] == -0.008616557037556804 and p["accel_gain_z"] == 0.9888257635935725
    assert _series(f) == {"gyro_x_mid": -0.020422701289068118,
                          "accel_z_last": -8.226885945458156,
                          "gps_lat_mid": -35.3570812953067, "gps_vel_n_last": 47.80129664990486,
                          "roll_mid": -0.03158911198634361}
    assert f.truth["wind_ned_mps"] == [3.05079984920048, 1.1929199396600405, 0.0]
    # the same seed draws the same hidden air-data errors in both engines
    own = simulate_flight("m1", seed=5, duration_s=5.0, vanes=True)
    assert f.air_data == own.air_data
    air = f.truth["air_data"]
    assert air["density_model"] == "JSBSim atmosphere"
    assert air["vanes"]["alpha"]["scale"] == own.air_data.vanes.alpha_scale


def test_vanes_only_when_asked():
    plain = simulate_flight("m3", seed=8, duration_s=20.0)
    assert "flow_angles" not in plain.log.extra and plain.truth["air_data"]["vanes"] is None
    clean = simulate_flight("m3", seed=8, duration_s=20.0, vanes=True, aux_noise=0.0)
    fa, v = clean.log.extra["flow_angles"], clean.air_data.vanes
    tr = clean.trajectory
    idx = np.searchsorted(tr.time, fa.time - 1e-9)
    np.testing.assert_allclose(fa["alpha"], v.alpha_scale * tr.alpha[idx] + v.alpha_bias,
                               rtol=0, atol=1e-15)
    np.testing.assert_allclose(fa["beta"], v.beta_scale * tr.beta[idx] + v.beta_bias,
                               rtol=0, atol=1e-15)
    assert clean.truth["air_data"]["vanes"] == {
        "alpha": {"bias_rad": v.alpha_bias, "scale": v.alpha_scale},
        "beta": {"bias_rad": v.beta_bias, "scale": v.beta_scale}}
    assert abs(v.alpha_bias) > 0 and v.beta_scale != 1.0
    noisy = simulate_flight("m3", seed=8, duration_s=20.0, vanes=True)
    res = noisy.log.extra["flow_angles"]["alpha"] - fa["alpha"]
    assert np.std(res) == pytest.approx(np.radians(0.2), rel=0.15)
    # the vanes' draws come after the pitot's: its samples are those without vanes
    np.testing.assert_array_equal(noisy.log.airspeed["airspeed"], plain.log.airspeed["airspeed"])
    with pytest.raises(ValueError, match="fixed wings"):
        simulate_flight("copter", seed=1, duration_s=5.0, vanes=True)


def test_barometer_is_the_isa_at_the_height():
    for profile in ("plane", "copter"):
        f = simulate_flight(profile, seed=4, duration_s=30.0)
        baro = f.log.extra["barometer"]
        assert len(baro) == 301 and baro.median_rate_hz == pytest.approx(10.0)
        gp = f.extras["global_position"]                          # the true position
        p, t = isa_pressure_temperature(np.interp(baro.time, gp.time, gp["height"]))
        np.testing.assert_allclose(baro["pressure"], p, rtol=1e-9)
        np.testing.assert_allclose(baro["temperature"], t - 273.15, atol=1e-6)
        assert f.truth["rates_hz"]["barometer"] == 10.0
        assert f.truth["air_data"]["density_model"] == "ISA (fprlog.atmosphere)"
    assert f.log.airspeed is None and f.truth["air_data"]["pitot"] is None


def test_rest_periods_read_the_wind_through_the_same_pitot():
    f = simulate_flight("plane", seed=6, duration_s=20.0, rest_s=(20.0, 10.0), noise=0.0,
                        aux_noise=0.0, wind_ned=(6.0, -3.0, 0.0), vanes=True)
    s, w = f.log.airspeed, f.truth["rest_windows"][0]
    at = (s.time >= w[0]) & (s.time <= w[1])
    pit, home = f.air_data.pitot, f.truth["rest_gyro_bias"][0]["position"]["height_m"]
    assert home == pytest.approx(f.truth["home_height_m"], abs=1e-6)
    eas2 = 45.0 * isa_density(home) / RHO0_KGPM3                  # |wind|^2 = 45 m^2/s^2
    np.testing.assert_allclose(s["airspeed"][at] ** 2,
                               pit.pressure_scale * eas2 + ARSPD_RATIO * pit.offset_pa,
                               rtol=1e-12)
    baro = f.log.extra["barometer"]
    rest_b = (baro.time >= w[0]) & (baro.time <= w[1])
    np.testing.assert_allclose(baro["pressure"][rest_b], isa_pressure_temperature(home)[0],
                               rtol=1e-12)
    assert len(f.log.extra["flow_angles"]) == len(s)
    assert f.truth["rest_gyro_bias"][0]["static_pressure_pa"] == pytest.approx(
        float(isa_pressure_temperature(home)[0]))


def test_jsbsim_pitot_uses_jsbsims_atmosphere():
    pytest.importorskip("jsbsim")
    from fprlog.sim.jsbsim_engine import simulate_jsbsim_flight

    f = simulate_jsbsim_flight("c172p", seed=3, duration_s=30.0, aux_noise=0.0,
                               turbulence="none", rest_s=(5.0, 0.0))
    s, baro, tr = f.log.airspeed, f.log.extra["barometer"], f.trajectory
    pit = f.truth["air_data"]["pitot"]
    flying = s.time >= f.truth["rest"]["flight_window"][0]
    t = s.time[flying]
    idx = np.searchsorted(tr.time, t - 1e-9)
    rho = np.interp(t, baro.time, baro["pressure"]) / (
        287.05287 * (np.interp(t, baro.time, baro["temperature"]) + 273.15))
    eas2 = tr.airspeed[idx] ** 2 * rho / RHO0_KGPM3
    a = np.column_stack([eas2, np.ones(len(t))])
    (scale, intercept), *_ = np.linalg.lstsq(a, s["airspeed"][flying] ** 2, rcond=None)
    assert scale == pytest.approx(pit["pressure_scale"], abs=1e-3)
    assert intercept / ARSPD_RATIO == pytest.approx(pit["offset_pa"], abs=0.05)
    # JSBSim's static pressure, not fprlog's ISA at the GPS height (they differ by pascals)
    gps = f.log.gps[0]
    isa = isa_pressure_temperature(np.interp(baro.time, gps.time, gps["height"]))[0]
    assert 0.0 < np.abs(baro["pressure"][baro.time > t[0]] - isa[baro.time > t[0]]).max() < 200.0
    assert f.truth["air_data"]["density_model"] == "JSBSim atmosphere"
    # the ground rest: the hydrostatic pressure below the flight, the same pitot on the wind
    rest = f.truth["rest_gyro_bias"][0]
    assert rest["static_pressure_pa"] > baro["pressure"][baro.time > t[0]].max()


def test_truth_mean_wind_is_the_flights_total_wind():
    """``wind_mean_ned_mps``: the steady wind without turbulence (both engines); with JSBSim's
    turbulence the mean of its total wind, gusts included (m/s)."""
    f = simulate_flight("plane", seed=2, duration_s=30.0, wind_ned=(4.0, -3.0, 0.0))
    air = f.truth["air_data"]
    assert air["wind_mean_ned_mps"] == air["wind_ned_mps"] == [4.0, -3.0, 0.0]
    pytest.importorskip("jsbsim")
    from fprlog.sim.jsbsim_engine import simulate_jsbsim_flight

    calm = simulate_jsbsim_flight("c172p", seed=3, duration_s=20.0, turbulence="none",
                                  wind_ned=(2.0, 1.0, 0.0)).truth["air_data"]
    np.testing.assert_allclose(calm["wind_mean_ned_mps"], [2.0, 1.0, 0.0], atol=1e-9)
    gusty = simulate_jsbsim_flight("c172p", seed=3, duration_s=20.0, turbulence="light",
                                   wind_ned=(2.0, 1.0, 0.0))
    total = gusty.extras["wind_total_ned"]
    np.testing.assert_allclose(gusty.truth["air_data"]["wind_mean_ned_mps"], total.mean(axis=0),
                               atol=1e-9)
