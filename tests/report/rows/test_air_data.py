"""The air-data rows (issue 29 item 6): one airspeed-scale 1-sigma, with the air density's
error and labelled, in every report; a wind below its own 1-sigma gets no direction."""

from __future__ import annotations

import math

import pytest

from fprlog.report.markdown import render_markdown
from fprlog.report.rows.air_data import (air_data_card, air_data_rows, airspeed_scale_error,
                                         wind_speed)
from fprlog.report.text import render_report

PS, PS_FIT, PS_DENS = 0.978, 0.0024, 0.0101          # pressure scale, fit-only and with density


def _block(wind_n: float = 3.0, wind_e: float = -4.0, wind_sigma: float = 0.05) -> dict:
    return {"airspeed": {
        "source": "VFR_HUD", "kind": "indicated", "channel": "pitot_airspeed",
        "density": {"source": "barometer", "sigma_rel": 0.01, "mean_kgpm3": 1.14,
                    "eas2tas_mean": 1.04},
        "pressure_scale": {"value": PS, "sigma": PS_FIT, "unit": "1", "identifiable": True,
                           "held": False, "sigma_with_density": PS_DENS},
        "airspeed_scale": {"value": math.sqrt(PS), "sigma": PS_FIT / (2 * math.sqrt(PS)),
                           "unit": "1", "identifiable": True}},
        "wind": {"mode": "constant over the flight",
                 "wind_n": {"value": wind_n, "sigma": wind_sigma, "unit": "m/s",
                            "identifiable": True},
                 "wind_e": {"value": wind_e, "sigma": wind_sigma, "unit": "m/s",
                            "identifiable": True},
                 "speed_mps": math.hypot(wind_n, wind_e),
                 "from_deg": math.degrees(math.atan2(-wind_e, -wind_n)) % 360.0,
                 "onboard": None},
        "flow_angles": None}


def _result(block: dict) -> dict:
    return {"schema": "fprlog.calibration/1", "log": {"path": "x.tlog"}, "segments": [],
            "parameters": {}, "fit": {}, "warnings": [], "air_data": block}


def test_the_scale_sigma_includes_the_density_and_the_fit_alone_is_labelled():
    sc = airspeed_scale_error(_block()["airspeed"])
    assert sc["sigma"] == pytest.approx(100 * PS_DENS / (2 * math.sqrt(PS)))      # 0.51 %
    assert sc["sigma_fit"] == pytest.approx(100 * PS_FIT / (2 * math.sqrt(PS)))   # 0.12 %
    assert sc["reads"] == "low" and sc["value"] == pytest.approx(100 * (math.sqrt(PS) - 1))


def test_one_scale_sigma_in_every_report():
    """Terminal, Markdown and HTML give the airspeed scale error the same 1-sigma (with
    the density's error, 0.51 %), each saying what it includes; none gives the fit's
    alone (0.12 %) unlabelled."""
    result = _result(_block())
    with_density = f"{100 * PS_DENS / (2 * math.sqrt(PS)):.2g}"
    fit_only = f"{100 * PS_FIT / (2 * math.sqrt(PS)):.2g}"
    assert (with_density, fit_only) == ("0.51", "0.12")
    text = render_report(result)
    line = next(ln for ln in text.splitlines() if "airspeed sensor" in ln)
    assert f"reads {100 * (1 - math.sqrt(PS)):.3g} +- {with_density} % low" in line
    assert f"1-sigma with the air density's +-1.0 % (barometer); from the fit alone " \
           f"+-{fit_only} %" in text
    row = next(r for r in air_data_rows(result) if r["name"].startswith("airspeed scale"))
    assert row["sigma"] == with_density and row["estimate"].endswith(f"± {with_density}")
    assert f"1σ with the air density's ±1.0 %, the fit alone ±{fit_only} %" in row["note"]
    md = render_markdown(result)
    assert f"{100 * (math.sqrt(PS) - 1):.4g} ± {with_density}" in md and f"the fit alone ±{fit_only} %" in md
    assert air_data_card(result) is None          # no ratio parameter: no card


def test_a_wind_below_its_own_sigma_is_calm_without_direction():
    block = _block(wind_n=0.0025, wind_e=-0.0048, wind_sigma=0.0166)
    ws = wind_speed(block["wind"])
    assert ws["calm"] and ws["from_deg"] is None and ws["sigma"] == pytest.approx(0.0166)
    assert ws["text"] == "calm within 0.017 m/s"
    text = render_report(_result(block))
    wind = next(ln for ln in text.splitlines() if ln.startswith("  wind:"))
    assert "calm within 0.017 m/s" in wind and "deg" not in wind
    row = next(r for r in air_data_rows(_result(block)) if r["name"] == "wind speed, from")
    assert row["value"] == "calm within 0.017" and row["unit"] == "m/s"
    assert "from" not in row["value"] and "no direction" in row["note"]


def test_a_wind_above_its_sigma_keeps_its_direction():
    block = _block()
    ws = wind_speed(block["wind"])
    assert not ws["calm"] and ws["text"] == "5 m/s from 127 deg"
    assert "(5 m/s from 127 deg, constant" in render_report(_result(block))
    row = next(r for r in air_data_rows(_result(block)) if r["name"] == "wind speed, from")
    assert row["value"] == "5 from 127"
