"""The tlog scanning state machine (numba), step for step pymavlink's.

It replays what ``mavutil.mavlogfile.recv_msg`` does on a file: read the 8-byte
time stamp (``pre_message``, with ``scan_timestamp``'s byte-wise search after
a BAD_DATA when the stamp is more than 3 days off), then feed the parser
exactly the bytes ``MAVLink.bytes_needed()`` asks for, and parse as
``MAVLink.__parse_char_legacy`` and ``MAVLink.decode`` do (robust parsing):

* a first byte that is not 0xFE / 0xFD: BAD_DATA "Bad prefix", skipping to
  the next marker byte already in the buffer;
* packet length from the header (+13 for a MAVLink 2 signature, incompat flag
  0x01); MAVLink 2 with other incompat flags: BAD_DATA;
* an id not in the dialect: an UNKNOWN message (no CRC check);
* X.25 CRC (CRC-16/MCRF4XX) over the packet after the marker plus the
  message's CRC_EXTRA; a mismatch is BAD_DATA;
* payload zero-padded (truncated MAVLink 2 payloads) or cut to the dialect's size.

Bytes come from a window (a memory-mapped part of the file); the function
returns ``NEED_BYTES`` when the next read would leave the window and resumes
from the state arrays with the next window, so the file is never read whole.
"""

from __future__ import annotations

import numpy as np

from fprlog.jit import njit

__all__ = [
    "DONE", "NEED_BYTES", "EVENTS_FULL",
    "GOOD", "UNKNOWN", "BAD_PREFIX", "BAD_FLAGS", "BAD_CRC",
    "new_state", "scan",
]

# return codes
DONE, NEED_BYTES, EVENTS_FULL = 0, 1, 2
# message kinds (event codes)
GOOD, UNKNOWN, BAD_PREFIX, BAD_FLAGS, BAD_CRC = 0, 1, 2, 3, 4
# phases of one recv_msg() call
_PRE, _SCAN, _LOOP = 0, 1, 2
# slots of the int64 state
_POS, _PHASE, _EXPECTED, _BUFLEN, _LAST_BAD, _HAVE_GOOD, _INDEX, _NEV = range(8)
_THREE_DAYS = 3.0 * 24 * 60 * 60
_BUF = 1024


def new_state() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Fresh (int64 state, uint64 state, float64 state, parser buffer) for :func:`scan`."""
    ist = np.zeros(16, np.int64)
    ist[_EXPECTED] = 8          # HEADER_LEN_V1 + 2, pymavlink's initial expected_length
    ust = np.zeros(2, np.uint64)  # current stamp (µs), stamp being scanned
    fst = np.zeros(2, np.float64)  # last good message's stamp (s), current stamp (s)
    return ist, ust, fst, np.zeros(_BUF, np.uint8)


@njit(nogil=True)
def _x25(buf, start, stop, extra):
    crc = np.uint32(0xFFFF)
    for k in range(start, stop + 1):
        b = np.uint32(buf[k]) if k < stop else np.uint32(extra)
        tmp = b ^ (crc & np.uint32(0xFF))
        tmp = (tmp ^ (tmp << np.uint32(4))) & np.uint32(0xFF)
        crc = ((crc >> np.uint32(8)) ^ (tmp << np.uint32(8)) ^ (tmp << np.uint32(3))
               ^ (tmp >> np.uint32(4))) & np.uint32(0xFFFF)
    return crc


@njit(nogil=True)
def _consume(buf, buflen, n):
    for k in range(buflen - n):
        buf[k] = buf[k + n]
    return buflen - n


@njit(nogil=True)
def _put_le(out, at, value, nbytes):
    v = np.uint64(value)
    for k in range(nbytes):
        out[at + k] = np.uint8(v & np.uint64(0xFF))
        v = v >> np.uint64(8)


@njit(nogil=True)
def scan(win, win_start, file_size, ist, ust, fst, buf, crc_extra, known, payload_size,
         counts, ev_index, ev_pos, ev_kind, ev_msgid, ev_len,
         slot_of, out, out_base, out_stride, out_cap, out_count, write):
    """Run pymavlink's recv_msg() loop over ``win`` (file bytes from ``win_start``).

    Returns DONE (end of file), NEED_BYTES (give the window from ``ist[0]`` on) or
    EVENTS_FULL (grow the ``ev_*`` arrays and call again). Counts good messages per
    id (``counts``), records every other message (UNKNOWN, BAD_DATA) in ``ev_*``
    (ordinal, file position, kind, id, bytes), and when ``write`` copies the good
    messages of ids with ``slot_of[id] >= 0`` into ``out`` (header + padded payload;
    at most ``out_cap[slot]`` records per slot).
    """
    win_end = win_start + win.shape[0]
    pos = ist[_POS]
    phase = ist[_PHASE]
    expected = ist[_EXPECTED]
    buflen = ist[_BUFLEN]
    last_bad = ist[_LAST_BAD]
    have_good = ist[_HAVE_GOOD]
    index = ist[_INDEX]
    nev = ist[_NEV]
    cur_us = ust[0]
    tbuf = ust[1]
    last_good = fst[0]
    cur_t = fst[1]
    code = DONE
    while True:
        if phase == _PRE:
            if nev >= ev_index.shape[0]:
                code = EVENTS_FULL
                break
            if pos + 8 <= file_size:
                if pos + 8 > win_end:
                    code = NEED_BYTES
                    break
                t8 = np.uint64(0)
                for k in range(8):
                    t8 = (t8 << np.uint64(8)) | np.uint64(win[pos - win_start + k])
                pos += 8
                t = np.float64(t8) * 1.0e-6
                if have_good == 1 and last_bad == 1 and abs(t - last_good) > _THREE_DAYS:
                    tbuf = t8
                    phase = _SCAN
                else:
                    cur_us = t8
                    cur_t = t
                    phase = _LOOP
            else:
                pos = file_size
                phase = _LOOP
        if phase == _SCAN:
            need_more = False
            while True:
                t = np.float64(tbuf) * 1.0e-6
                if abs(t - last_good) <= _THREE_DAYS or pos >= file_size:
                    break
                if pos >= win_end:
                    need_more = True
                    break
                tbuf = (tbuf << np.uint64(8)) | np.uint64(win[pos - win_start])
                pos += 1
            if need_more:
                code = NEED_BYTES
                break
            cur_us = tbuf
            cur_t = np.float64(tbuf) * 1.0e-6
            phase = _LOOP
        # _LOOP: one bytes_needed() read, one parse step
        need = expected - buflen
        if need <= 0:
            need = 1
        take = min(need, file_size - pos)
        if pos + take > win_end:
            code = NEED_BYTES
            break
        if buflen + take > buf.shape[0]:
            code = -1
            break
        for k in range(take):
            buf[buflen + k] = win[pos - win_start + k]
        buflen += take
        pos += take

        kind = -1
        msgid = 0
        plen = 0
        if buflen >= 1:
            b0 = buf[0]
            header_len = 10 if b0 == 0xFD else 6
            if b0 != 0xFE and b0 != 0xFD:
                j = 1
                while j < buflen and buf[j] != 0xFE and buf[j] != 0xFD:
                    j += 1
                buflen = _consume(buf, buflen, j)
                expected = header_len + 2
                kind = BAD_PREFIX
                plen = j
            else:
                flags = 0
                if buflen >= 3:
                    flags = buf[2]
                    expected = buf[1]
                    if b0 == 0xFD and (flags & 1):
                        expected += 13
                    expected += header_len + 2
                if expected >= header_len + 2 and buflen >= expected:
                    plen = expected
                    expected = header_len + 2
                    if b0 == 0xFD and (flags & 0xFE) != 0:
                        kind = BAD_FLAGS
                    else:
                        if b0 == 0xFE:
                            hl = 6
                            seq, sysid, compid = buf[2], buf[3], buf[4]
                            msgid = np.int64(buf[5])
                            iflags = 0
                        else:
                            hl = 10
                            seq, sysid, compid = buf[4], buf[5], buf[6]
                            msgid = np.int64(buf[7]) | (np.int64(buf[8]) << 8) | (np.int64(buf[9]) << 16)
                            iflags = flags
                        siglen = 13 if (iflags & 1) else 0
                        if msgid >= known.shape[0] or not known[msgid]:
                            kind = UNKNOWN
                        else:
                            crc = np.uint32(buf[plen - siglen - 2]) | (np.uint32(buf[plen - siglen - 1]) << np.uint32(8))
                            if crc != _x25(buf, 1, plen - siglen - 2, crc_extra[msgid]):
                                kind = BAD_CRC
                            else:
                                kind = GOOD
                                counts[msgid] += 1
                                slot = slot_of[msgid]
                                if write and slot >= 0 and out_count[slot] < out_cap[slot]:
                                    at = out_base[slot] + out_count[slot] * out_stride[slot]
                                    _put_le(out, at, cur_us, 8)
                                    _put_le(out, at + 16, index, 8)
                                    out[at + 24] = sysid
                                    out[at + 25] = compid
                                    out[at + 26] = seq
                                    out[at + 27] = 1 if b0 == 0xFE else 2
                                    out[at + 28] = iflags
                                    psize = payload_size[msgid]
                                    have = plen - hl - 2 - siglen
                                    n = min(have, psize)
                                    p = at + 32
                                    for k in range(n):
                                        out[p + k] = buf[hl + k]
                                    for k in range(n, psize):
                                        out[p + k] = 0
                                    out_count[slot] += 1
                    buflen = _consume(buf, buflen, plen)
        if kind < 0:
            if take == 0:
                code = DONE
                break
            continue
        # a message came out of recv_msg(): post_message bookkeeping
        if kind != GOOD:
            ev_index[nev] = index
            ev_pos[nev] = pos
            ev_kind[nev] = kind
            ev_msgid[nev] = msgid
            ev_len[nev] = plen
            nev += 1
        if kind >= BAD_PREFIX:
            last_bad = 1
        else:
            last_bad = 0
            have_good = 1
            last_good = cur_t
        index += 1
        phase = _PRE
    ist[_POS] = pos
    ist[_PHASE] = phase
    ist[_EXPECTED] = expected
    ist[_BUFLEN] = buflen
    ist[_LAST_BAD] = last_bad
    ist[_HAVE_GOOD] = have_good
    ist[_INDEX] = index
    ist[_NEV] = nev
    ust[0] = cur_us
    ust[1] = tbuf
    fst[0] = last_good
    fst[1] = cur_t
    return code
