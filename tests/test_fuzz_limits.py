"""Input limits: long logs, 1 kHz IMUs, tiny logs, several vehicles in one tlog.

Each is either handled (the numbers checked) or refused with a reason naming the file.
"""

from __future__ import annotations

import json
import pathlib
import struct
import subprocess
import sys
import time
import tracemalloc

import numpy as np
import pytest

import fuzz_support as fs
from fprlog.errors import InsufficientDataError, LogFormatError, MissingStreamError
from fprlog.flightlog import FlightLog, Stream
from fprlog.io import read_log
from fprlog.prepare import prepare
from fprlog.sim import simulate_flight
from fprlog.sim.writers import write_log


@pytest.fixture(scope="module")
def sim_dir(tmp_path_factory) -> pathlib.Path:
    d = tmp_path_factory.mktemp("limits")
    fs.simulated_seeds(d)
    return d


# ------------------------------------------------------------------ high IMU rates

@pytest.fixture(scope="module")
def fast_imu(tmp_path_factory) -> dict[str, pathlib.Path]:
    d = tmp_path_factory.mktemp("khz")
    flight = simulate_flight("copter", seed=5, imu_rate=1000.0, duration_s=4.0)
    return {ext: write_log(flight, d / f"khz{ext}")[0] for ext in (".bin", ".tlog")}


@pytest.mark.parametrize("ext", [".bin", ".tlog"])
def test_1khz_imu_is_read_at_its_rate(fast_imu, ext):
    flog = read_log(fast_imu[ext])
    imu = flog.imu[0]
    assert len(imu) == 4001 and imu.repairs.total_dropped() == 0
    assert imu.median_rate_hz == pytest.approx(1000.0, rel=1e-3)
    prepared = prepare(flog)
    assert prepared.t_imu.size == 4001 and np.all(np.diff(prepared.t_imu) > 0)


# ------------------------------------------------------------------ tiny logs

@pytest.mark.parametrize("name", ["sim_plane.tlog", "sim_plane.bin", "sim_plane.csv"])
def test_tiny_logs_are_read_or_refused_with_a_reason(sim_dir, tmp_path, name):
    """The first 1, 2, 5, 20 and 60 records of a log: nothing decodable is a
    LogFormatError; a readable stub that cannot be prepared says what is missing."""
    blob = (sim_dir / name).read_bytes()
    fmt = fs.format_of(name)
    recs = fs._records(blob, fmt)
    header = 0 if fmt != "dataflash" else sum(r.kind == 0x80 for r in recs)
    seen = set()
    for k in (1, 2, 5, 20, 60):
        end = recs[header + k - 1].start + recs[header + k - 1].length
        p = tmp_path / f"tiny{k}{pathlib.Path(name).suffix}"
        p.write_bytes(blob[:end])
        try:
            flog = read_log(p)
        except LogFormatError as exc:
            assert p.name in str(exc) and "\n" not in str(exc)
            seen.add("refused")
            continue
        try:
            out = prepare(flog)
        except (MissingStreamError, InsufficientDataError) as exc:
            assert p.name in str(exc) and ("IMU" in str(exc) or "GPS" in str(exc)), str(exc)
            seen.add("cannot prepare")
            continue
        assert out.t_imu.size >= 2 and out.t_gps.size >= 1
        seen.add("prepared")
    assert "prepared" in seen and len(seen) >= 2, seen


def test_prepare_refuses_a_single_imu_sample():
    imu = Stream("imu", [1.0], {c: np.zeros(1) for c in
                                ("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z")})
    gps = Stream("gps", [1.0], {"lat": [47.0], "lon": [8.0], "height": [500.0],
                                "fix_type": [3]})
    with pytest.raises(MissingStreamError, match="fewer than 2 valid samples"):
        prepare(FlightLog(path="one.csv", format="csv", imu=[imu], gps=[gps]))


# ------------------------------------------------------------------ several vehicles

def _restamp_sysid(blob: bytes, sysid: int, shift_us: int = 0) -> list[bytes]:
    """The tlog's records with the sender system id replaced (CRC recomputed)."""
    out = []
    for rec in fs.tlog_records(blob):
        buf = bytearray(blob[rec.start:rec.start + rec.length])
        local = fs.Record(0, rec.length, rec.kind, rec.body, rec.body_len, extra=rec.extra)
        buf[8 + (3 if buf[8] == 0xFE else 5)] = sysid
        fs.fix_tlog_crc(buf, local)
        (wall,) = struct.unpack_from(">Q", buf, 0)
        struct.pack_into(">Q", buf, 0, wall + shift_us)
        out.append(bytes(buf))
    return out


def test_tlog_with_two_vehicles_keeps_the_first_autopilot(sim_dir, tmp_path):
    """Copter (system 1, its HEARTBEAT heard 1 ms before the plane's) and plane (system
    2) on one link, plus a ground station (255, MAV_AUTOPILOT_INVALID) heard first; the
    plane sends more. The copter's streams are
    exactly those of its own log; the others are counted in meta["other_sources"]."""
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    copter = _restamp_sysid((sim_dir / "sim_copter.tlog").read_bytes(), 1)
    plane = _restamp_sysid((sim_dir / "sim_plane.tlog").read_bytes(), 2, shift_us=1000)
    plane = plane + plane[len(plane) // 2:]      # the plane is the busier sender
    gcs = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    hb = gcs.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    first_wall = struct.unpack_from(">Q", copter[0])[0] - 10
    records = [struct.pack(">Q", first_wall) + hb.pack(gcs)]
    records += sorted(copter + plane, key=lambda r: struct.unpack_from(">Q", r)[0])
    p = tmp_path / "two.tlog"
    p.write_bytes(b"".join(records))
    flog, alone = read_log(p), read_log(sim_dir / "sim_copter.tlog")
    assert flog.meta["system_id"] == 1 and flog.meta["vehicle_type"] == "quadrotor"
    others = flog.meta["other_sources"]
    assert set(others) == {"2:1", "255:190"} and others["255:190"] == 1
    assert others["2:1"] == len(plane)
    np.testing.assert_array_equal(flog.imu[0].stack(("gyro_x", "accel_z")),
                                  alone.imu[0].stack(("gyro_x", "accel_z")))
    assert len(flog.gps[0]) == len(alone.gps[0]) and flog.corrupt_packets == 0


# ------------------------------------------------------------------ long logs

def repeat_dataflash(blob: bytes, repeats: int) -> bytes:
    """A DataFlash log ``repeats`` times as long: its data records again and again, with
    TimeUS shifted each time by the log's span (a synthetic long flight)."""
    recs, fmts = fs.dataflash_records(blob)
    head = [r for r in recs if r.name in ("FMT", "MSG", "PARM", "MODE")]
    data = [r for r in recs if r.name not in ("FMT", "MSG", "PARM", "MODE")]
    tpos = []
    for r in data:
        fields = fs.dataflash_fields(r, fmts)
        tpos.append(next(o - r.start for n, o, _ in fields if n == "TimeUS"))
    t = [struct.unpack_from("<Q", blob, r.start + o)[0] for r, o in zip(data, tpos)]
    span = max(t) - min(t) + 20_000
    chunks = [blob[r.start:r.start + r.length] for r in head]
    for k in range(repeats):
        for r, o in zip(data, tpos):
            b = bytearray(blob[r.start:r.start + r.length])
            struct.pack_into("<Q", b, o, struct.unpack_from("<Q", b, o)[0] + k * span)
            chunks.append(bytes(b))
    return b"".join(chunks)


_MEASURE = """
import json, resource, sys, time
from fprlog.io import read_log
from fprlog.prepare import prepare
t = time.perf_counter()
flog = read_log(sys.argv[1])
read_s = time.perf_counter() - t
p = prepare(flog)
print(json.dumps({"read_s": read_s, "total_s": time.perf_counter() - t,
                  "imu": len(flog.imu[0]), "span_s": flog.imu[0].duration,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def measure_read(path: pathlib.Path) -> dict:
    """Read and prepare ``path`` in a fresh interpreter: time (s) and peak RSS (MB)."""
    out = subprocess.run([sys.executable, "-c", _MEASURE, str(path)], check=True,
                         capture_output=True, text=True, timeout=1800)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_repeated_dataflash_is_a_continuous_long_flight(sim_dir, tmp_path):
    blob = (sim_dir / "sim_plane.bin").read_bytes()
    base = read_log(sim_dir / "sim_plane.bin")
    p = tmp_path / "x5.bin"
    p.write_bytes(repeat_dataflash(blob, 5))
    flog = read_log(p)
    assert len(flog.imu[0]) == 5 * len(base.imu[0])
    assert flog.imu[0].repairs.total_dropped() == 0 and len(flog.imu[0].repairs.gaps) == 0
    assert flog.imu[0].duration == pytest.approx(5 * base.imu[0].duration + 4 * 0.02, abs=1e-3)


def test_three_hour_flight_prepares_in_bounded_time_and_memory():
    """A 3-hour flight at 100 Hz (1.08 million IMU samples) through timestamp cleaning
    and prepare: seconds, and memory a small multiple of the data itself."""
    n = 3 * 3600 * 100
    t = 100.0 + np.arange(n) * 0.01
    t[n // 3] += 5e5                      # one damaged stamp, far in the future
    rng = np.random.default_rng(0)
    imu = Stream("imu", t, {c: rng.normal(size=n) for c in
                            ("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z")})
    tg = 100.0 + np.arange(n // 20) * 0.2
    gps = Stream("gps", tg, {"lat": 47.0 + 1e-6 * np.arange(tg.size), "lon": np.full(tg.size, 8.0),
                             "height": np.full(tg.size, 500.0), "fix_type": np.full(tg.size, 3)})
    flog = FlightLog(path="long.bin", format="dataflash", imu=[imu], gps=[gps])
    data_mb = 7 * n * 8 / 1e6
    tracemalloc.start()
    t0 = time.perf_counter()
    out = prepare(flog)
    elapsed = time.perf_counter() - t0
    peak_mb = tracemalloc.get_traced_memory()[1] / 1e6
    tracemalloc.stop()
    assert out.t_imu.size == n - 1 and out.duration == pytest.approx(3 * 3600 - 0.01)
    assert elapsed < 20.0
    assert peak_mb < 6 * data_mb, (peak_mb, data_mb)


@pytest.mark.slow
@pytest.mark.parametrize("hours", [1.0])
def test_hour_long_dataflash_log_reads_in_bounded_time_and_memory(sim_dir, tmp_path, hours):
    """The slow study: a DataFlash log of ``hours`` (the 8 s simulated flight repeated),
    read and prepared in a fresh interpreter."""
    blob = (sim_dir / "sim_plane.bin").read_bytes()
    p = tmp_path / "long.bin"
    p.write_bytes(repeat_dataflash(blob, int(hours * 3600 / 8.02)))
    got = measure_read(p)
    print(f"\n{hours} h DataFlash, {p.stat().st_size / 1e6:.0f} MB: {got}")
    assert got["span_s"] > hours * 3600 - 10
    assert got["peak_rss_mb"] < 2000 and got["total_s"] < 900
