"""The DataFlash record index (numba), step for step pymavlink's ``dfindexer``.

pymavlink's ``DFReader_binary`` (with its compiled ``dfindexer``, the default)
locates records before decoding any: from offset 0, a byte pair other than
0xA3 0x95 is skipped one byte at a time ("bad header"); at a header, an FMT
record (type 0x80) first sets the length of the type it defines (bytes 3 and
4 of the record); the record's offset is added to its type's list and the
scan jumps by the type's length. A type with no length yet (an unknown type)
or an FMT giving a length below 3 ends the index there. FMT's own length is
taken as 89 until an FMT record says otherwise.

:func:`index` runs that loop over a window of the file and returns
``NEED_BYTES`` when it needs bytes past the window, resuming from its state.
"""

from __future__ import annotations

import numpy as np

from fprlog.jit import njit

__all__ = ["DONE", "NEED_BYTES", "FMT_FULL", "STOP_UNKNOWN_TYPE", "STOP_BAD_FMT_LENGTH",
           "STOP_CUT_FMT", "new_state", "index", "gather"]

DONE, NEED_BYTES, FMT_FULL = 0, 1, 2
# why the index ended early (state slot 1)
STOP_UNKNOWN_TYPE, STOP_BAD_FMT_LENGTH, STOP_CUT_FMT = 1, 2, 3
_POS, _STOP, _STOP_AT, _BAD, _REPORTS, _RUNS, _IN_RUN, _NFMT = range(8)
_FMT_TYPE = 0x80
_FMT_LENGTH = 89
_TAIL = 528  # DFReader does not report bad bytes in the last 528 bytes (end-of-log garbage)


def new_state() -> tuple[np.ndarray, np.ndarray]:
    """Fresh (int64 state, per-type record lengths) for :func:`index`."""
    lengths = np.zeros(256, np.int64)
    lengths[_FMT_TYPE] = _FMT_LENGTH
    return np.zeros(8, np.int64), lengths


@njit(nogil=True)
def index(win, win_start, file_size, st, lengths, counts, fmt_off, slot_of, off_out, off_count,
          write):
    """Index records of ``win`` (file bytes from ``win_start``) as pymavlink's dfindexer does.

    Counts records per type (``counts``), stores FMT record offsets (``fmt_off``;
    returns FMT_FULL when it is full) and, when ``write``, the offsets of types with
    ``slot_of[type] >= 0`` into the array ``off_out[slot]`` (a typed list; the ``_offset``
    column of the output, so no separate index is held). State in ``st``: position,
    stop reason and offset, bad bytes, bad bytes DFReader reports, runs of bad bytes.
    """
    win_end = win_start + win.shape[0]
    i = st[_POS]
    code = DONE
    while st[_STOP] == 0 and i + 3 < file_size:
        if i + 5 > win_end and win_end < file_size:
            code = NEED_BYTES
            break
        j = i - win_start
        if win[j] != 0xA3 or win[j + 1] != 0x95:
            st[_BAD] += 1
            if file_size - i >= _TAIL or file_size < _TAIL:
                st[_REPORTS] += 1
            if st[_IN_RUN] == 0:
                st[_RUNS] += 1
                st[_IN_RUN] = 1
            i += 1
            continue
        st[_IN_RUN] = 0
        mtype = win[j + 2]
        if mtype == _FMT_TYPE:
            if i + 4 >= file_size:
                st[_STOP] = STOP_CUT_FMT
                st[_STOP_AT] = i
                break
            if win[j + 4] < 3:
                st[_STOP] = STOP_BAD_FMT_LENGTH
                st[_STOP_AT] = i
                break
            if st[_NFMT] >= fmt_off.shape[0]:
                code = FMT_FULL
                break
            lengths[win[j + 3]] = win[j + 4]
        mlen = lengths[mtype]
        if mlen == 0:
            st[_STOP] = STOP_UNKNOWN_TYPE
            st[_STOP_AT] = i
            break
        if mtype == _FMT_TYPE:
            fmt_off[st[_NFMT]] = i
            st[_NFMT] += 1
        counts[mtype] += 1
        if write:
            s = slot_of[mtype]
            if s >= 0 and off_count[s] < off_out[s].shape[0]:
                off_out[s][off_count[s]] = i
                off_count[s] += 1
        i += mlen
    st[_POS] = i
    return code


@njit(nogil=True)
def gather(win, win_start, offsets, skip, out):
    """Copy ``out.shape[1]`` bytes from ``offset + skip`` for each offset into the rows of ``out``."""
    width = out.shape[1]
    for r in range(offsets.shape[0]):
        a = offsets[r] + skip - win_start
        for k in range(width):
            out[r, k] = win[a + k]
