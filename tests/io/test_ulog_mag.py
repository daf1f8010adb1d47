"""ULogReader's compass streams: sensor_mag (gauss) -> the raw field in mGauss, body frame,
CAL_MAG{n}_* matched by device id; checked against PX4's own vehicle_magnetometer."""

from __future__ import annotations

import numpy as np
import pytest

from fprlog.flightlog import MAG_COLUMNS
from fprlog.io import read_log
from fprlog.io._compass import px4_rotation

NEW = "auterion_corrupt_unregistered_msg_id.ulg"     # PX4 v1.17: sensor_mag raw
OLD = "pyulog_sample_log_small.ulg"                  # PX4 v1.11: the driver calibrated it


def _vehicle_magnetometer(path):
    import pyulog

    u = pyulog.ULog(str(path), ["vehicle_magnetometer"])
    d = [d for d in u.data_list if d.name == "vehicle_magnetometer"][0]
    t = d.data.get("timestamp_sample", d.data["timestamp"]) * 1e-6
    v = np.column_stack([d.data[f"magnetometer_ga[{i}]"] for i in range(3)]) * 1000.0
    dev = int(d.data["device_id"][0]) if "device_id" in d.data else None
    return t, v, dev


def _px4_correct(s, params) -> np.ndarray:
    """What vehicle_magnetometer holds, from the raw body-frame field read: R S (R^T raw - OFF)."""
    n = s.notes["calibration_slot"]
    cal = s.notes["calibration_in_effect"]
    rot, _ = px4_rotation(params, n)
    p = f"CAL_MAG{n}_"
    d = [cal.get(f"{p}{a}SCALE", 1.0) for a in "XYZ"]
    o = [cal.get(f"{p}{a}ODIAG", 0.0) for a in "XYZ"]
    scale = np.array([[d[0], o[0], o[1]], [o[0], d[1], o[2]], [o[1], o[2], d[2]]])
    off = np.array([cal.get(f"{p}{a}OFF", 0.0) for a in "XYZ"]) * 1000.0
    return ((s.stack(MAG_COLUMNS) @ rot - off) @ scale.T) @ rot.T


#: name -> [(source, device_id, calibration slot, samples, undone)], motor-load source
REAL_MAG = {
    NEW: ([("sensor_mag[0]", 4395033, 0, 95, False), ("sensor_mag[1]", 8944643, 1, 95, False)],
          "actuator_motors (mean) + battery_status.current_a"),
    "auterion_quadrotor_local.ulg": ([("sensor_mag[0]", 396809, 0, 92, False),
                                      ("sensor_mag[1]", 396321, 1, 92, False)],
                                     "actuator_motors (mean) + battery_status.current_a"),
    OLD: ([("sensor_mag[0]", 589858, 0, 6, True), ("sensor_mag[1]", 592905, 1, 6, True)],
          "actuator_controls_0.control[3] + battery_status.current_a"),
}


@pytest.mark.realdata
@pytest.mark.parametrize("name", sorted(REAL_MAG))
def test_real_ulog_mag_inventory(real_log, name):
    flog = read_log(real_log(name))
    want, load_source = REAL_MAG[name]
    got = [(s.source, s.notes["device_id"], s.notes["calibration_slot"], len(s),
            s.notes["undone"]) for s in flog.mag]
    assert got == want
    for s in flog.mag:
        assert s.notes["logged_units"] == "gauss" and s.notes["frame"].startswith("body FRD")
        assert 250.0 < np.median(np.linalg.norm(s.stack(MAG_COLUMNS), axis=1)) < 800.0
    load = flog.extra["motor_load"]
    assert load.source == load_source
    assert 0.0 <= np.nanmin(load["throttle"]) and np.nanmax(load["throttle"]) <= 1.0


@pytest.mark.realdata
@pytest.mark.parametrize("name,tol", [(OLD, 1e-3), (NEW, 15.0)])
def test_raw_field_recalibrated_is_vehicle_magnetometer(real_log, name, tol):
    """PX4's calibration applied to the raw field read gives PX4's own calibrated field: exactly
    where the v1.11 driver had calibrated sensor_mag (its prime compass is sampled with
    vehicle_magnetometer), within the motion between samples up to 0.3 s apart in v1.17."""
    path = real_log(name)
    flog = read_log(path)
    t, v, dev = _vehicle_magnetometer(path)
    prime = [s for s in flog.mag if dev is None or s.notes["device_id"] == dev]
    s = prime[-1] if dev is None else prime[0]     # v1.11: the external one is prime
    j = np.clip(np.searchsorted(t, s.time), 0, len(t) - 1)
    diff = np.median(np.abs(_px4_correct(s, flog.params) - v[j]), axis=0)
    assert np.all(diff < tol), diff
    # and the raw field itself is not the calibrated one (the test can tell them apart)
    assert np.any(np.median(np.abs(s.stack(MAG_COLUMNS) - v[j]), axis=0) > tol)

