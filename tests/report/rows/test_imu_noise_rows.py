"""fprlog.report.rows.imu_noise and plots.allan_figure: the result's imu_noise block as
display lines and a log-log figure."""

from __future__ import annotations

import base64
import math

import numpy as np
import pytest

from fprlog.imu_noise import MeasuredImuNoise, _axis, IMU_AXES
from fprlog.report.plots import allan_figure
from fprlog.report.rows.imu_noise import imu_noise_lines


@pytest.fixture(scope="module")
def block():
    rng = np.random.default_rng(5)
    fs, n = 50.0, 3000
    level = {"gyro": 0.003, "accel": 0.03}
    axes = {a: _axis(a, level[a[:-2]] * rng.standard_normal(n), fs) for a in IMU_AXES}
    b = MeasuredImuNoise(0, (0.0, n / fs), fs, axes).as_json()
    b["used"] = {a: {"sigma_per_sample": 0.003, "unit": "rad/s", "source": "measured: rest 60 s"}
                 for a in IMU_AXES}
    return b


def test_lines_in_display_units(block):
    lines = imu_noise_lines({"imu_noise": block})
    assert lines[0].startswith("IMU noise (Allan deviation, rest window 60 s at 50 Hz")
    arw = next(ln for ln in lines if ln.startswith("gyro angle random walk"))
    # 0.003 rad/s per sample at 50 Hz: N = 0.003 / sqrt(50) rad/s/sqrt(Hz) in deg/sqrt(h)
    want = 0.003 / math.sqrt(50.0) * math.degrees(1.0) * 60.0
    x = float(arw.split("x ")[1].split(" ")[0])
    assert x == pytest.approx(want, rel=0.1)
    assert any(ln.startswith("error model's IMU noise: measured: rest 60 s") for ln in lines)
    assert imu_noise_lines({"imu_noise": None}) == []


def test_allan_figure_is_a_png(block):
    uri = allan_figure(block)
    assert uri.startswith("data:image/png;base64,")
    assert base64.b64decode(uri.split(",", 1)[1])[:4] == b"\x89PNG"
    assert allan_figure(None) is None
