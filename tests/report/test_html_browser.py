"""The HTML report in a real browser (headless Chromium, issue 19): the sample log's report
loads with no console error, every plot is drawn and on screen, the page is not blank.

``.ci/run`` installs Chromium when it is absent; elsewhere the test skips without it.
``FPRLOG_SCREENSHOTS=DIR`` keeps the screenshots (full page, and the first screen) to look at.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from browser import Browser, blankness, chromium_path
from fprlog.cli import main
from fprlog.report.html import SECTION_IDS

REPO = Path(__file__).resolve().parents[2]
SAMPLE = REPO / "sample_logs" / "m3_plane.tlog"

pytestmark = pytest.mark.skipif(chromium_path() is None,
                                reason="chromium not installed (.ci/run installs it)")


def _look(html: Path):
    """Load a report in Chromium; with ``FPRLOG_SCREENSHOTS=DIR`` keep the page and its
    full-page screenshot (``<name>_full.png``) there."""
    with Browser(width=1280, height=900) as b:
        seen = b.load(html)
    keep = os.environ.get("FPRLOG_SCREENSHOTS")
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        (Path(keep) / f"{html.stem}_full.png").write_bytes(seen.screenshot)
        shutil.copy(html, Path(keep) / html.name)
    return seen


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    out = tmp_path_factory.mktemp("browser")
    html = out / "m3_plane.html"
    assert main(["calibrate", str(SAMPLE), "--html", str(html), "-q"]) == 0
    return _look(html)


def test_no_console_errors(page):
    assert page.errors == []
    assert [m for m in page.console if m["level"] == "warning"] == []


def test_every_plot_drawn_and_visible(page):
    assert len(page.images) >= 6          # track, one per output channel, UKF, comparison
    for img in page.images:
        assert img["complete"] and img["natural_width"] > 100, img
        assert img["visible"] and img["width"] > 300 and img["height"] > 100, img


def test_every_section_on_the_page(page):
    ids = [s["id"] for s in page.sections]
    assert ids == list(SECTION_IDS)
    assert all(s["height"] > 20 for s in page.sections), page.sections


def test_screenshot_is_not_blank(page):
    stats = blankness(page.screenshot)
    assert stats["width"] >= 1000 and stats["height"] > 3000      # the whole page
    assert stats["ink"] > 0.05, stats                              # text, tables and plots
    assert stats["colours"] > 50, stats                            # coloured plots, not text only


# ------------------------------------------------------------------ 40 segments (issue 29)
@pytest.fixture(scope="module")
def page40(tmp_path_factory):
    """A 40-segment report in Chromium, and the problems of its figures' layouts."""
    from _pytest.monkeypatch import MonkeyPatch

    from figure_layout import capture_figures, layout_problems
    from fprlog.report.html import render_html
    from many_segments import many_segments

    out = tmp_path_factory.mktemp("browser40")
    html = out / "segments40.html"
    mp = MonkeyPatch()
    try:
        figs = capture_figures(mp)
        html.write_text(render_html(*many_segments(40)), encoding="utf-8")
    finally:
        mp.undo()
    return _look(html), [p for f in figs for p in layout_problems(f)]


def test_40_segments_legends_inside_their_figures(page40):
    seen, problems = page40
    assert problems == []
    assert seen.errors == []


def test_40_segments_every_plot_on_screen_within_the_page(page40):
    seen, _ = page40
    assert len(seen.images) == 10
    width = seen.size[0]
    for img in seen.images:
        assert img["complete"] and img["natural_width"] > 100, img
        assert img["visible"] and 300 < img["width"] <= width and img["height"] > 100, img
    stats = blankness(seen.screenshot)
    assert stats["ink"] > 0.05 and stats["colours"] > 50, stats
