"""Atomic file writes: a temp file in the target's folder, then ``os.replace``.

Every output fprlog writes (reports, parameter files, simulated logs, batch
results) goes through here, so an interrupted or failed write never leaves a
half-written file behind, and files get the ordinary ``0o666 & ~umask`` mode.
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Callable, Iterator

__all__ = ["atomic_write_many", "atomic_write_text", "atomic_write_bytes", "atomic_target"]


def _umask() -> int:
    current = os.umask(0o022)
    os.umask(current)
    return current


def atomic_write_many(items: list[tuple[Path, Callable[[IO[bytes]], None]]]) -> None:
    """Write each ``(path, writer(binary file))`` to a temp file, then move all into place.

    Nothing is replaced unless every writer succeeded; temp files are removed on error.
    """
    temps: list[tuple[str, Path]] = []
    mode = 0o666 & ~_umask()
    try:
        for path, writer in items:
            path = Path(path)
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp",
                                       dir=path.parent)
            temps.append((tmp, path))
            os.fchmod(fd, mode)
            with os.fdopen(fd, "wb") as fh:
                writer(fh)
        for tmp, path in temps:
            os.replace(tmp, path)
        temps = []
    finally:
        for tmp, _ in temps:
            if os.path.exists(tmp):
                os.unlink(tmp)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns the path."""
    path = Path(path)
    atomic_write_many([(path, lambda fh: fh.write(data))])
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns the path."""
    return atomic_write_bytes(path, text.encode("utf-8"))


@contextmanager
def atomic_target(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` for a writer that wants a file name
    (e.g. Parquet); move it onto ``path`` when the block succeeds.

    On any error (or interrupt) the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.fchmod(fd, 0o666 & ~_umask())
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
