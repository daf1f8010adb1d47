"""The tlog reader's boot-clock bridging: the whole-array version gives the loop's values."""

from __future__ import annotations

import numpy as np
import pytest

from fprlog.io import tlog
from fprlog.timestamps import time_outliers


def _stamps(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(0, 3000))
    wall = np.cumsum(rng.uniform(0.001, 0.05, n)) + 1.7e9
    boot = wall - (wall[0] if n else 0.0) + 10.0
    for _ in range(int(rng.integers(0, 4))):          # reboots
        if n > 10:
            k = int(rng.integers(1, n))
            boot[k:] -= boot[k] - rng.uniform(0, 5)
    for _ in range(int(rng.integers(0, 6))):          # bursts of late packets
        if n > 20:
            k, m = int(rng.integers(10, n)), int(rng.integers(1, 8))
            boot[k:k + m] -= rng.uniform(1.5, 20)
    for _ in range(int(rng.integers(0, 4))):          # lone stamps far ahead
        if n > 5:
            boot[int(rng.integers(0, n))] += rng.uniform(50, 1e4)
    return np.round(boot, 3), wall, np.arange(n) * 3


@pytest.mark.parametrize("seed", range(60))
def test_continuous_is_the_loop(seed):
    boot, wall, idx = _stamps(seed)
    odd = time_outliers(boot, tlog.REBOOT_JUMP_S)
    fast = tlog._continuous(boot, wall, idx, odd)
    ref = tlog._continuous_loop(boot, wall, idx, odd)
    assert np.array_equal(fast[0], ref[0])
    assert fast[1:] == ref[1:]


def test_reboots_found():
    found = sum(len(tlog._continuous(b, w, i, time_outliers(b, tlog.REBOOT_JUMP_S))[3])
                for b, w, i in map(_stamps, range(60)))
    assert found > 10
