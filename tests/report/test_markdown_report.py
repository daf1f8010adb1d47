"""Markdown report: tables well formed, every parameter and segment present, text escaped."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from fprlog.report.markdown import render_markdown
from fprlog.report.rows.air_data import air_data_rows
from fprlog.report.rows.parameters import parameter_rows
from report_fixtures import fit_result, shared_dir, simulated_log


def _result():
    path, _ = simulated_log(shared_dir())
    return fit_result(path, ukf=True)[0]


def _tables(text: str) -> list[list[str]]:
    tables, cur = [], []
    for line in text.splitlines():
        if line.startswith("|"):
            cur.append(line)
        elif cur:
            tables.append(cur)
            cur = []
    return tables + ([cur] if cur else [])


def _cells(line: str) -> int:
    return len(line.replace("\\|", "").strip("|").split("|"))


def test_markdown_tables_are_well_formed():
    result = _result()
    text = render_markdown(result, html_link="report.html")
    tables = _tables(text)
    assert len(tables) == 5             # parameters, air data, GPS antenna, segments, fit
    for t in tables:
        assert {_cells(line) for line in t} == {_cells(t[0])}
        assert set(t[1].replace("|", "")) == {"-"}
    params, air, lever, segments, fit = tables
    assert len(lever) - 2 == 3
    assert len(air) - 2 == len(air_data_rows(result)) >= 6
    assert len(params) - 2 == 12
    assert len(segments) - 2 == len(result["segments"])
    assert len(fit) - 2 == len(result["fit"])
    assert "[report.html](report.html)" in text
    assert result["log"]["sha256"] in text


def test_markdown_values_in_human_units():
    result = _result()
    p = result["parameters"]["gyro_bias_x"]
    row = next(r for r in parameter_rows(result) if r["name"] == "gyro_bias_x")
    assert row["unit"] == "deg/s"
    assert row["estimate"] == f"{np.degrees(p['value']):.4g} ± {np.degrees(p['sigma']):.2g}"
    gain = next(r for r in parameter_rows(result) if r["name"] == "accel_gain_z")
    assert gain["identifiable"] == ("yes" if result["parameters"]["accel_gain_z"]["identifiable"]
                                    else "no")


def test_markdown_escapes_pipes():
    result = copy.deepcopy(_result())
    result["warnings"] = ["a | b"]
    result["segments"][0]["reason"] = "x | y"
    text = render_markdown(result)
    assert "a \\| b" in text and "x \\| y" in text
    for t in _tables(text):
        assert {_cells(line) for line in t} == {_cells(t[0])}


def test_each_not_identifiable_reason_is_its_own_list_item():
    """The 'Not identifiable' list: one line per held parameter (the template's trim_blocks
    once glued every item onto the line before)."""
    result = copy.deepcopy(_result())
    held = ["accel_gain_x", "accel_gain_y", "accel_gain_z"]
    for n in held:
        p = result["parameters"][n]
        p.update(identifiable=False, sigma=None, reason="1-sigma is 0.3 x its range (limit 0.1)")
    text = render_markdown(result)
    items = [line for line in text.splitlines() if line.startswith("- `accel_gain_")]
    assert len(items) == len(held) and all(line.count("- `") == 1 for line in items), items


def _air_block() -> dict:
    """An ArduPilot-style ``air_data`` block as fprlog.calibrate.air_data writes it."""
    return {
        "airspeed": {
            "source": "ARSP[0]", "kind": "indicated", "channel": "pitot_airspeed",
            "rmse_mps": 0.09,
            "density": {"source": "barometer", "sigma_rel": 0.01, "mean_kgpm3": 1.1,
                        "eas2tas_mean": 1.055},
            "pressure_scale": {"value": 1.08, "sigma": 0.002, "sigma_with_density": 0.0110,
                               "unit": "1", "identifiable": True},
            "airspeed_scale": {"value": 1.0392, "sigma": 0.001, "unit": "1",
                               "identifiable": True},
            "offset_ias2": {"value": 0.0, "sigma": None, "unit": "m^2/s^2",
                            "identifiable": False, "reason": "held: 8 x its range"},
            "offset_pa": {"value": 0.0, "sigma": None, "unit": "Pa", "identifiable": False,
                          "reason": "held: 8 x its range"},
            "ratio": {"parameter": "ARSPD_RATIO", "logged": 2.0, "estimate": 1.85185,
                      "sigma": 0.0034, "sigma_with_density": 0.0189, "identifiable": True,
                      "onboard": {"value": 1.93, "what": "ratio", "source": "AIRSPEED_AUTOCAL",
                                  "note": ""}},
            "baseline": {"method": "GPS wind triangle (no IMU)", "pressure_scale": 1.21,
                         "pressure_scale_sigma": 0.01, "wind_n": 3.1, "wind_e": -4.2,
                         "wind_n_sigma": 0.1, "wind_e_sigma": 0.1, "samples": 900,
                         "heading_change_deg": 800.0, "rmse_mps": 0.3, "inflation": 4.0,
                         "ratio": {"parameter": "ARSPD_RATIO", "logged": 2.0,
                                   "estimate": 2.0 / 1.21, "sigma": 0.014,
                                   "sigma_with_density": 0.02, "identifiable": True}}},
        "wind": {"mode": "constant over the flight",
                 "wind_n": {"value": 3.0, "sigma": 0.02, "unit": "m/s", "identifiable": True},
                 "wind_e": {"value": -4.0, "sigma": 0.03, "unit": "m/s", "identifiable": True},
                 "speed_mps": 5.0, "from_deg": 126.87,
                 "onboard": {"wind_n": 2.8, "wind_e": -4.1, "source": "WIND"}},
        "flow_angles": {"alpha": {
            "gain": {"value": 1.02, "sigma": 0.005, "unit": "1", "identifiable": True},
            "bias": {"value": np.radians(0.5), "sigma": np.radians(0.05), "unit": "rad",
                     "identifiable": True}}},
    }


def test_air_data_rows_in_display_units():
    rows = {r["name"]: r for r in air_data_rows({"air_data": _air_block()})}
    ps = rows["pressure scale (IAS² / EAS²)"]
    assert ps["value"] == "1.08" and ps["sigma"] == "0.011"           # with the density's error
    sc = rows["airspeed scale error (IAS / EAS − 1)"]
    assert sc["unit"] == "%" and sc["value"] == "3.92" and "reads high" in sc["note"]
    # the square root of the pressure scale: half its relative sigma
    assert float(sc["sigma"]) == pytest.approx(100 * 0.011 / (2 * np.sqrt(1.08)), rel=0.01)
    off = rows["zero offset"]
    assert off["unit"] == "Pa" and off["identifiable"] == "no"
    assert "not determined" in off["value"] and "held: 8 x its range" in off["note"]
    r = rows["ARSPD_RATIO"]
    assert (r["logged"], r["value"], r["sigma"], r["onboard"]) == ("2", "1.852", "0.019", "1.93")
    assert "AIRSPEED_AUTOCAL" in r["note"]
    assert rows["wind north (toward)"]["estimate"] == "3 ± 0.02"
    assert rows["wind east (toward)"]["onboard"] == "-4.1"
    assert rows["wind speed, from"]["value"] == "5 from 127"
    # the plain wind triangle beside the estimate
    assert ps["baseline"] == "1.21 ± 0.01" and r["baseline"] == "1.653 ± 0.02"
    assert sc["baseline"] == "10" and rows["wind east (toward)"]["baseline"] == "-4.2 ± 0.1"
    assert "wind north drift" not in rows
    assert rows["angle-of-attack vane gain error"]["value"] == "2"
    assert rows["angle-of-attack vane bias"]["estimate"] == "0.5 ± 0.05"
    assert "sideslip vane bias" not in rows


def test_air_data_table_in_the_markdown_and_older_results_without_it():
    result = copy.deepcopy(_result())
    result["air_data"] = _air_block()
    text = render_markdown(result)
    assert "### Air data" in text and "| ARSPD_RATIO | 1 | 2 | 1.852 ± 0.019 | 1.93 |" in text
    assert "- air density from barometer (assumed ±1.0 %)" in text
    for t in _tables(text):
        assert {_cells(line) for line in t} == {_cells(t[0])}
    del result["air_data"]                         # a result of fprlog before air data
    old = render_markdown(result)
    assert "### Air data" not in old and len(_tables(old)) == 4     # with the GPS antenna
    assert air_data_rows(result) == []


def test_air_data_rows_of_a_drifting_wind():
    block = _air_block()
    block["wind"].update(epoch_s=400.0, mode="linear drift over the flight, constant within "
                         "each segment",
                         wind_n_rate={"value": 0.001, "sigma": 2e-4, "unit": "m/s^2",
                                      "identifiable": True},
                         wind_e_rate={"value": -0.0005, "sigma": None, "unit": "m/s^2",
                                      "identifiable": False, "reason": "too short"})
    rows = {r["name"]: r for r in air_data_rows({"air_data": block})}
    assert rows["wind north drift"]["unit"] == "m/s per min"
    assert rows["wind north drift"]["estimate"] == "0.06 ± 0.012"
    assert rows["wind east drift"]["identifiable"] == "no" and "too short" in \
        rows["wind east drift"]["note"]
    assert rows["wind north (toward)"]["note"].endswith("at t = 400 s")


@pytest.mark.parametrize("estimator", ["output-error", "gls"])
def test_markdown_names_the_estimator_that_ran(estimator):
    result = copy.deepcopy(_result())
    result["method"]["estimator"] = estimator
    assert f"Estimate ± 1σ ({estimator})." in render_markdown(result)
