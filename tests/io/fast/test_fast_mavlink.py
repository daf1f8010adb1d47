"""decode_tlog against pymavlink's mavlogfile: real, simulated, crafted and corrupted tlogs."""

from __future__ import annotations

import struct

import numpy as np
import pymavlink.dialects.v10.ardupilotmega as v10
import pymavlink.dialects.v20.ardupilotmega as v20
import pytest
from fast_reference import TLOG_TYPES, compare_tlog, pymavlink_tlog
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fprlog.errors import LogFormatError
from fprlog.io.fast import decode_tlog

REAL_TLOGS = ("dronekit_flight_replay.tlog", "arduplane_sitl_vtol.tlog")
STAMP = 1_700_000_000_000_000  # µs, 2023


def _record(packet: bytes, usec: int) -> bytes:
    return struct.pack(">Q", usec) + packet


_REFERENCE: dict = {}


def _reference(path, module):
    """pymavlink's messages, read once per (file version, dialect)."""
    key = (str(path), path.stat().st_mtime_ns, path.stat().st_size, module.__name__)
    if key not in _REFERENCE:
        _REFERENCE[key] = pymavlink_tlog(path, module)
    return _REFERENCE[key]


def _check(path, module=v20, **kw):
    res = decode_tlog(path, mavlink2=module is v20, **kw)
    msgs = _reference(path, module)
    assert compare_tlog(res, msgs) == []
    return res, msgs


@pytest.mark.realdata
@pytest.mark.parametrize("name", REAL_TLOGS)
def test_real_tlog_every_field_equals_pymavlink(real_log, name):
    res, msgs = _check(real_log(name))
    assert res.total_messages == len(msgs) > 20000
    assert set(TLOG_TYPES) & set(res.messages) >= {"ATTITUDE", "HEARTBEAT", "PARAM_VALUE"}


@pytest.mark.realdata
def test_dronekit_corrupt_packets_counted_as_pymavlink(real_log):
    res, msgs = _check(real_log("dronekit_flight_replay.tlog"), types=list(TLOG_TYPES))
    assert res.bad_data == 1314 == sum(m.get_type() == "BAD_DATA" for m in msgs)
    assert res.bad_crc == 1314 and sum(res.bad_crc_ids.values()) == 1314
    assert set(res.messages) == set(TLOG_TYPES)  # requested types only, empty ones included
    assert len(res.messages["HIGHRES_IMU"]) == 0 and res.counts["RAW_IMU"] > 2800


def test_sim_tlog_equals_pymavlink_v20_and_v10(sim_logs):
    res, _ = _check(sim_logs["tlog"])
    assert res.counts["RAW_IMU"] == 6001 and res.bad_data == 0
    assert res.messages["GPS_RAW_INT"].dtype.names[-1] == "yaw"  # MAVLink 2 extension field
    old, _ = _check(sim_logs["tlog"], module=v10)
    assert "yaw" not in old.messages["GPS_RAW_INT"].dtype.names
    assert np.array_equal(old.messages["GPS_RAW_INT"]["lat"], res.messages["GPS_RAW_INT"]["lat"])


def test_text_fields_decoded_like_pymavlink(sim_logs):
    res = decode_tlog(sim_logs["tlog"], ["STATUSTEXT", "PARAM_VALUE"])
    msgs = [m for m in _reference(sim_logs["tlog"], v20) if m.get_type() == "STATUSTEXT"]
    assert res.text("STATUSTEXT", "text") == [m.text for m in msgs]
    assert any(t.startswith("ArduPlane") for t in res.text("STATUSTEXT", "text"))


def _crafted(path):
    mav = v20.MAVLink(None, srcSystem=7, srcComponent=1)
    signer = v20.MAVLink(None, srcSystem=9, srcComponent=2)
    signer.signing.secret_key = bytes(range(32))
    signer.signing.sign_outgoing = True
    signer.signing.link_id = 3
    gps = v20.MAVLink_gps_raw_int_message(1, 3, 1, 2, 3, 4, 5, 6, 7, 8, alt_ellipsoid=99, h_acc=5)
    parts = [
        gps.pack(mav),                                                  # extensions set
        v20.MAVLink_gps_raw_int_message(0, 0, 0, 0, 0, 0, 0, 0, 0, 0).pack(mav),  # trimmed zeros
        gps.pack(mav, force_mavlink1=True),                             # MAVLink 1
        v20.MAVLink_attitude_message(5, 0.1, -0.2, 3.0, 0, 0, 0).pack(signer),   # signed
        v20.MAVLink_statustext_message(4, b"hello\x00junk").pack(signer),
    ]
    bad_flags = bytearray(v20.MAVLink_heartbeat_message(1, 3, 0, 0, 4, 3).pack(mav))
    bad_flags[2] = 0x02
    unknown = bytearray(v20.MAVLink_heartbeat_message(1, 3, 0, 0, 4, 3).pack(mav))
    unknown[7:10] = (60000).to_bytes(3, "little")
    parts += [bytes(bad_flags), bytes(unknown), b"garbage!", parts[0], parts[0]]
    path.write_bytes(b"".join(_record(p, STAMP + 1000 * k) for k, p in enumerate(parts)))
    return path


def test_signed_truncated_extensions_flags_unknown(tmp_path):
    res, msgs = _check(_crafted(tmp_path / "crafted.tlog"))
    g = res.messages["GPS_RAW_INT"]
    # v2, zero-trimmed v2, v1 (pymavlink packs the extension bytes too), and after the
    # garbage only the second copy: the first one's stamp and header went into BAD_DATA
    assert g["alt_ellipsoid"].tolist() == [99, 0, 99, 99]
    assert g["_version"].tolist() == [2, 2, 1, 2]
    assert g["_index"].tolist() == [0, 1, 2, 8]
    att = res.messages["ATTITUDE"]
    assert att["_incompat_flags"].tolist() == [1] and att["_sysid"].tolist() == [9]
    assert res.text("STATUSTEXT", "text") == ["hello"]
    assert res.bad_flags == 1 and res.unknown == {60000: 1} and res.bad_prefix >= 1


def test_timestamp_rescan_after_bad_data(tmp_path):
    """After a BAD_DATA, a stamp more than 3 days off is searched for byte by byte
    (mavlogfile.scan_timestamp), which realigns on the next record here."""
    mav = v20.MAVLink(None, srcSystem=1, srcComponent=1)
    hb = v20.MAVLink_heartbeat_message(1, 3, 0, 0, 4, 3).pack(mav)
    bad_crc = bytearray(hb)
    bad_crc[-1] ^= 0xFF
    data = (_record(hb, STAMP) + _record(bytes(bad_crc), STAMP + 5) + b"\x00\x01\x02"
            + _record(hb, STAMP + 10) + _record(hb, STAMP + 20))
    path = tmp_path / "rescan.tlog"
    path.write_bytes(data)
    res, msgs = _check(path)
    assert res.bad_data == res.bad_crc == 1
    assert res.messages["HEARTBEAT"]["_time_us"].tolist() == [STAMP, STAMP + 10, STAMP + 20]


def _mutate(data: bytes, kind: str, rng: np.random.Generator) -> bytes:
    d = bytearray(data)
    if kind == "bitflips":
        for i in rng.integers(0, len(d), 25):
            d[i] ^= 1 << int(rng.integers(8))
    elif kind == "garbage":
        for _ in range(6):
            i = int(rng.integers(len(d)))
            d[i:i] = rng.integers(0, 256, int(rng.integers(1, 300)), dtype=np.uint8).tobytes()
    elif kind == "overwrite":
        for _ in range(10):
            i = int(rng.integers(len(d) - 8))
            d[i:i + 8] = rng.integers(0, 256, 8, dtype=np.uint8).tobytes()
    elif kind == "truncate":
        d = d[:int(rng.integers(len(d) // 2, len(d)))] + b"\xfe\xfd\x09"
    return bytes(d)


KINDS = ("bitflips", "garbage", "overwrite", "truncate")


@pytest.mark.fuzz
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("source", ("real", "sim"))
def test_corrupt_copies_resync_like_pymavlink(real_log, sim_logs, tmp_path, kind, source):
    src = real_log("dronekit_flight_replay.tlog") if source == "real" else sim_logs["tlog"]
    rng = np.random.default_rng(KINDS.index(kind) + 10 * (source == "sim"))
    path = tmp_path / f"{kind}.tlog"
    path.write_bytes(_mutate(src.read_bytes()[:40_000], kind, rng))
    res, msgs = _check(path, chunk_bytes=4096)
    good = sum(m.get_type() != "BAD_DATA" for m in msgs)
    assert good == sum(res.counts.values()) + sum(res.unknown.values()) > 300


@pytest.mark.fuzz
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cuts=st.lists(st.tuples(st.integers(0, 9_999), st.binary(max_size=40)), max_size=6),
       flips=st.lists(st.tuples(st.integers(0, 9_999), st.integers(0, 7)), max_size=10))
def test_fuzz_edits_match_pymavlink(sim_logs, tmp_path, cuts, flips):
    d = bytearray(sim_logs["tlog"].read_bytes()[5_000:15_000])
    for i, bit in flips:
        d[i] ^= 1 << bit
    for i, junk in sorted(cuts, reverse=True):
        d[i:i] = junk
    path = tmp_path / "fuzz.tlog"
    path.write_bytes(bytes(d))
    _check(path, chunk_bytes=4096)


def test_windows_give_the_same_columns(sim_logs):
    whole = decode_tlog(sim_logs["tlog"])
    small = decode_tlog(sim_logs["tlog"], chunk_bytes=4096)
    assert small.stats["windows"] > 100 and whole.stats["windows"] == 1
    assert whole.counts == small.counts
    for name, arr in whole.messages.items():
        assert arr.tobytes() == small.messages[name].tobytes(), name


def test_comparison_catches_a_one_bit_change(sim_logs):
    res = decode_tlog(sim_logs["tlog"], ["ATTITUDE"])
    msgs = _reference(sim_logs["tlog"], v20)
    res.messages["ATTITUDE"]["roll"][7] = np.nextafter(res.messages["ATTITUDE"]["roll"][7], 1)
    assert compare_tlog(res, msgs) == ["ATTITUDE.roll differs"]


def test_requested_types_only_and_bad_names(sim_logs, tmp_path):
    res = decode_tlog(sim_logs["tlog"], "RAW_IMU")
    assert list(res.messages) == ["RAW_IMU"] and res.counts["ATTITUDE"] == 1201
    assert res.nbytes == res.messages["RAW_IMU"].nbytes
    with pytest.raises(ValueError, match="NOT_A_MESSAGE"):
        decode_tlog(sim_logs["tlog"], ["NOT_A_MESSAGE"])
    with pytest.raises(LogFormatError, match="missing.tlog"):
        decode_tlog(tmp_path / "missing.tlog")
    empty = tmp_path / "empty.tlog"
    empty.write_bytes(b"")
    assert decode_tlog(empty).total_messages == 0
