"""The coloured-noise bound in every calibration, and the GLS estimator behind --estimator."""

import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from calibrate_cases import simulated_calibration, simulated_log  # noqa: E402

from fprlog.calibrate import CalibrationOptions, calibrate  # noqa: E402


@pytest.fixture(scope="module")
def both():
    path, truth = simulated_log("plane")
    gls = calibrate(str(path), CalibrationOptions(ukf=False, estimator="gls"))
    return simulated_calibration("plane", ukf=False), gls, truth


def test_every_identified_parameter_has_its_bound_and_efficiency(both):
    oe, gls, _ = both
    assert oe.report["method"]["estimator"] == "output-error"
    assert gls.report["method"]["estimator"] == "gls"
    for rep in (oe.report, gls.report):
        for n, p in rep["parameters"].items():
            if n.startswith(("gyro_", "accel_")) and p["identifiable"]:
                assert p["crlb"] > 0
                assert math.isclose(p["efficiency"], p["crlb"] / p["sigma"], rel_tol=1e-9)
            elif n.startswith(("gyro_", "accel_")):
                assert "crlb" not in p


def test_the_bound_does_not_depend_on_the_estimator_much(both):
    oe, gls, _ = both
    for n, p in oe.report["parameters"].items():
        q = gls.report["parameters"].get(n, {})
        if p.get("crlb") and q.get("crlb"):
            assert q["crlb"] == pytest.approx(p["crlb"], rel=0.2), n


def test_gls_estimate_is_within_three_sigma_of_the_truth(both):
    _, gls, truth = both
    z = [abs(p["value"] - truth["parameters"][n]["value"]) / p["sigma"]
         for n, p in gls.report["parameters"].items()
         if n in truth["parameters"] and p["identifiable"]]
    assert len(z) >= 8 and max(z) < 3.0


def test_a_bound_too_large_for_memory_is_skipped_and_the_estimate_is_unchanged(
        both, monkeypatch, caplog):
    """Past CRLB_MAX_BYTES of whitened Jacobian the output-error calibration reports no
    bound (one warning) and the same estimates and sigmas, bit for bit."""
    import logging

    import fprlog.calibrate.efficient as efficient

    oe, _, _ = both
    monkeypatch.setattr(efficient, "CRLB_MAX_BYTES", 0)
    path, _ = simulated_log("plane")
    with caplog.at_level(logging.WARNING, logger="fprlog.calibrate.efficient"):
        small = calibrate(str(path), CalibrationOptions(ukf=False))
    assert any("Cramer-Rao bound not computed" in r.getMessage() for r in caplog.records)
    assert small.report["parameters"].keys() == oe.report["parameters"].keys()
    for n, p in small.report["parameters"].items():
        assert "crlb" not in p
        q = oe.report["parameters"][n]
        assert (p["value"], p.get("sigma")) == (q["value"], q.get("sigma")), n
