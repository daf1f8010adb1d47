"""fprlog.compass_calibration: ArduPilot's and PX4's compass corrections, applied and undone."""

from __future__ import annotations

import numpy as np
import pytest

from fprlog.compass_calibration import (
    apply_ardupilot, ardupilot_calibration, ardupilot_correction, ardupilot_matrix,
    px4_calibration, undo_ardupilot, undo_px4,
)


def _ardupilot_params(suffix: str = "") -> dict[str, float]:
    return {f"COMPASS_OFS{suffix}_X": 120.0, f"COMPASS_OFS{suffix}_Y": -40.0,
            f"COMPASS_OFS{suffix}_Z": 75.0, f"COMPASS_DIA{suffix}_X": 1.05,
            f"COMPASS_DIA{suffix}_Y": 0.97, f"COMPASS_DIA{suffix}_Z": 1.01,
            f"COMPASS_ODI{suffix}_X": 0.02, f"COMPASS_ODI{suffix}_Y": -0.03,
            f"COMPASS_ODI{suffix}_Z": 0.01, f"COMPASS_MOT{suffix}_X": 30.0,
            f"COMPASS_MOT{suffix}_Y": -12.0, f"COMPASS_MOT{suffix}_Z": 5.0,
            "COMPASS_MOTCT": 1.0, "COMPASS_USE": 1.0, "ARSPD_TYPE": 0.0}


def _ardupilot_correct(raw, p, suffix, thr):
    """ArduPilot's correct_field written out: M (raw + OFS) + MOT * thr."""
    v = lambda g: np.array([p[f"COMPASS_{g}{suffix}_{a}"] for a in "XYZ"])  # noqa: E731
    d, o = v("DIA"), v("ODI")
    m = np.array([[d[0], o[0], o[1]], [o[0], d[1], o[2]], [o[1], o[2], d[2]]])
    return (raw + v("OFS")) @ m.T + thr[:, None] * v("MOT")


@pytest.mark.parametrize("index,suffix", [(0, ""), (1, "2"), (2, "3")])
def test_ardupilot_undo_inverts_correct_field(index, suffix):
    rng = np.random.default_rng(index)
    raw = rng.normal(0.0, 300.0, (50, 3))
    thr = rng.uniform(0.0, 1.0, 50)
    p = _ardupilot_params(suffix)
    cal = ardupilot_calibration(p, index)
    assert set(cal) == {k for k in p if k.startswith("COMPASS_") and k != "COMPASS_USE"}
    got, notes = undo_ardupilot(_ardupilot_correct(raw, p, suffix, thr), cal, index,
                                load={"throttle": thr})
    np.testing.assert_allclose(got, raw, atol=1e-9)
    assert notes == []
    # the logged motor offset (DataFlash MOX..) gives the same raw field
    mo = thr[:, None] * np.array([30.0, -12.0, 5.0])
    got2, _ = undo_ardupilot(_ardupilot_correct(raw, p, suffix, thr), cal, index, motor_offset=mo)
    np.testing.assert_allclose(got2, raw, atol=1e-9)


def test_ardupilot_current_compensation_scale_and_missing_load():
    p = _ardupilot_params()
    p.update({"COMPASS_MOTCT": 2.0, "COMPASS_SCALE": 1.1})
    cal = ardupilot_calibration(p, 0)
    raw = np.array([[100.0, -200.0, 300.0], [0.0, 50.0, -400.0]])
    amps = np.array([0.0, 12.5])
    corr = _ardupilot_correct(1.1 * (raw + np.array([120.0, -40.0, 75.0])) - np.array(
        [120.0, -40.0, 75.0]), p, "", amps)
    got, _ = undo_ardupilot(corr, cal, 0, load={"current": amps})
    np.testing.assert_allclose(got, raw, atol=1e-9)
    _, notes = undo_ardupilot(corr, cal, 0, load={"throttle": np.ones(2)})
    assert len(notes) == 1 and "no current" in notes[0]


def test_ardupilot_matrix_zero_diagonal_is_identity():
    np.testing.assert_array_equal(ardupilot_matrix({}, 0), np.eye(3))
    m = ardupilot_matrix({"COMPASS_DIA2_X": 1.1, "COMPASS_DIA2_Y": 1.0, "COMPASS_DIA2_Z": 0.9,
                          "COMPASS_ODI2_X": 0.1, "COMPASS_ODI2_Y": 0.2, "COMPASS_ODI2_Z": 0.3}, 1)
    np.testing.assert_array_equal(m, m.T)
    assert (m[0, 1], m[0, 2], m[1, 2]) == (0.1, 0.2, 0.3)


def test_px4_undo_inverts_its_correction():
    p = {"CAL_MAG1_XOFF": 0.1, "CAL_MAG1_YOFF": -0.05, "CAL_MAG1_ZOFF": 0.2,
         "CAL_MAG1_XSCALE": 1.1, "CAL_MAG1_YSCALE": 0.95, "CAL_MAG1_ZSCALE": 1.0,
         "CAL_MAG1_XODIAG": 0.01, "CAL_MAG1_YODIAG": -0.02, "CAL_MAG1_ZODIAG": 0.03,
         "CAL_MAG0_XOFF": 9.0}
    cal = px4_calibration(p, 1)
    assert "CAL_MAG0_XOFF" not in cal and len(cal) == 9
    s = np.array([[1.1, 0.01, -0.02], [0.01, 0.95, 0.03], [-0.02, 0.03, 1.0]])
    raw = np.random.default_rng(1).normal(0, 300, (20, 3))
    corrected = (raw - np.array([100.0, -50.0, 200.0])) @ s.T
    np.testing.assert_allclose(undo_px4(corrected, cal, 1), raw, atol=1e-9)


def test_apply_is_the_inverse_of_undo_and_the_correction_corrects():
    """apply_ardupilot is correct_field written out (scale inside its limits included), and
    the parameters of ardupilot_correction turn A m + b + c thr back into m."""
    rng = np.random.default_rng(3)
    m = rng.normal(0.0, 300.0, (40, 3))
    thr = rng.uniform(0.0, 1.0, 40)
    p = _ardupilot_params("2")
    p["COMPASS_SCALE2"] = 0.95
    cal = ardupilot_calibration(p, 1)
    raw = rng.normal(0.0, 300.0, (40, 3))
    corr = apply_ardupilot(raw, cal, 1, load={"throttle": thr})
    expected = _ardupilot_correct(0.95 * (raw + [120.0, -40.0, 75.0]) - [120.0, -40.0, 75.0], p,
                                  "2", thr)
    np.testing.assert_allclose(corr, expected, atol=1e-9)
    np.testing.assert_allclose(undo_ardupilot(corr, cal, 1, load={"throttle": thr})[0], raw,
                               atol=1e-9)
    a = np.array([[1.05, 0.02, -0.01], [0.02, 0.96, 0.03], [-0.01, 0.03, 1.01]])
    b, c = np.array([150.0, -80.0, 40.0]), np.array([20.0, -5.0, 12.0])
    sensor = m @ a.T + b + thr[:, None] * c
    fix = ardupilot_correction(a, b, c)
    assert fix["COMPASS_OFS_X"] == -150.0 and fix["COMPASS_MOTCT"] == 1.0
    np.testing.assert_allclose(apply_ardupilot(sensor, fix, 0, load={"throttle": thr}), m,
                               atol=1e-9)
    with pytest.raises(ValueError, match="symmetric"):
        ardupilot_correction(a + np.triu(np.ones((3, 3)), 1) * 0.1, b, c)
