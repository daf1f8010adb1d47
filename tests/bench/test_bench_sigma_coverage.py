"""``benchmarks/bench_sigma_coverage.py``: the error processes drawn independently of the
error model's priors (issue 30), and the per-class coverage."""

from __future__ import annotations

import math

import numpy as np
import pytest
from benchmark_scripts import load

bench = load("bench_sigma_coverage")


def test_random_walk_grows_by_its_level_every_tau():
    t = np.arange(0.0, 400.0, 0.5)
    w = np.stack([bench.random_walk(np.random.default_rng(k), t, np.array([1.0, 3.0]), 25.0)
                  for k in range(400)])
    assert w.shape == (400, t.size, 2)
    sd = w.std(axis=0)
    # N(0, level^2) at the start; variance level^2 (1 + t / tau) after t
    assert sd[0] == pytest.approx([1.0, 3.0], rel=0.12)
    assert sd[-1] == pytest.approx(np.array([1.0, 3.0]) * math.sqrt(1 + t[-1] / 25.0), rel=0.12)


def test_drawn_noise_is_independent_of_the_priors_and_reproducible():
    assert bench.drawn_noise("prior", 5) == {}
    a, b = bench.drawn_noise("gm", 5), bench.drawn_noise("gm", 5)
    assert a["attitude_noise"] == b["attitude_noise"] and a["gps"] == b["gps"]
    levels, taus = [], []
    for seed in range(200):
        kw = bench.drawn_noise("walk", seed)
        att, gps = kw["attitude_noise"], kw["gps"]
        assert att.kind == gps.kind == "walk"
        levels.append(np.array(att.level) / np.radians([0.2, 0.2, 1.0]))
        taus += [att.tau, gps.wander_tau]
        # the receiver reports the default accuracy: the estimator is not told the level
        assert gps.accuracy() == bench.GpsNoise().accuracy()
    levels = np.array(levels)
    assert 0.3 <= levels.min() < 0.4 and 2.6 < levels.max() <= 3.0
    assert 10.0 <= min(taus) < 13.0 and 80.0 < max(taus) <= 100.0
    with pytest.raises(SystemExit, match="unknown error model"):
        bench.drawn_noise("pink", 1)


def test_drawn_noises_sample_their_kind():
    t = np.arange(0.0, 300.0, 0.2)
    euler = np.zeros((t.size, 3))
    kw = bench.drawn_noise("gm", 3)
    att = kw["attitude_noise"]
    e = att.sample(np.random.default_rng(1), t, euler)
    assert e.shape == euler.shape and np.all(np.abs(e[:, 2]) <= math.pi)
    walk = bench.DrawnAttitudeNoise(level=(0.01, 0.01, 0.01), tau=10.0, kind="walk", white=0.0)
    w = walk.sample(np.random.default_rng(1), t, euler)
    # a walk over 30 time constants wanders far beyond its level; a Gauss-Markov does not
    gm = bench.DrawnAttitudeNoise(level=(0.01, 0.01, 0.01), tau=10.0, kind="gm", white=0.0)
    g = gm.sample(np.random.default_rng(1), t, euler)
    assert np.std(g) < 0.015 < np.max(np.abs(w))
    gps = kw["gps"]
    p, v = gps.sample(np.random.default_rng(2), t, np.zeros((t.size, 3)), np.zeros((t.size, 3)))
    assert p.shape == v.shape == (t.size, 3)


def test_class_coverage_counts_finite_z_per_class():
    names = ["gyro_bias_x", "gyro_bias_y", "gyro_gain_x", "accel_bias_x", "accel_gain_x"]
    z = np.array([[0.5, -3.0, 1.0, math.nan, 2.5],
                  [1.5, 0.1, -0.2, 0.3, 0.4]])
    cc = bench.class_coverage(z, names)
    assert cc["gyro_bias"] == {"n": 4, "coverage": 0.75, "median": pytest.approx(1.0)}
    assert cc["accel_bias"]["n"] == 1 and cc["accel_bias"]["coverage"] == 1.0
    assert cc["accel_gain"]["coverage"] == 0.5
