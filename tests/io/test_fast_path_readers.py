"""The tlog and DataFlash readers' fast path (fprlog.io.fast) against their pymavlink path.

Every FlightLog read with the fast decoder must equal the one read with pymavlink
(``decoder="pymavlink"``): every stream's time and columns bit for bit (same dtype,
NaN where NaN), repairs, notes, corrupt-packet count, params and meta (but the
``decoder`` key that says which path ran), on the real logs, fresh simulator logs
and damaged copies of both.
"""

from __future__ import annotations

import math
import os
import pathlib
import struct
import tempfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v10 import ardupilotmega as v10
from pymavlink.dialects.v20 import ardupilotmega as v20

from fprlog.errors import LogFormatError
from fprlog.io import read_log
from fprlog.io._mavlink_common import DECODER_ENV, decoder_choice
from fprlog.io.dataflash import DataFlashReader
from fprlog.io.tlog import TlogReader

REAL = ("dronekit_flight_replay.tlog", "arduplane_sitl_vtol.tlog", "dkla_log171.bin",
        "uob_2023-07-06_10-12-18.bin")
KINDS = ("bitflips", "garbage", "zeros", "truncate")
STAMP = 1_700_000_000_000_000  # µs


def _reader(path, decoder):
    return (TlogReader if str(path).endswith(".tlog") else DataFlashReader)(decoder)


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, dict) and isinstance(b, dict):
        return list(a) == list(b) and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return type(a) is type(b) and a == b


def _stream_diff(x, y, where: str) -> list[str]:
    out = [f"{where}.{k}" for k in ("kind", "source", "instance")
           if getattr(x, k) != getattr(y, k)]
    if x.time.dtype != y.time.dtype or x.time.tobytes() != y.time.tobytes():
        out.append(f"{where}.time")
    if list(x.columns) != list(y.columns):
        out.append(f"{where} columns {list(x.columns)} vs {list(y.columns)}")
    for k, v in x.columns.items():
        w = y.columns.get(k)
        if w is None or v.dtype != w.dtype or v.tobytes() != w.tobytes():
            out.append(f"{where}.{k}")
    if x.repairs.as_dict() != y.repairs.as_dict():
        out.append(f"{where}.repairs {x.repairs.as_dict()} vs {y.repairs.as_dict()}")
    if not _same(x.notes, y.notes):
        out.append(f"{where}.notes {x.notes} vs {y.notes}")
    return out


def flightlog_diff(a, b) -> list[str]:
    """Everything that differs between two FlightLogs (bit-level for arrays); [] if equal."""
    sa, sb = dict(a.streams()), dict(b.streams())
    out = [] if list(sa) == list(sb) else [f"streams {list(sa)} vs {list(sb)}"]
    for k in sa.keys() & sb.keys():
        out += _stream_diff(sa[k], sb[k], k)
    for k in ("format", "corrupt_packets", "notes", "params"):
        if not _same(getattr(a, k), getattr(b, k)):
            out.append(f"{k}: {getattr(a, k)!r:.200} vs {getattr(b, k)!r:.200}")
    ma = {k: v for k, v in a.meta.items() if k != "decoder"}
    mb = {k: v for k, v in b.meta.items() if k != "decoder"}
    out += [f"meta[{k!r}]: {ma.get(k)!r} vs {mb.get(k)!r}" for k in ma.keys() | mb.keys()
            if not _same(ma.get(k), mb.get(k))]
    return out


def _both(path, expect_fast: bool = True):
    fast = _reader(path, "fast").read(path)
    slow = _reader(path, "pymavlink").read(path)
    assert slow.meta["decoder"] == "pymavlink"
    if expect_fast:
        assert fast.meta["decoder"] == "fast"
    assert flightlog_diff(fast, slow) == []
    return fast, slow


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    """Fresh simulator logs: {(profile, fmt): path} for a plane and a copter, 60 s."""
    from fprlog.sim.flight import simulate_flight
    from fprlog.sim.writers import write_log

    d = tmp_path_factory.mktemp("fast_path_sim")
    out = {}
    for profile, seed in (("plane", 3), ("copter", 4)):
        flight = simulate_flight(profile, seed=seed, duration_s=60.0)
        for fmt in ("tlog", "bin"):
            out[(profile, fmt)] = write_log(flight, d / f"{profile}.{fmt}", fmt)[0]
    return out


@pytest.mark.realdata
@pytest.mark.parametrize("name", REAL)
def test_real_logs_equal_pymavlink_path(real_log, name):
    fast, slow = _both(real_log(name))
    assert sum(len(s) for _, s in fast.streams()) > 1000
    if name.startswith("dronekit"):
        assert fast.corrupt_packets == 1315 and fast.meta["other_sources"] == {"255:0": 1760,
                                                                                "51:68": 2740}
    if name.startswith("uob"):
        assert fast.corrupt_packets == 1 and "last record lacks" in " ".join(fast.notes)


@pytest.mark.parametrize("key", [("plane", "tlog"), ("plane", "bin"), ("copter", "tlog"),
                                 ("copter", "bin")])
def test_simulator_logs_equal_pymavlink_path(sim, key):
    fast, _ = _both(sim[key])
    assert len(fast.imu[0]) > 1000 and len(fast.gps[0]) > 100 and fast.params


def _mutate(data: bytes, kind: str, rng: np.random.Generator) -> bytes:
    d = bytearray(data)
    lo = 2000
    if kind == "bitflips":
        for i in rng.integers(lo, len(d), 40):
            d[int(i)] ^= 1 << int(rng.integers(8))
    elif kind == "garbage":
        for _ in range(5):
            i = int(rng.integers(lo, len(d)))
            d[i:i] = rng.integers(0, 256, int(rng.integers(1, 300)), dtype=np.uint8).tobytes()
    elif kind == "zeros":
        i = int(rng.integers(lo, len(d) - 2000))
        d[i:i + 1024] = bytes(1024)
    else:
        d = d[:int(rng.integers(len(d) // 2, len(d)))]
    return bytes(d)


@pytest.mark.fuzz
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("source", ["dronekit_flight_replay.tlog", "dkla_log171.bin",
                                    ("plane", "tlog"), ("copter", "bin")])
def test_damaged_copies_equal_pymavlink_path(real_log, sim, tmp_path, kind, source):
    src = sim[source] if isinstance(source, tuple) else real_log(source)
    rng = np.random.default_rng(KINDS.index(kind) + 7 * len(str(source)))
    path = tmp_path / f"{kind}{src.suffix}"
    path.write_bytes(_mutate(src.read_bytes()[:250_000], kind, rng))
    fast, slow = _both(path, expect_fast=False)
    # the fast path handles these: pymavlink is only the fallback
    assert fast.meta["decoder"] == "fast"
    if kind != "truncate":
        assert fast.corrupt_packets > 0


def _gps(mod, **ext):
    return mod.MAVLink_gps_raw_int_message(5_000_000, 3, 473_977_420, 85_455_940, 500_000,
                                           120, 150, 1500, 9000, 10, **ext)


def _crafted_tlog(path, tail: bytes = b""):
    """HEARTBEAT, then GPS_RAW_INT as MAVLink 1 (no extensions) and MAVLink 2 (with them)."""
    m1, m2 = v10.MAVLink(None, 1, 1), v20.MAVLink(None, 1, 1)
    m2.WIRE_PROTOCOL_VERSION = "2.0"
    hb = v20.MAVLink_heartbeat_message(1, 3, 0, 0, 4, 3)
    recs = [(hb.pack(m2), 0)]
    for k in range(10):
        if k % 2:
            msg = _gps(v20, alt_ellipsoid=510_000, h_acc=1500, v_acc=2500, vel_acc=300,
                       hdg_acc=0, yaw=0)
            recs.append((msg.pack(m2), k))
        else:
            recs.append((_gps(v10).pack(m1), k))
    data = b"".join(struct.pack(">Q", STAMP + 200_000 * k) + p for p, k in recs)
    path.write_bytes(data + tail)
    return path


def test_extension_fields_of_mavlink1_packets_are_not_sent(tmp_path):
    """pymavlink's v20 dialect zero-pads a MAVLink 1 packet's extension fields: both paths
    read those zeros as "not sent" (NaN before the unit conversions)."""
    path = _crafted_tlog(tmp_path / "v1v2.tlog")
    fast, slow = _both(path)
    gps = fast.gps[0]
    v1 = np.arange(len(gps)) % 2 == 0
    assert len(gps) == 10
    assert np.all(np.isnan(gps["h_acc"][v1])) and np.all(gps["h_acc"][~v1] == 1.5)
    assert np.all(np.isnan(gps["s_acc"][v1])) and np.all(gps["s_acc"][~v1] == 0.3)
    from fprlog.io import tlog

    raw = tlog._scan_fast(path)
    assert np.isnan(raw.cols["GPS_RAW_INT"]["h_acc"][v1]).all()
    from fprlog.io.fast import decode_tlog

    assert (decode_tlog(path, ["GPS_RAW_INT"]).messages["GPS_RAW_INT"]["h_acc"][v1] == 0).all()


def test_unlocatable_tail_falls_back_to_pymavlink(tmp_path):
    """A file ending in a message of an id the dialect lacks: the fast path cannot tell where
    it ended, so the reader decodes the file with pymavlink (same FlightLog)."""
    assert 12345 not in v20.mavlink_map
    unknown = b"\xfd\x01\x00\x00\x07\x01\x01\x39\x30\x00\x00\xaa\xbb"  # id 12345: no CRC check
    path = _crafted_tlog(tmp_path / "unknown_tail.tlog", struct.pack(">Q", STAMP + 9_000_000)
                         + unknown)
    fast, slow = _both(path, expect_fast=False)
    assert fast.meta["decoder"] == "pymavlink" and len(fast.gps[0]) == 10


def test_cut_last_record_counted_alike(tmp_path):
    path = _crafted_tlog(tmp_path / "cut.tlog")
    data = path.read_bytes()
    path.write_bytes(data + data[:8 + 11])   # a stamp and a piece of the HEARTBEAT
    fast, _ = _both(path)
    assert fast.corrupt_packets == 1 and "the last 19 bytes" in fast.notes[0]


def test_redefined_dataflash_type_falls_back_to_dfreader(sim, tmp_path):
    """A type defined by two different FMT records: DFReader's result depends on its parse
    order, so the fast path declines and the reader uses DFReader."""
    from fprlog.io.fast import decode_dataflash

    src = sim[("copter", "bin")]
    imu = decode_dataflash(src, ["IMU"]).formats["IMU"]
    body = struct.pack("<BB4s16s64s", imu.type, 19, b"IMU", b"Qfff", b"TimeUS,A,B,C")
    path = tmp_path / "redefined.bin"
    path.write_bytes(src.read_bytes() + b"\xa3\x95\x80" + body)
    flog = DataFlashReader().read(path)
    assert flog.meta["decoder"] == "pymavlink" and len(flog.attitude) > 500


def test_decoder_choice_from_keyword_and_environment(sim, monkeypatch):
    path = sim[("plane", "tlog")]
    monkeypatch.delenv(DECODER_ENV, raising=False)
    assert decoder_choice() == "fast" and decoder_choice("pymavlink") == "pymavlink"
    assert read_log(path).meta["decoder"] == "fast"
    monkeypatch.setenv(DECODER_ENV, "pymavlink")
    assert read_log(path).meta["decoder"] == "pymavlink"
    assert read_log(sim[("plane", "bin")]).meta["decoder"] == "pymavlink"
    assert TlogReader("fast").read(path).meta["decoder"] == "fast"   # the keyword wins
    monkeypatch.setenv(DECODER_ENV, "quick")
    with pytest.raises(ValueError, match="FPRLOG_DECODER='quick'"):
        decoder_choice()
    with pytest.raises(LogFormatError, match="FPRLOG_DECODER"):
        read_log(path)
    assert os.environ[DECODER_ENV] == "quick"


def _outcome(path, decoder):
    try:
        return _reader(path, decoder).read(path)
    except LogFormatError as exc:
        return f"LogFormatError: {exc}"


@pytest.mark.fuzz
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(blob=st.binary(min_size=0, max_size=1500),
       kind=st.sampled_from(["tlog", "bin"]), seed=st.integers(0, 3))
def test_arbitrary_bytes_read_alike(blob, kind, seed):
    """Random bytes after a valid start (a few good records of a simulator log): both paths
    give the same FlightLog, or the same one-line error."""
    from fprlog.sim.writers import write_log

    if kind not in _SMALL:
        from fprlog.sim.flight import simulate_flight

        d = pathlib.Path(tempfile.mkdtemp(prefix="fprlog_fastpath_"))
        flight = simulate_flight("plane", seed=5, duration_s=2.0)
        _SMALL[kind] = write_log(flight, d / f"small.{kind}", kind)[0].read_bytes()
    head = _SMALL[kind][:[400, 3000, 9000, len(_SMALL[kind])][seed]]
    with tempfile.TemporaryDirectory() as d:
        path = pathlib.Path(d) / f"case.{kind}"
        path.write_bytes(head + blob)
        fast, slow = _outcome(path, "fast"), _outcome(path, "pymavlink")
    if isinstance(fast, str) or isinstance(slow, str):
        assert fast == slow
    else:
        assert flightlog_diff(fast, slow) == []


_SMALL: dict[str, bytes] = {}
