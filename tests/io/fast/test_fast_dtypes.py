"""Structured dtypes built from pymavlink's definitions decode payloads as pymavlink's structs do."""

from __future__ import annotations

import struct

import numpy as np
import pymavlink.dialects.v10.ardupilotmega as v10
import pymavlink.dialects.v20.ardupilotmega as v20
import pytest

from fprlog.io.fast.dtypes import HEADER_BYTES, dialect_module, half_to_float, mavlink_layouts


@pytest.mark.parametrize("module", (v10, v20), ids=("v10", "v20"))
def test_every_mavlink_message_layout_unpacks_like_pymavlink(module):
    """Random payloads of every message: numpy view == pymavlink's unpacker, field by field."""
    rng = np.random.default_rng(5)
    layouts = mavlink_layouts(module)
    assert len(layouts) == len(module.mavlink_map) > 180
    for mid, cls in module.mavlink_map.items():
        lay = layouts[mid]
        assert lay.payload_size == cls.unpacker.size and lay.crc_extra == cls.crc_extra
        payload = rng.integers(0, 256, cls.unpacker.size, dtype=np.uint8).tobytes()
        row = np.frombuffer(bytes(HEADER_BYTES) + payload, lay.dtype)[0]
        values = cls.unpacker.unpack(payload)
        k = 0
        for j, name in enumerate(cls.ordered_fieldnames):
            n = cls.lengths[j]  # values of the j-th wire field
            mine = row[name]
            if isinstance(values[k], bytes):
                assert bytes(mine) == values[k].rstrip(b"\x00"), (cls.msgname, name)
                k += 1
                continue
            theirs = values[k:k + n]
            k += n
            with np.errstate(invalid="ignore"):  # signalling NaNs quieten when widened
                got = np.atleast_1d(mine).astype(np.float64) if np.asarray(mine).dtype.kind == "f" \
                    else np.atleast_1d(mine).tolist()
            if isinstance(got, np.ndarray):
                with np.errstate(invalid="ignore"):
                    assert np.array_equal(got.view(np.uint64),
                                          np.asarray(theirs, np.float64).view(np.uint64)), name
            else:
                assert got == list(theirs), (cls.msgname, name)
        assert list(lay.dtype.names[-len(cls.fieldnames):]) == list(cls.fieldnames)


def test_dialect_module_names():
    assert dialect_module("ardupilotmega") is v20
    assert dialect_module("ardupilotmega", mavlink2=False) is v10
    assert dialect_module(v10) is v10


def test_half_floats_widened_as_struct_does():
    bits = np.arange(1 << 16, dtype="<u2")
    mine = half_to_float(bits)
    theirs = np.array(struct.unpack(f"<{1 << 16}e", bits.tobytes()))
    assert np.array_equal(mine.view(np.uint64), theirs.view(np.uint64))
    assert half_to_float(np.array([1.5], np.float16)).tolist() == [1.5]
