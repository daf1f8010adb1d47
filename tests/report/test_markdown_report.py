"""Markdown report: tables well formed, every parameter and segment present, text escaped."""

from __future__ import annotations

import copy

import numpy as np

from fprlog.report.markdown import parameter_rows, render_markdown
from report_fixtures import fit_result, shared_dir, simulated_log


def _result():
    path, _ = simulated_log(shared_dir())
    return fit_result(path, ukf=True)[0]


def _tables(text: str) -> list[list[str]]:
    tables, cur = [], []
    for line in text.splitlines():
        if line.startswith("|"):
            cur.append(line)
        elif cur:
            tables.append(cur)
            cur = []
    return tables + ([cur] if cur else [])


def _cells(line: str) -> int:
    return len(line.replace("\\|", "").strip("|").split("|"))


def test_markdown_tables_are_well_formed():
    result = _result()
    text = render_markdown(result, html_link="report.html")
    tables = _tables(text)
    assert len(tables) == 3                     # parameters, segments, fit
    for t in tables:
        assert {_cells(line) for line in t} == {_cells(t[0])}
        assert set(t[1].replace("|", "")) == {"-"}
    params, segments, fit = tables
    assert len(params) - 2 == 12
    assert len(segments) - 2 == len(result["segments"])
    assert len(fit) - 2 == len(result["fit"])
    assert "[report.html](report.html)" in text
    assert result["log"]["sha256"] in text


def test_markdown_values_in_human_units():
    result = _result()
    p = result["parameters"]["gyro_bias_x"]
    row = next(r for r in parameter_rows(result) if r["name"] == "gyro_bias_x")
    assert row["unit"] == "deg/s"
    assert row["estimate"] == f"{np.degrees(p['value']):.4g} ± {np.degrees(p['sigma']):.2g}"
    gain = next(r for r in parameter_rows(result) if r["name"] == "accel_gain_z")
    assert gain["identifiable"] == ("yes" if result["parameters"]["accel_gain_z"]["identifiable"]
                                    else "no")


def test_markdown_escapes_pipes():
    result = copy.deepcopy(_result())
    result["warnings"] = ["a | b"]
    result["segments"][0]["reason"] = "x | y"
    text = render_markdown(result)
    assert "a \\| b" in text and "x \\| y" in text
    for t in _tables(text):
        assert {_cells(line) for line in t} == {_cells(t[0])}


def test_each_not_identifiable_reason_is_its_own_list_item():
    """The 'Not identifiable' list: one line per held parameter (the template's trim_blocks
    once glued every item onto the line before)."""
    result = copy.deepcopy(_result())
    held = ["accel_gain_x", "accel_gain_y", "accel_gain_z"]
    for n in held:
        p = result["parameters"][n]
        p.update(identifiable=False, sigma=None, reason="1-sigma is 0.3 x its range (limit 0.1)")
    text = render_markdown(result)
    items = [line for line in text.splitlines() if line.startswith("- `accel_gain_")]
    assert len(items) == len(held) and all(line.count("- `") == 1 for line in items), items
