"""fprlog.magnetometer.samples: saturation, spikes and dropouts kept out of the fit."""

from __future__ import annotations

import numpy as np

from fprlog.magnetometer.samples import screen_samples


def _series(n=2000, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.02
    y = np.column_stack([200 * np.cos(t / 5), 200 * np.sin(t / 5), np.full(n, -150.0)])
    return t, y + rng.normal(0, 1.5, (n, 3))


def test_clean_samples_pass():
    t, y = _series()
    s = screen_samples(t, y)
    assert s.good.all() and s.spikes == 0 and s.saturated == 0 and not s.gaps
    assert abs(s.rate_hz - 50.0) < 1e-6


def test_spikes_and_their_neighbours_are_flagged():
    t, y = _series()
    y[500, 1] += 60.0
    y[1200, 2] -= 40.0
    s = screen_samples(t, y)
    assert not s.good[[499, 500, 501, 1199, 1200, 1201]].any()
    assert s.spikes == 6 and s.good.sum() == t.size - 6


def test_an_axis_stuck_at_full_scale_is_saturation():
    t, y = _series()
    y[800:830, 0] = 4900.0
    s = screen_samples(t, y)
    assert s.saturated == 30 and not s.good[800:830].any()


def test_gaps_are_listed_as_dropouts():
    t, y = _series()
    keep = np.r_[0:600, 700:2000]
    s = screen_samples(t[keep], y[keep])
    assert len(s.gaps) == 1 and s.as_json()["dropouts"] == 1
    assert s.gaps[0][0] == t[599] and s.gaps[0][1] == t[700]
