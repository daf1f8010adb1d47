"""Helpers shared by the tlog and DataFlash readers (fprlog.io._mavlink_common)."""

from __future__ import annotations

import numpy as np

from fprlog.io._mavlink_common import interpolate_at, nearest_match


def test_interpolate_at_is_linear_inside_and_nan_outside_and_across_gaps():
    t = np.array([0.0, 1.0, 2.0, 10.0, 11.0])
    v = 3.0 * t + 1.0
    ref = np.array([-0.5, 0.0, 0.25, 1.5, 2.0, 5.0, 10.0, 10.5, 11.0, 11.5])
    got = interpolate_at(ref, t, v, max_gap=2.0)
    expect = 3.0 * ref + 1.0
    expect[[0, 5, 9]] = np.nan       # before the first, inside the 8 s gap, after the last
    np.testing.assert_allclose(got, expect)


def test_interpolate_at_skips_non_finite_and_unsorted_samples():
    t = np.array([2.0, 0.0, 1.0, np.nan])
    v = np.array([20.0, 0.0, np.nan, 5.0])
    np.testing.assert_allclose(interpolate_at(np.array([0.5, 1.5]), t, v, max_gap=5.0), [5.0, 15.0])
    assert np.isnan(interpolate_at(np.array([0.5, 1.5]), t, v, max_gap=1.5)).all()
    assert np.isnan(interpolate_at(np.array([1.0]), np.array([]), np.array([]), 1.0)).all()


def test_nearest_match_tolerance():
    got = nearest_match(np.array([0.0, 1.0, 2.0]), np.array([0.001, 1.5]), np.array([7.0, 8.0]), tol=0.01)
    assert got[0] == 7.0 and np.isnan(got[1:]).all()
