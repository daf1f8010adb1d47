"""The compass in the reports (fprlog.report.magnetometer, compass_plots, the templates'
compass section): terminal lines, table rows, figures, the params-file lines."""

from __future__ import annotations

import numpy as np
import pytest

from fprlog.calibrate.result import CompassTrace, Histories
from fprlog.report.compass_plots import compass_section
from fprlog.report.magnetometer import (NO_COMPASS, compass_export, compass_rows,
                                        compass_tables, render_compass)
from fprlog.report.markdown import template_environment


def _block(load="throttle"):
    p = {n: {"value": v, "sigma": 0.001, "unit": "1", "identifiable": True}
         for n, v in (("soft_iron_xx", 1.02), ("soft_iron_yy", 0.94), ("soft_iron_zz", 1.0),
                      ("soft_iron_xy", 0.02), ("soft_iron_xz", -0.01), ("soft_iron_yz", 0.0))}
    p["soft_iron_zz"] = {"value": 1.0, "sigma": None, "unit": "1", "identifiable": False,
                         "reason": "1-sigma 0.3 is 1.5 x its range; held at nominal",
                         "fly": "banked turns"}
    for a, v in zip("xyz", (-218.8, -80.4, 224.4)):
        p[f"hard_iron_{a}"] = {"value": v, "sigma": 0.2, "unit": "mGauss", "identifiable": True}
    for a, v in zip("xyz", (-36.9, -22.5, -38.5)):
        p[f"motor_{a}"] = {"value": v, "sigma": 0.1, "unit": "mGauss", "identifiable": True}
    score = {"field_rms_mgauss": 3.0, "heading_error_rms_deg": 0.6,
             "heading_error_max_deg": 2.8, "magnitude_mean_mgauss": 233.0,
             "magnitude_std_mgauss": 1.6}
    return {"instance": 0, "source": "RAW_IMU", "parameters": p,
            "load": {"kind": load, "source": "VFR_HUD throttle", "unit": "1"},
            "attitude": {"source": "the reconstructed attitude", "error_deg": [0.1, 0.1, 0.5],
                         "walk_deg_per_30s": 0.05},
            "samples": {"fitted": 100, "total": 101, "spikes": 1, "saturated": 0,
                        "dropouts": 0, "reader": {"not_sent": 2}},
            "noise_mgauss": 1.5,
            "reference_field": {"model": "WMM2025", "date": "2025-10-09",
                                "date_source": "the log's start time", "lat_deg": -19.87,
                                "lon_deg": -43.96, "north_mgauss": 165.9, "east_mgauss": -70.5,
                                "down_mgauss": -147.7, "total_mgauss": 233.0,
                                "declination_deg": -23.04, "inclination_deg": -39.32,
                                "estimated_inclination_deg": -39.34, "notes": []},
            "before": {**score, "field_rms_mgauss": 324.0, "heading_error_max_deg": 180.0},
            "after": score,
            "baselines": {"sphere": {**score, "field_rms_mgauss": 27.3},
                          "logged_attitude": {**score, "field_rms_mgauss": 3.2}},
            "ardupilot": {"COMPASS_OFS_X": 218.8, "COMPASS_DIA_X": 0.98, "COMPASS_MOTCT": 1.0},
            "px4": {"CAL_MAG0_XOFF": -0.2188, "CAL_MAG_COMP_TYP": 1.0},
            "logged": {"COMPASS_OFS_X": 100.0}}


def _trace(n=500):
    t = np.linspace(0, 100, n)
    rng = np.random.default_rng(0)
    raw = rng.normal(size=(n, 3)) * 100 + [200, -80, 220]
    cor = raw - [200, -80, 220]
    return CompassTrace(0, "RAW_IMU", t, np.degrees(np.linspace(-3, 3, n)), raw, raw, cor,
                        rng.normal(size=n) * 20, rng.normal(size=n) * 0.5, 233.0)


def test_terminal_lines():
    lines = render_compass({"magnetometer": [_block()]})
    text = "\n".join(lines)
    assert "reference WMM2025 2025-10-09: 233 mGauss, declination -23.0 deg" in text
    assert "compass 0 (RAW_IMU): hard iron -218.8 ± 0.2" in text
    assert "held at 1" in text                       # the held z soft iron
    assert "motor (throttle): -36.9 ± 0.1" in text
    assert "field residual 324 -> 3 mGauss RMS" in text
    assert "baselines, field residual mGauss RMS: sphere 27.3, logged_attitude 3.2" in text
    assert render_compass({"magnetometer": []}) == ["", NO_COMPASS]


def test_rows_keep_the_reasons_and_the_fly_hint():
    (c,) = compass_rows({"magnetometer": [_block()]})
    zz = next(r for r in c["params"] if r["name"] == "soft_iron_zz")
    assert zz["estimate"] == "held at 1" and "To identify it, fly: banked turns." in zz["note"]
    assert [s["method"] for s in c["scores"]][0].startswith("fprlog")
    assert {"name": "COMPASS_OFS_X", "new": "218.8", "logged": "100"} in c["autopilot"]
    assert any("declination -23.04 deg" in i for i in c["info"])
    assert any("1 spikes" in i and "2 not sent" in i for i in c["info"])
    t = compass_tables({})
    assert t == {"present": False, "none": False, "compasses": []}


def test_section_has_three_figures_per_compass_and_renders():
    hist = Histories(np.zeros(0), np.zeros((0, 3)), [], [], None, [], {}, compass=[_trace()])
    ctx = compass_section({"magnetometer": [_block()]}, hist)
    figs = ctx["compasses"][0]["figures"]
    assert len(figs) == 3 and all(f["uri"].startswith("data:image/png;base64,") for f in figs)
    html = template_environment(True).get_template("compass.html.j2").render(compass=ctx)
    assert html.count("<img ") == 3 and 'id="compass"' in html and "COMPASS_OFS_X" in html
    none = template_environment(True).get_template("compass.html.j2").render(
        compass=compass_section({"magnetometer": None}, None))
    assert "no magnetometer" in none
    md = template_environment(False).get_template("compass.md.j2").render(
        compass=compass_tables({"magnetometer": [_block()]}))
    assert "### Compass" in md and "| `hard_iron_x` | mGauss | -218.8 ± 0.2 |" in md


@pytest.mark.parametrize("autopilot, key", [("ardupilot", "COMPASS_OFS_X"),
                                             ("px4", "CAL_MAG0_XOFF")])
def test_params_export_lines_put_the_logged_value_beside_the_new(autopilot, key):
    values, lines = compass_export([_block()], autopilot)
    assert key in values
    text = "\n".join(lines)
    assert "field residual 324 -> 3 mGauss RMS" in text
    assert "not identifiable, written at nominal: soft_iron_zz" in text
    if autopilot == "ardupilot":
        assert "COMPASS_OFS_X: logged 100 -> 218.8" in text
    else:
        assert "CAL_MAG0_XOFF: logged not in the log -> -0.2188" in text
    assert compass_export(None, autopilot) == ({}, [])
