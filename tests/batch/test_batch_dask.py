"""Same results from --jobs 1, --jobs 2 (process pool) and a Dask LocalCluster."""

from __future__ import annotations

import pandas as pd
import pytest
from batch_fixtures import FAST, fleet

from fprlog.batch import run_batch

pytest.importorskip("dask.distributed")

#: columns that must agree exactly (everything but timings, paths of outputs, reuse)
_SAME = ("path", "sha256", "status", "error_type", "error", "vehicle", "firmware", "nfev")


def _results(df: pd.DataFrame) -> pd.DataFrame:
    cols = [c for c in df.columns if c in _SAME or c.startswith("rmse_")
            or c.split("_")[0] in ("gyro", "accel", "gps")]
    return df[cols].reset_index(drop=True)


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    """The reference: the 3-log batch run in this process, one log after the other."""
    return run_batch(fleet(3, (1,)), tmp_path_factory.mktemp("b") / "serial", FAST, jobs=1)


def test_serial_pool_and_dask_give_identical_results(tmp_path, serial):
    logs = fleet(3, (1,))
    runs = {
        "serial": serial,
        "pool": run_batch(logs, tmp_path / "pool", FAST, jobs=2),
        "dask": run_batch(logs, tmp_path / "dask", FAST, jobs=2, executor="dask"),
    }
    ref = _results(runs["serial"].summary)
    assert list(ref["status"]) == ["ok", "failed", "ok"]
    assert ref["gyro_bias_x"].notna().sum() == 2
    for name, r in runs.items():
        assert r.ran == 3 and r.reused == 0, name
        pd.testing.assert_frame_equal(_results(r.summary), ref, check_exact=True, obj=name)
    # the per-log reports agree too, apart from timings
    import json

    for name in ("pool", "dask"):
        for a, b in zip(sorted((serial.files["csv"].parent / "reports").glob("*.json")),
                        sorted((tmp_path / name / "reports").glob("*.json"))):
            ja, jb = json.loads(a.read_text()), json.loads(b.read_text())
            for j in (ja, jb):
                j.pop("timing")
                j["method"].pop("elapsed_s")
            assert ja == jb, (name, a.name)


def test_existing_scheduler_by_address(tmp_path, serial):
    from dask.distributed import LocalCluster

    logs = fleet(3, (1,))[:1]
    ref = serial.summary.iloc[:1]
    with LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=None) as cluster:
        got = run_batch(logs, tmp_path / "remote", FAST, scheduler=cluster.scheduler_address,
                        executor="dask").summary
    pd.testing.assert_frame_equal(_results(got), _results(ref), check_exact=True,
                                  check_dtype=False)
    assert got["status"].tolist() == ["ok"]
