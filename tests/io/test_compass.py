"""fprlog.io._compass: the screening of the compass samples and the motor-load stream."""

from __future__ import annotations

import numpy as np

from fprlog.flightlog import MAG_COLUMNS, Stream
from fprlog.io._compass import load_at, mag_stream, motor_load_stream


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
