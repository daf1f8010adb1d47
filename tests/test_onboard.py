"""The onboard estimator's biases summarised over the used windows, per core."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fprlog.flightlog import FlightLog, Stream
from fprlog.io import read_log
from fprlog.onboard import core_summary, onboard_summary


def _core(instance: int, gx: np.ndarray, imu=None, estimator="EKF3") -> Stream:
    t = np.arange(gx.size, dtype=float)
    cols = {"gyro_bias_x": gx, "gyro_bias_y": np.zeros_like(gx),
            "gyro_bias_z": np.full_like(gx, np.nan), "accel_bias_z": 0.1 + 0 * gx}
    notes = {"estimator": estimator}
    if imu is not None:
        notes["imu_instance"] = imu
    return Stream("onboard_bias", t, cols, source=f"XKF1+XKF2[{instance}]", instance=instance,
                  notes=notes)


def test_mean_over_windows_only_and_nan_axes_left_out():
    gx = np.r_[np.full(10, 1.0), np.full(10, 3.0)]
    s = core_summary(_core(0, gx), [(0.0, 4.0), (12.0, 13.0)])
    assert s["samples"] == 7
    assert s["parameters"]["gyro_bias_x"]["value"] == pytest.approx((5 * 1.0 + 2 * 3.0) / 7)
    assert s["parameters"]["gyro_bias_x"]["std"] > 0
    assert "gyro_bias_z" not in s["parameters"]          # all NaN
    assert s["parameters"]["accel_bias_z"]["unit"] == "m/s^2"
    assert s["source"] == "EKF3 XKF1+XKF2[0]"


def test_core_on_the_calibrated_imu_is_chosen():
    log = FlightLog("x.bin", "dataflash")
    log.onboard_bias = [_core(0, np.zeros(5), imu=0), _core(1, np.ones(5), imu=2)]
    out = onboard_summary(log, None, imu_instance=2)
    assert out["parameters"]["gyro_bias_x"]["value"] == 1.0
    assert "core 1 runs on IMU 2" in out["selection"]
    assert len(out["cores"]) == 2
    unknown = FlightLog("y.ulg", "ulog")
    unknown.onboard_bias = [_core(0, np.zeros(5)), _core(1, np.ones(5))]
    out = onboard_summary(unknown, None, imu_instance=1)
    assert out["parameters"]["gyro_bias_x"]["value"] == 1.0
    assert "does not say" in out["selection"]


def test_none_when_no_estimate_inside_the_windows():
    log = FlightLog("x.bin", "dataflash")
    assert onboard_summary(log, None) is None
    log.onboard_bias = [_core(0, np.zeros(5))]
    assert onboard_summary(log, [(100.0, 200.0)]) is None


@pytest.mark.realdata
def test_ekf3_cores_of_a_real_log_in_si_and_fprlog_sign(real_log):
    log = read_log(real_log("uob_2023-07-06_10-12-18.bin"))
    out = onboard_summary(log, [(1052.8, 1123.5)], imu_instance=1)
    assert out["source"].startswith("EKF3") and out["source"].endswith("[1]")
    assert [c["imu_instance"] for c in out["cores"]] == [0, 1, 2]
    gx = out["parameters"]["gyro_bias_x"]
    # XKF1.GX is logged in deg/s: a plausible in-flight bias is far below 1 deg/s, i.e. < 0.02 rad/s
    assert gx["unit"] == "rad/s" and abs(gx["value"]) < math.radians(1.0)
    raw = [s for s in log.onboard_bias if s.instance == 1][0]
    m = (raw.time >= 1052.8) & (raw.time <= 1123.5)
    assert gx["value"] == pytest.approx(float(np.mean(raw["gyro_bias_x"][m])))
