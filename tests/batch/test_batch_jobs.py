"""fprlog.batch.jobs / adapter: one pure job per log, failures recorded, never raised."""

from __future__ import annotations

import json

import pytest
from batch_fixtures import FAST, fleet

from fprlog.batch.adapter import calibration_options, options_dict, options_hash
from fprlog.batch.jobs import JobSpec, run_job
from fprlog.batch.state import file_sha256
from fprlog.report.json_report import validate_report
from fprlog.sim import simulate_flight
from fprlog.sim.writers import write_log


def _spec(path, settings=FAST) -> JobSpec:
    return JobSpec(path=str(path), sha256=file_sha256(path), options_hash=options_hash(settings),
                   settings=options_dict(settings))


def test_good_log_gives_a_valid_report_and_identifiers():
    good = fleet(3, (2,))[0]
    res = run_job(_spec(good))
    assert res["status"] == "ok", res["error"]
    assert res["error"] is None
    assert validate_report(res["report"]) == []
    assert res["report"]["log"]["sha256"] == res["sha256"]
    assert res["identifiers"]["vehicle"] == "quadrotor"
    assert res["identifiers"]["autopilot"] == "ardupilot"
    assert set(res["report"]["parameters"]) >= set(FAST["params"])
    assert res["report"]["ukf"] is None
    json.dumps(res, allow_nan=False)  # JSON-ready, so any executor can ship it


def test_corrupt_log_is_a_final_failure_not_an_exception():
    bad = fleet(3, (2,))[2]
    res = run_job(_spec(bad))
    assert res["status"] == "failed" and res["report"] is None
    assert res["error"]["type"] == "LogFormatError"
    assert res["error"]["exit_code"] == 2 and res["error"]["final"] is True
    assert "not a recognised log" in res["error"]["message"]
    assert not res["error"]["message"].startswith(str(bad))


def test_too_short_log_is_skipped_with_the_reason(tmp_path):
    flight = simulate_flight("copter", seed=5, noise="mems", imu_rate=25.0, duration_s=12.0)
    path, _ = write_log(flight, tmp_path / "short.bin")
    res = run_job(_spec(path))
    assert res["status"] == "skipped"
    assert res["error"]["exit_code"] == 3 and res["error"]["final"] is True
    assert "too short" in res["error"]["message"]


def test_missing_file_is_a_failure():
    spec = JobSpec(path="/nonexistent/x.bin", sha256="0" * 64, options_hash="h", settings={})
    res = run_job(spec)
    assert res["status"] == "failed" and res["error"]["message"]


def test_options_hash_follows_every_option():
    base = options_hash(FAST)
    assert options_hash(dict(FAST)) == base
    assert options_hash({**FAST, "seed": 1}) != base
    assert options_hash({**FAST, "ukf": True}) != base
    # defaults are filled in: giving a default explicitly is the same options
    assert options_hash({**FAST, "imu": 0}) == base
    assert options_dict(FAST)["segment_length"] == calibration_options(None).segment_length


def test_unknown_option_is_refused():
    with pytest.raises(ValueError, match="unknown calibration options"):
        calibration_options({"nonsense": 1})
