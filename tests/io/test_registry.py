"""Reader registry: entry-point discovery, broken plugins, choice by content, read_log errors."""

from __future__ import annotations

import logging
import struct
from importlib import metadata

import numpy as np
import pytest

from fprlog.errors import LogFormatError, PluginError
from fprlog.io import registry
from fprlog.io.dataflash import DataFlashReader
from fprlog.io.registry import available_readers, choose_reader, read_log, reader_errors
from fprlog.io.tlog import TlogReader

TLOG = "arduplane_sitl_vtol.tlog"


@pytest.fixture
def fresh_registry():
    """Re-scan entry points before and after the test (monkeypatches are undone first)."""
    registry.refresh()
    yield
    registry.refresh()


def _tlog_head() -> bytes:
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    out = b""
    for i in range(3):
        pkt = mav.heartbeat_encode(2, 3, 0, 0, 0).pack(mav)
        out += struct.pack(">Q", 1_600_000_000_000_000 + i * 1000) + pkt
    return out


def test_builtin_readers_are_registered(fresh_registry):
    readers = available_readers()
    assert {"tlog", "dataflash"} <= set(readers)
    for r in readers.values():
        assert isinstance(r, registry.Reader)
        assert all(e.startswith(".") for e in r.extensions)


def test_broken_entry_point_is_reported_and_others_load(fresh_registry, monkeypatch, caplog):
    real = list(metadata.entry_points(group=registry.ENTRY_POINT_GROUP))
    broken = metadata.EntryPoint("broken", "fprlog_no_such_module:Reader", registry.ENTRY_POINT_GROUP)
    monkeypatch.setattr(metadata, "entry_points", lambda group: [broken] + real)
    with caplog.at_level(logging.WARNING, logger="fprlog.io.registry"):
        readers = available_readers(refresh=True)
    assert "tlog" in readers and "dataflash" in readers
    errs = [e for e in reader_errors() if "broken" in e.entry_point]
    assert len(errs) == 1 and isinstance(errs[0], PluginError)
    assert "fprlog_no_such_module" in str(errs[0]) and errs[0].group == registry.ENTRY_POINT_GROUP
    assert any("fprlog_no_such_module" in r.message for r in caplog.records)


def test_sniffers_accept_their_own_magic_only():
    tlog, df = TlogReader(), DataFlashReader()
    head = _tlog_head()
    assert tlog.sniff(head) and not df.sniff(head)
    assert df.sniff(b"\xa3\x95\x80" + bytes(86)) and not tlog.sniff(b"\xa3\x95\x80" + bytes(86))
    assert df.sniff(b"FMT, 128, 89, FMT, BBnNZ, Type,Length,Name,Format,Columns\n")
    assert not tlog.sniff(b"time,ax,ay\n0,1,2\n") and not df.sniff(b"time,ax,ay\n0,1,2\n")
    # a MAVLink start byte at offset 8 but garbage where the next record should begin
    bad = bytearray(head)
    bad[len(head) // 3 + 8] = 0x00
    assert not tlog.sniff(bytes(bad[: len(head)]))


def test_content_beats_extension(tmp_path, real_log):
    src = real_log(TLOG)
    renamed = tmp_path / "flight.bin"
    renamed.write_bytes(src.read_bytes()[:200_000])
    head = renamed.read_bytes()[:registry.HEAD_BYTES]
    assert choose_reader(renamed, head).name == "tlog"
    flog = read_log(renamed)
    assert flog.format == "tlog" and len(flog.imu[0]) > 100


def test_read_log_rejects_missing_dir_empty(tmp_path):
    with pytest.raises(LogFormatError, match="no such file") as e:
        read_log(tmp_path / "nope.tlog")
    assert "nope.tlog" in str(e.value)
    with pytest.raises(LogFormatError, match="directory"):
        read_log(tmp_path)
    (tmp_path / "empty.bin").write_bytes(b"")
    with pytest.raises(LogFormatError, match="empty"):
        read_log(tmp_path / "empty.bin")


def test_text_renamed_bin_is_a_clear_error(tmp_path):
    p = tmp_path / "notes.bin"
    p.write_text("this is my shopping list\nmilk\neggs\n")
    with pytest.raises(LogFormatError) as e:
        read_log(p)
    msg = str(e.value)
    assert "notes.bin" in msg and "text" in msg and "\n" not in msg


def test_random_bytes_are_rejected(tmp_path):
    p = tmp_path / "noise.tlog"
    p.write_bytes(np.random.default_rng(7).integers(0, 256, 5000, dtype=np.uint8).tobytes())
    with pytest.raises(LogFormatError, match="not a recognised log"):
        read_log(p)


def test_reader_crash_becomes_log_format_error(tmp_path, monkeypatch):
    p = tmp_path / "x.tlog"
    p.write_bytes(_tlog_head())

    def boom(self, path):
        raise ValueError("decoder exploded")

    monkeypatch.setattr(TlogReader, "read", boom)
    with pytest.raises(LogFormatError) as e:
        read_log(p)
    assert "x.tlog" in str(e.value) and "decoder exploded" in str(e.value)


def test_unknown_format_name_lists_known(tmp_path):
    p = tmp_path / "x.tlog"
    p.write_bytes(_tlog_head())
    with pytest.raises(LogFormatError, match="unknown log format 'nonsense'.*tlog"):
        read_log(p, format="nonsense")
