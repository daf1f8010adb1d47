"""The shared genetic operators: coding (eq. 4.51), selection, crossover, mutation."""

from __future__ import annotations

import numpy as np
import pytest

from fprlog.optimizers.genetic.operators import (BinaryCoding, crossover, merit_from_cost,
                                                 mutate, random_genes, select, select_sus,
                                                 select_tournament)


def test_decode_follows_eq_4_51_and_the_study_example():
    # eq. 4.50: s = 0100 1010 decodes to v_d = [4, 10]; bounds [0, 2**4 - 1] make theta = v_d
    coding = BinaryCoding(np.zeros(2), np.full(2, 15.0), np.array([4, 4]))
    genes = np.array([[0, 1, 0, 0, 1, 0, 1, 0]], np.uint8)
    np.testing.assert_array_equal(coding.decode(genes), [[4.0, 10.0]])
    c12 = BinaryCoding.uniform([-0.6, -0.02], [0.6, 0.02], 12)
    ones = np.ones((1, 24), np.uint8)
    np.testing.assert_allclose(c12.decode(ones), [[0.6, 0.02]])
    np.testing.assert_allclose(c12.decode(np.zeros((1, 24), np.uint8)), [[-0.6, -0.02]])


def test_encode_decode_round_trip_to_grid_resolution():
    rng = np.random.default_rng(0)
    lo, hi = np.array([-1.0, 0.0, 5.0]), np.array([1.0, 0.02, 6.0])
    coding = BinaryCoding.uniform(lo, hi, 12)
    x = rng.uniform(lo, hi, size=(50, 3))
    back = coding.decode(coding.encode(x))
    assert np.all(np.abs(back - x) <= 0.5 * (hi - lo) / 4095 + 1e-15)
    genes = random_genes(20, coding.length, rng)
    np.testing.assert_array_equal(coding.encode(coding.decode(genes)), genes)


def test_coding_rejects_infinite_bounds():
    with pytest.raises(ValueError, match="finite"):
        BinaryCoding.uniform([0.0], [np.inf])


def test_proportional_selection_frequencies_follow_merit():
    rng = np.random.default_rng(1)
    merit = np.array([1.0, 2.0, 3.0, 4.0])
    counts = np.bincount(select("proportional", merit, 40000, rng), minlength=4)
    np.testing.assert_allclose(counts / 40000, merit / merit.sum(), atol=0.01)


def test_sus_gives_each_individual_floor_or_ceil_of_its_expected_copies():
    rng = np.random.default_rng(2)
    merit = np.array([0.5, 1.5, 3.0, 5.0])
    expected = merit / merit.sum() * 10
    for _ in range(50):
        counts = np.bincount(select_sus(merit, 10, rng), minlength=4)
        assert np.all(counts >= np.floor(expected)) and np.all(counts <= np.ceil(expected))


def test_tournament_gives_best_two_copies_and_worst_none():
    rng = np.random.default_rng(3)
    merit = rng.permutation(10).astype(float)
    for _ in range(20):
        counts = np.bincount(select_tournament(merit, 10, rng), minlength=10)
        assert counts[np.argmax(merit)] == 2 and counts[np.argmin(merit)] == 0
        assert counts.sum() == 10


def test_ranking_ignores_scale_differences():
    rng = np.random.default_rng(4)
    merit = np.array([1.0, 2.0, 1e9])          # proportional would pick only the last
    counts = np.bincount(select("ranking", merit, 30000, rng), minlength=3)
    np.testing.assert_allclose(counts / 30000, [1 / 6, 2 / 6, 3 / 6], atol=0.01)
    assert np.all(merit_from_cost(np.array([3.0, 1.0, 2.0])) == [0.0, 2.0, 1.0])


@pytest.mark.parametrize("kind", ["one_point", "two_point", "per_variable", "uniform"])
def test_crossover_exchanges_bits_between_mates_only(kind):
    rng = np.random.default_rng(5)
    coding = BinaryCoding.uniform(np.zeros(4), np.ones(4), 6)
    parents = random_genes(40, coding.length, rng)
    kids = crossover(parents, rng, kind=kind, probability=1.0, segments=coding.segments)
    a, b = parents[0::2], parents[1::2]
    ka, kb = kids[0::2], kids[1::2]
    # every bit position keeps the pair of parental bits, swapped or not
    assert np.all(((ka == a) & (kb == b)) | ((ka == b) & (kb == a)))
    assert np.any(kids != parents)
    untouched = crossover(parents, rng, kind=kind, probability=0.0, segments=coding.segments)
    np.testing.assert_array_equal(untouched, parents)


def test_one_and_two_point_masks_are_contiguous():
    rng = np.random.default_rng(6)
    a = np.zeros((200, 30), np.uint8)
    b = np.ones((200, 30), np.uint8)
    pairs = np.empty((400, 30), np.uint8)
    pairs[0::2], pairs[1::2] = a, b
    for kind, changes in (("one_point", 1), ("two_point", 2)):
        kid = crossover(pairs, rng, kind=kind, probability=1.0)[0::2]
        switches = np.abs(np.diff(kid.astype(int), axis=1)).sum(axis=1)
        assert np.all(switches == changes)


def test_per_variable_crossover_cuts_inside_every_variable():
    rng = np.random.default_rng(7)
    coding = BinaryCoding.uniform(np.zeros(3), np.ones(3), 8)
    pairs = np.empty((100, 24), np.uint8)
    pairs[0::2], pairs[1::2] = 0, 1
    kid = crossover(pairs, rng, kind="per_variable", probability=1.0,
                    segments=coding.segments)[0::2]
    blocks = kid.reshape(50, 3, 8)
    assert np.all(blocks[:, :, 0] == 0) and np.all(blocks[:, :, -1] == 1)   # one cut, 1..7
    assert np.all(np.diff(blocks.astype(int), axis=2) >= 0)


def test_mutation_rates_per_bit_variable_and_individual():
    rng = np.random.default_rng(8)
    coding = BinaryCoding.uniform(np.zeros(6), np.ones(6), 12)
    genes = np.zeros((5000, coding.length), np.uint8)
    p = 0.01
    flipped = mutate(genes, rng, kind="bit", probability=p)
    assert abs(flipped.mean() - p) < 0.001
    per_var = mutate(genes, rng, kind="variable", probability=p, segments=coding.segments)
    assert per_var.reshape(5000, 6, 12).sum(axis=2).max() == 1
    assert abs(per_var.mean() - p) < 0.002
    per_ind = mutate(genes, rng, kind="individual", probability=p)
    assert per_ind.sum(axis=1).max() == 1
    assert abs(per_ind.sum(axis=1).mean() - p * coding.length) < 0.03
    with pytest.raises(ValueError, match="unknown mutation"):
        mutate(genes, rng, kind="gaussian")
