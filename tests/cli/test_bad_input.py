"""Bad input through ``fprlog inspect``: one line on stderr naming the file, exit code 2, or a
successful read with the damage counted; never a traceback."""

from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pytest

from fprlog.cli import main

REAL = ["dkla_log171.bin", "uob_2023-07-06_10-12-18.bin", "dronekit_flight_replay.tlog",
        "arduplane_sitl_vtol.tlog", "auterion_corrupt_unregistered_msg_id.ulg",
        "auterion_quadrotor_local.ulg", "pyulog_sample_log_small.ulg"]


def run(args: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(args)
    return code, out.getvalue(), err.getvalue()


def assert_one_line_error(code: int, out: str, err: str, name: str, problem: str) -> None:
    assert code == 2, (code, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("fprlog: error: ") and name in lines[0] and problem in lines[0]
    assert "Traceback" not in err and out == ""


def test_missing_path(tmp_path):
    assert_one_line_error(*run(["inspect", str(tmp_path / "gone.tlog")]), "gone.tlog", "no such file")


def test_directory(tmp_path):
    assert_one_line_error(*run(["inspect", str(tmp_path)]), tmp_path.name, "directory")


def test_empty_file(tmp_path):
    p = tmp_path / "empty.bin"
    p.write_bytes(b"")
    assert_one_line_error(*run(["inspect", str(p)]), "empty.bin", "empty")


@pytest.mark.parametrize("suffix", [".bin", ".tlog", ".ulg", ".dat"])
def test_random_bytes(tmp_path, suffix):
    p = tmp_path / f"noise{suffix}"
    p.write_bytes(np.random.default_rng(3).integers(0, 256, 20_000, dtype=np.uint8).tobytes())
    assert_one_line_error(*run(["inspect", str(p)]), p.name, "not a recognised log")


def test_text_renamed_bin(tmp_path):
    p = tmp_path / "readme.bin"
    p.write_text("Flight notes\nwind 5 kt, two batteries\n")
    assert_one_line_error(*run(["inspect", str(p)]), "readme.bin",
                          "the extension says dataflash but the content does not match")


def test_magic_then_garbage(tmp_path):
    """Right magic bytes, nothing decodable after them."""
    p = tmp_path / "fake.bin"
    p.write_bytes(b"\xa3\x95\x80" + bytes(range(256)) * 4)
    assert_one_line_error(*run(["inspect", str(p)]), "fake.bin", "nothing could be decoded")


@pytest.mark.realdata
@pytest.mark.parametrize("name", REAL)
def test_truncated_copy_of_each_real_log(real_log, tmp_path, name):
    data = real_log(name).read_bytes()
    p = tmp_path / f"cut_{name}"
    p.write_bytes(data[: len(data) // 2 + 17])      # + 17: inside a record in each of these
    code, out, err = run(["inspect", str(p), "--json"])
    assert "Traceback" not in err and "internal error" not in err
    if code == 2:
        assert len(err.strip().splitlines()) == 1 and p.name in err
        return
    assert code == 0, err
    s = json.loads(out)
    assert s["duration_s"] > 0 and s["streams"]
    if not name.endswith(".ulg"):       # this reader's own damage report
        assert s["corrupt_packets"] >= 1 and any("truncated" in n for n in s["notes"])
