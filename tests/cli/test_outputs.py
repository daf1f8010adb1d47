"""Issue 29, item 1: an output that cannot be written is found before any work is done (no
log read, no flight simulated): exit 2, one line naming the option and the path, nothing
written. Three kinds of unwritable folder: permission bits (not for root, who writes
through them), a read-only mount (root only), and a "folder" that is a regular file
(anyone)."""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
from pathlib import Path

import pytest

from fprlog.atomic import write_problem
from fprlog.cli import main

REPO = Path(__file__).resolve().parents[2]
SAMPLE = REPO / "sample_logs" / "m3_plane.tlog"
KINDS = ("permissions", "read-only mount", "under a file")


@contextlib.contextmanager
def unwritable_folder(tmp_path: Path, kind: str):
    """A path standing for a folder that cannot be written, of the given kind."""
    if kind == "under a file":
        blocker = tmp_path / "notes.txt"
        blocker.write_text("a file, not a folder\n")
        yield blocker / "sub"
        return
    folder = tmp_path / "locked"
    folder.mkdir()
    if kind == "permissions":
        if os.geteuid() == 0:
            pytest.skip("root writes through permission bits; the read-only mount and the "
                        "under-a-file variants test the root case")
        folder.chmod(0o555)
        try:
            yield folder
        finally:
            folder.chmod(0o755)
        return
    if os.geteuid() != 0:
        pytest.skip("a read-only bind mount needs root; the permissions variant runs here")
    mounted = subprocess.run(["mount", "--bind", str(folder), str(folder)],
                             capture_output=True, text=True)
    if mounted.returncode != 0:
        pytest.skip(f"mount --bind not allowed here ({mounted.stderr.strip()}); the "
                    "under-a-file variant tests the root case")
    try:
        ro = subprocess.run(["mount", "-o", "remount,bind,ro", str(folder)],
                            capture_output=True, text=True)
        if ro.returncode != 0:
            pytest.skip(f"read-only remount not allowed here ({ro.stderr.strip()})")
        yield folder
    finally:
        subprocess.run(["umount", str(folder)], check=True)


def run(args: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(args)
    return code, out.getvalue(), err.getvalue()


def assert_refused(result: tuple[int, str, str], option: str, path: Path) -> None:
    code, out, err = result
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"fprlog: error: {option}: cannot write {str(path)!r}: "), err
    assert "Traceback" not in err and out == ""


@pytest.fixture
def no_work(monkeypatch):
    """Fail the test if a command starts its work before checking its outputs."""
    import fprlog.batch
    import fprlog.calibrate
    import fprlog.cli.report_cmd
    import fprlog.sim.flight

    def boom(*a, **k):
        raise AssertionError("the work started before the outputs were checked")

    monkeypatch.setattr(fprlog.calibrate, "calibrate", boom)
    monkeypatch.setattr(fprlog.cli.report_cmd, "_calibrate", boom)
    monkeypatch.setattr(fprlog.cli.report_cmd, "load_result", boom)
    monkeypatch.setattr(fprlog.sim.flight, "simulate_flight", boom)
    monkeypatch.setattr(fprlog.batch, "run_batch", boom)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("option, file", [("--json", "r.json"), ("--html", "r.html"),
                                          ("--params-out", "r.param"), ("--out", None)])
def test_calibrate_outputs(tmp_path, no_work, kind, option, file):
    with unwritable_folder(tmp_path, kind) as folder:
        value = folder if file is None else folder / file
        target = folder / "m3_plane.calibration.json" if file is None else value
        assert_refused(run(["calibrate", str(SAMPLE), option, str(value)]), option, target)
        assert not folder.exists() or list(folder.iterdir()) == []


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("args, option", [(["-o", "{d}/r.html"], "-o"),
                                          (["--format", "md", "-o", "{d}/r.md"], "-o"),
                                          (["--params-out", "{d}/r.param"], "--params-out")])
def test_report_outputs(tmp_path, no_work, kind, args, option):
    with unwritable_folder(tmp_path, kind) as folder:
        args = [a.format(d=folder) for a in args]
        result = run(["report", str(SAMPLE), *args])
        assert_refused(result, option, Path(args[-1]))


def test_report_default_output_beside_an_unwritable_result(no_work):
    """No -o: the HTML goes beside SOURCE; a read-only place there is refused by name."""
    code, _, err = run(["report", "/proc/version"])
    assert code == 2 and err.startswith(
        "fprlog: error: -o (default: SOURCE with .html): cannot write '/proc/version.html'"), err


@pytest.mark.parametrize("kind", KINDS)
def test_simulate_out(tmp_path, no_work, kind):
    with unwritable_folder(tmp_path, kind) as folder:
        out = folder / "x.bin"
        assert_refused(run(["simulate", str(out), "--profile", "m1", "--seed", "1"]),
                       "OUT", out)


@pytest.mark.parametrize("kind", KINDS)
def test_batch_out(tmp_path, no_work, kind):
    with unwritable_folder(tmp_path, kind) as folder:
        out = folder / "fleet"
        assert_refused(run(["batch", str(SAMPLE), "--out", str(out)]), "--out", out)
        if kind != "under a file":          # an existing unwritable output folder itself
            assert_refused(run(["batch", str(SAMPLE), "--out", str(folder)]), "--out", folder)


def test_write_problem_names_each_case(tmp_path):
    (tmp_path / "f.txt").write_text("x")
    assert write_problem(tmp_path / "ok.json") is None
    assert write_problem(tmp_path / "new", folder=True) is None
    assert write_problem(tmp_path, folder=True) is None
    assert "does not exist" in write_problem(tmp_path / "no" / "x.json")
    assert write_problem(tmp_path / "f.txt" / "a" / "x.json") == \
        f"{str(tmp_path / 'f.txt')!r} is a file, not a folder"
    assert write_problem(tmp_path) == f"{str(tmp_path)!r} is a directory"
    assert write_problem(tmp_path / "f.txt", folder=True).endswith("is a file, not a folder")
    assert "cannot be written" in write_problem("/proc/x.json")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.txt"]     # the probe is gone
