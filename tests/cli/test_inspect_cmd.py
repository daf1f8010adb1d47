"""``fprlog inspect`` on every real log: format, vehicle, rates within 10 % of SOURCES.md, damage."""

from __future__ import annotations

import contextlib
import functools
import io
import json
import importlib.util

import pytest

from fprlog.cli import main
from fprlog.inspect import SCHEMA

# From ../shared/real_logs/SOURCES.md: format, vehicle class and type, duration (s; for the
# tlog with a silent tail the whole file's receive-time span), stream rates (Hz).
EXPECTED = {
    "dkla_log171.bin": dict(format="dataflash", vclass="multirotor", vtype="quadrotor",
                            duration=242, rates={"imu[0]": 50, "imu[1]": 50, "imu[2]": 50,
                                                 "attitude": 10, "gps[0]": 5}),
    "uob_2023-07-06_10-12-18.bin": dict(format="dataflash", vclass="multirotor", vtype="quadrotor",
                                        duration=98, rates={"imu[0]": 25, "imu[1]": 25,
                                                            "imu[2]": 25, "attitude": 10,
                                                            "gps[0]": 5}),
    "auterion_corrupt_unregistered_msg_id.ulg": dict(format="ulog", vclass="multirotor",
                                                     vtype="quadrotor", duration=95,
                                                     rates={"imu[0]": 200, "attitude": 20,
                                                            "gps[0]": 0.6}),
    "auterion_quadrotor_local.ulg": dict(format="ulog", vclass="multirotor", vtype="quadrotor",
                                         duration=92, rates={"attitude": 20}),
    "pyulog_sample_log_small.ulg": dict(format="ulog", vclass="vtol", vtype="vtol",
                                        duration=6.5, rates={}),
    "dronekit_flight_replay.tlog": dict(format="tlog", vclass="multirotor", vtype="quadrotor",
                                        duration=1377, rates={"imu[0]": 2.7, "gps[0]": 2.7,
                                                              "attitude": 2.7}),
    "arduplane_sitl_vtol.tlog": dict(format="tlog", vclass="vtol", vtype="vtol", duration=208,
                                     rates={"imu[0]": 4, "attitude": 4, "gps[0]": 4,
                                            "airspeed": 4}),
}

pytestmark = pytest.mark.realdata


def run(args: list[str]) -> tuple[int, str, str]:
    """fprlog's exit code, stdout and stderr."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(args)
    return code, out.getvalue(), err.getvalue()


@functools.lru_cache(maxsize=None)
def _inspect_json(path: str) -> tuple[int, str, str]:
    return run(["inspect", path, "--json"])


def _path(real_log, name):
    if name.endswith(".ulg") and importlib.util.find_spec("fprlog.io.ulog") is None:
        pytest.skip("the ULog reader (fprlog/io/ulog.py) is not there yet")
    return real_log(name)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_inspect_json_matches_sources(real_log, name):
    exp = EXPECTED[name]
    code, out, err = _inspect_json(str(_path(real_log, name)))
    assert code == 0, err
    s = json.loads(out)
    assert s["schema"] == SCHEMA
    assert (s["format"], s["vehicle_class"], s["vehicle_type"]) == \
        (exp["format"], exp["vclass"], exp["vtype"])
    span = s["file_span_s"] if s["file_span_s"] else s["duration_s"]
    assert span == pytest.approx(exp["duration"], rel=0.10)
    rates = {st["name"]: st["rate_hz"] for st in s["streams"]}
    for stream, hz in exp["rates"].items():
        assert rates[stream] == pytest.approx(hz, rel=0.10), stream
    assert s["parameters"] > 100 and (s["firmware"] or s["firmware_family"])
    for st in s["streams"]:
        assert st["count"] > 0 and st["largest_gap_s"] >= 0


def test_damage_is_counted(real_log):
    s = json.loads(_inspect_json(str(_path(real_log, "dronekit_flight_replay.tlog")))[1])
    # the radio's 1314 damaged packets and the cut-off last record
    assert s["corrupt_packets"] == 1315 == s["repairs"]["corrupt_packets"]
    assert any("truncated" in n for n in s["notes"])
    assert max(st["largest_gap_s"] for st in s["streams"]) > 17.0      # the 18 s gap
    s = json.loads(_inspect_json(str(_path(real_log, "auterion_corrupt_unregistered_msg_id.ulg")))[1])
    assert s["corrupt_packets"] > 0


def test_gps_fix_summaries(real_log):
    s = json.loads(_inspect_json(str(_path(real_log, "auterion_quadrotor_local.ulg")))[1])
    assert s["gps"]["has_3d_fix"] is False and s["gps"]["fraction_3d_fix"] == 0.0
    s = json.loads(_inspect_json(str(_path(real_log, "uob_2023-07-06_10-12-18.bin")))[1])
    assert s["gps"]["best_fix_type"] >= 3 and s["gps"]["fraction_3d_fix"] == 1.0
    assert s["gps"]["satellites_max"] >= 10
    assert s["onboard_bias"]["source"].startswith("EKF3") and s["onboard_bias"]["cores"] == 3
    s = json.loads(_inspect_json(str(_path(real_log, "dkla_log171.bin")))[1])
    assert 0.5 < s["gps"]["fraction_3d_fix"] < 1.0            # no fix at the start
    assert "accel_bias_z" in s["onboard_bias"]["axes"]


def test_human_table(real_log):
    code, out, err = run(["inspect", str(_path(real_log, "arduplane_sitl_vtol.tlog"))])
    assert code == 0 and err == ""
    assert "vehicle    vtol (vtol)" in out and "ArduPlane V3.10.0-dev" in out
    assert "imu[0]" in out and "RAW_IMU" in out and "best fix RTK fixed" in out
    assert "onboard    AHRS" in out


#: per real log: (stream name, source, logged units, undone) of each compass, motor-load source
MAG = {
    "dkla_log171.bin": ([("mag[0]", "MAG[0]", "mGauss", True), ("mag[1]", "MAG2[1]", "mGauss", True),
                         ("mag[2]", "MAG3[2]", "mGauss", True)], "CTUN+CURR"),
    "uob_2023-07-06_10-12-18.bin": ([("mag[0]", "MAG[0]", "mGauss", True),
                                     ("mag[1]", "MAG[1]", "mGauss", True)], "CTUN+BAT"),
    "auterion_quadrotor_local.ulg": ([("mag[0]", "sensor_mag[0]", "gauss", False),
                                      ("mag[1]", "sensor_mag[1]", "gauss", False)],
                                     "actuator_motors (mean) + battery_status.current_a"),
    "dronekit_flight_replay.tlog": ([("mag[0]", "RAW_IMU", "mGauss", True),
                                     ("mag[1]", "SCALED_IMU2", "mGauss", True)],
                                    "VFR_HUD+SYS_STATUS"),
}


@pytest.mark.parametrize("name", sorted(MAG))
def test_inspect_lists_the_compasses(real_log, name):
    """--json: one entry per compass with rate, gaps, saturation and the calibration in
    effect; the text: two lines per compass and the motor load."""
    path = str(_path(real_log, name))
    code, out, _ = _inspect_json(path)
    assert code == 0
    s = json.loads(out)
    want, load = MAG[name]
    assert [(m["name"], m["source"], m["logged_units"], m["undone"]) for m in s["mag"]] == want
    assert s["motor_load"]["source"] == load
    for m in s["mag"]:
        assert m["median_rate_hz"] > 0.5 and m["saturated"] == 0
        assert 250 < m["field_median_mgauss"] < 1000
        assert m["calibration_in_effect"]            # every one of these logs has parameters
    assert [st["name"] for st in s["streams"] if st["kind"] == "mag"] == [w[0] for w in want]
    code, text, _ = run(["inspect", path])
    lines = [ln for ln in text.splitlines() if ln.startswith("compass")]
    assert len(lines) == len(want)
    assert all(f"{w[0]} {w[1]} ({w[2]})" in ln for w, ln in zip(want, lines))
    assert text.count("in effect: ") == len(want) and f"motor load {load}" in text
    if name.endswith(".bin"):
        assert "in effect: OFS " in text and "MOTCT 0" in text


def test_inspect_calibration_text():
    from fprlog.cli.inspect_cmd import calibration_text

    assert calibration_text({}) == "none logged"
    assert calibration_text({"COMPASS_OFS2_X": 1.0, "COMPASS_OFS2_Y": -2.5, "COMPASS_OFS2_Z": 3.0,
                             "COMPASS_MOTCT": 1.0}) == "OFS 1 -2.5 3, MOTCT 1"
    assert calibration_text({"CAL_MAG0_XOFF": 0.1, "CAL_MAG0_YOFF": 0.2, "CAL_MAG0_ZOFF": 0.3,
                             "CAL_MAG0_YAW": 0.0}) == "OFF 0.1 0.2 0.3, YAW 0"
