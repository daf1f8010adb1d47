"""Resumability: 20 logs (2 corrupt) killed half-way with SIGKILL, then finished by a rerun."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

from batch_fixtures import FAST, fleet

from fprlog.batch import run_batch
from fprlog.batch.state import RECORD_SCHEMA, BatchState

#: FAST on the command line; ``--imu 0`` because the CLI's default is ``--imu all`` and the
#: library's FAST one instance: other options would hash differently and nothing be reused
_CLI_FAST = ["--params", ",".join(FAST["params"]), "--no-ukf", "--robust-rounds", "0",
             "--max-segments", "1", "--imu", "0"]


def _records(out):
    return sorted((out / "records").glob("*.json")) if (out / "records").is_dir() else []


def test_killed_batch_resumes_without_redoing_finished_logs(tmp_path):
    logs = fleet(20, (5, 14))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "fprlog", "batch", *map(str, logs), "--out", str(out),
           "--jobs", "2", "-q", *_CLI_FAST]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    k = 6
    try:
        deadline = time.monotonic() + 240
        while len(_records(out)) < k and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the batch and its workers, as a crash would
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    done = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in _records(out)}
    assert k <= len(done) < 20, "the kill must land half-way"
    assert not (out / "summary.csv").exists()
    for body in (json.loads(b) for _, b in done.values()):   # every record is whole
        assert body["schema"] == RECORD_SCHEMA
        if body["status"] == "ok":
            assert (out / body["report_file"]).is_file()

    seen = []
    result = run_batch(logs, out, FAST, jobs=2, progress=seen.append)
    assert result.reused == len(done) and result.ran == 20 - len(done)
    assert result.counts == {"ok": 18, "failed": 2, "skipped": 0}
    failed = result.summary[result.summary["status"] == "failed"]
    assert sorted(failed["path"]) == sorted(str(logs[i]) for i in (5, 14))
    assert (failed["error_type"] == "LogFormatError").all()
    # the finished logs were not redone: their records are byte-identical and untouched
    for name, (mtime, body) in done.items():
        p = out / "records" / name
        assert p.stat().st_mtime_ns == mtime and p.read_bytes() == body
    assert len(seen) == 20 and sum(bool(r.get("reused")) for r in seen) == len(done)
    assert result.summary["reused"].sum() == len(done)
    assert (out / "summary.csv").is_file() and (out / "fleet.md").is_file()

    again = run_batch(logs, out, FAST, jobs=2)
    assert again.ran == 0 and again.reused == 20


def test_non_final_failures_are_retried_and_final_ones_kept(tmp_path):
    state = BatchState(tmp_path / "o")
    base = {"key": "k", "path": "x.bin", "sha256": "ab" * 32, "options_hash": "h",
            "identifiers": {}, "elapsed_s": 0.0}
    lost = {**base, "status": "failed", "report": None, "html": None,
            "error": {"type": "RuntimeError", "message": "worker died", "exit_code": 1,
                      "final": False}}
    assert not state.is_done(state.commit(lost))
    corrupt = {**lost, "error": {**lost["error"], "type": "LogFormatError", "final": True}}
    assert state.is_done(state.commit(corrupt))
    ok = {**base, "status": "ok", "report": {"schema": "x"}, "html": None, "error": None}
    rec = state.commit(ok)
    assert state.is_done(rec) and not state.is_done(rec, html=True)  # --html added later
    (tmp_path / "o" / rec["report_file"]).unlink()
    assert not state.is_done(state.load("k"))  # a report lost since: redone
    state.record_path("k").write_text("{truncated")
    assert state.load("k") is None
