"""Mutation fuzzing of every reader (bounded for CI) and regression tests for what it found.

Every mutated log must end in a read that keeps the FlightLog invariants (times
finite and increasing, no NaN kept in IMU / attitude / airspeed, repairs counted)
or in an FprlogError with a one-line message naming the file; never another
exception, an FprlogError wrapping a bug in fprlog's own code, or a case running
past its time limit. ``benchmarks/fuzz_readers.py`` runs the same cases at length.
"""

from __future__ import annotations

import os
import pathlib
import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fuzz_support as fs
from fprlog.errors import LogFormatError
from fprlog.io import read_log
from fprlog.prepare import clean_timestamps, time_outliers
from fprlog.flightlog import Stream

# as tests/conftest.py has it ("from conftest import" may find tests/io/fast/conftest.py)
REAL_LOGS = pathlib.Path(os.environ.get(
    "FPRLOG_REAL_LOGS", pathlib.Path(__file__).resolve().parents[2] / "shared" / "real_logs"))
REAL = {"tlog": ["dronekit_flight_replay.tlog", "arduplane_sitl_vtol.tlog"],
        "dataflash": ["dkla_log171.bin", "uob_2023-07-06_10-12-18.bin"],
        "ulog": ["auterion_corrupt_unregistered_msg_id.ulg", "auterion_quadrotor_local.ulg",
                 "pyulog_sample_log_small.ulg"]}
CASE_LIMIT_S = 10.0
FUZZ = settings(max_examples=20, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])


@pytest.fixture(scope="session")
def sim_dir(tmp_path_factory) -> pathlib.Path:
    d = tmp_path_factory.mktemp("fuzz_seeds")
    fs.simulated_seeds(d)
    return d


@pytest.fixture(scope="session")
def seeds(sim_dir) -> dict[str, list[tuple[str, bytes]]]:
    """format -> [(name, bytes)]: the simulated logs and slices of the real logs present."""
    out: dict[str, list[tuple[str, bytes]]] = {f: [] for f in fs.FORMATS}
    for p in sorted(sim_dir.iterdir()):
        if p.suffix in (".tlog", ".bin", ".csv"):
            out[fs.format_of(p)].append((p.name, p.read_bytes()))
    for fmt, names in REAL.items():
        for n in names:
            if (REAL_LOGS / n).is_file():
                out[fmt].append((n, fs.real_seed_bytes(REAL_LOGS / n)))
    return out


def _run(path: pathlib.Path) -> fs.Outcome:
    with fs.time_limit(CASE_LIMIT_S):
        try:
            return fs.check_case(path)
        except fs.CaseTimeout:
            return fs.Outcome("hang", f"over {CASE_LIMIT_S} s")


@pytest.mark.fuzz
@pytest.mark.parametrize("fmt", fs.FORMATS)
def test_mutated_logs_read_or_refused(fmt, seeds, tmp_path):
    @FUZZ
    @given(data=st.data())
    def case(data):
        name, blob = data.draw(st.sampled_from(seeds[fmt]), label="seed")
        mutation = data.draw(st.sampled_from(sorted(fs.MUTATIONS)), label="mutation")
        key = data.draw(st.integers(0, 2**32 - 1), label="key")
        path = tmp_path / f"case{pathlib.Path(name).suffix}"
        path.write_bytes(fs.mutate(blob, mutation, key, fmt))
        out = _run(path)
        assert out.ok, (name, mutation, key, out)

    case()


@pytest.mark.fuzz
@given(blob=st.binary(min_size=1, max_size=3000),
       magic=st.sampled_from([b"", b"ULog\x01\x12\x35\x01", b"\xa3\x95\x80",
                              b"\x00\x05\xf0\x00\x00\x00\x00\x00\xfd", b"time_s,gyro_x\n"]))
@FUZZ
def test_arbitrary_bytes_behind_each_magic(blob, magic, tmp_path):
    path = tmp_path / "any.log"
    path.write_bytes(magic + blob)
    out = _run(path)
    assert out.ok, out


@pytest.mark.fuzz
def test_each_mutation_changes_the_log_and_keeps_it_bounded(seeds):
    for fmt, items in seeds.items():
        name, blob = items[0]
        for mutation in fs.MUTATIONS:
            out = fs.mutate(blob, mutation, 7, fmt)
            assert out != blob or mutation == "reorder_records", (fmt, mutation)
            assert 0 < len(out) <= 3 * len(blob) + 300_000, (fmt, mutation)
            assert out == fs.mutate(blob, mutation, 7, fmt)  # deterministic


def test_structure_aware_tlog_edits_pass_the_crc(sim_dir):
    """A NaN written into ATTITUDE with the CRC recomputed reaches the reader (no
    corrupt packet) and the sample is dropped and counted."""
    blob = (sim_dir / "sim_plane.tlog").read_bytes()
    buf = bytearray(blob)
    rec = next(r for r in fs.tlog_records(blob) if r.kind == 30)
    off = next(o for n, o, _ in fs.tlog_fields(rec) if n == "roll")
    buf[off:off + 4] = struct.pack("<f", float("nan"))
    fs.fix_tlog_crc(buf, rec)
    p = sim_dir.parent / "nan_att.tlog"
    p.write_bytes(bytes(buf))
    flog, base = read_log(p), read_log(sim_dir / "sim_plane.tlog")
    assert flog.corrupt_packets == 0
    assert len(flog.attitude) == len(base.attitude) - 1
    assert flog.attitude.repairs.invalid_values == 1


# ----------------------------------------------------------------- regressions: time stamps

def test_time_outliers_marks_isolated_runs_only():
    t = np.arange(40) * 0.1
    for idx, value in (([20], 1e6), ([20, 21, 22], 1e6), ([0], 1e6), ([39], 1e6),
                       ([38, 39], 5e5)):
        a = t.copy()
        a[idx] = value + np.arange(len(idx))
        np.testing.assert_array_equal(np.flatnonzero(time_outliers(a)), idx)
    reboot = np.concatenate([10 + t, t])               # the clock restarts: no outlier
    late = np.concatenate([t[:10], t[20:25], [1.0], t[25:]])   # one late sample: running max
    jitter = t + np.tile([0.0, 0.04], 20)
    for a in (reboot, late, jitter, t[::-1]):
        assert not time_outliers(a).any()
    assert not time_outliers(np.array([0.0, 1e9])).any()


def test_future_stamp_no_longer_drops_the_rest_of_the_stream():
    t = np.arange(1000) * 0.02
    t[300] = 4e9
    s = clean_timestamps(Stream("imu", t, {"x": np.arange(1000.0)}))
    assert len(s) == 999 and s.duration == pytest.approx(19.98)
    assert s.repairs.invalid_values == 1 and s.repairs.backward_timestamps == 0
    assert any("far out of line" in n for n in s.repairs.notes)


def _spike_imu_time(blob: bytes, fmt: str, delta_s: float) -> bytes:
    """Move the stamp of one IMU record in the middle of the log by ``delta_s``."""
    if fmt == "csv":
        lines = blob.splitlines(keepends=True)
        body = [i for i, ln in enumerate(lines) if ln[:1].isdigit()]
        k = body[len(body) // 2]
        cells = lines[k].split(b",")
        cells[0] = repr(float(cells[0]) + delta_s).encode()
        lines[k] = b",".join(cells)
        return b"".join(lines)
    buf = bytearray(blob)
    imu = [(r, f, fix) for r, f, fix in fs._field_sets(blob, fmt)
           if (fmt == "tlog" and r.kind == 27) or (fmt == "dataflash" and r.name == "IMU")]
    rec, fields, fix = imu[len(imu) // 2]
    name, off, code = fields[0]
    code = "<" + code
    (v,) = struct.unpack_from(code, buf, off)
    struct.pack_into(code, buf, off, v + int(delta_s * 1e6))
    fix(buf, rec)
    return bytes(buf)


@pytest.mark.parametrize("name", ["sim_plane.tlog", "sim_copter.bin", "sim_plane.csv"])
def test_one_far_future_imu_stamp_costs_one_sample(sim_dir, tmp_path, name):
    """Before: DataFlash and CSV lost the rest of the flight (running maximum); the tlog
    clock took the spike for a reboot and shifted the rest of the flight by 1e6 s."""
    base = read_log(sim_dir / name)
    p = tmp_path / name
    p.write_bytes(_spike_imu_time((sim_dir / name).read_bytes(), fs.format_of(p), 1e6))
    flog = read_log(p)
    assert len(flog.imu[0]) == len(base.imu[0]) - 1
    assert flog.imu[0].duration == pytest.approx(base.imu[0].duration)
    assert flog.imu[0].repairs.invalid_values == 1
    assert not flog.meta.get("reboots")


# ----------------------------------------------------------------- regressions: readers

def _ulog_small(real_log) -> bytes:
    return fs.real_seed_bytes(real_log("pyulog_sample_log_small.ulg"))


def _ulog_edit(blob: bytes, kind: str, old: bytes, new: bytes) -> bytes:
    """Replace ``old`` by ``new`` (same length) inside the first record of ``kind`` holding it."""
    recs, _ = fs.ulog_records(blob)
    rec = next(r for r in recs if r.kind == ord(kind) and old in blob[r.start:r.start + r.length])
    body = blob[rec.start:rec.start + rec.length].replace(old, new, 1)
    return blob[:rec.start] + body + blob[rec.start + rec.length:]


@pytest.mark.realdata
def test_ulog_damaged_parameter_type_is_skipped(real_log, tmp_path):
    blob = _ulog_small(real_log)
    p = tmp_path / "p.ulg"
    p.write_bytes(_ulog_edit(blob, "P", b"float ", b"flxat "))
    flog, base = read_log(p), read_log(real_log("pyulog_sample_log_small.ulg"))
    assert 0 < len(flog.params) == len(base.params) - 1
    assert any("parameter values were not finite numbers" in n for n in flog.notes)


@pytest.mark.realdata
def test_ulog_damaged_version_info_keeps_the_rest(real_log, tmp_path):
    blob = _ulog_small(real_log)
    p = tmp_path / "v.ulg"
    p.write_bytes(_ulog_edit(blob, "I", b"uint32_t ver_sw_release", b"uxnt32_t ver_sw_release"))
    flog = read_log(p)
    assert flog.meta["firmware"].startswith("PX4") and "v1." not in flog.meta["firmware"]
    assert len(flog.imu[0]) > 100


@pytest.mark.realdata
def test_ulog_damaged_field_name_skips_that_topic_only(real_log, tmp_path):
    blob = _ulog_small(real_log)
    p = tmp_path / "f.ulg"
    p.write_bytes(_ulog_edit(blob, "F", b"indicated_airspeed_m_s", b"inxicated_airspeed_m_s"))
    flog = read_log(p)
    assert flog.airspeed is None and len(flog.imu[0]) > 100 and flog.attitude is not None
    assert any("no field 'indicated_airspeed_m_s'" in n for n in flog.notes)


@pytest.mark.realdata
def test_ulog_nan_imu_samples_are_dropped_and_counted(real_log, tmp_path):
    blob = bytearray(_ulog_small(real_log))
    recs, defs = fs.ulog_records(bytes(blob))
    layout = dict((n, o) for n, o, _ in defs["sensor_combined"])
    hits = [r for r in recs if r.kind == ord("D") and r.name == "sensor_combined"][10:15]
    for r in hits:
        off = r.start + r.body + layout["gyro_rad[1]"]
        blob[off:off + 4] = struct.pack("<f", float("inf"))
    p = tmp_path / "n.ulg"
    p.write_bytes(bytes(blob))
    flog = read_log(p)
    base = read_log(real_log("pyulog_sample_log_small.ulg"))
    assert np.all(np.isfinite(flog.imu[0]["gyro_y"]))
    assert flog.imu[0].repairs.invalid_values == 5
    assert len(flog.imu[0]) < len(base.imu[0])


def test_pyulog_going_round_in_circles_is_stopped():
    from fprlog.io.ulog import _GuardedBytes, _NoProgress

    f = _GuardedBytes(b"0123456789", max_revisits=3)
    assert f.read(4) == b"0123"
    for _ in range(3):
        f.seek(2)
        f.read(2)
    f.seek(2)
    with pytest.raises(_NoProgress, match="byte 2"):
        f.read(2)
    g = _GuardedBytes(bytes(1000))
    assert sum(len(g.read(10)) for _ in range(100)) == 1000   # plain reading: no limit


@pytest.mark.realdata
def test_ulog_that_made_pyulog_loop_forever_is_refused_quickly(real_log, tmp_path):
    """Found by the long run (case 359 of seed 2): pyulog 1.3 seeks back past a record
    cut by the end of the file and loops forever in its definitions section."""
    blob = fs.real_seed_bytes(real_log("auterion_quadrotor_local.ulg"))
    p = tmp_path / "loop.ulg"
    p.write_bytes(fs.mutate(blob, "reorder_chunks", 2000365, "ulog"))
    with fs.time_limit(CASE_LIMIT_S):
        with pytest.raises(LogFormatError, match="loop.ulg: cannot parse ULog: the decoder went back"):
            read_log(p)


def test_dataflash_fmt_without_time_column_skips_that_message(sim_dir, tmp_path):
    blob = (sim_dir / "sim_plane.bin").read_bytes()
    recs, fmts = fs.dataflash_records(blob)
    imu_type = next(t for t, f in fmts.items() if f[1] == "IMU")
    fmt_rec = next(r for r in recs if r.kind == 0x80 and blob[r.start + 3] == imu_type)
    cols = blob[fmt_rec.start + 25:fmt_rec.start + 89].replace(b"TimeUS", b"TimeXX", 1)
    p = tmp_path / "t.bin"
    p.write_bytes(blob[:fmt_rec.start + 25] + cols + blob[fmt_rec.start + 89:])
    flog = read_log(p)
    assert flog.imu == [] and len(flog.gps[0]) > 10 and flog.attitude is not None
    assert any("IMU records skipped: their FMT has no TimeUS" in n for n in flog.notes)


@pytest.mark.parametrize("name", ["sim_copter.tlog", "sim_copter.bin"])
def test_infinite_parameter_value_is_skipped(sim_dir, tmp_path, name):
    """Before: int(inf) in the vehicle-type logic raised OverflowError."""
    blob = (sim_dir / name).read_bytes()
    fmt = fs.format_of(name)
    buf = bytearray(blob)
    hit = 0
    for rec, fields, fix in fs._field_sets(blob, fmt):
        for field_name, off, code in fields:
            if field_name in ("param_value", "Value"):
                buf[off:off + 4] = struct.pack("<f", float("inf"))
                fix(buf, rec)
                hit += 1
    p = tmp_path / name
    p.write_bytes(bytes(buf))
    flog = read_log(p)
    assert hit > 0 and flog.params == {}
    assert any("NaN or infinite value skipped" in n for n in flog.notes)
    assert flog.meta["vehicle_type"] == "quadrotor"


def test_csv_with_bad_bytes_inside_keeps_the_other_rows(sim_dir, tmp_path):
    blob = (sim_dir / "sim_plane.csv").read_bytes()
    lines = blob.splitlines(keepends=True)
    n = len(lines)
    lines[n // 2] = lines[n // 2][:5] + b"\xff\xfe" + lines[n // 2][5:]
    p = tmp_path / "u.csv"
    p.write_bytes(b"".join(lines) + bytes(5000))   # and a zero-filled tail (power loss)
    flog, base = read_log(p), read_log(sim_dir / "sim_plane.csv")
    assert len(flog.imu[0]) == len(base.imu[0]) - 1
    assert flog.corrupt_packets == 2          # the damaged row and the zeros
    assert any("not UTF-8" in n for n in flog.notes)


def test_binary_named_csv_is_still_refused(tmp_path):
    p = tmp_path / "x.csv"
    p.write_bytes(b"time_s,gyro_x\n" + bytes(range(256)) * 20)
    from fprlog.io.csvlog import CsvReader

    with pytest.raises(LogFormatError, match="binary data|not UTF-8"):
        CsvReader().read(p)


def test_outcome_check_flags_bugs_in_fprlog_code(tmp_path, monkeypatch):
    """The harness itself: an exception from fprlog's own code wrapped into a
    LogFormatError by read_log is an ``internal`` failure, not a refusal."""
    from fprlog.io import csvlog

    p = tmp_path / "ok.csv"
    p.write_text("time_s,gyro_x,gyro_y,gyro_z,accel_x,accel_y,accel_z\n0,0,0,0,0,0,9.8\n"
                 "0.1,0,0,0,0,0,9.8\n")
    assert fs.check_case(p, prepare_too=False).kind == "read"

    from fprlog.io import vehicle

    monkeypatch.setattr(csvlog, "_generic", lambda *a: vehicle.type_from_mav_type("x"))
    out = fs.check_case(p, prepare_too=False)
    assert out.kind == "internal" and "ValueError at vehicle.py" in out.detail
