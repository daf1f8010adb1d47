"""Calibration export: names, rotations, the firmware correction order, files, round trip."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fprlog.calibrate import CalibrationOptions, calibrate_log
from fprlog.errors import CalibrationExportError
from fprlog.report.params_export import (calibration_in_effect, firmware_correct,
                                         firmware_uncorrect, format_params, param_names,
                                         plan_export, read_params, rotation_matrix)
from fprlog.sim import simulate_flight

AX = "xyz"


def test_param_names_per_instance():
    assert param_names("ardupilot", 0)["gyro_offset"] == ("INS_GYROFFS_X", "INS_GYROFFS_Y",
                                                          "INS_GYROFFS_Z")
    assert param_names("ardupilot", 1)["accel_scale"][2] == "INS_ACC2SCAL_Z"
    assert param_names("ardupilot", 2)["gyro_offset"][0] == "INS_GYR3OFFS_X"
    assert param_names("ardupilot", 2)["accel_offset"][1] == "INS_ACC3OFFS_Y"
    assert param_names("px4", 1)["accel_scale"] == ("CAL_ACC1_XSCALE", "CAL_ACC1_YSCALE",
                                                    "CAL_ACC1_ZSCALE")
    assert param_names("px4", 0)["gyro_offset"][2] == "CAL_GYRO0_ZOFF"
    with pytest.raises(CalibrationExportError):
        param_names("ardupilot", 3)
    with pytest.raises(CalibrationExportError):
        param_names("betaflight", 0)


# ArduPilot's Vector3<T>::rotate (AP_Math/vector3.cpp), transcribed case by case
AP_ROTATE = {
    2: lambda x, y, z: (-y, x, z),            # YAW_90
    4: lambda x, y, z: (-x, -y, z),           # YAW_180
    8: lambda x, y, z: (x, -y, -z),           # ROLL_180
    10: lambda x, y, z: (y, x, -z),           # ROLL_180_YAW_90
    12: lambda x, y, z: (-x, y, -z),          # PITCH_180
    16: lambda x, y, z: (x, -z, y),           # ROLL_90
    24: lambda x, y, z: (z, y, -x),           # PITCH_90
    36: lambda x, y, z: (z, -x, -y),          # ROLL_90_PITCH_180_YAW_90
}


@pytest.mark.parametrize("code", sorted(AP_ROTATE))
def test_rotation_matrix_matches_ardupilot_rotate(code):
    r, _ = rotation_matrix(code)
    v = np.array([1.0, 2.0, 3.0])
    np.testing.assert_allclose(r @ v, AP_ROTATE[code](*v), atol=1e-12)


def test_custom_rotation_refused():
    assert rotation_matrix(100)[0] is None
    with pytest.raises(CalibrationExportError, match="custom"):
        plan_export({"gyro_bias_x": {"value": 0.01, "identifiable": True}},
                    {"AHRS_ORIENTATION": 100.0}, "ardupilot")


def _estimate(b_g, b_a, k_g, k_a, ok=True):
    p = {}
    for i, a in enumerate(AX):
        p[f"gyro_bias_{a}"] = {"value": b_g[i], "sigma": 1e-4, "unit": "rad/s", "identifiable": ok}
        p[f"accel_bias_{a}"] = {"value": b_a[i], "sigma": 1e-3, "unit": "m/s^2", "identifiable": ok}
        p[f"gyro_gain_{a}"] = {"value": k_g[i], "sigma": 1e-3, "unit": "1", "identifiable": ok}
        p[f"accel_gain_{a}"] = {"value": k_a[i], "sigma": 1e-3, "unit": "1", "identifiable": ok}
    return p


def _old_params(autopilot, instance, rot_code, go, ao, asc):
    names = param_names(autopilot, instance)
    p = {}
    for kind, vals in (("gyro_offset", go), ("accel_offset", ao), ("accel_scale", asc)):
        p.update(dict(zip(names[kind], map(float, vals))))
    p["AHRS_ORIENTATION" if autopilot == "ardupilot" else "SENS_BOARD_ROT"] = float(rot_code)
    if autopilot == "ardupilot":
        p["INS_GYR_CAL"] = 0.0          # offsets not re-measured at boot: written ones hold
    return p


def _applied(text, params, autopilot, instance):
    """The calibration a firmware would run with after loading the file over ``params``."""
    return calibration_in_effect({**params, **read_params(text)}, autopilot, instance)


vec3 = st.lists(st.floats(-1, 1), min_size=3, max_size=3).map(np.array)


@settings(max_examples=40, deadline=None)
@given(autopilot=st.sampled_from(["ardupilot", "px4"]), instance=st.integers(0, 2),
       rot=st.sampled_from([0, 2, 4, 6, 8, 10, 12, 16, 24, 36]), go=vec3, ao=vec3, asc=vec3,
       bg=vec3, ba=vec3, kg=vec3, ka=vec3, seed=st.integers(0, 2**31))
def test_folding_removes_estimated_errors_exactly(autopilot, instance, rot, go, ao, asc, bg, ba,
                                                 kg, ka, seed):
    """Logged = gain * true + bias after the old calibration; the new one gives back true."""
    params = _old_params(autopilot, instance, rot, 0.05 * go, 0.3 * ao, 1 + 0.03 * asc)
    old = calibration_in_effect(params, autopilot, instance)
    rng = np.random.default_rng(seed)
    true_g, true_a = rng.normal(0, 1, (50, 3)), rng.normal(0, 5, (50, 3))
    est = _estimate(0.02 * bg, 0.3 * ba, 1 + 0.02 * kg, 1 + 0.02 * ka)
    k_g, k_a = 1 + 0.02 * kg, 1 + 0.02 * ka
    # the logged IMU data (already corrected by the old calibration) carry the estimated errors
    raw_g, raw_a = firmware_uncorrect(k_g * true_g + 0.02 * bg, k_a * true_a + 0.3 * ba, old)
    export = plan_export(est, params, autopilot, instance)
    text = format_params(export, {"path": "x.bin"}, generated="2024-01-01T00:00:00Z")
    new = _applied(text, params, autopilot, instance)
    g, a = firmware_correct(raw_g, raw_a, new)
    assert np.all(np.abs(a - true_a) <= 2e-5 * (1 + np.abs(true_a)))  # 9 significant digits
    # no gyro scale parameter exists: what remains is exactly the gyro gain error
    np.testing.assert_allclose(g, k_g * true_g, atol=2e-6)
    assert set(export.skipped) == {f"gyro_gain_{a}" for a in AX}


def test_non_axis_rotation_writes_offsets_not_scales():
    params = _old_params("ardupilot", 0, 1, [0.01, 0, 0], [0.1, 0.2, 0.3], [1.01, 0.99, 1.0])
    est = _estimate([0.01, -0.02, 0.005], [0.2, -0.1, 0.05], [1, 1, 1], [1.01, 1.0, 0.99])
    export = plan_export(est, params, "ardupilot")
    assert not any("SCAL" in n for n in export.values)
    assert "does not map" in export.skipped["accel_gain_x"]
    old = calibration_in_effect(params, "ardupilot")
    true_g, true_a = np.eye(3), 9.8 * np.eye(3)
    raw_g, raw_a = firmware_uncorrect(true_g + [0.01, -0.02, 0.005], true_a + [0.2, -0.1, 0.05],
                                      old)
    g, a = firmware_correct(raw_g, raw_a, calibration_in_effect({**params, **export.values},
                                                                "ardupilot"))
    np.testing.assert_allclose(g, true_g, atol=1e-12)
    np.testing.assert_allclose(a, true_a, atol=1e-12)


def test_only_identifiable_parameters_written_and_header():
    est = _estimate([0.01, 0.02, 0.03], [0.1, 0.2, 0.3], [1, 1, 1], [1.01, 1.02, 1.03])
    est["gyro_bias_z"]["identifiable"] = False
    est["accel_gain_x"]["identifiable"] = False
    params = _old_params("ardupilot", 1, 0, [0.001] * 3, [0.05] * 3, [1.0] * 3)
    export = plan_export(est, params, "ardupilot", 1)
    assert "INS_GYR2OFFS_Z" not in export.values and "INS_ACC2SCAL_X" not in export.values
    assert export.values["INS_GYR2OFFS_X"] == pytest.approx(0.011)
    assert export.values["INS_ACC2SCAL_Y"] == pytest.approx(1 / 1.02)
    flight = {"path": "/logs/f.bin", "sha256": "ab" * 32, "date": "2024-01-01T00:00:00Z",
              "method": "levenberg-marquardt"}
    text = format_params(export, flight, generated="2025-02-03T04:05:06Z")
    head = [ln for ln in text.splitlines() if ln.startswith("#")]
    body = [ln for ln in text.splitlines() if ln and not ln.startswith("#")]
    joined = "\n".join(head)
    for piece in ("/logs/f.bin", "ab" * 32, "2024-01-01T00:00:00Z", "2025-02-03T04:05:06Z",
                  "fprlog 0.1.0", "INS_GYR2OFFS_X = 0.001", "gyro_bias_z: not identifiable",
                  "AHRS_ORIENTATION=0 (NONE)", "ACC_SCALE"):
        assert piece in joined, piece
    assert all("," in ln for ln in body) and len(body) == len(export.values)
    assert read_params(text) == pytest.approx(export.values)


def test_px4_file_format():
    est = _estimate([0.01, 0.0, 0.0], [0.1, 0.0, 0.0], [1, 1, 1], [1, 1, 1])
    params = _old_params("px4", 0, 0, [0.0] * 3, [0.0] * 3, [1.0] * 3)
    params["CAL_ACC0_ID"] = 2949130.0
    export = plan_export(est, params, "px4", 0)
    text = format_params(export, generated="2025-01-01T00:00:00Z")
    body = [ln for ln in text.splitlines() if ln and not ln.startswith("#")]
    assert body[0] == "1\t1\tCAL_GYRO0_XOFF\t0.01\t9"
    assert "CAL_ACC0_ID=2949130" in text
    assert read_params(text)["CAL_ACC0_XSCALE"] == pytest.approx(1.0)


# ---------------------------------------------------------------------- round trip
BIASES = ("gyro_bias_x", "gyro_bias_y", "gyro_bias_z", "accel_bias_x", "accel_bias_y",
          "accel_bias_z")
ERRORS = {"gyro_bias_x": 0.006, "gyro_bias_y": -0.009, "gyro_bias_z": 0.004,
          "accel_bias_x": 0.12, "accel_bias_y": -0.2, "accel_bias_z": 0.15,
          **{f"{k}_gain_{a}": 1.0 for k in ("gyro", "accel") for a in AX}}
OLD = {"AHRS_ORIENTATION": 2.0,  # YAW_90: the board is mounted rotated
       "INS_GYROFFS_X": 0.002, "INS_GYROFFS_Y": -0.001, "INS_GYROFFS_Z": 0.0015,
       "INS_ACCOFFS_X": 0.05, "INS_ACCOFFS_Y": -0.08, "INS_ACCOFFS_Z": 0.1,
       "INS_ACCSCAL_X": 1.01, "INS_ACCSCAL_Y": 0.985, "INS_ACCSCAL_Z": 1.0,
       "INS_GYR_CAL": 0.0}


@pytest.fixture(scope="module")
def calibrated_flight():
    """A simulated flight on a rotated board whose raw samples went through an old
    calibration (offsets, and scales that match the sensor's true scale factors), the
    biases estimated from the logged IMU, and the raw samples.

    The simulator's IMU (body frame, gain 1, injected biases ERRORS) is turned into the raw
    board-frame sensor ``raw = (R^T sim) / old scale`` and logged as the firmware would
    (``R ((raw - old offset) * old scale)``); the logged data then carry the biases
    ``sim bias - R (old offset * old scale)``, which the fit estimates.
    """
    sf = simulate_flight("plane", seed=5, noise="mems", errors=ERRORS, duration_s=130)
    imu = sf.log.imu[0]
    sim_g = imu.stack(("gyro_x", "gyro_y", "gyro_z"))
    sim_a = imu.stack(("accel_x", "accel_y", "accel_z"))
    sf.log.params.update(OLD)
    old = calibration_in_effect(sf.log.params, "ardupilot")
    r = old.rotation
    raw_g, raw_a = sim_g @ r, (sim_a @ r) / old.accel_scale
    log_g, log_a = firmware_correct(raw_g, raw_a, old)
    for i, a in enumerate(AX):
        imu.columns[f"gyro_{a}"], imu.columns[f"accel_{a}"] = log_g[:, i], log_a[:, i]
    t0 = float(imu.time[0])
    cal = calibrate_log(sf.log, CalibrationOptions(
        params=BIASES, segments=[(t0 + a, t0 + a + 30) for a in (38, 68, 98)], ukf=False))
    est = {n: {k: cal.report["parameters"][n][k] for k in ("value", "sigma", "identifiable")}
           | {"unit": ""} for n in BIASES}
    return sf, raw_g, raw_a, est


#: issue 8's accuracy targets for the biases (rad/s, m/s^2): an injected error this much
#: larger than them must shrink
TARGET = {"gyro": 0.0005, "accel": 0.03}


def test_round_trip_removes_injected_errors_within_sigmas(calibrated_flight):
    """Export, apply to the raw samples as ArduPilot would, compare with the true motion.

    What remains after the new calibration is exactly the estimation error (the export
    adds nothing to it), and it is within 3 reported sigmas.
    """
    sf, raw_g, raw_a, est = calibrated_flight
    assert all(p["identifiable"] for p in est.values())
    export = plan_export(est, sf.log.params, "ardupilot", 0)
    assert set(export.values) == {f"INS_{k}_{a}" for k in ("GYROFFS", "ACCOFFS") for a in "XYZ"}
    new = calibration_in_effect({**sf.log.params, **read_params(format_params(export))},
                                "ardupilot")
    g, a = firmware_correct(raw_g, raw_a, new)
    g_old, a_old = firmware_correct(raw_g, raw_a, calibration_in_effect(sf.log.params,
                                                                         "ardupilot"))
    truth = {"gyro": sf.trajectory.gyro, "accel": sf.trajectory.accel}
    for kind, new_c, old_c in (("gyro", g, g_old), ("accel", a, a_old)):
        for i, ax in enumerate(AX):
            name = f"{kind}_bias_{ax}"
            before = float(np.mean(old_c[:, i] - truth[kind][:, i]))   # logged-frame bias
            after = float(np.mean(new_c[:, i] - truth[kind][:, i]))
            assert after == pytest.approx(before - est[name]["value"], abs=1e-8)
            assert abs(after) <= 3 * est[name]["sigma"], (name, after, est[name]["sigma"])
            if abs(before) > 3 * max(3 * est[name]["sigma"], TARGET[kind]):
                assert abs(after) < 0.2 * abs(before), (name, before, after)


# ------------------------------------------------- issue 29: gyro offsets, a missing ratio
GYRO_NAMES = ("INS_GYROFFS_X", "INS_GYROFFS_Y", "INS_GYROFFS_Z")


@pytest.mark.parametrize("gyr_cal, kept, said", [
    (None, False, "INS_GYR_CAL=1 (ArduPilot default, not in the log)"),
    (1.0, False, "INS_GYR_CAL=1 (logged)"),
    (0.0, True, "INS_GYR_CAL=0 (logged)"),
])
def test_gyro_offsets_are_set_only_where_the_firmware_keeps_them(gyr_cal, kept, said):
    """ArduPilot re-measures the gyro offsets at every boot unless INS_GYR_CAL is 0: there
    the new offsets are parameters, elsewhere comments that say why."""
    est = _estimate([0.01, -0.02, 0.005], [0.1, 0.0, 0.0], [1, 1, 1], [1, 1, 1])
    params = _old_params("ardupilot", 0, 0, [0.0] * 3, [0.0] * 3, [1.0] * 3)
    params.pop("INS_GYR_CAL")
    if gyr_cal is not None:
        params["INS_GYR_CAL"] = gyr_cal
    export = plan_export(est, params, "ardupilot")
    text = format_params(export, generated="2025-01-01T00:00:00Z")
    written = read_params(text)
    assert ("INS_ACCOFFS_X" in written) and (set(GYRO_NAMES) <= set(written)) == kept
    note = next(line for line in text.splitlines() if "INS_GYR_CAL=" in line)
    assert said in note
    if kept:
        assert "do not" not in note and "take effect" in note
    else:
        assert "re-measures the gyro offsets at every boot" in note and "INS_GYR_CAL=0" in note
        assert "# INS_GYROFFS_X,0.01" in text.splitlines()
        assert set(export.commented) == set(GYRO_NAMES)


def test_gyro_offsets_alone_give_a_file_of_comments():
    est = {f"gyro_bias_{a}": {"value": 0.01, "sigma": 1e-4, "unit": "rad/s",
                              "identifiable": True} for a in AX}
    text = format_params(plan_export(est, {}, "ardupilot"), generated="2025-01-01T00:00:00Z")
    assert read_params(text) == {} and "# INS_GYROFFS_Z,0.01" in text


def _pitot(scale: float, identifiable: bool = True, params: dict | None = None) -> dict:
    from fprlog.calibrate.air_data import ratio_parameter

    gain = {"value": scale, "sigma": 0.002, "unit": "1", "identifiable": identifiable}
    if not identifiable:
        gain.update(sigma=None, reason="1-sigma is 0.3 x its range (limit 0.1)")
    return {"airspeed": {"source": "VFR_HUD", "kind": "indicated", "channel": "pitot_airspeed",
                         "density": {"source": "ISA at the GPS height", "sigma_rel": 0.035},
                         "pressure_scale": gain,
                         "ratio": ratio_parameter("ardupilot", params or {}, gain, 0.035, None)}}


def test_no_arspd_ratio_in_the_log_says_what_to_set():
    """A 9 % pressure-scale error and no ARSPD_RATIO in the log: nothing can be written, so the
    header gives the factor for the ratio in use and the value at ArduPilot's default."""
    imu = _estimate([0.01, 0.0, 0.0], [0.1, 0.0, 0.0], [1, 1, 1], [1, 1, 1])
    export = plan_export(imu, {}, "ardupilot", air_data=_pitot(0.91))
    assert "ARSPD_RATIO" not in export.values
    text = format_params(export, generated="2025-01-01T00:00:00Z")
    assert "ARSPD_RATIO" not in read_params(text)
    head = "\n".join(ln for ln in text.splitlines() if ln.startswith("#"))
    assert ("set ARSPD_RATIO = ratio in use / 0.9100 = ratio in use x 1.0989 (the indicated "
            "airspeed reads -4.6 %)") in head
    assert f"ArduPilot's default ARSPD_RATIO 1.9936 that is ARSPD_RATIO,{1.9936 / 0.91:.4f}" in head
    # a pressure scale the flight cannot give: said, nothing to set
    export = plan_export(imu, {}, "ardupilot", air_data=_pitot(0.91, identifiable=False))
    assert any("ARSPD_RATIO: not in the log, and the pressure scale is not identifiable" in ln
               for ln in export.air_data)
    # with the ratio in the log the new value is written, as before
    export = plan_export(imu, {"ARSPD_RATIO": 2.0}, "ardupilot",
                         air_data=_pitot(0.91, params={"ARSPD_RATIO": 2.0}))
    assert export.values["ARSPD_RATIO"] == pytest.approx(2.0 / 0.91)


def test_px4_scale_not_in_the_log_names_both_forms():
    from fprlog.calibrate.air_data import ratio_parameter

    gain = {"value": 0.81, "sigma": 0.002, "unit": "1", "identifiable": True}
    air = {"airspeed": {"source": "airspeed", "kind": "indicated", "channel": "pitot_airspeed",
                        "density": {"source": "barometer", "sigma_rel": 0.01},
                        "pressure_scale": gain,
                        "ratio": ratio_parameter("px4", {}, gain, 0.01, None)}}
    est = _estimate([0.01, 0.0, 0.0], [0.0] * 3, [1, 1, 1], [1, 1, 1])
    export = plan_export(est, {}, "px4", air_data=air)
    assert export.values["ASPD_SCALE_1"] == pytest.approx(1 / 0.9)
    assert any("old / sqrt(pressure scale) = old x 1.11111111" in ln for ln in export.air_data)


# ---------------------------------------------------------------------- GPS lever arm
def _lever_block(gps_params, estimates, identifiable):
    """A result's ``gps_lever`` block: configured 0.1, 0, -0.05 m; per-axis estimates."""
    conf = [0.1, 0.0, -0.05]
    return {"configured": {"lever_m": conf, "gps_params": gps_params, "imu_params": [],
                           "note": None},
            "parameters": {f"gps_lever_{a}": {
                "configured": c, "estimate": e if ok else None, "sigma": 0.01 if ok else None,
                "identifiable": ok, "reason": None if ok else "1-sigma too large"}
                for a, c, e, ok in zip(AX, conf, estimates, identifiable)}}


@pytest.mark.parametrize("names", [["GPS_POS1_X", "GPS_POS1_Y", "GPS_POS1_Z"],
                                   ["GPS1_POS_X", "GPS1_POS_Y", "GPS1_POS_Z"]])
def test_lever_written_under_the_logs_names_plus_the_imu_position(names):
    """new GPS_POS = INS_POS + lever; an axis not identifiable is a comment at the configured
    value; the log's naming (4.5 GPS_POS1_*, 4.6 GPS1_POS_*) is kept."""
    est = _estimate([0.01, 0.0, 0.0], [0.0] * 3, [1, 1, 1], [1, 1, 1])
    params = {**_old_params("ardupilot", 0, 0, [0.0] * 3, [0.0] * 3, [1.0] * 3),
              "INS_POS1_X": 0.02, "INS_POS1_Z": 0.01}
    lever = _lever_block(names, [0.31, 0.0, -0.19], [True, False, True])
    export = plan_export(est, params, "ardupilot", 0, gps_lever=lever)
    assert export.values[names[0]] == pytest.approx(0.33)
    assert export.values[names[2]] == pytest.approx(-0.18)
    assert names[1] not in export.values and export.commented[names[1]] == 0.0
    text = format_params(export, generated="2025-01-01T00:00:00Z")
    assert f"# {names[1]},0" in text and f"\n{names[0]},0.33" in text
    assert "gps_lever_y = 0 kept (commented out: 1-sigma too large)" in text


def test_lever_px4_names_and_commented_axes():
    est = _estimate([0.01, 0.0, 0.0], [0.0] * 3, [1, 1, 1], [1, 1, 1])
    params = {**_old_params("px4", 0, 0, [0.0] * 3, [0.0] * 3, [1.0] * 3),
              "EKF2_IMU_POS_X": -0.03}
    lever = _lever_block(["EKF2_GPS_POS_X", "EKF2_GPS_POS_Y", "EKF2_GPS_POS_Z"],
                         [0.2, 0.0, 0.0], [True, False, False])
    text = format_params(plan_export(est, params, "px4", 0, gps_lever=lever),
                         generated="2025-01-01T00:00:00Z")
    body = [ln for ln in text.splitlines() if ln and not ln.startswith("#")]
    assert "1\t1\tEKF2_GPS_POS_X\t0.17\t9" in body
    assert "# 1\t1\tEKF2_GPS_POS_Z\t-0.05\t9" in text.splitlines()
    assert read_params(text)["EKF2_GPS_POS_X"] == pytest.approx(0.17)
