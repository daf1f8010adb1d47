"""Simulated logs for the fast-decoder tests (written once per session by fprlog's simulator)."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def sim_logs(tmp_path_factory):
    """{"tlog": path, "bin": path} of a 120 s simulated plane flight (seed 1)."""
    from fprlog.sim.flight import simulate_flight
    from fprlog.sim.writers import write_log

    d = tmp_path_factory.mktemp("fast_sim")
    flight = simulate_flight("plane", seed=1, duration_s=120.0)
    return {fmt: write_log(flight, d / f"plane.{fmt}", fmt)[0] for fmt in ("tlog", "bin")}
