"""DataFlashReader: values equal DFReader's own decoding in SI; EKF bias units and sign."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest
from pymavlink import DFReader

from fprlog.io import read_log
from fprlog.io.dataflash import DataFlashReader

DKLA = "dkla_log171.bin"      # ArduCopter 3.3: IMU/IMU2/IMU3, GPS with TimeMS + T, EKF1/EKF2
UOB = "uob_2023-07-06_10-12-18.bin"   # ArduCopter 4.3: IMU[I], XKF1/XKF2 per core
DEG = np.pi / 180.0


@functools.lru_cache(maxsize=None)
def _read(path: Path):
    return read_log(path, clean=False)


@functools.lru_cache(maxsize=None)
def _dfreader(path: Path) -> dict[str, list]:
    """DFReader's own decoding of the messages the reader uses."""
    log = DFReader.DFReader_binary(str(path))
    types = ["IMU", "IMU2", "IMU3", "GPS", "ATT", "EKF1", "EKF2", "XKF1", "XKF2", "GPA"]
    out: dict[str, list] = {}
    while (m := log.recv_match(type=types)) is not None:
        out.setdefault(m.get_type(), []).append(m.to_dict())
    return out


def _col(rows, field, scale=1.0):
    return np.array([r[field] for r in rows], dtype=float) * scale


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


@pytest.mark.realdata
def test_old_copter_log_equals_dfreader(real_log):
    path = real_log(DKLA)
    flog, ref = _read(path), _dfreader(path)
    for inst, name in enumerate(("IMU", "IMU2", "IMU3")):
        imu, rows = flog.imu[inst], ref[name]
        np.testing.assert_allclose(imu.time, _col(rows, "TimeMS", 1e-3))
        for axis in "XYZ":
            np.testing.assert_allclose(imu[f"gyro_{axis.lower()}"], _col(rows, f"Gyr{axis}"))
            np.testing.assert_allclose(imu[f"accel_{axis.lower()}"], _col(rows, f"Acc{axis}"))
    gps, rows = flog.gps[0], ref["GPS"]
    np.testing.assert_allclose(gps.time, _col(rows, "T", 1e-3))     # boot ms, not GPS week ms
    np.testing.assert_allclose(gps["lat"], _col(rows, "Lat"))
    np.testing.assert_allclose(gps["lon"], _col(rows, "Lng"))
    np.testing.assert_allclose(gps["height"], _col(rows, "Alt"))
    crs = _col(rows, "GCrs", DEG)
    np.testing.assert_allclose(gps["vel_n"], _col(rows, "Spd") * np.cos(crs))
    np.testing.assert_allclose(gps["vel_e"], _col(rows, "Spd") * np.sin(crs))
    np.testing.assert_allclose(gps["vel_d"], _col(rows, "VZ"))
    np.testing.assert_array_equal(gps["fix_type"], _col(rows, "Status"))
    np.testing.assert_array_equal(gps["satellites"], _col(rows, "NSats"))
    att, rows = flog.attitude, ref["ATT"]
    np.testing.assert_allclose(att["roll"], _col(rows, "Roll", DEG))
    np.testing.assert_allclose(att["pitch"], _col(rows, "Pitch", DEG))
    np.testing.assert_allclose(att["yaw"], _wrap(_col(rows, "Yaw", DEG)))
    bias = flog.onboard_bias[0]
    assert bias.source == "EKF1+EKF2[0]" and bias.notes["estimator"] == "EKF1"
    for axis in "XYZ":   # EKF1 GX..GZ: deg/s
        np.testing.assert_allclose(bias[f"gyro_bias_{axis.lower()}"], _col(ref["EKF1"], f"G{axis}", DEG))
    # EKF2 AZ1bias: int8 holding 100 * m/s^2 (pymavlink does not scale 'b' fields)
    np.testing.assert_allclose(bias["accel_bias_z"], _col(ref["EKF2"], "AZ1bias", 0.01))
    assert np.all(np.isnan(bias["accel_bias_x"]))
    assert flog.meta["vehicle_type"] == "quadrotor"            # from the "Frame: QUAD" message
    assert flog.meta["firmware_family"] == "ArduCopter"
    assert len(flog.params) == 491 and flog.params["SYSID_SW_TYPE"] == 10


@pytest.mark.realdata
def test_ekf3_log_equals_dfreader(real_log):
    path = real_log(UOB)
    flog, ref = _read(path), _dfreader(path)
    rows = ref["IMU"]
    inst = _col(rows, "I")
    assert [s.instance for s in flog.imu] == [0, 1, 2]
    for i, imu in enumerate(flog.imu):
        sel = [r for r, k in zip(rows, inst) if k == i]
        np.testing.assert_allclose(imu.time, _col(sel, "TimeUS", 1e-6))
        np.testing.assert_allclose(imu["gyro_y"], _col(sel, "GyrY"))
        np.testing.assert_allclose(imu["accel_z"], _col(sel, "AccZ"))
    gpa = ref["GPA"]
    np.testing.assert_allclose(flog.gps[0]["h_acc"], _col(gpa, "HAcc"))
    np.testing.assert_allclose(flog.gps[0]["s_acc"], _col(gpa, "SAcc"))
    x1, x2 = ref["XKF1"], ref["XKF2"]
    for core, bias in enumerate(flog.onboard_bias):
        g = [r for r in x1 if r["C"] == core]
        a = [r for r in x2 if r["C"] == core]
        np.testing.assert_allclose(bias.time, _col(g, "TimeUS", 1e-6))
        np.testing.assert_allclose(bias["gyro_bias_z"], _col(g, "GZ", DEG))
        ta = _col(a, "TimeUS", 1e-6)
        matched = np.isin(bias.time, ta)
        np.testing.assert_allclose(bias["accel_bias_x"][matched],
                                   _col(a, "AX")[np.isin(ta, bias.time)])
        assert bias.notes["imu_instance"] == core                 # EK3_IMU_MASK = 7
    assert flog.meta["firmware"] == "ArduCopter V4.3.6 (0c5e999c)"
    assert flog.meta["vehicle_type"] == "quadrotor"            # FRAME_CLASS = 1


@pytest.mark.realdata
def test_ekf_gyro_bias_sign_is_measured_minus_true(real_log):
    """The true rate is common to the three IMUs, so mean(measured_i - measured_0) over
    the flight must equal bias_i - bias_0 if bias = measured - true (and not its negative)."""
    flog = _read(real_log(UOB))
    same, flipped, checked = 0.0, 0.0, 0
    for i in (1, 2):
        for axis in "xyz":
            d_meas = np.mean(flog.imu[i][f"gyro_{axis}"] - flog.imu[0][f"gyro_{axis}"])
            c = f"gyro_bias_{axis}"
            d_bias = np.nanmean(flog.onboard_bias[i][c]) - np.nanmean(flog.onboard_bias[0][c])
            same += (d_meas - d_bias) ** 2
            flipped += (d_meas + d_bias) ** 2
            if abs(d_bias) > 2e-3:          # rad/s: large enough to tell the signs apart
                assert abs(d_meas - d_bias) < 0.5 * abs(d_bias)
                assert abs(d_meas + d_bias) > 1.5 * abs(d_bias)
                checked += 1
    assert checked >= 3 and same < 0.05 * flipped


def test_text_dataflash_log(tmp_path):
    text = "\n".join([
        "FMT, 128, 89, FMT, BBnNZ, Type,Length,Name,Format,Columns",
        "FMT, 129, 23, PARM, QNf, TimeUS,Name,Value",
        "FMT, 130, 40, IMU, QBffffff, TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ",
        "FMT, 131, 20, ATT, QccC, TimeUS,Roll,Pitch,Yaw",
        "FMT, 132, 75, MSG, QZ, TimeUS,Message",
        "FMT, 133, 18, NKF1, QBccc, TimeUS,C,GX,GY,GZ",
        "FMT, 134, 13, NKF2, QBb, TimeUS,C,AZbias",
        "PARM, 1000, Q_ENABLE, 1",
        "MSG, 1000, ArduPlane V4.5.0 (abcdef12)",
    ] + [f"IMU, {1_000_000 + 20_000 * k}, 0, 0.01, -0.02, 0.03, 0.1, 0.2, -9.8" for k in range(50)]
      + [f"ATT, {1_000_000 + 100_000 * k}, 1.5, -2.5, 350" for k in range(10)]
      + [f"NKF1, {1_000_000 + 100_000 * k}, {c}, 0.5, -0.25, {c}" for k in range(10) for c in (0, 1)]
      + [f"NKF2, {1_000_000 + 100_000 * k}, {c}, {12 + c}" for k in range(10) for c in (0, 1)]
    ) + "\n"
    path = tmp_path / "flight.log"
    path.write_text(text)
    assert DataFlashReader().sniff(text.encode()[:4096])
    flog = read_log(path)
    assert flog.format == "dataflash" and flog.meta["vehicle_type"] == "vtol"
    imu = flog.imu[0]
    assert len(imu) == 50 and imu.rate_hz == pytest.approx(50.0)
    np.testing.assert_allclose(imu["gyro_y"], -0.02)
    np.testing.assert_allclose(flog.attitude["yaw"], np.radians(-10.0))
    np.testing.assert_allclose(flog.attitude["pitch"], np.radians(-2.5))
    # EKF2 lanes: GX.. deg/s; AZbias int8 cm/s^2
    assert [b.instance for b in flog.onboard_bias] == [0, 1]
    for core, b in enumerate(flog.onboard_bias):
        assert b.notes["estimator"] == "EKF2" and len(b) == 10
        np.testing.assert_allclose(b["gyro_bias_y"], np.radians(-0.25))
        np.testing.assert_allclose(b["gyro_bias_z"], np.radians(core))
        np.testing.assert_allclose(b["accel_bias_z"], (12 + core) / 100)


@pytest.mark.realdata
def test_truncated_binary_log_reads_the_whole_records(real_log, tmp_path):
    data = real_log(UOB).read_bytes()
    cut = tmp_path / "cut.bin"
    cut.write_bytes(data[: len(data) // 3 + 5])
    half = read_log(cut, clean=False)
    full = _read(real_log(UOB))
    n = len(half.imu[0])
    assert 0 < n < len(full.imu[0])
    np.testing.assert_array_equal(half.imu[0]["gyro_x"], full.imu[0]["gyro_x"][:n])


def _unknown_char_in_fmt(data: bytes, name: bytes, char: bytes = b"X") -> bytes:
    """``data`` with the second format character of ``name``'s FMT record replaced by one
    DFReader does not know (the record's length is left alone)."""
    import struct

    k = 0
    while (k := data.find(b"\xa3\x95\x80", k)) >= 0:
        _, _, nm, fmt, _ = struct.unpack_from("<BB4s16s64s", data, k + 3)
        if nm.rstrip(b"\0") == name:
            at = k + 3 + 2 + 4 + 1
            return data[:at] + char + data[at + 1:]
        k += 3
    raise AssertionError(f"no FMT record for {name!r}")


@pytest.fixture(scope="module")
def sim_bin(tmp_path_factory):
    from fprlog.sim import simulate_flight
    from fprlog.sim.writers import write_log

    flight = simulate_flight("copter", seed=3, noise="mems", imu_rate=50.0, duration_s=30.0)
    path, _ = write_log(flight, tmp_path_factory.mktemp("df") / "copter.bin")
    return path


@pytest.mark.parametrize("decoder", ["fast", "pymavlink"])
def test_unknown_format_char_skips_only_that_type(sim_bin, tmp_path, decoder):
    """An FMT record with a format character DFReader does not know: pymavlink alone refuses
    the whole log; fprlog skips that type, counts its records and reads the rest."""
    bad = tmp_path / "bad_fmt.bin"
    bad.write_bytes(_unknown_char_in_fmt(sim_bin.read_bytes(), b"ATT"))
    with pytest.raises(Exception, match="Unsupported format char: 'X' in message ATT"):
        DFReader.DFReader_binary(str(bad))
    good = DataFlashReader(decoder).read(sim_bin)
    flog = DataFlashReader(decoder).read(bad)
    assert flog.meta["decoder"] == decoder
    assert good.attitude is not None and flog.attitude is None
    n_att = len(good.attitude)
    assert flog.corrupt_packets == good.corrupt_packets + n_att
    assert f"ATT: {n_att} records skipped, its FMT record cannot be decoded " \
           "(Unsupported format char: 'X' in message ATT)" in flog.notes
    assert flog.meta["skipped_types"] == {"ATT": "Unsupported format char: 'X' in message ATT"}
    assert good.meta["skipped_types"] == {}
    for a, b in ((good.imu[0], flog.imu[0]), (good.gps[0], flog.gps[0])):
        np.testing.assert_array_equal(a.time, b.time)
        for c in a.columns:
            np.testing.assert_array_equal(a[c], b[c])
    assert flog.params == good.params and flog.meta["firmware"] == good.meta["firmware"]


def test_unknown_format_char_in_the_imu_fmt_names_the_missing_stream(sim_bin, tmp_path):
    from fprlog.errors import MissingStreamError
    from fprlog.io.fast import decode_dataflash
    from fprlog.prepare import prepare

    bad = tmp_path / "bad_imu_fmt.bin"
    bad.write_bytes(_unknown_char_in_fmt(sim_bin.read_bytes(), b"IMU"))
    res = decode_dataflash(bad)
    assert set(res.skipped) == {"IMU"} and "IMU" not in res.messages
    assert res.counts["IMU?"] == decode_dataflash(sim_bin).counts["IMU"]
    flog = read_log(bad)
    assert flog.imu == [] and flog.attitude is not None
    with pytest.raises(MissingStreamError, match="IMU"):
        prepare(flog)


def test_unknown_format_char_in_a_text_log(tmp_path):
    text = "\n".join([
        "FMT, 128, 89, FMT, BBnNZ, Type,Length,Name,Format,Columns",
        "FMT, 130, 40, IMU, QBffffff, TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ",
        "FMT, 131, 20, ATT, QXcC, TimeUS,Roll,Pitch,Yaw",
    ] + [f"IMU, {1_000_000 + 20_000 * k}, 0, 0.01, -0.02, 0.03, 0.1, 0.2, -9.8" for k in range(50)]
      + [f"ATT, {1_000_000 + 100_000 * k}, 1.5, -2.5, 350" for k in range(10)]) + "\n"
    path = tmp_path / "flight.log"
    path.write_text(text)
    flog = read_log(path)
    assert len(flog.imu[0]) == 50 and flog.attitude is None
    assert flog.meta["skipped_types"] == {"ATT": "Unsupported format char: 'X' in message ATT"}
    assert flog.corrupt_packets == 10


@pytest.mark.parametrize("decoder", ["fast", "pymavlink"])
def test_fmt_redefining_fmt_with_an_unknown_char_is_ignored(sim_bin, tmp_path, decoder):
    bad = tmp_path / "bad_fmt_fmt.bin"
    bad.write_bytes(_unknown_char_in_fmt(sim_bin.read_bytes(), b"FMT"))
    good = DataFlashReader(decoder).read(sim_bin)
    flog = DataFlashReader(decoder).read(bad)
    assert flog.corrupt_packets == good.corrupt_packets + 1
    assert any(n.startswith("FMT: a record redefining FMT itself") for n in flog.notes)
    assert len(flog.imu[0]) == len(good.imu[0]) and len(flog.attitude) == len(good.attitude)


@pytest.mark.realdata
def test_unknown_format_char_with_units_and_in_parm_both_decoders_alike(real_log, tmp_path):
    """ArduCopter 4.3 (FMTU units for every type) with the FMT records of PARM and ATT
    damaged: DFReader's own PARM handling and the FMTU records must leave the placeholder
    formats alone, and both decoders give the same FlightLog."""
    data = real_log(UOB).read_bytes()[:600_000]
    bad = tmp_path / "uob_bad_fmt.bin"
    bad.write_bytes(_unknown_char_in_fmt(_unknown_char_in_fmt(data, b"PARM"), b"ATT", b"\\"))
    fast = DataFlashReader("fast").read(bad)
    slow = DataFlashReader("pymavlink").read(bad)
    assert fast.meta["decoder"] == "fast" and slow.meta["decoder"] == "pymavlink"
    assert set(fast.meta["skipped_types"]) == {"ATT", "PARM"}
    assert fast.meta["skipped_types"] == slow.meta["skipped_types"]
    assert fast.params == slow.params == {} and fast.attitude is None is slow.attitude
    assert fast.corrupt_packets == slow.corrupt_packets > 100 and fast.notes == slow.notes
    assert len(fast.imu) == len(slow.imu) == 3
    for a, b in zip(fast.imu + fast.gps, slow.imu + slow.gps):
        np.testing.assert_array_equal(a.time, b.time)
        np.testing.assert_array_equal(a["gyro_x" if "gyro_x" in a.columns else "lat"],
                                      b["gyro_x" if "gyro_x" in b.columns else "lat"])


@pytest.mark.parametrize("decoder", ["fast", "pymavlink"])
def test_damaged_msg_and_parm_column_names(sim_bin, tmp_path, decoder):
    """MSG and PARM FMT records whose column names are damaged (found by fuzzing: DFReader's
    path raised AttributeError): no texts or parameters, the rest read."""
    data = sim_bin.read_bytes()
    bad = tmp_path / "bad_cols.bin"
    bad.write_bytes(data.replace(b"TimeUS,Message", b"TimeUS,Mess\xffge", 1)
                    .replace(b"TimeUS,Name,Value", b"TimeUS,N\xffme,Value", 1))
    flog = DataFlashReader(decoder).read(bad)
    good = DataFlashReader(decoder).read(sim_bin)
    assert good.params and good.meta["firmware"]
    assert flog.params == {} and flog.meta["firmware"] is None
    assert len(flog.imu[0]) == len(good.imu[0])


@pytest.mark.realdata
@pytest.mark.parametrize("name, field, ranges", [
    (UOB, "T", [(44.9, 45.2), (45.9, 46.2), (40.4, 41.2)]),     # IMU[I].T, FMTU degC
    (DKLA, "Temp", [(25.4, 30.5), (27.3, 32.4), (25.5, 42.0)]),  # IMU, IMU2, IMU3 .Temp
])
def test_imu_temperature_equals_dfreader(real_log, name, field, ranges):
    path = real_log(name)
    flog = _read(path)
    log = DFReader.DFReader_binary(str(path))
    rows: dict[int, list[float]] = {}
    while (m := log.recv_match(type=["IMU", "IMU2", "IMU3"])) is not None:
        inst = int(getattr(m, "I", {"IMU": 0, "IMU2": 1, "IMU3": 2}[m.get_type()]))
        rows.setdefault(inst, []).append(getattr(m, field))
    assert len(flog.imu) == 3
    for imu, (lo, hi) in zip(flog.imu, ranges):
        np.testing.assert_array_equal(imu["temperature"], np.array(rows[imu.instance]))
        assert lo <= imu["temperature"].min() and imu["temperature"].max() <= hi


# --- air data: ARSP, BARO, EKF wind, AOA, ARSPD_* parameters -------------------------------

#: ArduPilot 4.3 layouts (the FMT records of the real ArduCopter 4.3.6 log, ARSP of Plane 4.3)
_AIR_FORMATS = {
    "PARM": (32, "QNff", "TimeUS,Name,Value,Default"),
    "ARSP": (107, "QBffcffBBffB", "TimeUS,I,Airspeed,DiffPress,Temp,RawPress,Offset,U,H,Hp,TR,Pri"),
    "BARO": (112, "QBffcfIffB", "TimeUS,I,Alt,Press,Temp,CRt,SMS,Offset,GndTemp,Health"),
    "XKF1": (120, "QBccCfffffffccce",
             "TimeUS,C,Roll,Pitch,Yaw,VN,VE,VD,dPD,PN,PE,PD,GX,GY,GZ,OH"),
    "XKF2": (121, "QBccccchhhhhhfff",
             "TimeUS,C,AX,AY,AZ,VWN,VWE,MN,ME,MD,MX,MY,MZ,IDX,IDY,IS"),
    "AOA": (130, "Qff", "TimeUS,AOA,SSA"),
}


def _df_bin(records: list[tuple[str, tuple]]) -> bytes:
    """A binary DataFlash log: FMT records, then ``(name, field values)`` packed as ArduPilot
    does (fixed-point fields as integers of value / DFReader's multiplier)."""
    import struct

    def pack(fmt: str, values) -> bytes:
        out = b""
        for ch, v in zip(fmt, values):
            code, mult = DFReader.FORMAT_TO_STRUCT[ch][:2]
            if mult is not None:
                v = int(round(v / mult))
            elif isinstance(v, str):
                v = v.encode()
            out += struct.pack("<" + code, v)
        return out

    body = [b"\xa3\x95\x80" + struct.pack("<BB4s16s64s", 0x80, 89, b"FMT", b"BBnNZ",
                                          b"Type,Length,Name,Format,Columns")]
    for name, (mid, fmt, cols) in _AIR_FORMATS.items():
        length = 3 + struct.calcsize("<" + "".join(DFReader.FORMAT_TO_STRUCT[c][0] for c in fmt))
        body.append(b"\xa3\x95\x80" + struct.pack("<BB4s16s64s", mid, length, name.encode(),
                                                  fmt.encode(), cols.encode()))
    for name, values in records:
        mid, fmt, _ = _AIR_FORMATS[name]
        body.append(b"\xa3\x95" + bytes([mid]) + pack(fmt, values))
    return b"".join(body)


@pytest.fixture(scope="module")
def air_bin(tmp_path_factory):
    """Two pitots (the first without a temperature sensor half the time), two barometers,
    EKF3 cores 0 and 1 with different winds, the computed AOA/SSA and the ARSPD_* params."""
    recs = [("PARM", (1000, "ARSPD_RATIO", 2.05, 1.9936)), ("PARM", (1000, "ARSPD_OFFSET", 1.5, 0.0)),
            ("PARM", (1000, "ARSPD_AUTOCAL", 0.0, 0.0)), ("PARM", (1000, "ARSPD_TYPE", 1.0, 0.0)),
            ("PARM", (1000, "ARSPD2_RATIO", 1.9936, 1.9936))]
    for k in range(20):
        us = 1_000_000 + 100_000 * k
        dp = 100.0 + 10.0 * k
        recs += [("ARSP", (us, 0, float(np.sqrt(2.05 * dp)), dp, 0.0 if k < 10 else 21.37, dp, 1.5,
                           1, 1, 1.0, 0.1, 0)),
                 ("ARSP", (us, 1, 3.0, 5.0, 18.0, 5.0, 0.0, 0, 1, 1.0, 0.1, 0)),
                 ("BARO", (us, 0, 100.0, 95000.0 - k, 31.25, 0.0, us // 1000, 0.0, 30.0, 1)),
                 ("BARO", (us, 1, 101.0, 95010.0, 33.5, 0.0, us // 1000, 0.0, 30.0, 1)),
                 ("XKF1", (us, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0.5, -0.25, 0.125, 0)),
                 ("XKF1", (us, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0.5, -0.25, 0.125, 0)),
                 ("XKF2", (us, 0, 0.01, 0.02, 0.03, 3.25, -4.5, 0, 0, 0, 0, 0, 0, 0, 0, 0)),
                 ("XKF2", (us, 1, 0.01, 0.02, 0.03, 7.0, 7.0, 0, 0, 0, 0, 0, 0, 0, 0, 0)),
                 ("AOA", (us, 4.0, -1.5))]
    path = tmp_path_factory.mktemp("air") / "air.bin"
    path.write_bytes(_df_bin(recs))
    return path


@pytest.mark.parametrize("decoder", ["fast", "pymavlink"])
def test_air_data_streams_and_units(air_bin, decoder):
    flog = DataFlashReader(decoder).read(air_bin)
    assert flog.meta["decoder"] == decoder
    air = flog.airspeed
    assert air.source == "ARSP[0]" and air.notes["airspeed_kind"] == "indicated" and len(air) == 20
    dp = 100.0 + 10.0 * np.arange(20)
    np.testing.assert_allclose(air["diff_pressure"], dp)                       # Pa, as logged
    np.testing.assert_allclose(air["airspeed"] ** 2, 2.05 * dp, rtol=1e-6)     # sqrt(ratio dp)
    # Temp: int16 of 100 degC; 0 is what ArduPilot logs when the sensor has no temperature
    assert np.isnan(air["temperature"][:10]).all()
    np.testing.assert_allclose(air["temperature"][10:], 21.37)
    spare = flog.extra["airspeed[1]"]
    np.testing.assert_allclose([spare["airspeed"][0], spare["diff_pressure"][0],
                                spare["temperature"][0]], [3.0, 5.0, 18.0])
    baro = flog.extra["barometer"]
    assert baro.source == "BARO[0]" and "density" not in baro
    np.testing.assert_allclose(baro["pressure"], 95000.0 - np.arange(20))
    np.testing.assert_allclose(baro["temperature"], 31.25)
    np.testing.assert_allclose(flog.extra["barometer[1]"]["temperature"], 33.5)
    # the wind of the core onboard_bias[0] comes from (EKF3 core 0), int16 of 100 m/s
    wind = flog.extra["onboard_wind"]
    assert flog.onboard_bias[0].instance == 0 and wind.source == "XKF2[0]"
    np.testing.assert_allclose(wind["wind_n"], 3.25)
    np.testing.assert_allclose(wind["wind_e"], -4.5)
    ang = flog.extra["onboard_flow_angles"]
    np.testing.assert_allclose(ang["alpha"], np.radians(4.0))
    np.testing.assert_allclose(ang["beta"], np.radians(-1.5))
    assert "flow_angles" not in flog.extra            # ArduPilot's AOA is computed, not a vane
    np.testing.assert_allclose([flog.params[k] for k in ("ARSPD_RATIO", "ARSPD_OFFSET",
                                                         "ARSPD_AUTOCAL", "ARSPD_TYPE",
                                                         "ARSPD2_RATIO")],
                               [2.05, 1.5, 0.0, 1.0, 1.9936], rtol=1e-6)


def test_air_data_both_decoders_alike(air_bin):
    from test_fast_path_readers import flightlog_diff

    assert flightlog_diff(DataFlashReader("fast").read(air_bin),
                          DataFlashReader("pymavlink").read(air_bin)) == []


def test_text_log_without_air_data_has_none(tmp_path):
    text = "\n".join([
        "FMT, 128, 89, FMT, BBnNZ, Type,Length,Name,Format,Columns",
        "FMT, 130, 40, IMU, QBffffff, TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ",
    ] + [f"IMU, {1_000_000 + 20_000 * k}, 0, 0, 0, 0, 0, 0, -9.8" for k in range(10)]) + "\n"
    path = tmp_path / "imu_only.log"
    path.write_text(text)
    flog = read_log(path)
    assert flog.airspeed is None
    assert not {"barometer", "onboard_wind", "onboard_flow_angles"} & set(flog.extra)


@pytest.mark.realdata
@pytest.mark.parametrize("name, baros, estimator, wind_source", [
    (DKLA, ("BARO[0]", "BAR2[1]"), "EKF1", "EKF2[0]"),     # Copter 3.3: BARO/BAR2, NavEKF
    (UOB, ("BARO[0]", "BARO[1]"), "EKF3", "XKF2[0]"),      # Copter 4.3: BARO[I], EKF3
])
def test_real_logs_air_data(real_log, name, baros, estimator, wind_source):
    """Both are copters without an airspeed sensor: barometers and the EKF's (zero) wind."""
    path = real_log(name)
    flog = _read(path)
    assert flog.airspeed is None and "onboard_flow_angles" not in flog.extra
    assert (flog.extra["barometer"].source, flog.extra["barometer[1]"].source) == baros
    log = DFReader.DFReader_binary(str(path))
    press, temp = [], []
    while (m := log.recv_match(type=["BARO"])) is not None:
        if getattr(m, "I", 0) == 0:
            press.append(m.Press), temp.append(m.Temp)
    baro = flog.extra["barometer"]
    np.testing.assert_array_equal(baro["pressure"], press)
    np.testing.assert_array_equal(baro["temperature"], temp)       # DFReader's 'c' / 100: degC
    assert 9.0e4 < baro["pressure"].min() and baro["temperature"].max() < 50.0
    wind = flog.extra["onboard_wind"]
    assert wind.source == wind_source and wind.notes["estimator"] == estimator
    assert len(wind) > 900 and np.all(wind["wind_n"] == 0) and np.all(wind["wind_e"] == 0)
    assert flog.params.get("ARSPD_TYPE", 0.0) == 0.0


@pytest.mark.parametrize("decoder", ["fast", "pymavlink"])
def test_start_wall_time_from_the_gps_week(sim_bin, decoder):
    """The simulator's writer puts GWk/GMS of its wall clock in GPS: the reader's
    start_wall_time is that clock's zero (GPS time less the 18 leap seconds of 2017 on)."""
    from fprlog.sim.flight import WALL_EPOCH

    flog = DataFlashReader(decoder).read(sim_bin)
    assert flog.meta["start_wall_time"] == pytest.approx(WALL_EPOCH, abs=0.002)


@pytest.mark.realdata
@pytest.mark.parametrize("name, date", [(DKLA, "2015-11-21"),   # GPS Week/TimeMS, boot time T
                                        (UOB, "2023-07-06")])   # GWk/GMS; the file's name
def test_real_logs_start_date(real_log, name, date):
    """The flight's UTC date from the first 3D fix's GPS week and ms (the compass's WMM date):
    the uob file is named for its local start time, 10:12:18 BST, 1046 s after boot."""
    import datetime as dt

    flog = _read(real_log(name))
    start = dt.datetime.fromtimestamp(flog.meta["start_wall_time"], dt.timezone.utc)
    assert start.date().isoformat() == date
    if name == UOB:
        flown = start + dt.timedelta(seconds=float(flog.imu[0].time[0]))
        assert abs((flown - dt.datetime(2023, 7, 6, 9, 12, 18, tzinfo=dt.timezone.utc))
                   .total_seconds()) < 60.0
