"""Issue 29, item 10: ``--help`` lists the options under sections, and no help line breaks a
word."""

from __future__ import annotations

import re

import click
import pytest

from fprlog.cli import COMMANDS, cli
from fprlog.cli.sections import SectionedCommand


def _help(name: str, width: int = 80) -> str:
    cmd = cli.get_command(click.Context(cli), name)
    parent = click.Context(cli, info_name="fprlog", terminal_width=width)
    return cmd.get_help(click.Context(cmd, info_name=name, parent=parent, terminal_width=width))


def test_calibrate_help_has_its_four_sections_in_order():
    text = _help("calibrate")
    heads = [ln[:-1] for ln in text.splitlines() if ln and not ln[0].isspace() and ln[-1] == ":"]
    assert heads == ["Input", "Estimation", "References", "Outputs", "Other options"]
    cmd = cli.get_command(click.Context(cli), "calibrate")
    options = {p.name for p in cmd.params if isinstance(p, click.Option)}
    placed = [n for _, names in cmd.sections for n in names]
    assert len(placed) == len(set(placed)) and set(placed) == options    # each exactly once
    # every section shares one first column
    rows = [re.match(r"^  (-.*?\S) {2,}(?=\S)", ln) for ln in text.splitlines()]
    starts = {m.end() for m in rows if m}
    assert len(starts) == 1, starts


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_no_help_line_breaks_a_word(name):
    text = _help(name)
    cmd = cli.get_command(click.Context(cli), name)
    words = set(re.sub(r"-\n\s+", "-", text).split())       # a break after a hyphen is fine
    for p in cmd.params:
        for word in (getattr(p, "help", None) or "").split():
            assert word in words, f"{name} {p.name}: {word!r} broken in\n{text}"


def test_sections_must_name_real_options():
    with pytest.raises(ValueError, match="unknown parameters"):
        SectionedCommand("x", params=[click.Option(["--a"])], sections=[("S", ["a", "b"])])
