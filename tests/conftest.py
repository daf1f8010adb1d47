"""Shared fixtures: the real logs in ../shared/real_logs (skipped when absent)."""

from __future__ import annotations

import importlib
import importlib.metadata
import os
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
REAL_LOGS = Path(os.environ.get("FPRLOG_REAL_LOGS", REPO.parent / "shared" / "real_logs"))
SAMPLE_LOGS = REPO / "sample_logs"


def real_log_path(name: str) -> Path:
    """Path of a real log, or skip the test when the folder or the file is absent."""
    path = REAL_LOGS / name
    if not path.is_file():
        pytest.skip(f"real log {name} not available in {REAL_LOGS}")
    return path


@pytest.fixture
def real_log():
    """``real_log("dkla_log171.bin")`` -> Path, skipping when the file is absent."""
    return real_log_path


@pytest.fixture
def blind_screen(monkeypatch):
    """``blind_screen("gyro_bias_z")``: identifiability's screen then finds that parameter
    not identifiable ("made blind by the test"), as from a flight that cannot give it."""
    import fprlog.calibrate.identify as ident

    screen = ident.screen

    def install(name: str) -> None:
        def blind(problem, x, params, **kw):
            good, why, cond = screen(problem, x, params, **kw)
            if name in good:
                good[name], why[name] = False, "made blind by the test"
            return good, why, cond

        monkeypatch.setattr(ident, "screen", blind)

    return install


def _refresh_registries() -> None:
    from fprlog.io import registry as readers
    from fprlog.optimizers import registry as optimizers

    optimizers.refresh()
    readers.refresh()


@pytest.fixture
def fake_dist(tmp_path, monkeypatch):
    """``fake_dist(name, entry_points, modules, version="1.0", group="fprlog.optimizers")``
    adds a fake distribution.

    ``entry_points`` maps entry-point names in ``group`` to ``module:attr``; ``modules``
    maps module names to their source, written to a folder put on ``sys.path``.
    ``importlib.metadata.entry_points`` is monkeypatched to return the real entry points
    plus the fake ones (each with its fake ``Distribution`` attached, as installed ones
    have). The optimizer and reader registries are forgotten before and after.
    """
    real = importlib.metadata.entry_points
    fakes: list = []
    mods, meta = tmp_path / "modules", tmp_path / "metadata"   # only modules/ is on sys.path
    mods.mkdir()
    meta.mkdir()
    monkeypatch.syspath_prepend(str(mods))

    def patched(**params):
        eps = list(real(**params))
        eps += [ep for ep in fakes if params.get("group") in (None, ep.group)]
        return importlib.metadata.EntryPoints(eps)

    monkeypatch.setattr(importlib.metadata, "entry_points", patched)

    def install(name: str, entry_points: dict[str, str], modules: dict[str, str] | None = None,
                version: str = "1.0", group: str = "fprlog.optimizers"):
        for mod, src in (modules or {}).items():
            (mods / f"{mod}.py").write_text(textwrap.dedent(src))
        info = meta / f"{name.replace('-', '_')}-{version}.dist-info"
        info.mkdir()
        (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n")
        lines = [f"[{group}]"] + [f"{k} = {v}" for k, v in entry_points.items()]
        (info / "entry_points.txt").write_text("\n".join(lines) + "\n")
        dist = importlib.metadata.PathDistribution(info)
        fakes.extend(dist.entry_points.select(group=group))
        importlib.invalidate_caches()
        _refresh_registries()
        return dist

    _refresh_registries()
    yield install
    monkeypatch.undo()
    _refresh_registries()


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    """Say (even with -q) how many tests skipped for want of the real logs, and where
    they were looked for: README.md, "Test logs"."""
    skipped = [r for r in terminalreporter.stats.get("skipped", [])
               if "real log" in str(getattr(r, "longrepr", ""))]
    if skipped:
        terminalreporter.write_line(
            f"{len(skipped)} test(s) skipped: real logs not found in {REAL_LOGS} "
            "(put them there, or set FPRLOG_REAL_LOGS=DIR; see README.md, Test logs)",
            yellow=True)
