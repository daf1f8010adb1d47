"""fprlog.magnetometer.reference: the WMM field at a place and date (pygeomag)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from fprlog.magnetometer.reference import decimal_year, field_from_components, wmm_field

SHARED = Path(__file__).resolve().parents[3] / "shared" / "independent_flights"


def test_decimal_year():
    assert decimal_year(1735689600.0) == pytest.approx(2025.0)          # 2025-01-01
    assert decimal_year(1751328000.0) == pytest.approx(2025.0 + 181 / 365)  # 2025-07-01


def test_matches_the_independent_generators_wmm_field():
    """The shared JSBSim flights' generator took the WMM at the take-off point: fprlog's
    reference at the first fix and the log's date agrees to 0.05 mGauss."""
    p = SHARED / "jsbsim_fixedwing_raw50_mag.truth.json"
    if not p.is_file():
        pytest.skip("../shared/independent_flights absent")
    truth = np.array(json.loads(p.read_text())["mag"]["field_ned_mgauss"])
    ref = wmm_field(-19.8711937, -43.9556617, 1848.8, 1760000000.0)
    assert ref.model == "WMM2025" and ref.date == "2025-10-09"
    assert np.abs(ref.ned_mgauss - truth).max() < 0.05
    assert ref.total_mgauss == pytest.approx(np.linalg.norm(truth), abs=0.05)


def test_declination_inclination_and_the_model_epoch():
    ref = wmm_field(51.5, -0.1, 0.0, 1577836800.0)                      # London, 2020-01-01
    assert ref.model == "WMM2020"
    n, e, d = ref.ned_mgauss
    assert ref.declination_deg == pytest.approx(math.degrees(math.atan2(e, n)))
    assert ref.inclination_deg == pytest.approx(math.degrees(math.atan2(d, math.hypot(n, e))))
    assert 60 < ref.inclination_deg < 70 and -3 < ref.declination_deg < 1
    assert 480 < ref.total_mgauss < 500
    assert ref.as_json()["declination_deg"] == ref.declination_deg


def test_no_date_is_assumed_and_said():
    ref = wmm_field(0.0, 0.0, 0.0, None)
    assert ref.date_source.startswith("assumed") and ref.model == "WMM2025"
    assert any("no date" in n for n in ref.notes)


def test_estimated_components_keep_the_declination():
    ref = wmm_field(47.0, 8.0, 500.0, 1700000000.0)
    est = field_from_components(ref, 400.0, 50.0, "anomaly")
    assert est.total_mgauss == pytest.approx(400.0)
    assert est.inclination_deg == pytest.approx(50.0)
    assert est.declination_deg == pytest.approx(ref.declination_deg)
    assert est.notes[-1] == "anomaly" and "estimated" in est.model
