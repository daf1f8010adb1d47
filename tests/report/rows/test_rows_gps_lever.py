"""The GPS lever arm's display rows and terminal lines."""

from fprlog.report.rows.gps_lever import gps_lever_info, gps_lever_rows
from fprlog.report.text import render_gps_lever

RESULT = {"gps_lever": {
    "configured": {"lever_m": [0.0, 0.0, 0.0], "gps_params": [], "imu_params": [],
                   "note": "the log has no GPS_POS1_X|Y|Z: the antenna taken at the body origin"},
    "parameters": {
        "gps_lever_x": {"configured": 0.0, "estimate": None, "sigma": None, "unit": "m",
                        "identifiable": False, "held": True,
                        "reason": "1-sigma is 0.15 x its range (limit 0.1): held"},
        "gps_lever_y": {"configured": 0.0, "estimate": 0.052, "sigma": 0.035, "unit": "m",
                        "identifiable": True, "held": False},
        "gps_lever_z": {"configured": 0.0, "estimate": -0.2006, "sigma": 0.0318, "unit": "m",
                        "identifiable": True, "held": False}}}}


def test_rows_in_cm_beside_the_configured_value():
    rows = gps_lever_rows(RESULT)
    assert [r["name"] for r in rows] == ["gps_lever_x", "gps_lever_y", "gps_lever_z"]
    assert rows[0]["value"] == "held" and "0.15 x its range" in rows[0]["note"]
    assert rows[2]["value"] == "-20.1" and rows[2]["sigma"] == "3.2"
    assert rows[1]["configured"] == "+0.0" and rows[1]["unit"] == "cm"
    assert gps_lever_info(RESULT) == [RESULT["gps_lever"]["configured"]["note"]]


def test_terminal_lines_and_none_without_a_block():
    lines = render_gps_lever(RESULT)
    assert lines[1] == "GPS antenna relative to the IMU (body axes, cm):"
    assert "  gps_lever_z: configured +0.0, estimate -20.1 +- 3.2" in lines
    assert render_gps_lever({}) == []
    conf = {**RESULT["gps_lever"]["configured"], "note": None,
            "gps_params": ["GPS1_POS_X", "GPS1_POS_Y", "GPS1_POS_Z"],
            "imu_params": ["INS_POS1_X", "INS_POS1_Y", "INS_POS1_Z"]}
    info = gps_lever_info({"gps_lever": {**RESULT["gps_lever"], "configured": conf}})
    assert info == ["configured: GPS1_POS_X, GPS1_POS_Y, GPS1_POS_Z less INS_POS1_X, INS_POS1_Y, "
                    "INS_POS1_Z (antenna relative to the IMU, body axes)"]
