"""The greedy choice, on made-up block information (no simulation)."""

import numpy as np

from fprlog.plan.design import LibraryInformation, _greedy, _key_blocks, _order, block_spans


def _lib():
    # two parameters; block "a" informs p0, block "b" p1 (b twice as long); p2 nothing
    common = ["p0", "p1", "p2"]
    info = {"a": np.diag([4.0, 0.0, 0.0]), "b": np.diag([0.0, 4.0, 1e-6])}
    return LibraryInformation("fixed_wing", info, {"a": 10.0, "b": 20.0}, common,
                              {"p0": 1.0, "p1": 1.0, "p2": 1.0},
                              {"p0": 0.2, "p1": 0.45, "p2": 0.01}, np.full(3, 1e-3))


def test_greedy_adds_until_every_reachable_sigma_is_below_its_margin():
    lib = _lib()
    counts, unreachable = _greedy(lib, max_s=200.0, margin=0.8)
    assert unreachable == ["p2"]
    # p0: 1 / sqrt(4 n) <= 0.8 * 0.2 -> n >= 10; p1: 1 / sqrt(4 n) <= 0.8 * 0.45 -> n >= 2;
    # p2 (1e-6 per block) stays far above 0.01 whatever the mix
    assert counts == {"a": 10, "b": 2}


def test_a_short_budget_leaves_out_what_it_cannot_reach():
    # 52 s after the lead-in: p0 needs 100 s of block a, so only p1 is aimed for
    counts, unreachable = _greedy(_lib(), max_s=60.0, margin=0.8)
    assert unreachable == ["p0", "p2"]
    assert counts == {"a": 0, "b": 2}


def test_key_blocks_and_order():
    lib = _lib()
    assert _key_blocks(lib, {"a": 2, "b": 1}) == {"p0": "a", "p1": "b", "p2": "b"}
    assert _order({"a": 3, "b": 1}) == ["a", "b", "a", "a"]


def test_block_spans_follow_each_other():
    spans = block_spans(["loiter_pair", "pop_ups"], "fixed_wing", t0=10.0)
    assert spans[0][1] == 18.0 and spans[0][2] == spans[1][1]
