"""Summary table (CSV, Parquet) and the fleet report: distributions, trends, outliers."""

from __future__ import annotations

import math

import html5lib
import numpy as np
import pandas as pd
import pytest

from fprlog.batch.fleet import (Z_OUTLIER, fleet_stats, render_fleet_html,
                                render_fleet_markdown, robust_z)
from fprlog.batch.summary import summary_frame, summary_row, write_summary

_PARAMS = ("gyro_bias_x", "accel_bias_y", "gyro_gain_z")


def _report(values: dict[str, float], ident: dict[str, bool]) -> dict:
    return {"log": {"format": "dataflash", "duration_s": 60.0, "vehicle": "quadrotor",
                    "firmware": "ArduCopter V4.5.7"},
            "method": {"name": "levenberg-marquardt", "nfev": 40},
            "parameters": {n: {"value": v, "sigma": 1e-4 if ident[n] else None,
                               "identifiable": ident[n]} for n, v in values.items()},
            "fit": {"pos_n": {"rmse": 0.3}}, "warnings": [],
            "timing": {"read": 0.1, "fit": 1.0}}


def _fleet(n_vehicles=3, flights=6, seed=1):
    """Synthetic records: per-vehicle gyro_bias_x drifting linearly in time, one outlier."""
    rng = np.random.default_rng(seed)
    rows, truth = [], {}
    t0 = pd.Timestamp("2025-01-01", tz="UTC")
    for v in range(n_vehicles):
        drift = 1e-4 * (v + 1)                    # rad/s per 30 days
        truth[f"serial-{v}"] = drift
        for k in range(flights):
            when = t0 + pd.Timedelta(days=10 * k + v)
            vals = {"gyro_bias_x": 0.002 + drift * (10 * k + v) / 30.0,
                    "accel_bias_y": 0.05 + 0.001 * rng.uniform(-1, 1),
                    "gyro_gain_z": 1.0}
            ident = {"gyro_bias_x": True, "accel_bias_y": True, "gyro_gain_z": k % 2 == 0}
            entry = {"path": f"/logs/v{v}/f{k}.bin", "sha256": f"{v}{k}" * 32,
                     "status": "ok", "options_hash": "h", "elapsed_s": 1.5,
                     "report_file": f"reports/v{v}f{k}.calibration.json",
                     "identifiers": {"vehicle": "quadrotor", "vehicle_id": f"serial-{v}",
                                     "system_id": v + 1, "flight_time":
                                     when.strftime("%Y-%m-%dT%H:%M:%SZ")}}
            rows.append(summary_row(entry, _report(vals, ident)))
    rows[4]["accel_bias_y"] = 0.5                 # a sensor gone bad on one flight
    rows.append(summary_row({"path": "/logs/bad.tlog", "sha256": "", "status": "failed",
                             "error": {"type": "LogFormatError", "message": "not a log",
                                       "exit_code": 2}, "elapsed_s": 0.01}, None))
    rows.append(summary_row({"path": "/logs/short.bin", "status": "skipped",
                             "error": {"type": "InsufficientDataError", "message": "too short",
                                       "exit_code": 3}}, None))
    return summary_frame(rows), truth


def test_summary_columns_and_round_trips(tmp_path):
    df, _ = _fleet()
    cols = list(df.columns)
    for c in ("path", "sha256", "vehicle", "system_id", "vehicle_id", "firmware", "status",
              "error", "rmse_pos_n", "time_fit", "time_total", "report"):
        assert c in cols
    for n in _PARAMS:
        assert cols.index(f"{n}_sigma") == cols.index(n) + 1
    assert cols.index("gyro_bias_x") < cols.index("accel_bias_y") < cols.index("gyro_gain_z")
    files = write_summary(df, tmp_path)
    back = pd.read_csv(files["csv"])
    assert len(back) == len(df) == 20
    assert list(back["status"]).count("ok") == 18
    assert back.loc[back["path"] == "/logs/bad.tlog", "error"].item() == "not a log"
    np.testing.assert_allclose(back["gyro_bias_x"], df["gyro_bias_x"], rtol=1e-9)
    pq = pytest.importorskip("pyarrow.parquet")
    table = pq.read_table(files["parquet"])
    assert table.num_rows == 20
    assert str(table.schema.field("gyro_bias_x").type) == "double"
    assert str(table.schema.field("gyro_gain_z_identifiable").type) == "bool"
    assert not list(tmp_path.glob(".*.tmp"))


def test_robust_z_flags_the_outlier_only():
    x = np.array([1.0, 1.1, 0.9, 1.05, 0.95, 1.02, 5.0])
    z = robust_z(x)
    assert np.flatnonzero(np.abs(z) > Z_OUTLIER).tolist() == [6]
    # MAD = 0 (most values equal): the mean absolute deviation takes over
    z0 = robust_z(np.array([1.0, 1.0, 1.0, 1.0, 2.0]))
    assert np.isfinite(z0).all() and np.argmax(np.abs(z0)) == 4
    assert not robust_z(np.ones(5)).any()


def test_fleet_stats_distributions_outliers_trends():
    df, truth = _fleet()
    s = fleet_stats(df)
    assert s.counts == {"ok": 18, "failed": 1, "skipped": 1, "total": 20}
    d = s.distributions.set_index("parameter")
    assert d.loc["gyro_bias_x", "n"] == 18
    assert d.loc["gyro_gain_z", "n"] == 9        # only the logs where it was identifiable
    assert d.loc["gyro_bias_x", "unit"] == "deg/s" and d.loc["accel_bias_y", "unit"] == "mg"
    assert math.isclose(d.loc["accel_bias_y", "median"], 0.05 * 1000 / 9.80665, rel_tol=0.05)
    out = s.outliers
    assert list(zip(out["path"], out["parameter"])) == [("/logs/v0/f4.bin", "accel_bias_y")]
    tr = s.trends[s.trends["parameter"] == "gyro_bias_x"].set_index("vehicle_id")
    assert set(tr.index) == set(truth)
    for vid, drift in truth.items():     # slope in deg/s per 30 days
        assert tr.loc[vid, "per"] == "per 30 days"
        assert math.isclose(tr.loc[vid, "slope"], math.degrees(drift), rel_tol=1e-6)
    assert set(s.problems["status"]) == {"failed", "skipped"}


def test_fleet_reports_render(tmp_path):
    df, _ = _fleet()
    s = fleet_stats(df)
    md = render_fleet_markdown(s)
    for head in ("Parameter distributions", "Outliers", "Per-vehicle trends",
                 "Failed and skipped logs"):
        assert f"## {head}" in md
    assert "/logs/v0/f4.bin" in md and "not a log" in md
    page = render_fleet_html(s)
    doc = html5lib.HTMLParser(strict=False).parse(page)
    ids = {e.get("id") for e in doc.iter() if e.get("id")}
    assert {"distributions", "outliers", "trends", "problems"} <= ids
    assert "data:image/png;base64," in page and "<script" not in page
