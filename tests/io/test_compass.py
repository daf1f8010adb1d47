"""fprlog.io._compass: ArduPilot's and PX4's compass correction undone exactly, the screening."""

from __future__ import annotations

import numpy as np
import pytest

from fprlog.flightlog import MAG_COLUMNS, Stream
from fprlog.io._compass import (
    ardupilot_calibration, ardupilot_matrix, load_at, mag_stream, motor_load_stream,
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


def test_mag_stream_screens_not_sent_saturated_and_spikes():
    n = 60
    t = np.arange(n) * 0.1
    raw = np.tile([200.0, -50.0, 400.0], (n, 1)) + np.random.default_rng(0).normal(0, 2, (n, 3))
    raw[5] = 0.0                     # not sent
    raw[10, 1] = 32767.0             # at the int16 limit
    raw[20] = [2000.0, 0.0, 0.0]     # spike
    raw[30, 2] = np.nan
    s = mag_stream(t, raw, source="RAW_IMU", instance=0, int16=True,
                   carry={"wall_time": t + 1e9})
    assert (s.notes["not_sent"], s.notes["saturated"], s.notes["spikes"], s.notes["not_finite"]) \
        == (1, 1, 1, 1)
    assert len(s) == n - 4 and s.repairs.invalid_values == 4 and list(s.columns)[:3] == list(
        MAG_COLUMNS)
    assert 20 * 0.1 not in s.time and "wall_time" in s
    assert mag_stream(t, np.zeros((n, 3)), source="RAW_IMU", instance=0) is None


def test_motor_load_stream_omits_empty_columns_and_interpolates():
    t = np.array([0.0, 1.0, 2.0])
    s = motor_load_stream(t, {"throttle": [0.2, 0.4, 0.6], "current": [np.nan] * 3}, source="x")
    assert list(s.columns) == ["throttle"]
    got = load_at(s, np.array([-1.0, 0.5, 5.0]))
    np.testing.assert_allclose(got["throttle"], [0.2, 0.3, 0.6])
    assert motor_load_stream(t, {"current": [np.nan] * 3}, source="x") is None
    assert load_at(None, t) == {} and isinstance(s, Stream)
