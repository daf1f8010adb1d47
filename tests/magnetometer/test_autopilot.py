"""fprlog.magnetometer.autopilot: ArduPilot's and PX4's parameter forms of a correction."""

from __future__ import annotations

import numpy as np
import pytest

from fprlog.compass_calibration import apply_ardupilot
from fprlog.magnetometer.autopilot import from_calibration, to_ardupilot, to_px4
from synthetic import A_TRUE, B_TRUE, C_TRUE


def test_ardupilot_parameters_correct_the_raw_field_exactly():
    rng = np.random.default_rng(1)
    h = rng.normal(size=(20, 3)) * 200
    thr = rng.uniform(size=20)
    raw = h @ A_TRUE.T + B_TRUE + np.outer(thr, C_TRUE)
    p = to_ardupilot(A_TRUE, B_TRUE, C_TRUE, 0, "throttle")
    assert p["COMPASS_MOTCT"] == 1.0 and p["COMPASS_SCALE"] == 1.0
    assert np.allclose(apply_ardupilot(raw, p, 0, load={"throttle": thr}), h, atol=1e-9)
    assert p["COMPASS_OFS_X"] == pytest.approx(-B_TRUE[0])


def test_second_compass_names_and_no_load_writes_no_motor_terms():
    p = to_ardupilot(A_TRUE, B_TRUE, None, 1, None)
    assert "COMPASS_OFS2_X" in p and "COMPASS_DIA2_Z" in p and "COMPASS_SCALE2" in p
    assert not any("MOT" in k for k in p)


@pytest.mark.parametrize("form", ["ardupilot", "px4"])
def test_round_trip_through_the_logged_form(form):
    if form == "ardupilot":
        vals = to_ardupilot(A_TRUE, B_TRUE, C_TRUE, 2, "current")
        A, b, c, load = from_calibration(vals, 2)
        assert load == "current" and np.allclose(c, C_TRUE)
    else:
        vals = to_px4(A_TRUE, B_TRUE, C_TRUE, 1, "throttle")
        assert vals["CAL_MAG1_XOFF"] == pytest.approx(B_TRUE[0] / 1000.0)
        assert vals["CAL_MAG1_XCOMP"] == pytest.approx(-C_TRUE[0] / 1000.0)
        A, b, c, load = from_calibration(vals, 1)
    assert np.allclose(A, A_TRUE) and np.allclose(b, B_TRUE)
    assert from_calibration({"ARSPD_RATIO": 2.0}, 0) is None
