"""CsvReader: the study's 26-column layout with unit flags and the generic header layout."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fprlog.errors import LogFormatError
from fprlog.geodesy import geodetic2ned, ned2geodetic
from fprlog.io.csvlog import FPR2007_COLUMNS, CsvReader
from fprlog.prepare import prepare

FT = 0.3048
REF = (-19.87, -43.96, 850.0)  # Belo Horizonte, the study's home (lat deg, lon deg, h m)


def _study_table(n: int = 101, seed: int = 0) -> dict[str, np.ndarray]:
    """A study-layout flight in SI (m, rad) with a straight north-east track."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.05
    cols = {c: rng.normal(0.0, 0.1, n) for c in FPR2007_COLUMNS}
    cols["az"] = -9.8 + rng.normal(0.0, 0.1, n)
    cols["vt"] = 50.0 + rng.normal(0.0, 0.5, n)
    cols["psi"] = np.linspace(3.0, 3.3, n)  # crosses +-pi after wrapping
    cols["psi"] = (cols["psi"] + np.pi) % (2 * np.pi) - np.pi
    lat, lon, h = ned2geodetic(40.0 * t, 30.0 * t, -5.0 * t, *REF)
    cols["lat"], cols["lgt"], cols["h"] = np.radians(lat), np.radians(lon), h
    return {"time": t, **cols}


def _write(path, table: dict[str, np.ndarray], *, header=True, flag: str | None = None,
           scale: dict[str, float] | None = None, blank: dict[str, np.ndarray] | None = None):
    names = list(table)
    lines = [] if flag is None else [f"# fprlog-csv: {flag}"]
    if header:
        lines.append(",".join(names))
    n = len(table["time"])
    for i in range(n):
        cells = []
        for c in names:
            if blank and c in blank and blank[c][i]:
                cells.append("")
            else:
                cells.append(repr(float(table[c][i] / (scale or {}).get(c, 1.0))))
        lines.append(",".join(cells))
    path.write_text("\n".join(lines) + "\n")
    return path


def test_study_layout_si_round_trip(tmp_path):
    table = _study_table()
    path = _write(tmp_path / "m2.csv", table,
                  flag="layout=fpr2007 length=m angle=rad vehicle=fixed_wing")
    log = CsvReader().read(path)
    assert log.format == "csv" and log.meta["layout"] == "fpr2007"
    assert log.meta["vehicle_type"] == "fixed_wing" and log.meta["vehicle_class"] == "fixed_wing"
    imu = log.imu[0]
    np.testing.assert_array_equal(imu.time, table["time"])
    for ours, theirs in zip(("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"),
                            ("p", "q", "r", "ax", "ay", "az")):
        np.testing.assert_allclose(imu[ours], table[theirs], rtol=1e-15)
    np.testing.assert_allclose(log.attitude["yaw"], table["psi"], rtol=1e-15)
    np.testing.assert_allclose(log.airspeed["airspeed"], table["vt"], rtol=1e-15)
    np.testing.assert_allclose(log.gps[0]["lat"], np.degrees(table["lat"]), rtol=1e-15)
    np.testing.assert_allclose(log.gps[0]["height"], table["h"], rtol=1e-15)
    assert np.all(log.gps[0]["fix_type"] == 3) and np.all(np.isnan(log.gps[0]["vel_n"]))
    assert log.gps[0].notes["height_datum"] == "msl"
    np.testing.assert_allclose(log.extra["body_velocity"]["u"], table["u"], rtol=1e-15)
    np.testing.assert_allclose(log.extra["flow_angles"]["beta"], table["beta"], rtol=1e-15)
    np.testing.assert_allclose(log.extra["state_derivatives"]["psidot"], table["psidot"],
                               rtol=1e-15)
    assert log.corrupt_packets == 0


def test_study_layout_feet_and_degrees_flags(tmp_path):
    table = _study_table()
    length = ("ax", "ay", "az", "u", "v", "w", "udot", "vdot", "wdot", "vt", "h", "odo")
    angle = ("p", "q", "r", "phi", "theta", "psi", "phidot", "thetadot", "psidot", "alpha",
             "beta", "lat", "lgt")
    scale = {**{c: FT for c in length}, **{c: math.pi / 180 for c in angle}}
    path = _write(tmp_path / "fg.csv", table, flag="layout=fpr2007, length=ft, angle=deg",
                  scale=scale)
    log = CsvReader().read(path)
    np.testing.assert_allclose(log.imu[0]["accel_z"], table["az"], rtol=1e-12)  # m/s^2
    np.testing.assert_allclose(log.imu[0]["gyro_y"], table["q"], rtol=1e-12)  # rad/s
    np.testing.assert_allclose(log.airspeed["airspeed"], table["vt"], rtol=1e-12)  # m/s
    np.testing.assert_allclose(log.gps[0]["lon"], np.degrees(table["lgt"]), rtol=1e-12)  # deg
    np.testing.assert_allclose(log.gps[0]["height"], table["h"], rtol=1e-12)  # m
    np.testing.assert_allclose(log.extra["odometer"]["odo"], table["odo"], rtol=1e-12)  # m


def test_headerless_study_file_with_latlon_in_degrees(tmp_path):
    table = _study_table(n=30)
    scale = {"lat": math.pi / 180, "lgt": math.pi / 180}
    path = _write(tmp_path / "raw.csv", table, header=False, flag="latlon=deg", scale=scale)
    reader = CsvReader()
    assert reader.sniff(path.read_bytes()[:4096])
    log = reader.read(path)
    np.testing.assert_allclose(log.gps[0]["lat"], np.degrees(table["lat"]), rtol=1e-12)
    np.testing.assert_allclose(log.imu[0]["gyro_x"], table["p"], rtol=1e-15)


def test_zero_columns_are_absent_and_blank_cells_make_slower_streams(tmp_path):
    table = _study_table()
    for c in ("vt", "alpha", "beta"):
        table[c] = np.zeros_like(table[c])
    slow = np.arange(len(table["time"])) % 20 != 0  # GPS at 1 Hz on a 20 Hz file
    path = _write(tmp_path / "m1.csv", table, flag="layout=fpr2007",
                  blank={"h": slow, "lat": slow, "lgt": slow})
    log = CsvReader().read(path)
    assert log.airspeed is None and "flow_angles" not in log.extra
    assert any("airspeed" in n and "flow_angles" in n for n in log.notes)
    assert len(log.gps[0]) == 6 and len(log.imu[0]) == 101
    assert log.gps[0].rate_hz == pytest.approx(1.0)


def test_study_file_prepares_to_the_generating_track(tmp_path):
    table = _study_table()
    path = _write(tmp_path / "m3.csv", table, flag="layout=fpr2007 height=ellipsoid")
    pf = prepare(CsvReader().read(path))
    expected = np.column_stack([40.0 * table["time"], 30.0 * table["time"],
                                -5.0 * table["time"]])
    np.testing.assert_allclose(pf.pos_ned, expected, rtol=0, atol=1e-3)  # m
    assert pf.ref == pytest.approx(REF, abs=1e-9)
    assert pf.vel_ned is None and pf.gps_h_acc is None
    assert pf.airspeed.shape == (101,)


def _generic_text(extra_lines: str = "") -> str:
    rows = ["time_s,gyro_x_deg_s,gyro_y_deg_s,gyro_z_deg_s,accel_x_g,accel_y_g,accel_z_g,"
            "lat_deg,lon_deg,height_ft,vel_n_m_s,vel_e_m_s,vel_d_m_s,roll_deg,pitch_deg,yaw_deg,"
            "airspeed_kt,temperature_c"]
    for i in range(10):
        gps = f"{REF[0] + 1e-5 * i},{REF[1]},{1000.0 + i},{1.0 * i},0,-0.5" if i % 5 == 0 \
            else ",,,,,"
        rows.append(f"{0.1 * i},{i},{-i},{2 * i},0,0,-1,{gps},10,-5,{170 + 5 * i},{100 + i},"
                    f"{20 + i}")
    return extra_lines + "\n".join(rows) + "\n"


def test_generic_layout_units(tmp_path):
    path = tmp_path / "generic.csv"
    path.write_text(_generic_text())
    reader = CsvReader()
    assert reader.sniff(path.read_bytes())
    log = reader.read(path)
    imu, gps = log.imu[0], log.gps[0]
    np.testing.assert_allclose(imu["gyro_z"], np.radians(2.0 * np.arange(10)), rtol=1e-12)
    np.testing.assert_allclose(imu["accel_z"], -9.80665, rtol=1e-12)  # 1 g
    assert len(gps) == 2 and np.all(gps["fix_type"] == 3)
    np.testing.assert_allclose(gps["height"], np.array([1000.0, 1005.0]) * FT, rtol=1e-12)
    np.testing.assert_allclose(gps["vel_d"], -0.5)
    np.testing.assert_allclose(log.airspeed["airspeed"][0], 100 * 1852 / 3600, rtol=1e-12)
    yaw = log.attitude["yaw"]
    np.testing.assert_allclose(yaw[0], np.radians(170.0), rtol=1e-12)
    np.testing.assert_allclose(log.extra["other_columns"]["temperature_c"][-1], 29.0)


def test_generic_layout_header_mapping(tmp_path):
    path = tmp_path / "mapped.csv"
    path.write_text("# fprlog-map: t=time_ms, wx=gyro_x, wy=gyro_y, wz=gyro_z, fx=accel_x, "
                    "fy=accel_y, fz=accel_z\n"
                    "t,wx,wy,wz,fx,fy,fz\n0,0.1,0.2,0.3,0,0,-9.8\n10,0.1,0.2,0.3,0,0,-9.8\n")
    log = CsvReader().read(path)
    np.testing.assert_allclose(log.imu[0].time, [0.0, 0.01])
    np.testing.assert_allclose(log.imu[0]["gyro_z"], 0.3)
    other = tmp_path / "mapped2.csv"
    other.write_text("t,wx,wy,wz,fx,fy,fz\n0,1,2,3,0,0,-1\n")
    log = CsvReader(mapping={"t": "time_s", "wx": "gyro_x_deg_s", "wy": "gyro_y", "wz": "gyro_z",
                             "fx": "accel_x_g", "fy": "accel_y", "fz": "accel_z_g"}).read(other)
    np.testing.assert_allclose(log.imu[0]["gyro_x"], math.radians(1.0))
    np.testing.assert_allclose(log.imu[0]["accel_z"], -9.80665)


def test_bad_rows_are_counted_not_fatal(tmp_path):
    path = tmp_path / "damaged.csv"
    text = _generic_text().splitlines()
    text[3] = text[3] + ",1,2,3"  # too many fields
    text[5] = text[5].replace("0.4", "0.4x", 1)  # not a number
    path.write_text("\n".join(text) + "\n" + "0.95,1,2")  # truncated last row
    log = CsvReader().read(path)
    assert log.corrupt_packets == 3
    assert len(log.imu[0]) == 8
    assert any("could not be parsed" in n for n in log.notes)


@pytest.mark.parametrize("content, message", [
    ("# fprlog-csv: layout=fpr2007 length=yards\n" + ",".join(["0"] * 26) + "\n", "length"),
    ("# fprlog-csv: colour=blue\ntime_s,gyro_x\n0,1\n", "unknown fprlog-csv flag"),
    ("time_s,gyro_x_rad_s,accel_x_m_s2\n0,1,2\n", "imu columns incomplete"),
    ("a,b,c\n1,2,3\n", "not a known CSV layout"),
    ("# fprlog-csv: layout=generic\na,b,c\n1,2,3\n", "needs a time column"),
    ("", "no header"),
    ("time_s,gyro_x_rad_s\n", "no data"),
    ("time_s,roll_rad,pitch_rad,yaw_rad\nx,y,z,w\n", "no numeric data"),
])
def test_unreadable_csv(tmp_path, content, message):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with pytest.raises(LogFormatError) as err:
        CsvReader().read(path)
    assert message in str(err.value) and str(path) in str(err.value)


def test_sniff_and_non_text(tmp_path):
    reader = CsvReader()
    assert not reader.sniff(b"ULog\x01\x12\x35\x01")
    assert not reader.sniff(b"Just some notes about the flight.\nNo commas here\n")
    assert not reader.sniff(b"name,value\nfoo,1\n")
    assert reader.sniff(b"# fprlog-csv: layout=fpr2007\ntime," + ",".join(FPR2007_COLUMNS)
                        .encode() + b"\n")
    binary = tmp_path / "x.csv"
    binary.write_bytes(bytes(range(256)))
    with pytest.raises(LogFormatError):
        reader.read(binary)
    with pytest.raises(LogFormatError):
        reader.read(tmp_path)


def test_study_and_generic_agree_on_ned(tmp_path):
    table = _study_table(n=21)
    path = _write(tmp_path / "s.csv", table, flag="layout=fpr2007 height=ellipsoid")
    gps = CsvReader().read(path).gps[0]
    n, e, d = geodetic2ned(gps["lat"], gps["lon"], gps["height"], *REF)
    np.testing.assert_allclose(n, 40.0 * table["time"], atol=1e-3)  # m
    np.testing.assert_allclose(e, 30.0 * table["time"], atol=1e-3)  # m


def test_study_header_columns_are_taken_by_name(tmp_path):
    table = _study_table(n=15)
    names = ["t", *reversed(FPR2007_COLUMNS)]
    shuffled = {"time": table["time"], **{c: table[c] for c in names[1:]}}
    path = _write(tmp_path / "shuffled.csv", shuffled)
    path.write_text(path.read_text().replace("time,", "t,", 1))
    log = CsvReader().read(path)
    assert log.meta["layout"] == "fpr2007"
    np.testing.assert_allclose(log.imu[0]["gyro_x"], table["p"], rtol=1e-15)
    np.testing.assert_allclose(log.gps[0]["height"], table["h"], rtol=1e-15)
