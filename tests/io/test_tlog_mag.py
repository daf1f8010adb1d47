"""TlogReader's compass streams: RAW_IMU / SCALED_IMU2 (mGauss) and HIGHRES_IMU (gauss), the
in-flight correction undone, the motor load; the independent JSBSim flights and the real logs."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fprlog.flightlog import MAG_COLUMNS
from fprlog.io import read_log
from fprlog.io.tlog import TlogReader
from fprlog.rotations import euler2dcm

SHARED = Path(__file__).resolve().parents[2] / ".." / "shared" / "independent_flights"


class _Writer:
    def __init__(self) -> None:
        self.buf = bytearray()
        self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)

    def send(self, wall_s: float, name: str, *args):
        pkt = getattr(self.mav, f"{name}_encode")(*args).pack(self.mav)
        self.buf += struct.pack(">Q", int(round(wall_s * 1e6))) + pkt


OFS = np.array([120.0, -40.0, 75.0])
DIA = np.array([1.05, 0.97, 1.01])
ODI = np.array([0.02, -0.03, 0.01])
MOT = np.array([30.0, -12.0, 5.0])
M = np.array([[DIA[0], ODI[0], ODI[1]], [ODI[0], DIA[1], ODI[2]], [ODI[1], ODI[2], DIA[2]]])


def _ardupilot_tlog(path: Path, raw: np.ndarray, thr: np.ndarray, amps: np.ndarray) -> None:
    """ArduCopter-like: COMPASS_* parameters, RAW_IMU carrying the corrected field (int16
    mGauss, as send_raw_imu sends compass.get_field(0)), SCALED_IMU2 without a compass (zeros),
    VFR_HUD throttle (%) and SYS_STATUS current (cA) in the same bursts."""
    w = _Writer()
    epoch = 1_700_000_000.0
    w.send(epoch, "heartbeat", 2, 3, 0, 0, 0)
    params = {f"COMPASS_{g}_{a}": float(v[i]) for g, v in (("OFS", OFS), ("DIA", DIA),
                                                             ("ODI", ODI), ("MOT", MOT))
              for i, a in enumerate("XYZ")}
    params["COMPASS_MOTCT"] = 1.0
    for i, (k, v) in enumerate(params.items()):
        w.send(epoch + 0.01, "param_value", k.encode(), v, 9, len(params), i)
    corrected = (raw + OFS) @ M.T + thr[:, None] * MOT
    for k in range(len(raw)):
        boot, wall = 5.0 + 0.1 * k, epoch + 1.0 + 0.1 * k
        mx, my, mz = (int(round(v)) for v in corrected[k])
        w.send(wall, "raw_imu", int(boot * 1e6), 0, 0, -1000, 0, 0, 0, mx, my, mz)
        w.send(wall, "scaled_imu2", int(boot * 1e3), 0, 0, -1000, 0, 0, 0, 0, 0, 0)
        w.send(wall, "vfr_hud", 0.0, 0.0, 0, int(round(100 * thr[k])), 10.0, 0.0)
        w.send(wall, "sys_status", 0, 0, 0, 500, 12000, int(round(100 * amps[k])), 80, 0, 0,
               0, 0, 0, 0)
    path.write_bytes(bytes(w.buf))


def test_ardupilot_raw_imu_correction_undone(tmp_path):
    n = 50
    yaw = np.linspace(0.0, 2 * np.pi, n)       # a turn: the field rotates in the body frame
    c_bn = np.transpose(euler2dcm(np.column_stack([0.2 * np.sin(yaw), 0.1 * np.cos(yaw), yaw])),
                        (0, 2, 1))
    raw = c_bn @ np.array([200.0, -30.0, 400.0]) + np.array([-60.0, 90.0, 20.0])
    thr = np.round(np.linspace(0.1, 0.9, n), 2)
    amps = np.linspace(1.0, 20.0, n)
    path = tmp_path / "copter.tlog"
    _ardupilot_tlog(path, raw, thr, amps)
    for decoder in ("fast", "pymavlink"):
        flog = TlogReader(decoder).read(path)
        assert len(flog.mag) == 1          # SCALED_IMU2's zeros: no second compass
        s = flog.mag[0]
        assert (s.kind, s.source, s.instance) == ("mag", "RAW_IMU", 0)
        # the int16 rounding of the corrected field is all that separates it from the raw one
        np.testing.assert_allclose(s.stack(MAG_COLUMNS), raw, atol=1.0)
        assert s.notes["undone"] is True and s.notes["logged_units"] == "mGauss"
        assert s.notes["calibration_in_effect"]["COMPASS_OFS_X"] == 120.0
        assert s.notes["calibration_in_effect"]["COMPASS_MOTCT"] == 1.0
        assert s.notes["saturated"] == 0 and s.notes["not_sent"] == 0
        load = flog.extra["motor_load"]
        np.testing.assert_allclose(load["throttle"], thr)
        np.testing.assert_allclose(load["current"], amps, atol=0.005)
        assert load.source == "VFR_HUD+SYS_STATUS"
        assert ("mag[0]", s) in list(flog.streams())


def test_px4_highres_imu_gauss_and_cal_mag(tmp_path):
    """PX4 (MAV_AUTOPILOT 12): HIGHRES_IMU xmag.. in gauss, the CAL_MAG0 correction undone;
    samples whose fields_updated does not mark the compass are not new ones and are left out."""
    w = _Writer()
    epoch = 1_700_000_000.0
    w.send(epoch, "heartbeat", 2, 12, 0, 0, 0)
    cal = {"CAL_MAG0_XOFF": 0.05, "CAL_MAG0_YOFF": -0.02, "CAL_MAG0_ZOFF": 0.1,
           "CAL_MAG0_XSCALE": 1.1, "CAL_MAG0_YSCALE": 1.0, "CAL_MAG0_ZSCALE": 0.9}
    for i, (k, v) in enumerate(cal.items()):
        w.send(epoch, "param_value", k.encode(), v, 9, len(cal), i)
    raw_g = np.array([0.2, -0.1, 0.4])
    corr = (raw_g - [0.05, -0.02, 0.1]) * [1.1, 1.0, 0.9]
    for k in range(20):
        fu = 0x1FF if k % 2 == 0 else 0x3F
        w.send(epoch + 1 + 0.01 * k, "highres_imu", int((3.0 + 0.01 * k) * 1e6), 0, 0, -9.8,
               0, 0, 0, *corr, 1000.0, 0, 0, 20.0, fu, 0)
    path = tmp_path / "px4.tlog"
    path.write_bytes(bytes(w.buf))
    s = read_log(path).mag[0]
    assert s.source == "HIGHRES_IMU" and len(s) == 10 and s.notes["samples_not_updated"] == 10
    np.testing.assert_allclose(s.stack(MAG_COLUMNS), np.tile(raw_g * 1000, (10, 1)), atol=1e-3)
    assert s.notes["undone"] is True and s.notes["logged_units"] == "gauss"
    assert set(s.notes["calibration_in_effect"]) == set(cal)


def _shared(name: str) -> tuple[Path, dict]:
    path = SHARED / f"{name}.tlog"
    if not path.exists():
        pytest.skip(f"{path} absent")
    return path, json.loads(path.with_suffix("").with_suffix(".truth.json").read_text())


@pytest.mark.parametrize("name,source,units", [
    ("jsbsim_fixedwing_raw50_mag", "RAW_IMU", "mGauss"),
    ("jsbsim_multirotor_hr100_mag", "HIGHRES_IMU", "gauss"),
])
def test_independent_jsbsim_flights_field_matches_truth(name, source, units):
    """The raw field read matches the truth's model A C_bn m_n + b + c thr (ATTITUDE and
    VFR_HUD throttle from the log), and corrected with the truth's ArduPilot parameters its
    length is the WMM field's (~233 mGauss) within the noise."""
    path, truth = _shared(name)
    flog = read_log(path)
    mag = truth["mag"]
    assert [s.source for s in flog.mag] == [source]
    s = flog.mag[0]
    assert s.notes["logged_units"] == units and s.notes["undone"] is False
    assert s.notes["calibration_in_effect"] == {}
    raw = s.stack(MAG_COLUMNS)
    att = flog.attitude
    eul = [np.interp(s.time, att.time, np.unwrap(att[c])) for c in ("roll", "pitch", "yaw")]
    c_bn = np.transpose(euler2dcm(np.column_stack(eul)), (0, 2, 1))    # NED -> body
    thr = np.interp(s.time, flog.extra["motor_load"].time, flog.extra["motor_load"]["throttle"])
    m_b = np.einsum("nij,j->ni", c_bn, np.asarray(mag["field_ned_mgauss"]))
    model = m_b @ np.asarray(mag["A"]).T + mag["b_mgauss"] + thr[:, None] * np.asarray(
        mag["c_mgauss_per_throttle"])
    rms = np.sqrt(np.mean((raw - model) ** 2, axis=0))
    assert np.all(rms < 6.0), rms    # 1.5 mGauss noise, ~0.3 deg attitude error, 1 mGauss steps
    ap = mag["ardupilot"]
    m = np.array([[ap["COMPASS_DIA_X"], ap["COMPASS_ODI_X"], ap["COMPASS_ODI_Y"]],
                  [ap["COMPASS_ODI_X"], ap["COMPASS_DIA_Y"], ap["COMPASS_ODI_Z"]],
                  [ap["COMPASS_ODI_Y"], ap["COMPASS_ODI_Z"], ap["COMPASS_DIA_Z"]]])
    ofs = np.array([ap[f"COMPASS_OFS_{a}"] for a in "XYZ"])
    mot = np.array([ap[f"COMPASS_MOT_{a}"] for a in "XYZ"])
    corrected = (raw + ofs) @ m.T + thr[:, None] * mot
    length = np.linalg.norm(corrected, axis=1)
    field = np.linalg.norm(mag["field_ned_mgauss"])
    assert 200.0 < field < 260.0
    assert abs(np.median(length) - field) < 2.0 and np.std(length) < 6.0


#: compass inventory of the real logs: (source, instance, samples, undone, COMPASS_OFS_X)
REAL_MAG = {
    "dronekit_flight_replay.tlog": [("RAW_IMU", 0, 2856, True, -95.9601821899414),
                                    ("SCALED_IMU2", 1, 2852, True, -139.0)],
    "arduplane_sitl_vtol.tlog": [("RAW_IMU", 0, 794, True, 4.528585910797119),
                                 ("SCALED_IMU2", 1, 795, True, 4.528585910797119)],
}


@pytest.mark.realdata
@pytest.mark.parametrize("name", sorted(REAL_MAG))
def test_real_tlog_mag_inventory(real_log, name):
    flog = read_log(real_log(name))
    got = [(s.source, s.instance, len(s), s.notes["undone"],
            s.notes["calibration_in_effect"].get(f"COMPASS_OFS{'' if i == 0 else i + 1}_X"))
           for i, s in enumerate(flog.mag)]
    assert got == REAL_MAG[name]
    for s in flog.mag:
        length = np.linalg.norm(s.stack(MAG_COLUMNS), axis=1)
        assert 300.0 < np.median(length) < 800.0     # the Earth's field plus hard iron
        assert s.notes["saturated"] == 0 and s.notes["spikes"] == 0
    assert "throttle" in flog.extra["motor_load"]
