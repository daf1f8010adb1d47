"""The UKF on a real ArduCopter log (skipped when ../shared/real_logs is absent)."""

from __future__ import annotations

import numpy as np
import pytest

from fprlog.io import read_log
from fprlog.prepare import prepare
from fprlog.ukf import run_ukf


@pytest.mark.slow
@pytest.mark.realdata
def test_uob_copter_log_runs_and_gyro_biases_near_the_onboard_ekf(real_log):
    log = read_log(real_log("uob_2023-07-06_10-12-18.bin"))
    result = run_ukf(prepare(log))
    assert {"gps_pos", "gps_vel", "attitude"} <= set(result.nis)
    for entry in result.parameters.values():
        assert np.isfinite(entry["value"]) and np.isfinite(entry["sigma"]) and entry["sigma"] > 0
    lane0 = log.onboard_bias[0]
    for axis, tol_deg in (("x", 0.15), ("y", 0.15), ("z", 0.3)):
        onboard = float(np.nanmean(lane0[f"gyro_bias_{axis}"]))
        ukf = result.parameters[f"gyro_bias_{axis}"]["value"]
        assert abs(np.degrees(ukf - onboard)) < tol_deg, axis
