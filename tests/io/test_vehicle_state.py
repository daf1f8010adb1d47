"""extra["vehicle_state"] (armed / landed, one row per change) from every reader."""

from __future__ import annotations

import functools
import struct
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from pymavlink import DFReader
from pymavlink.dialects.v20 import ardupilotmega as v20

from fprlog.flightlog import Stream, UNITS
from fprlog.io import read_log
from fprlog.io import ulog as ulog_module
from fprlog.io._vehicle_state import VEHICLE_STATE, state_stream
from fprlog.io.registry import clean_log

UOB = "uob_2023-07-06_10-12-18.bin"
DKLA = "dkla_log171.bin"
CORRUPT = "auterion_corrupt_unregistered_msg_id.ulg"
LOCAL = "auterion_quadrotor_local.ulg"
SMALL = "pyulog_sample_log_small.ulg"
VTOL = "arduplane_sitl_vtol.tlog"
REPLAY = "dronekit_flight_replay.tlog"
STAMP = 1_700_000_000_000_000     # tlog receive stamp, us since the epoch
NAN = np.nan


def _rows(s: Stream) -> list[tuple[float, float, float]]:
    return [(float(t), float(a), float(g)) for t, a, g in zip(s.time, s["armed"], s["landed"])]


def _same(a: float, b: float) -> bool:
    return (np.isnan(a) and np.isnan(b)) or a == b


@functools.lru_cache(maxsize=None)
def _read(path: Path):
    return read_log(path)


# ------------------------------------------------------------------ the helper

def test_state_stream_keeps_changes_and_holds_the_other_column():
    t = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    armed = np.array([0.0, 1.0, 1.0, NAN, NAN, 0.0])
    landed = np.array([NAN, NAN, NAN, 0.0, 1.0, NAN])
    s = state_stream(t, armed, landed, source="x", carry={"wall_time": t + 100})
    assert s.kind == VEHICLE_STATE
    assert _rows(s)[0][:2] == (1.0, 0.0) and np.isnan(_rows(s)[0][2])
    assert [r[0] for r in _rows(s)] == [1.0, 2.0, 4.0, 5.0, 6.0]       # 3.0 repeats the state
    assert list(s["armed"]) == [0, 1, 1, 1, 0]
    assert np.isnan(s["landed"][:2]).all() and list(s["landed"][2:]) == [0, 1, 1]
    assert list(s["wall_time"]) == [101, 102, 104, 105, 106]


def test_state_stream_same_time_keeps_the_last_message_and_sorts():
    t = np.array([5.0, 1.0, 5.0, NAN])
    s = state_stream(t, np.array([1.0, 0.0, 0.0, 1.0]), np.full(4, NAN), source="x")
    assert [(r[0], r[1]) for r in _rows(s)] == [(1.0, 0.0)]   # 5.0: armed then disarmed again
    assert state_stream(t, np.full(4, NAN), np.full(4, NAN), source="x") is None
    assert state_stream(np.empty(0), np.empty(0), np.empty(0), source="x") is None


def test_clean_log_leaves_the_event_series_alone():
    """Three events minutes apart: the timestamp cleaning would call the first an outlier."""
    from fprlog.flightlog import FlightLog

    s = state_stream(np.array([0.5, 600.0, 601.0]), np.array([0.0, 1.0, 0.0]),
                     np.full(3, NAN), source="x")
    flog = FlightLog(path="x", format="test", extra={VEHICLE_STATE: s})
    assert len(clean_log(flog).extra[VEHICLE_STATE]) == 3
    assert UNITS["armed"] == UNITS["landed"] == "1" and UNITS["temperature"] == "degC"


# ------------------------------------------------------------------ DataFlash

@functools.lru_cache(maxsize=None)
def _events(path: Path) -> dict[int, list[float]]:
    """DFReader's own EV (Id -> TimeUS s) and ARM records (ArmState -> TimeUS s, as -1 - state)."""
    log = DFReader.DFReader_binary(str(path), zero_time_base=False)
    out: dict[int, list[float]] = {}
    while (m := log.recv_match(type=["EV", "ARM"])) is not None:
        key = m.Id if m.get_type() == "EV" else -1 - m.ArmState
        out.setdefault(key, []).append(m.TimeUS * 1e-6)
    return out


@pytest.mark.realdata
def test_uob_armed_before_takeoff_disarmed_after_landing(real_log):
    """ArduCopter 4.3.6: the log opens armed (AUTO_ARMED, 15), takes off (NOT_LANDED, 28),
    lands (LAND_COMPLETE, 18; LAND_COMPLETE_MAYBE 17 before it changes nothing) and
    disarms (ARM ArmState 0, then EV DISARMED 11), at the EV/ARM TimeUS."""
    path = real_log(UOB)
    ev = _events(path)
    s = _read(path).extra[VEHICLE_STATE]
    assert s.source == "EV+ARM"
    rows = _rows(s)
    want = [(ev[15][0], 1.0, NAN), (ev[28][0], 1.0, 0.0), (ev[18][0], 1.0, 1.0),
            (ev[-1][0], 0.0, 1.0)]
    assert len(rows) == len(want)
    for got, exp in zip(rows, want):
        assert got[0] == pytest.approx(exp[0], abs=1e-9)
        assert all(_same(g, e) for g, e in zip(got[1:], exp[1:]))
    assert 1052.0 < rows[1][0] < 1052.2 and 1124.9 < rows[2][0] < 1125.0
    assert 1129.1 < rows[3][0] < ev[11][0] + 1e-9      # ARM record a few us before EV 11
    assert ev[17][0] < ev[18][0]                        # MAYBE first, not a row of its own
    imu_t = _read(path).imu[0].time
    assert rows[0][0] - imu_t[0] < 5.0 and imu_t[-1] > rows[-1][0]


@pytest.mark.realdata
def test_old_copter_events_without_time_take_the_record_before(real_log):
    """ArduCopter 3.3: EV records carry no time; ARMED (10) and NOT_LANDED (28) are dated by
    the timed record logged just before them (within an IMU interval, 20 ms here)."""
    path = real_log(DKLA)
    flog = _read(path)
    s = flog.extra[VEHICLE_STATE]
    assert s.source == "EV" and "time_source" in s.notes
    rows = _rows(s)
    assert [(r[1], r[2]) for r in rows][1:] == [(1.0, 0.0)]
    assert rows[0][1] == 1.0 and np.isnan(rows[0][2])
    assert rows[0][0] == pytest.approx(72.606, abs=0.03)
    assert rows[1][0] == pytest.approx(82.844, abs=0.03)
    imu = flog.imu[0].time
    for t in s.time:       # the preceding timed record is no further back than the IMU rate
        assert np.min(np.abs(imu - t)) <= 0.021


# ------------------------------------------------------------------ ULog

@pytest.mark.realdata
@pytest.mark.parametrize("name, armed, takeoff, landing, disarmed", [
    (CORRUPT, 408.889, 411.971, 501.060, 503.072),
    (LOCAL, 104.882, 110.085, 195.656, 196.433),
    (SMALL, 20.221, 22.674, 23.822, 25.830),
])
def test_ulog_status_and_land_detector(real_log, name, armed, takeoff, landing, disarmed):
    """vehicle_status.arming_state and vehicle_land_detected.landed; the log's own messages
    ("Armed by", "Takeoff detected", "Landing detected", "Disarmed") agree within 10 ms."""
    flog = _read(real_log(name))
    s = flog.extra[VEHICLE_STATE]
    assert s.source == "vehicle_status.arming_state + vehicle_land_detected.landed"
    rows = _rows(s)
    assert np.isnan(rows[0][1]) and rows[0][2] == 1.0        # land detector before status
    assert [r[1:] for r in rows[1:]] == [(1.0, 1.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
    np.testing.assert_allclose([r[0] for r in rows[1:]], [armed, takeoff, landing, disarmed],
                               atol=1e-3)
    texts = flog.meta["messages"]
    for word, t in (("Takeoff detected", takeoff), ("Landing detected", landing),
                    ("Disarmed", disarmed)):
        assert any(word in m and abs(tm - t) < 0.01 for tm, m in texts), word


def _fake_ulog(messages):
    return SimpleNamespace(data_list=[], logged_messages=[
        SimpleNamespace(timestamp=int(t * 1e6), message=m) for t, m in messages])


def test_ulog_falls_back_to_the_logged_messages():
    s = ulog_module._vehicle_state(_fake_ulog([
        (10.0, "[commander] Armed by RC switch\t"), (12.0, "[commander] Takeoff detected"),
        (50.0, "[commander] Landing detected"), (51.0, "[commander] Disarmed by landing"),
        (52.0, "[health_and_arming_checks] Preflight Fail: something")]))
    assert s.source == "logged messages"
    rows = _rows(s)
    assert rows[0][:2] == (10.0, 1.0) and np.isnan(rows[0][2])
    assert rows[1:] == [(12.0, 1.0, 0.0), (50.0, 1.0, 1.0), (51.0, 0.0, 1.0)]
    assert ulog_module._vehicle_state(_fake_ulog([(1.0, "[logger] Start file log")])) is None


# ------------------------------------------------------------------ tlog

@pytest.mark.realdata
def test_vtol_tlog_armed_from_the_heartbeats(real_log):
    """ArduPlane SITL: armed at the first HEARTBEAT, disarmed once ("Throttle disarmed");
    no EXTENDED_SYS_STATE, so landed is NaN throughout."""
    flog = _read(real_log(VTOL))
    s = flog.extra[VEHICLE_STATE]
    assert s.source == "HEARTBEAT" and list(s["armed"]) == [1.0, 0.0]
    assert np.isnan(s["landed"]).all()
    assert s.time[0] == pytest.approx(609.3, abs=0.1) and s.time[1] == pytest.approx(785.5, abs=0.1)
    assert s["wall_time"][1] - s["wall_time"][0] == pytest.approx(176.43, abs=0.01)


@pytest.mark.realdata
def test_replay_tlog_ignores_the_gcs_heartbeats(real_log):
    """dronekit replay: the GCS (255:0, MAV_TYPE_GCS) never arms; the copter arms seven times."""
    s = _read(real_log(REPLAY)).extra[VEHICLE_STATE]
    assert s.source == "HEARTBEAT"
    assert list(s["armed"]) == [0.0] + [1.0, 0.0] * 7
    assert np.all(np.diff(s.time) > 0)
    assert s.time[1] == pytest.approx(505.67, abs=0.05) and s.time[-1] == pytest.approx(1081.44, abs=0.05)


def _packet(mav, msg) -> bytes:
    return msg.pack(mav)


def test_crafted_tlog_heartbeat_extended_sys_state_and_temperature(tmp_path):
    """Autopilot and GCS HEARTBEATs, EXTENDED_SYS_STATE, SCALED_IMU2 with temperature (MAVLink 2
    extension, cdegC; 0 = not sent)."""
    ap, gcs = v20.MAVLink(None, 1, 1), v20.MAVLink(None, 255, 190)
    ap.WIRE_PROTOCOL_VERSION = gcs.WIRE_PROTOCOL_VERSION = "2.0"
    recs = []
    for k in range(20):
        t_ms = 1000 + 100 * k
        if k % 5 == 0:
            armed = v20.MAV_MODE_FLAG_SAFETY_ARMED if 5 <= k < 15 else 0
            recs.append(_packet(ap, v20.MAVLink_heartbeat_message(
                v20.MAV_TYPE_QUADROTOR, v20.MAV_AUTOPILOT_ARDUPILOTMEGA, armed | 1, 0, 4, 3)))
            recs.append(_packet(gcs, v20.MAVLink_heartbeat_message(
                v20.MAV_TYPE_GCS, v20.MAV_AUTOPILOT_INVALID, 128, 0, 0, 3)))
            landed = 1 if k < 5 or k >= 15 else 2 if k == 10 else 3
            recs.append(_packet(ap, v20.MAVLink_extended_sys_state_message(0, landed)))
        temp = 0 if k == 3 else 3512 + k
        recs.append(_packet(ap, v20.MAVLink_scaled_imu2_message(
            t_ms, 0, 0, -1000, 1, 2, 3, 0, 0, 0, temperature=temp)))
    path = tmp_path / "crafted.tlog"
    path.write_bytes(b"".join(struct.pack(">Q", STAMP + 25_000 * i) + p
                             for i, p in enumerate(recs)))
    for decoder in ("fast", "pymavlink"):
        from fprlog.io.tlog import TlogReader

        flog = TlogReader(decoder=decoder).read(path)
        imu = flog.imu[0]
        assert imu.source == "SCALED_IMU2"
        temp = imu["temperature"]
        assert np.isnan(temp[3]) and temp[0] == pytest.approx(35.12) and temp[19] == pytest.approx(35.31)
        s = flog.extra[VEHICLE_STATE]
        assert s.source == "HEARTBEAT+EXTENDED_SYS_STATE"
        states = [(a, g) for _, a, g in _rows(s)]
        assert states[0] == (0.0, 1.0) or (np.isnan(states[0][1]) and states[1] == (0.0, 1.0))
        assert states[-3:] == [(1.0, 0.0), (0.0, 0.0), (0.0, 1.0)]
        assert np.all(np.diff(s.time) > 0) and "wall_time" in s


# ------------------------------------------------------------------ generated logs

@pytest.fixture(scope="module")
def sim_logs(tmp_path_factory):
    """A 3 s simulated copter flight written as tlog, DataFlash and ULog."""
    from fprlog.sim.flight import simulate_flight
    from fprlog.sim.writers import write_log

    d = tmp_path_factory.mktemp("vehicle_state_sim")
    flight = simulate_flight("copter", seed=2, duration_s=3.0)
    return {fmt: write_log(flight, d / f"copter.{fmt}", fmt)[0] for fmt in ("tlog", "bin", "ulg")}


def test_generated_tlog_and_ulog_are_armed(sim_logs):
    """The simulator's tlog HEARTBEATs say armed (base_mode with SAFETY_ARMED) and its ULog
    vehicle_status says ARMED throughout: one row, armed, landed not said."""
    for fmt in ("tlog", "ulg"):
        flog = read_log(sim_logs[fmt])
        s = flog.extra[VEHICLE_STATE]
        assert len(s) == 1 and s["armed"][0] == 1.0 and np.isnan(s["landed"][0]), fmt
        assert s.time[0] <= flog.imu[0].time[0] + 1.0


def test_generated_logs_temperature_and_no_dataflash_events(sim_logs):
    """The simulator writes 40 degC as DataFlash IMU.T and RAW_IMU.temperature (4000 cdegC),
    and no EV/ARM records."""
    flog = read_log(sim_logs["bin"])
    assert VEHICLE_STATE not in flog.extra
    assert np.all(flog.imu[0]["temperature"] == 40.0)
    tl = read_log(sim_logs["tlog"])
    assert tl.imu[0].source == "RAW_IMU" and np.all(tl.imu[0]["temperature"] == 40.0)
    ul = read_log(sim_logs["ulg"])           # no sensor_gyro / sensor_accel topics
    assert all("temperature" not in s for s in ul.imu)
