"""The study's indices (sec. 3.3) on hand-made estimate sets."""

import math

import numpy as np
import pytest

from fprlog.bench.indices import (i2_percent, i2_study_grid, mode_estimate, percent_error,
                                  study_indices)
from fprlog.bench.published import PUBLISHED, published


def test_the_studys_own_two_dimensional_example():
    # sec. 3.3, fig. 3.7: three estimates in one 5 % cell of [0, 1]^2
    est = np.array([[0.14, 0.07], [0.13, 0.09], [0.12, 0.075]])
    i1, count = mode_estimate(est, [0, 0], [1, 1])
    np.testing.assert_allclose(i1, [0.13, 0.0783333333], rtol=1e-9)
    assert count == 3
    np.testing.assert_allclose(percent_error(i1, [0, 0], [0, 0], [1, 1]), [13.0, 7.8333333],
                               rtol=1e-6)


def test_mode_is_the_most_populated_cell_not_the_mean():
    est = np.array([[0.01, 0.01], [0.02, 0.03], [0.04, 0.01],   # cell (0, 0): 3
                    [0.90, 0.90], [0.91, 0.92]])                 # cell (18, 18): 2
    i1, count = mode_estimate(est, [0, 0], [1, 1])
    np.testing.assert_allclose(i1, [0.07 / 3, 0.05 / 3])
    assert count == 3


def test_estimates_on_or_beyond_the_bounds_fall_in_the_edge_cells():
    est = np.array([[1.0, 1.0], [0.97, 0.99], [1.2, 0.96], [0.5, 0.5]])
    i1, count = mode_estimate(est, [0, 0], [1, 1])
    assert count == 3
    np.testing.assert_allclose(i1, [(1.0 + 0.97 + 1.2) / 3, (1.0 + 0.99 + 0.96) / 3])


def test_percentages_divide_by_the_full_width_as_the_tables():
    # table 6.1: a gyro bias estimate of 0.16552 (range +-0.6) is printed as 13.793 %
    pct = percent_error([0.16552], [0.0], [-0.6], [0.6])
    assert pct[0] == pytest.approx(13.793, abs=1e-3)


def test_i2_is_the_best_infinity_norm_distance():
    truth = np.zeros(2)
    est = np.array([[0.2, 0.05],    # inf-norm 20 % of width 1
                    [0.1, -0.12],   # 12 %
                    [0.3, 0.0]])
    assert i2_percent(est, truth, [-0.5, -0.5], [0.5, 0.5]) == pytest.approx(12.0)
    assert i2_study_grid(12.0) == 15.0
    assert i2_study_grid(10.0) == 10.0
    assert math.isnan(i2_study_grid(60.0))


def test_all_indices_together():
    truth = np.array([0.0, 1.0])
    lo, hi = np.array([-1.0, 0.0]), np.array([1.0, 2.0])
    est = np.array([[0.6, 1.8], [0.61, 1.81], [-0.9, 0.1]])
    ix = study_indices(est, truth, lo, hi, nfev=[10, 20, 30], nfev_per_individual=[0.5, 1.5, 1.0])
    np.testing.assert_allclose(ix.I1, [0.605, 1.805])
    np.testing.assert_allclose(ix.I1_pct, [30.25, 40.25])
    assert ix.I2 == pytest.approx(40.0)      # best run: max(30 %, 40 %) of width 2
    assert ix.I3 == 20.0 and ix.I3_per_individual == 1.0
    assert ix.I4 == pytest.approx(math.hypot(0.605, 0.805))
    assert ix.I4_pct == pytest.approx(math.hypot(30.25, 40.25))
    assert ix.mode_count == 2 and ix.realizations == 3


def test_published_data_are_the_studys_tables():
    assert len(PUBLISHED) == 64 * 4            # GN has no set-5 table
    assert published("gauss-newton", 5, 0) is None
    nm = published("nelder-mead", 1, 0.0)      # table 6.1
    assert (nm.I2, nm.I3, nm.table) == (30.0, 168.54, "6.1")
    # I4,% = norm of the table's I1,% vector [3.448; 13.793; 6.897; 17.241; 10.345; 34.483]
    assert nm.I4_pct == pytest.approx(np.linalg.norm([3.448, 13.793, 6.897, 17.241, 10.345,
                                                      34.483]), abs=0.01)
    spea = published("spea", 4, 4.0)           # table 6.63
    assert (spea.I2, spea.I3) == (10.0, 127500.0)
