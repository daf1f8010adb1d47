"""The summary's rows: the method block as option -> value with units (issue 29 item 7)."""

from __future__ import annotations

from fprlog.report.rows.summary import method_rows, option_rows


def test_method_rows_name_each_option_with_its_unit():
    rows = method_rows({"method": {"name": "lm", "options": {"ftol": 1e-7, "max_iter": 40},
                                   "elapsed_s": 3.84329, "success": False,
                                   "outputs": ["position", "attitude"],
                                   "robust": {"loss": "huber", "reject_beyond": 6.0}}})
    by = {r["key"]: r for r in rows}
    assert [r["key"] for r in rows] == ["name", "options.ftol", "options.max_iter",
                                        "elapsed_s", "success", "outputs", "robust.loss",
                                        "robust.reject_beyond"]
    assert by["elapsed_s"] == {"key": "elapsed_s", "option": "fit time", "value": "3.843",
                               "unit": "s"}
    assert by["options.ftol"]["value"] == "1e-07" and by["success"]["value"] == "no"
    assert by["outputs"]["value"] == "position, attitude"
    assert by["robust.reject_beyond"]["unit"] == "robust sigmas"


def test_unlabelled_keys_take_the_unit_their_name_carries():
    rows = option_rows({"noise": {"gps_pos": {"accuracy_m": [0.27, 0.37]},
                                  "imu": {"imu_interval_s": 0.04, "gyro": {"sigma_radps": 0.1}}},
                        "options": {"rate_hz": 10.0, "gps_wander": True, "kappa": None}})
    by = {r["key"]: (r["value"], r["unit"]) for r in rows}
    assert by == {"noise.gps_pos.accuracy_m": ("0.27, 0.37", "m"),
                  "noise.imu.imu_interval_s": ("0.04", "s"),
                  "noise.imu.gyro.sigma_radps": ("0.1", "rad/s"),
                  "options.rate_hz": ("10", "Hz"), "options.gps_wander": ("yes", ""),
                  "options.kappa": ("–", "")}
