"""``fprlog report``: HTML and Markdown from a result JSON, --params-out, bad input."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import html5lib
import pytest

from fprlog.calibrate import STAGES
from fprlog.cli import main
from fprlog.report.html import SECTION_IDS
from fprlog.report.params_export import read_params

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "report"))
from report_fixtures import fit_result, shared_dir, simulated_log  # noqa: E402


@pytest.fixture(scope="module")
def result_json(tmp_path_factory):
    path, _ = simulated_log(shared_dir())
    result, _ = fit_result(path, ukf=True)
    out = tmp_path_factory.mktemp("report_cmd") / "result.json"
    out.write_text(json.dumps(result))
    return out


def test_html_report_and_params_file(result_json, capsys):
    html, params = result_json.with_name("r.html"), result_json.with_name("cal.param")
    code = main(["report", str(result_json), "-o", str(html), "--params-out", str(params),
                 "--no-ukf"])
    assert code == 0
    doc = html5lib.HTMLParser(strict=True).parse(html.read_text(encoding="utf-8"))
    ids = [s.get("id") for s in doc.iter("{http://www.w3.org/1999/xhtml}section")]
    assert ids == list(SECTION_IDS)
    values = read_params(params.read_text())
    result = json.loads(result_json.read_text())
    # the simulator's log has INS_GYROFFS_* = 0: the new offset is the estimated bias, a
    # comment only, since the log has no INS_GYR_CAL (ArduPilot's default 1 re-measures it)
    assert "INS_GYROFFS_X" not in values
    commented = read_params("\n".join(ln[2:] for ln in params.read_text().splitlines()
                                       if ln.startswith("# INS_GYROFFS_")))
    assert commented["INS_GYROFFS_X"] == pytest.approx(
        result["parameters"]["gyro_bias_x"]["value"], rel=1e-7)
    assert all(n.startswith("INS_") for n in values if n != "ARSPD_RATIO")
    # the plane's pitot: the new ARSPD_RATIO is the air-data estimate
    ratio = result["air_data"]["airspeed"]["ratio"]
    assert values["ARSPD_RATIO"] == pytest.approx(ratio["estimate"], rel=1e-7)
    head = params.read_text().splitlines()[:6]
    assert any(result["log"]["sha256"] in line for line in head)
    err = capsys.readouterr().err
    assert "report written" in err and "parameters written" in err


def test_markdown_to_stdout(result_json, capsys):
    assert main(["report", str(result_json), "--format", "md"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("## fprlog IMU calibration")
    assert "| gyro_bias_x | deg/s |" in out


@pytest.mark.parametrize("content, reason", [
    ("{not json", "not a JSON file"),
    ('{"schema": "other/1"}', "not a fprlog calibration result"),
])
def test_bad_result_exit_2_nothing_written(tmp_path, capsys, content, reason):
    bad = tmp_path / "bad.json"
    bad.write_text(content)
    out = tmp_path / "out.html"
    assert main(["report", str(bad), "-o", str(out), "--params-out", str(tmp_path / "p")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and reason in err[0] and str(bad) in err[0]
    assert "Traceback" not in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.json"]


def test_missing_log_exit_2(result_json, tmp_path, capsys):
    result = json.loads(result_json.read_text())
    result["log"]["path"] = str(tmp_path / "gone.bin")
    moved = tmp_path / "moved.json"
    moved.write_text(json.dumps(result))
    assert main(["report", str(moved), "-o", str(tmp_path / "x.html")]) == 2
    err = capsys.readouterr().err
    assert "gone.bin" in err and "--log" in err
    assert not (tmp_path / "x.html").exists()


SAMPLE = Path(__file__).resolve().parents[2] / "sample_logs" / "m3_plane.tlog"


@pytest.fixture(scope="module")
def sample_result(tmp_path_factory):
    out = tmp_path_factory.mktemp("report_sample") / "m3.json"
    assert main(["calibrate", str(SAMPLE), "--json", str(out), "-q"]) == 0
    return out


@pytest.mark.parametrize("fmt", ["html", "md"])
def test_report_of_a_log_calibrates_it_first(tmp_path, capsys, fmt):
    """Issue 19: `fprlog report LOG` failed with AttributeError 'Calibration' ... 'get'."""
    out, params = tmp_path / f"m3.{fmt}", tmp_path / "m3.param"
    code = main(["report", str(SAMPLE), "--format", fmt, "-o", str(out),
                 "--params-out", str(params)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    text = out.read_text(encoding="utf-8")
    if fmt == "html":
        doc = html5lib.HTMLParser(strict=True).parse(text)
        ids = [s.get("id") for s in doc.iter("{http://www.w3.org/1999/xhtml}section")]
        assert ids == list(SECTION_IDS)
        assert text.count("data:image/png") >= 4
    else:
        assert text.startswith("## fprlog IMU calibration") and "| gyro_bias_x |" in text
    assert "INS_GYROFFS_X" in params.read_text()
    assert f"fprlog report: [1/{len(STAGES)}] read" in captured.err       # progress, one line per stage
    assert f"report written to {out}" in captured.err
    assert not list(tmp_path.glob(".*.tmp"))


@pytest.mark.parametrize("fmt", ["html", "md"])
def test_report_of_the_calibrate_result(sample_result, tmp_path, capsys, fmt):
    out, params = tmp_path / f"r.{fmt}", tmp_path / "r.param"
    assert main(["report", str(sample_result), "--format", fmt, "-o", str(out),
                 "--params-out", str(params), "--no-ukf"]) == 0
    assert out.stat().st_size > 1000 and "INS_GYROFFS_X" in params.read_text()
    result = json.loads(sample_result.read_text())
    assert result["log"]["sha256"] in out.read_text(encoding="utf-8")


def test_report_default_output_beside_the_source(sample_result, capsys):
    assert main(["report", str(sample_result), "--no-ukf", "-q"]) == 0
    html = sample_result.with_suffix(".html")
    assert html.is_file()
    assert capsys.readouterr().err == ""


def test_rerun_ukf_histories_end_at_the_tables_values(sample_result):
    """The report's re-run UKF uses the windows the calibration's UKF ran on."""
    from fprlog.calibrate.histories import build_histories

    result = json.loads(sample_result.read_text())
    hist = build_histories(result, SAMPLE, rerun_ukf=True)
    for name, p in result["ukf"]["parameters"].items():
        if name in hist.ukf.values and p.get("value") is not None:
            # within half its sigma (over all the used segments accel_bias_z was 1.7 sigma off)
            assert abs(hist.ukf.values[name][-1] - p["value"]) < 0.5 * p["sigma"], name
