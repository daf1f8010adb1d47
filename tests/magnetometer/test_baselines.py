"""fprlog.magnetometer.baselines: the sphere fit and ArduPilot's bounded ellipsoid fit."""

from __future__ import annotations

import numpy as np

from fprlog.magnetometer.baselines import ellipsoid_fit, sphere_fit
from fprlog.magnetometer.fit import correct


def _directions(n, rng):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1)[:, None]


def test_sphere_fit_finds_centre_and_radius():
    rng = np.random.default_rng(3)
    y = 480.0 * _directions(2000, rng) + [120.0, -40.0, 300.0] + rng.normal(0, 1.0, (2000, 3))
    s = sphere_fit(y)
    assert np.allclose(s.center, [120.0, -40.0, 300.0], atol=0.3)
    assert abs(s.radius - 480.0) < 0.3 and s.rms_mgauss < 1.5
    # its correction, scaled to a reference intensity of 500, puts the samples on that sphere
    cor = correct(y, s.theta(500.0), None)
    assert abs(np.mean(np.linalg.norm(cor, axis=1)) - 500.0) < 0.5


def test_ellipsoid_fit_recovers_soft_iron_with_full_coverage_and_is_accepted():
    rng = np.random.default_rng(4)
    A = np.array([[1.05, 0.03, -0.02], [0.03, 0.96, 0.01], [-0.02, 0.01, 1.02]])
    y = 450.0 * _directions(3000, rng) @ A.T + [-200.0, 80.0, 150.0]
    e = ellipsoid_fit(y)
    assert e.accepted and not e.at_bounds
    cor = correct(y, e.theta(450.0), None)
    assert np.std(np.linalg.norm(cor, axis=1)) < 0.5
    assert np.allclose(-e.offsets, [-200.0, 80.0, 150.0], atol=1.0)


def test_ellipsoid_of_a_narrow_band_of_attitudes_sits_on_magfits_box():
    """Level flight covers a cone, not a sphere: the fit runs to the box MagFit bounds."""
    rng = np.random.default_rng(5)
    psi = rng.uniform(0, 2 * np.pi, 3000)
    y = np.column_stack([180 * np.cos(psi), 180 * np.sin(psi), np.full(3000, -150.0)])
    y = y + [50.0, 20.0, 100.0] + rng.normal(0, 1.5, (3000, 3))
    e = ellipsoid_fit(y)
    assert e.at_bounds
