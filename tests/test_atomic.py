"""Atomic writes: all or nothing, ordinary file mode."""

import os
import stat

import pytest

from fprlog.atomic import atomic_write_many, atomic_write_text


def test_text_is_written_with_the_umask_mode(tmp_path):
    path = atomic_write_text(tmp_path / "a.txt", "héllo\n")
    assert path.read_text(encoding="utf-8") == "héllo\n"
    umask = os.umask(0o022)
    os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask


def test_a_failing_writer_replaces_nothing_and_leaves_no_temp(tmp_path):
    keep = tmp_path / "keep.txt"
    keep.write_text("old")

    def boom(fh):
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        atomic_write_many([(keep, lambda fh: fh.write(b"new")), (tmp_path / "b", boom)])
    assert keep.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]



def test_a_fifo_target_is_written_in_place_not_replaced(tmp_path):
    """A target that is not a regular file (``-o /dev/null`` once renamed a regular file over
    /dev/null): written through, the node kept. A FIFO stands in for the device."""
    import stat as stat_mod
    import threading

    from fprlog.atomic import atomic_write_text

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_text()))
    reader.start()
    atomic_write_text(fifo, "through\n")
    reader.join(timeout=10)
    assert got == ["through\n"]
    assert stat_mod.S_ISFIFO(os.stat(fifo).st_mode)
    assert not [p for p in tmp_path.iterdir() if p.name != "pipe"]     # no temp file left
