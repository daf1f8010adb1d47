"""ULogReader on the real PX4 logs: values equal pyulog's own decoding in SI, damage counted."""

from __future__ import annotations

import contextlib
import functools
import io
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import pyulog
from scipy.spatial.transform import Rotation

from fprlog.errors import LogFormatError, MissingStreamError
from fprlog.io import ulog as ulog_module
from fprlog.io.ulog import ULOG_MAGIC, ULogReader, decode_ver_sw_release, scan_records
from fprlog.prepare import prepare

CORRUPT = "auterion_corrupt_unregistered_msg_id.ulg"
LOCAL = "auterion_quadrotor_local.ulg"
SMALL = "pyulog_sample_log_small.ulg"
ALL = (CORRUPT, LOCAL, SMALL)

pytestmark = pytest.mark.realdata


@functools.lru_cache(maxsize=None)
def _read(path: Path):
    return ULogReader().read(path)


@functools.lru_cache(maxsize=None)
def _pyulog(path: Path):
    with contextlib.redirect_stdout(io.StringIO()):
        return pyulog.ULog(str(path))


def _ds(ulog, name, multi_id=0):
    return ulog.get_dataset(name, multi_id).data


def _us(a):
    return np.asarray(a, dtype=np.float64) * 1e-6


@pytest.mark.parametrize("name", ALL)
def test_imu_equals_pyulog(real_log, name):
    path = real_log(name)
    flight, ref = _read(path), _ds(_pyulog(path), "sensor_combined")
    imu = flight.imu[0]
    np.testing.assert_array_equal(imu.time, _us(ref["timestamp"]))
    for i, axis in enumerate("xyz"):
        np.testing.assert_array_equal(imu[f"gyro_{axis}"], ref[f"gyro_rad[{i}]"].astype(float))
        np.testing.assert_array_equal(imu[f"accel_{axis}"],
                                      ref[f"accelerometer_m_s2[{i}]"].astype(float))
    assert np.all(ref["accelerometer_timestamp_relative"] == 0)  # no resampling in these logs


@pytest.mark.parametrize("name", ALL)
def test_gps_equals_pyulog(real_log, name):
    path = real_log(name)
    gps, ref = _read(path).gps[0], _ds(_pyulog(path), "vehicle_gps_position")
    assert gps.source == "vehicle_gps_position[0]"
    np.testing.assert_array_equal(gps.time, _us(ref["timestamp"]))
    if "latitude_deg" in ref:  # PX4 >= 1.14: float degrees and metres
        lat, lon, h = ref["latitude_deg"], ref["longitude_deg"], ref["altitude_ellipsoid_m"]
    else:  # PX4 1.11: int32 1e-7 deg and int32 mm
        lat, lon, h = ref["lat"] * 1e-7, ref["lon"] * 1e-7, ref["alt_ellipsoid"] * 1e-3
    np.testing.assert_allclose(gps["lat"], lat, rtol=0, atol=1e-12)  # deg
    np.testing.assert_allclose(gps["lon"], lon, rtol=0, atol=1e-12)  # deg
    np.testing.assert_allclose(gps["height"], h, rtol=0, atol=1e-9)  # m
    assert gps.notes["height_datum"] == "ellipsoid"
    valid = ref["vel_ned_valid"] != 0
    for a in "ned":
        np.testing.assert_array_equal(gps[f"vel_{a}"][valid], ref[f"vel_{a}_m_s"][valid])
        assert np.all(np.isnan(gps[f"vel_{a}"][~valid]))
    np.testing.assert_array_equal(gps["fix_type"], ref["fix_type"])
    np.testing.assert_array_equal(gps["satellites"], ref["satellites_used"])
    np.testing.assert_array_equal(gps["h_acc"], ref["eph"].astype(float))
    np.testing.assert_array_equal(gps["v_acc"], ref["epv"].astype(float))
    np.testing.assert_array_equal(gps["s_acc"], ref["s_variance_m_s"].astype(float))


@pytest.mark.parametrize("name", ALL)
def test_attitude_equals_pyulog_quaternion(real_log, name):
    path = real_log(name)
    att, ref = _read(path).attitude, _ds(_pyulog(path), "vehicle_attitude")
    t = ref["timestamp_sample"] if "timestamp_sample" in ref else ref["timestamp"]
    np.testing.assert_array_equal(att.time, _us(t))
    q = np.column_stack([ref[f"q[{i}]"] for i in (1, 2, 3, 0)]).astype(float)  # scalar last
    yaw, pitch, roll = Rotation.from_quat(q).as_euler("ZYX").T
    np.testing.assert_allclose(att["roll"], roll, rtol=0, atol=1e-6)  # rad
    np.testing.assert_allclose(att["pitch"], pitch, rtol=0, atol=1e-6)  # rad
    dyaw = (att["yaw"] - yaw + np.pi) % (2 * np.pi) - np.pi
    assert np.max(np.abs(dyaw)) < 1e-6  # rad


@pytest.mark.parametrize("name", ALL)
def test_onboard_bias_equals_pyulog_with_px4_sign(real_log, name):
    path = real_log(name)
    flight, ulog = _read(path), _pyulog(path)
    instances = sorted(d.multi_id for d in ulog.data_list if d.name == "estimator_sensor_bias")
    assert [b.instance for b in flight.onboard_bias] == instances
    for bias in flight.onboard_bias:
        ref = _ds(ulog, "estimator_sensor_bias", bias.instance)
        t = ref["timestamp_sample"] if "timestamp_sample" in ref else ref["timestamp"]
        np.testing.assert_array_equal(bias.time, _us(t))
        for i, axis in enumerate("xyz"):
            # PX4 corrects measurement - bias, so measured = true + bias: same sign as logged
            np.testing.assert_array_equal(bias[f"gyro_bias_{axis}"], ref[f"gyro_bias[{i}]"])
            np.testing.assert_array_equal(bias[f"accel_bias_{axis}"], ref[f"accel_bias[{i}]"])


def test_airspeed_equals_pyulog(real_log):
    path = real_log(SMALL)
    flight, ulog = _read(path), _pyulog(path)
    raw, validated = _ds(ulog, "airspeed"), _ds(ulog, "airspeed_validated")
    np.testing.assert_array_equal(flight.airspeed.time, _us(raw["timestamp"]))
    # the sensor's indicated airspeed (before ASPD_SCALE), the true one beside it
    assert flight.airspeed.notes["airspeed_kind"] == "indicated"
    np.testing.assert_array_equal(flight.airspeed["airspeed"], raw["indicated_airspeed_m_s"])
    np.testing.assert_array_equal(flight.airspeed["true_airspeed"], raw["true_airspeed_m_s"])
    np.testing.assert_array_equal(flight.airspeed["temperature"], raw["air_temperature_celsius"])
    kept = flight.extra["airspeed_validated[0]"]
    np.testing.assert_array_equal(kept["airspeed"], validated["indicated_airspeed_m_s"])
    np.testing.assert_array_equal(kept["true_airspeed"], validated["true_airspeed_m_s"])


@pytest.mark.parametrize("name", ALL)
def test_parameters_initial_then_changed(real_log, name):
    path = real_log(name)
    flight, ulog = _read(path), _pyulog(path)
    expected = dict(ulog.initial_parameters)
    expected.update({k: v for _, k, v in ulog.changed_parameters})
    assert flight.params == pytest.approx(expected)
    assert len(flight.params) > 900


# SOURCES.md: corrupt log 95 s, sensor_combined 200 Hz, vehicle_attitude 20 Hz, GPS ~0.6 Hz;
# local log 92 s hover; sample log 6.5 s of data.
@pytest.mark.parametrize("name, duration, rates", [
    (CORRUPT, 95.0, {"imu[0]": 200.0, "attitude": 20.0, "gps[0]": 0.6}),
    (LOCAL, 92.0, {}),
    (SMALL, 6.5, {}),
])
def test_durations_and_rates_match_sources(real_log, name, duration, rates):
    flight = _read(real_log(name))
    assert abs(flight.imu[0].duration - duration) <= 0.1 * duration
    streams = dict(flight.streams())
    for label, rate in rates.items():
        assert abs(streams[label].rate_hz - rate) <= 0.1 * rate, label


@pytest.mark.parametrize("name, vehicle, family, version", [
    (CORRUPT, "quadrotor", "multirotor", "v1.17.0-rc"),
    (LOCAL, "quadrotor", "multirotor", "v1.16.1-rc"),
    (SMALL, "vtol", "vtol", "v1.11.2-dev")])
def test_metadata(real_log, name, vehicle, family, version):
    flight = _read(real_log(name))
    assert flight.format == "ulog"
    assert flight.meta["vehicle_type"] == vehicle
    assert flight.meta["vehicle_class"] == family
    assert flight.meta["autopilot"] == "px4"
    assert flight.meta["firmware"].startswith(f"PX4 {version} (")


def test_corrupt_log_damage_is_counted(real_log):
    flight = _read(real_log(CORRUPT))
    # one data record with the unregistered id 32812 and two invalid headers around it
    assert flight.corrupt_packets == 3
    assert any("unregistered message id" in n for n in flight.notes)
    assert any("32812" in n for n in flight.notes)  # pyulog's own warning, captured
    assert len(flight.imu[0]) == 19104


def test_corrupt_log_prepares(real_log):
    flight = _read(real_log(CORRUPT))
    pf = prepare(flight)
    assert pf.t_gps.size == 58 and np.all(pf.pos_ned[0] == 0)
    assert abs(pf.ref[0] - 41.90) < 0.01
    assert 9.80 < pf.gravity < 9.81
    assert pf.vel_ned is not None and np.all(np.isfinite(pf.vel_ned))
    assert pf.euler is not None and pf.t_att.size == 1896


def test_no_gps_fix_log_refuses_with_reason(real_log):
    path = real_log(LOCAL)
    flight = _read(path)
    assert any("never reached a 3D fix" in n for n in flight.notes)
    with pytest.raises(MissingStreamError) as err:
        prepare(flight)
    msg = str(err.value)
    assert "3D fix" in msg and str(path) in msg and "best fix_type 0" in msg


@pytest.mark.parametrize("fraction", [0.3, 0.77])
def test_truncated_copy_reads_up_to_the_damage(real_log, tmp_path, fraction):
    path = real_log(SMALL)
    data = path.read_bytes()
    cut = tmp_path / "cut.ulg"
    cut.write_bytes(data[: int(len(data) * fraction)])
    full, part = _read(path), ULogReader().read(cut)
    assert any("truncated" in n for n in part.notes)
    assert part.corrupt_packets >= 1
    n = len(part.imu[0])
    assert 0 < n < len(full.imu[0])
    np.testing.assert_array_equal(part.imu[0]["gyro_x"], full.imu[0]["gyro_x"][:n])


@pytest.mark.parametrize("size", [0, 10, 2000])
def test_truncated_in_header_or_definitions_is_unreadable(real_log, tmp_path, size):
    cut = tmp_path / "head.ulg"
    cut.write_bytes(real_log(SMALL).read_bytes()[:size])
    with pytest.raises(LogFormatError) as err:
        ULogReader().read(cut)
    assert str(cut) in str(err.value)


def test_bad_inputs(tmp_path):
    reader = ULogReader()
    text = tmp_path / "notes.ulg"
    text.write_text("time,gyro\n1,2\n")
    junk = tmp_path / "junk.ulg"
    junk.write_bytes(np.random.default_rng(1).bytes(5000))
    for bad in (text, junk, tmp_path, tmp_path / "missing.ulg"):
        with pytest.raises(LogFormatError):
            reader.read(bad)
    assert reader.sniff(ULOG_MAGIC + b"\x01" + bytes(8))
    assert not reader.sniff(b"\xfe\x1c") and not reader.sniff(text.read_bytes())


def test_scan_counts_unknown_ids_and_truncation():
    header = ULOG_MAGIC + b"\x01" + bytes(8)

    def rec(kind: bytes, payload: bytes) -> bytes:
        return len(payload).to_bytes(2, "little") + kind + payload

    add = rec(b"A", b"\x00" + (5).to_bytes(2, "little") + b"topic")
    good, stray = rec(b"D", (5).to_bytes(2, "little") + bytes(8)), \
        rec(b"D", (9).to_bytes(2, "little") + bytes(8))
    scan = scan_records(header + add + good + stray + good)
    assert (scan.records, scan.unknown_id, scan.truncated_bytes) == (4, 1, 0)
    scan = scan_records(header + add + good + good[:-3])
    assert scan.truncated_bytes == 3 and scan.damaged == 1


def test_small_helpers():
    assert decode_ver_sw_release(0x010E00FF) == "v1.14.0"
    assert decode_ver_sw_release(0x010B0240) == "v1.11.2-alpha"


def _fake(name, **fields):
    """A stand-in for a pyulog dataset: ``.name``, ``.multi_id`` and ``.data`` arrays."""
    return SimpleNamespace(name=name, multi_id=0,
                           data={k: np.asarray(v) for k, v in fields.items()})


def test_bias_valid_flags_blank_the_values():
    d = _fake("estimator_sensor_bias", timestamp=[1_000_000, 2_000_000],
              gyro_device_id=[7, 7], accel_device_id=[8, 8],
              **{f"gyro_bias[{i}]": [0.01, 0.02] for i in range(3)},
              **{f"accel_bias[{i}]": [0.1, 0.2] for i in range(3)},
              gyro_bias_valid=[0, 1], accel_bias_valid=[1, 0])
    s = ulog_module._bias_stream(d)
    np.testing.assert_array_equal(s.time, [1.0, 2.0])
    assert np.isnan(s["gyro_bias_x"][0]) and s["gyro_bias_x"][1] == pytest.approx(0.02)
    assert s["accel_bias_z"][0] == pytest.approx(0.1) and np.isnan(s["accel_bias_z"][1])


def test_accelerometer_relative_timestamp_is_resampled_onto_gyro_time():
    t = np.arange(0, 1_000_000, 10_000)  # us, 100 Hz
    ramp = t * 1e-6  # accel sampled 2 ms after the gyro; its value is its own sample time (s)
    d = _fake("sensor_combined", timestamp=t, accelerometer_timestamp_relative=np.full(100, 2000),
              **{f"gyro_rad[{i}]": np.zeros(100) for i in range(3)},
              **{f"accelerometer_m_s2[{i}]": ramp + 0.002 for i in range(3)})
    d.data["accelerometer_timestamp_relative"][5] = 0x7FFFFFFF  # no accel sample in record 5
    s = ulog_module._imu_stream(d)
    ok = np.isfinite(s["accel_x"])
    np.testing.assert_allclose(s["accel_x"][ok], s.time[ok], atol=1e-9)  # now at gyro time
    assert "accel_resampled" in s.notes and ok.sum() >= 97


def test_gps_height_falls_back_to_msl_when_ellipsoid_unfilled():
    d = _fake("vehicle_gps_position", timestamp=[1, 2], lat=[473977420, 473977430],
              lon=[85455940, 85455950], alt=[488_000, 489_000], alt_ellipsoid=[0, 0],
              vel_n_m_s=[1.0, 1.0], vel_e_m_s=[0.0, 0.0], vel_d_m_s=[0.0, 0.0],
              vel_ned_valid=[1, 1], fix_type=[3, 3], satellites_used=[10, 10], eph=[1.0, 1.0],
              epv=[2.0, 2.0], s_variance_m_s=[0.3, 0.3])
    s = ulog_module._gps_stream(d)
    np.testing.assert_allclose(s["height"], [488.0, 489.0])
    np.testing.assert_allclose(s["lat"], [47.397742, 47.397743])
    assert s.notes["height_datum"] == "msl"


@pytest.mark.parametrize("name, topic, lo, hi", [
    (CORRUPT, "sensor_gyro", 19.5, 21.4),     # no sensor_selection: instance 0
    (LOCAL, "sensor_accel", 23.5, 25.0),      # the selected gyro reports NaN: its accel
    (SMALL, "sensor_gyro", 40.0, 40.4),       # sensor_selection gyro_device_id
])
def test_imu_temperature_from_the_selected_sensor(real_log, name, topic, lo, hi):
    """sensor_combined has no temperature: the selected sensor's (~1 Hz) is interpolated onto
    the IMU time stamps."""
    path = real_log(name)
    imu = _read(path).imu[0]
    src = _ds(_pyulog(path), topic, 0)
    assert imu.notes["temperature_source"].startswith(f"{topic}[0].temperature")
    assert int(src["device_id"][-1]) == int(imu.notes["temperature_source"].split()[-1][:-1])
    want = np.interp(imu.time, _us(src["timestamp"]), src["temperature"].astype(float))
    np.testing.assert_allclose(imu["temperature"], want)
    assert not np.isnan(imu["temperature"]).any()
    assert lo <= imu["temperature"].min() and imu["temperature"].max() <= hi


# --- air data: differential pressure, barometer, vanes, onboard wind and airspeed scale -----

def _fake_ulog(*datasets):
    """A stand-in for a pyulog.ULog holding ``datasets`` (:func:`_fake` ones)."""
    return SimpleNamespace(data_list=list(datasets))


def _multi(d, multi_id):
    d.multi_id = multi_id
    return d


def test_barometer_temperature_fields_across_px4_versions():
    old = _fake("vehicle_air_data", timestamp=[1_000_000, 2_000_000], baro_pressure_pa=[1e5, 1e5 - 2],
                baro_temp_celcius=[30.0, 31.0], rho=[1.2, 0.0])
    s = ulog_module._barometer_stream(old)
    np.testing.assert_allclose(s["pressure"], [1e5, 1e5 - 2])
    np.testing.assert_allclose(s["temperature"], [30.0, 31.0])
    assert s["density"][0] == pytest.approx(1.2) and np.isnan(s["density"][1])
    # PX4 >= 1.14: ambient_temperature, 15 degC by default when temperature_source is 0
    new = _fake("vehicle_air_data", timestamp=[1, 2, 3], baro_pressure_pa=[9e4] * 3,
                ambient_temperature=[15.0, 12.5, 12.0], temperature_source=[0, 2, 2], rho=[1.1] * 3)
    s = ulog_module._barometer_stream(new)
    assert np.isnan(s["temperature"][0]) and list(s["temperature"][1:]) == [12.5, 12.0]
    assert s.notes["temperature_default_samples"] == 1 and "density_note" in s.notes
    bare = ulog_module._barometer_stream(_fake("vehicle_air_data", timestamp=[1], baro_pressure_pa=[9e4]))
    assert np.isnan(bare["temperature"]).all() and "density" not in bare


def test_vanes_drop_invalid_samples_and_share_one_time_base():
    aoa = _fake("airflow_aoa", timestamp=[1_000_000, 2_000_000, 3_000_000],
                aoa_rad=[0.05, 0.5, np.nan], valid=[1, 0, 1])
    slip = _fake("airflow_slip", timestamp=[1_000_000, 2_500_000], slip_rad=[-0.01, 0.02], valid=[1, 1])
    s = ulog_module._flow_angles(_fake_ulog(aoa, slip), [])
    np.testing.assert_array_equal(s.time, [1.0, 2.5])
    np.testing.assert_allclose(s["alpha"], [0.05, np.nan])        # 0.5 flagged invalid, NaN dropped
    np.testing.assert_allclose(s["beta"], [-0.01, 0.02])
    assert s.repairs.invalid_values == 2 and s.source == "airflow_aoa+airflow_slip"
    only_aoa = ulog_module._flow_angles(_fake_ulog(aoa), [])
    assert np.isnan(only_aoa["beta"]).all() and np.isfinite(only_aoa["alpha"]).sum() == 1
    assert ulog_module._flow_angles(_fake_ulog(), []) is None
    skipped = []                                                   # a format without aoa_rad
    assert ulog_module._flow_angles(_fake_ulog(_fake("airflow_aoa", timestamp=[1], valid=[1])),
                                    skipped) is None
    assert "airflow_aoa[0]" in skipped[0] and "aoa_rad" in skipped[0]


def test_onboard_wind_and_airspeed_scale():
    wind = _fake("wind", timestamp=[1_000_000, 2_000_000], windspeed_north=[0.0, 3.0],
                 windspeed_east=[0.0, -2.0], variance_north=[0.0, 0.1], variance_east=[0.0, 0.1])
    beta_only = _fake("airspeed_wind", timestamp=[1_000_000, 2_000_000], windspeed_north=[1.0, 1.0],
                      windspeed_east=[1.0, 1.0], tas_scale_raw=[1.2, 1.2],
                      tas_scale_validated=[0.0, 0.0], source=[0, 0])
    sensor1 = _multi(_fake("airspeed_wind", timestamp=[1_500_000, 2_500_000],
                           windspeed_north=[2.0, 2.5], windspeed_east=[0.5, 0.5],
                           tas_scale_raw=[1.1, 1.05], tas_scale_validated=[0.0, 1.04], source=[1, 1]), 1)
    got = ulog_module._onboard_air(_fake_ulog(wind, beta_only, sensor1), [])
    w = got["onboard_wind"]
    np.testing.assert_array_equal(w.time, [2.0])                   # variances 0: not estimated
    assert (w["wind_n"][0], w["wind_e"][0]) == (3.0, -2.0) and w.source == "wind[0]"
    sc = got["onboard_airspeed_scale"]
    assert sc.source == "airspeed_wind[1]" and "tas_scale_validated" in sc.notes["what"]
    np.testing.assert_array_equal(sc.time, [2.5])                  # validated 0: no estimate yet
    assert sc["tas_scale"][0] == pytest.approx(1.04) and sc["wind_n"][0] == 2.5
    # PX4 <= 1.11: wind_estimate from both EKF2 (tas_scale never set) and the airspeed selector
    ekf = _fake("wind_estimate", timestamp=[1, 2], windspeed_north=[1.0, 1.5], windspeed_east=[0.0, 0.0],
                variance_north=[0.2, 0.2], variance_east=[0.2, 0.2], tas_scale=[0.0, 0.0])
    sel = _multi(_fake("wind_estimate", timestamp=[1, 2], windspeed_north=[9.0, 9.0],
                       windspeed_east=[9.0, 9.0], variance_north=[0.2, 0.2],
                       variance_east=[0.2, 0.2], tas_scale=[0.97, 0.98]), 1)
    got = ulog_module._onboard_air(_fake_ulog(sel, ekf), [])
    assert got["onboard_wind"].source == "wind_estimate[0]"
    np.testing.assert_allclose(got["onboard_wind"]["wind_n"], [1.0, 1.5])
    assert got["onboard_airspeed_scale"].source == "wind_estimate[1]"
    np.testing.assert_allclose(got["onboard_airspeed_scale"]["tas_scale"], [0.97, 0.98], rtol=1e-6)
    assert ulog_module._onboard_air(_fake_ulog(), []) == {}


def _air_flight(air_t_us):
    from fprlog.flightlog import FlightLog

    d = _fake("airspeed", timestamp=air_t_us, indicated_airspeed_m_s=np.full(len(air_t_us), 20.0),
              true_airspeed_m_s=np.full(len(air_t_us), 21.0))
    return FlightLog(path="x.ulg", format="ulog", airspeed=ulog_module._airspeed_stream(d))


def test_differential_pressure_is_a_column_only_when_sampled_with_the_airspeed():
    t = np.arange(100) * 20_000 + 1_000_000
    dp = _fake("differential_pressure", timestamp=t + 300, differential_pressure_pa=np.linspace(200, 300, 100),
               temperature=np.full(100, np.nan))
    flight = _air_flight(t)
    ulog_module._add_air_data(flight, _fake_ulog(dp), [])
    np.testing.assert_allclose(flight.airspeed["diff_pressure"], np.linspace(200, 300, 100))
    assert np.isnan(flight.airspeed["temperature"]).all()          # NaN: unknown (PX4 >= 1.13)
    assert flight.airspeed.notes["diff_pressure_source"] == \
        "differential_pressure[0].differential_pressure_pa"
    assert "differential_pressure" not in flight.extra
    # PX4 <= 1.12 fields, logged at 1 Hz: its own stream, -1000 degC = unknown
    old = _fake("differential_pressure", timestamp=t[::50], differential_pressure_raw_pa=[1.0, 2.0],
                differential_pressure_filtered_pa=[1.5, 2.5], temperature=[-1000.0, 22.0])
    flight = _air_flight(t)
    ulog_module._add_air_data(flight, _fake_ulog(old), [])
    assert "diff_pressure" not in flight.airspeed
    kept = flight.extra["differential_pressure"]
    assert kept.notes["field"] == "differential_pressure_filtered_pa"
    np.testing.assert_allclose(kept["diff_pressure"], [1.5, 2.5])
    assert np.isnan(kept["temperature"][0]) and kept["temperature"][1] == 22.0


@pytest.mark.parametrize("name, temperature_field, temperature_nan, density", [
    (SMALL, "baro_temp_celcius", False, (1.18, 1.20)),       # PX4 1.11
    (CORRUPT, "ambient_temperature", False, (1.16, 1.18)),   # PX4 1.16: measured temperature
    (LOCAL, "ambient_temperature", True, (1.22, 1.23)),      # temperature_source 0: default
])
def test_real_logs_barometer(real_log, name, temperature_field, temperature_nan, density):
    path = real_log(name)
    flight, ulog = _read(path), _pyulog(path)
    baro, ref = flight.extra["barometer"], _ds(ulog, "vehicle_air_data")
    np.testing.assert_array_equal(baro["pressure"], ref["baro_pressure_pa"])
    np.testing.assert_array_equal(baro.time, _us(ref["timestamp_sample"]))
    assert baro.notes["temperature_field"] == temperature_field
    assert np.isnan(baro["temperature"]).all() == temperature_nan
    assert density[0] < baro["density"].min() <= baro["density"].max() < density[1]
    assert "flow_angles" not in flight.extra and "onboard_flow_angles" not in flight.extra


def test_real_vtol_air_data(real_log):
    """PX4 1.11 standard VTOL on a 1.2 m hop: the pitot at ~90 Hz, differential_pressure
    logged at 1 Hz (kept apart), wind_estimate never estimated (variances 0), no scale."""
    path = real_log(SMALL)
    flight, ulog = _read(path), _pyulog(path)
    assert flight.airspeed.source == "airspeed[0]" and "diff_pressure" not in flight.airspeed
    dp, ref = flight.extra["differential_pressure"], _ds(ulog, "differential_pressure")
    np.testing.assert_array_equal(dp["diff_pressure"], ref["differential_pressure_filtered_pa"])
    assert "differential_pressure[1]" in flight.extra
    assert not {"onboard_wind", "onboard_airspeed_scale"} & set(flight.extra)
    assert flight.params["ASPD_SCALE"] == 1.0 and "ASPD_SCALE_1" not in flight.params


@pytest.mark.parametrize("name", [CORRUPT, LOCAL])
def test_real_quadrotors_have_no_airspeed(real_log, name):
    flight = _read(real_log(name))
    assert flight.airspeed is None and flight.params["ASPD_SCALE_1"] == 1.0
    assert not {"differential_pressure", "onboard_wind", "onboard_airspeed_scale"} & set(flight.extra)


def test_a_topic_instance_without_timestamp_is_left_out():
    """A damaged format definition can lose a topic's ``timestamp`` field (the fuzzer's
    non-UTF-8 mutation did, cases 596 and 908 of ``fuzz_readers.py --cases 20000``): such an
    instance cannot be placed in time and is skipped, not a KeyError."""
    from types import SimpleNamespace

    import numpy as np

    from fprlog.io.ulog import _datasets

    good = SimpleNamespace(name="sensor_mag", multi_id=1, data={"timestamp": np.arange(3)})
    bad = SimpleNamespace(name="sensor_mag", multi_id=0, data={"x": np.arange(3)})
    other = SimpleNamespace(name="sensor_gyro", multi_id=0, data={"timestamp": np.arange(3)})
    assert _datasets(SimpleNamespace(data_list=[bad, other, good]), "sensor_mag") == [good]


def test_further_imu_instances_from_sensor_gyro_and_sensor_accel():
    """Issue 32: every sensor_gyro / sensor_accel pair but the one behind sensor_combined is
    an IMU instance of its own, with its temperature and its calibration slot; the sample
    log holds them at 1 Hz (the logger's default profile)."""
    import pathlib

    from fprlog.io import read_log

    path = pathlib.Path(__file__).parents[2] / ".." / "shared" / "real_logs" / "pyulog_sample_log_small.ulg"
    if not path.is_file():
        pytest.skip("shared real logs absent")
    log = read_log(str(path))
    assert [s.source for s in log.imu] == ["sensor_combined[0]", "sensor_gyro[1]+sensor_accel",
                                           "sensor_gyro[2]+sensor_accel"]
    assert [s.instance for s in log.imu] == [0, 1, 2]
    for s in log.imu[1:]:
        assert "temperature" in s and s.median_rate_hz < 2.0
    assert log.imu[1].notes["cal_gyro_slot"] == 1 and log.imu[2].notes["cal_acc_slot"] == 2
