"""Read-only memory-mapped windows of a file, so a log is never read into memory whole."""

from __future__ import annotations

import contextlib
import mmap
import os
from typing import Iterator

import numpy as np

__all__ = ["MappedFile", "DEFAULT_CHUNK_BYTES"]

#: default window size (bytes): the part of a log mapped at any one time
DEFAULT_CHUNK_BYTES = 64 << 20


class MappedFile:
    """A file opened for windowed ``mmap`` access.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = os.fspath(path)
        self._fh = open(self.path, "rb")
        self.size = os.fstat(self._fh.fileno()).st_size

    def close(self) -> None:
        self._fh.close()

    def __enter__(self) -> "MappedFile":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @contextlib.contextmanager
    def window(self, start: int, stop: int) -> Iterator[tuple[np.ndarray, int]]:
        """Map bytes ``[start, stop)`` (clipped to the file); yields (uint8 array, its file offset).

        The array may begin before ``start`` (mappings start on an allocation-granularity
        boundary); the mapping is closed on exit.
        """
        stop = min(stop, self.size)
        base = start - start % mmap.ALLOCATIONGRANULARITY
        if stop <= base:
            yield np.zeros(0, np.uint8), start
            return
        mm = mmap.mmap(self._fh.fileno(), stop - base, access=mmap.ACCESS_READ, offset=base)
        if hasattr(mm, "madvise") and hasattr(mmap, "MADV_SEQUENTIAL"):
            mm.madvise(mmap.MADV_SEQUENTIAL)
        arr = np.frombuffer(mm, np.uint8)
        try:
            yield arr, base
        finally:
            del arr
            try:
                mm.close()
            except BufferError:  # a caller kept a view; the mapping goes with it
                pass

    def read(self, start: int, n: int) -> bytes:
        """``n`` bytes from ``start`` (fewer at the end of the file)."""
        return os.pread(self._fh.fileno(), n, start)
