"""The Dask executor on a 2-worker loopback LocalCluster gives the same rows as the local
executor for the same runs (apart from timings and host names), broken methods included."""

from __future__ import annotations

import pandas as pd
import pytest

from benchmarks.runner import method_entries, run_benchmark
from benchmarks.storage import load_runs
from tests.toy_methods import BROKEN_RUN_METHODS, KILL_GRACE, TIME_LIMIT, comparable_rows

pytest.importorskip("distributed")

from benchmarks.executors.dask import DaskExecutor  # noqa: E402 (after the optional import check)

#: the shared session fixtures (small_suite, broken_run), run once per test session
pytest_plugins = ["tests.harness_fixtures"]


def test_dask_rows_equal_local_rows(broken_run, small_suite, tmp_path):
    _, local = broken_run
    entries = method_entries(small_suite, BROKEN_RUN_METHODS, time_limit=TIME_LIMIT)
    executor = DaskExecutor(workers=2, kill_grace=KILL_GRACE)
    run_benchmark(small_suite, entries, tmp_path / "dask", executor=executor, progress=False)
    dask_rows = load_runs(tmp_path / "dask")
    assert set(dask_rows["status"]) == {"max-iterations", "error", "failed", "timeout", "crashed"}
    pd.testing.assert_frame_equal(comparable_rows(dask_rows), comparable_rows(local))
