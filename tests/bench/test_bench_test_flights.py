"""``benchmarks/bench_test_flights.py``: the results file keeps the groups a partial run
(``--only``) did not re-run."""

from __future__ import annotations

from benchmark_scripts import load

bench = load("bench_test_flights")


def test_sections_round_trip_and_unknown_group(tmp_path, monkeypatch):
    text = "\n".join(["# t", "", "<!-- group: real -->", "## Real", "", "- run A", "| a |",
                      "<!-- end: real -->", "", "<!-- group: ukf -->", "## UKF", "- run B",
                      "<!-- end: ukf -->"])
    s = bench.sections(text)
    assert list(s) == ["real", "ukf"] and s["real"][1] == "## Real" and s["ukf"][-1] == \
        "<!-- end: ukf -->"
    assert bench.sections("# old file without markers\n| x |") == {}
    out = tmp_path / "r.md"
    out.write_text(text)
    monkeypatch.setattr(bench, "ukf_group", lambda: ["## UKF", "| new |"])
    assert bench.main(["--only", "ukf", "--out", str(out)]) == 0
    new = bench.sections(out.read_text())
    assert new["real"] == s["real"]                       # kept as it was
    assert "| new |" in new["ukf"] and new["ukf"][3].startswith("- ") \
        and "--only ukf" in new["ukf"][3]
    assert bench.main(["--only", "sky", "--out", str(out)]) == 2
