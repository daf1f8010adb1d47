"""The rest windows' update refits by the selected estimator (fprlog.calibrate.references)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import fprlog.calibrate.references as refs
from fprlog.calibrate import CalibrationOptions, calibrate
from fprlog.calibrate.efficient import gls_refit
from fprlog.model.whitening import GLSProblem, noise_model


@pytest.fixture(scope="module")
def rest_flight(tmp_path_factory):
    from fprlog.sim import simulate_flight
    from fprlog.sim.writers import write_log

    flight = simulate_flight("plane", seed=5, noise="mems", errors="random", imu_rate=50.0,
                             duration_s=120.0, rest_s=(40.0, 40.0))
    path, tpath = write_log(flight, tmp_path_factory.mktemp("rest_gls") / "rest.tlog")
    return path, json.loads(tpath.read_text())


def test_output_error_refit_is_left_as_it_is(rest_flight):
    """gls_refit does nothing for the output-error estimator (its refit is the robust fit)."""
    x = np.arange(3.0)
    assert gls_refit(None, x, None, None, "lm", {}, CalibrationOptions()) is x


def test_gls_rest_update_refits_by_gls(rest_flight, monkeypatch):
    """With --estimator gls the refit after the rest update is the GLS minimum of the held
    problem (its GLS cost below the output-error refit's), and the report holds it."""
    path, truth = rest_flight
    seen = []

    def spy(problem, x, a, prep, method, mopts, o):
        out = gls_refit(problem, x, a, prep, method, mopts, o)
        seen.append((problem, np.array(x), out, a, prep, o))
        return out

    monkeypatch.setattr(refs, "gls_refit", spy)
    rep = calibrate(str(path), CalibrationOptions(ukf=False, estimator="gls")).report
    assert rep["method"]["estimator"] == "gls"
    assert rep["references"]["rest"]["used_in_fit"] is True
    assert len(seen) == 1
    problem, x_oe, x_gls, a, prep, o = seen[0]
    errors = problem.error_model(x_oe, imu_sigma=np.asarray(a.imu_sigma, float), seed=o.seed,
                                 reuse=True)
    gls = GLSProblem(problem, noise_model(problem, x_oe, errors, seed=o.seed))
    assert gls.cost(x_gls) < gls.cost(x_oe)
    for i, n in enumerate(problem.common):
        if n in rep["parameters"] and rep["parameters"][n]["identifiable"]:
            assert rep["parameters"][n]["value"] == pytest.approx(x_gls[i], rel=1e-9, abs=1e-12)
    for n in ("gyro_bias_x", "gyro_bias_y", "gyro_bias_z"):
        p = rep["parameters"][n]
        assert abs(p["value"] - truth["parameters"][n]["value"]) < 4 * p["sigma"], n


def test_gls_with_a_bias_held_at_its_rest_value(rest_flight, blind_screen):
    """A gyro bias the flight cannot give is held at the rest reading under GLS too; the GLS
    sigmas of the others then carry it at its rest 1-sigma (consider part), not its range."""
    path, truth = rest_flight
    blind_screen("gyro_bias_z")
    rep = calibrate(str(path), CalibrationOptions(ukf=False, estimator="gls")).report
    p = rep["parameters"]["gyro_bias_z"]
    rest = rep["references"]["rest"]
    assert p["identifiable"] and p["from"] == "rest windows"
    assert p["value"] == pytest.approx(rest["parameters"]["gyro_bias_z"]["value"], abs=1e-12)
    for n in ("gyro_bias_x", "gyro_bias_y"):
        q = rep["parameters"][n]
        assert abs(q["value"] - truth["parameters"][n]["value"]) < 4 * q["sigma"], n
