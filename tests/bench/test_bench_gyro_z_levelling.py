"""``benchmarks/bench_gyro_z_levelling.py``: the variants and the frame check (issue 30)."""

from __future__ import annotations

import pytest
from benchmark_scripts import load

bench = load("bench_gyro_z_levelling")


def test_variants_and_rows():
    assert bench.variant_kwargs("default") == {}
    assert bench.variant_kwargs("perfect_attitude")["attitude_noise"].gm_yaw == 0.0
    assert bench.variant_kwargs("calm") == {"turbulence": "none"}
    own = bench.variant_kwargs("attitude_seed_3")["attitude_noise"]
    assert own.gm_yaw == bench.variant_kwargs("yaw_0.3")["attitude_noise"].gm_yaw * 10 / 3
    with pytest.raises(SystemExit, match="unknown variant"):
        bench.variant_kwargs("windy")
    r = {"variant": "default", "error": None, "sim_s": 16.0, "calibrate_s": 20.0,
         "axes": {"x": (3.9e-5, 2.1e-5), "y": (-2.7e-5, 2.8e-5), "z": (1.16e-4, 8.1e-5)}}
    row = bench.rows([r, {"variant": "calm", "error": "boom"}], 15.0)
    assert row[0] == ("| 15 | default | +3.90e-05 (2.1e-05, 1.9) | -2.70e-05 (2.8e-05, 1.0) | "
                      "+1.16e-04 (8.1e-05, 1.4) | 16 + 20 |")
    assert row[1] == "| 15 | calm | failed: boom | | | |"


def test_frame_check_finds_the_earth_and_transport_rates_in_the_gyro():
    """The engine's gyro is the inertial rate: the trajectory's body rate plus the Earth and
    transport rates explain it; without the Earth rate z is off by about 4e-5 rad/s."""
    pytest.importorskip("jsbsim")
    lines = bench.frame_check(0.5)
    full, no_transport, no_earth = (
        [float(c.split()[0]) for c in ln.strip("|").split("|")[1:]] for ln in lines[-3:])
    assert max(abs(v) for v in full) < 2e-6
    assert abs(no_earth[2]) > 2e-5
