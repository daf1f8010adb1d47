"""Dominance, fronts, ranks, sharing, crowding, clustering and the estimate rules."""

from __future__ import annotations

import numpy as np

from fprlog.optimizers.genetic.moga import averaged_rank_fitness
from fprlog.optimizers.genetic.nsga2 import shared_front_fitness
from fprlog.optimizers.genetic.pareto import (cluster_reduce, compromise_index,
                                              crowding_distance, dominance_matrix,
                                              front_numbers, mode_estimate, niche_count,
                                              nondominated_mask, pareto_rank, sharing)
from fprlog.optimizers.genetic.spea import strength_fitness

# five points: a, b, c on the first front, d dominated by b only, e by everyone
F = np.array([[0.0, 1.0], [0.5, 0.5], [1.0, 0.0], [0.6, 0.6], [2.0, 2.0]])


def test_dominance_fronts_and_fonseca_fleming_rank():
    D = dominance_matrix(F)
    assert D[1, 3] and not D[3, 1] and not D[0, 1] and not D[1, 1]
    np.testing.assert_array_equal(nondominated_mask(F), [1, 1, 1, 0, 0])
    np.testing.assert_array_equal(front_numbers(F), [0, 0, 0, 1, 2])
    np.testing.assert_array_equal(pareto_rank(F), [1, 1, 1, 2, 5])      # eq. 4.61
    dup = np.vstack([F, F[:1]])                      # equal points share a front
    assert front_numbers(dup)[-1] == 0


def test_front_numbers_agree_with_brute_force_peeling():
    rng = np.random.default_rng(0)
    G = rng.random((60, 3))
    fronts = front_numbers(G)
    left = np.arange(60)
    k = 0
    while left.size:
        nd = left[nondominated_mask(G[left])]
        assert np.all(fronts[nd] == k)
        left = np.setdiff1d(left, nd)
        k += 1


def test_averaged_rank_fitness_eq_4_62():
    # the study's example: N-1 individuals of rank 1 and one of rank N
    n = 6
    r = averaged_rank_fitness(np.array([1, 1, 1, 1, 1, 6]))
    np.testing.assert_allclose(r, [n - 0.5 * 4] * 5 + [1.0])
    assert np.isclose(r.sum(), n * (n + 1) / 2)                 # averaging keeps the total


def test_sharing_function_and_niche_count_eq_4_59_4_60():
    d = np.array([0.0, 0.25, 0.5, 0.75])
    np.testing.assert_allclose(sharing(d, 0.5, 1.0), [1.0, 0.5, 0.0, 0.0])
    np.testing.assert_allclose(sharing(d, 0.5, 2.0), [1.0, 0.75, 0.0, 0.0])
    pts = np.array([0.0, 0.1, 1.0])
    dist = np.abs(pts[:, None] - pts[None, :])
    np.testing.assert_allclose(niche_count(dist, 0.5, 1.0), [1.8, 1.8, 1.0])
    np.testing.assert_allclose(niche_count(dist, 0.5, 1.0, groups=np.array([0, 1, 1])),
                               [1.0, 1.0, 1.0])


def test_nsga_shared_fitness_orders_fronts_and_rewards_isolation():
    front = front_numbers(F)
    d = np.abs(F[:, :1] - F[:, :1].T)
    d[0, 1] = d[1, 0] = 0.05          # a and b crowd each other
    fit = shared_front_fitness(front, d, sigma_share=0.5, alpha=2.0)
    assert fit[:3].min() > fit[3] > fit[4]
    assert fit[2] > fit[0] and fit[2] == len(F)                      # isolated keeps 2N


def test_crowding_distance_boundaries_infinite_interior_by_gaps():
    G = np.array([[0.0, 1.0], [0.2, 0.8], [0.6, 0.4], [1.0, 0.0]])
    cd = crowding_distance(G, np.zeros(4, int))
    assert np.isinf(cd[0]) and np.isinf(cd[3])
    np.testing.assert_allclose(cd[1:3], [0.6 + 0.6, 0.8 + 0.8])


def test_spea_strength_and_fitness_eq_4_67_4_68():
    ext = np.array([[0.0, 1.0], [1.0, 0.0]])
    pop = np.array([[0.5, 1.5], [1.5, 0.5], [2.0, 2.0]])
    s, f = strength_fitness(ext, pop)
    np.testing.assert_allclose(s, [2 / 4, 2 / 4])
    np.testing.assert_allclose(f, [1.5, 1.5, 2.0])


def test_cluster_reduce_keeps_one_point_per_group():
    rng = np.random.default_rng(1)
    centres = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0]])
    pts = np.vstack([c + 0.1 * rng.normal(size=(10, 2)) for c in centres])
    keep = cluster_reduce(pts, 3)
    assert keep.size == 3
    assert sorted(keep // 10) == [0, 1, 2]
    np.testing.assert_array_equal(cluster_reduce(pts[:2], 3), [0, 1])


def test_compromise_index_picks_the_balanced_member():
    G = np.array([[0.0, 10.0], [0.3, 3.0], [1.0, 0.0]])
    assert compromise_index(G) == 1


def test_mode_estimate_reproduces_the_study_example_fig_3_7():
    # sec. 3.3: three estimates in one 5 % cell of [0, 1]^2 give I1 = [0.13, 0.0783]
    est = np.array([[0.14, 0.07], [0.13, 0.09], [0.12, 0.075], [0.9, 0.9], [0.5, 0.2]])
    np.testing.assert_allclose(mode_estimate(est, np.zeros(2), np.ones(2)),
                               [0.13, 0.235 / 3], atol=1e-12)
