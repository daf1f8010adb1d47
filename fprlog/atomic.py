"""Atomic file writes: a temp file in the target's folder, then ``os.replace``.

Every output fprlog writes (reports, parameter files, simulated logs, batch
results) goes through here, so an interrupted or failed write never leaves a
half-written file behind, and files get the ordinary ``0o666 & ~umask`` mode.
:func:`write_problem` says before a long run whether such a write can succeed.
"""

from __future__ import annotations

import os
import stat
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Callable, Iterator

__all__ = ["atomic_write_many", "atomic_write_text", "atomic_write_bytes", "atomic_target",
           "write_problem"]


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
            if _special(path):
                # a device or a FIFO (``-o /dev/null``): written in place, never renamed over
                with open(tmp, "rb") as src, open(path, "wb") as dst:
                    dst.write(src.read())
                os.unlink(tmp)
            else:
                os.replace(tmp, path)
        temps = []
    finally:
        for tmp, _ in temps:
            if os.path.exists(tmp):
                os.unlink(tmp)


def _special(path: Path) -> bool:
    """An existing target that is neither a regular file nor a folder (``/dev/null``, a
    FIFO): a rename would replace the device node with a regular file."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return False
    return not (stat.S_ISREG(mode) or stat.S_ISDIR(mode))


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


def _probe(folder: Path) -> str | None:
    """Create and remove a temp file in ``folder`` (what an atomic write does first): the
    one test that also holds for root, read-only mounts and ACLs, where permission bits
    and ``os.access`` do not tell."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".fprlog-probe.", suffix=".tmp", dir=folder)
    except OSError as exc:
        return f"folder {str(folder)!r} cannot be written ({exc.strerror or exc})"
    os.close(fd)
    os.unlink(tmp)
    return None


def write_problem(path: str | os.PathLike, *, folder: bool = False,
                  parents: bool = False) -> str | None:
    """Why ``path`` could not be written by the functions above; None when it could.

    Checked before any work is done, so that a long run never ends in a lost result.

    Parameters
    ----------
    path : path-like
        The file to be written; with ``folder=True`` a folder to be created (if absent)
        and written into.
    folder : bool
        ``path`` names an output folder, not a file.
    parents : bool
        With ``folder``: the folder is created with its missing parents (``mkdir -p``),
        so the nearest existing ancestor is the one that must be writable.

    Returns
    -------
    str or None
        One phrase naming the folder and the problem: it does not exist, an ancestor is a
        file, the target is a directory (a file target) or a file (a folder target), or
        the folder cannot be written (read-only, no permission).
    """
    path = Path(path)
    if folder and path.exists():
        if not path.is_dir():
            return f"{str(path)!r} is a file, not a folder"
        return _probe(path)
    if not folder and path.is_dir():
        return f"{str(path)!r} is a directory"
    parent = path.parent
    if folder and parents:
        parent = next((a for a in path.parents if a.exists()), parent)
    if not parent.is_dir():
        blocker = next((a for a in (parent, *parent.parents) if a.exists()), None)
        if blocker is not None and not blocker.is_dir():
            return f"{str(blocker)!r} is a file, not a folder"
        return f"folder {str(parent)!r} does not exist"
    return _probe(parent)
