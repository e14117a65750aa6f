"""The Dask executor on a 2-worker loopback LocalCluster gives the same rows as the local
executor for the same runs (apart from timings and host names), broken methods included."""

from __future__ import annotations

import pandas as pd
import pytest

from benchmarks.records import KEY_COLUMNS
from benchmarks.runner import method_entries, run_benchmark
from benchmarks.storage import load_runs
from tests.harness_fixtures import (  # noqa: F401 (fixtures)
    BROKEN_RUN_METHODS,
    KILL_GRACE,
    TIME_LIMIT,
    TIMING_COLUMNS,
    broken_run,
    small_suite,
)

pytest.importorskip("distributed")

from benchmarks.dask_executor import DaskExecutor  # noqa: E402 (after the optional import check)


def _comparable(runs: pd.DataFrame) -> pd.DataFrame:
    return runs.drop(columns=TIMING_COLUMNS).sort_values(list(KEY_COLUMNS)).reset_index(drop=True)


def test_dask_rows_equal_local_rows(broken_run, small_suite, tmp_path):
    _, local = broken_run
    entries = method_entries(small_suite, BROKEN_RUN_METHODS, time_limit=TIME_LIMIT)
    executor = DaskExecutor(workers=2, kill_grace=KILL_GRACE)
    run_benchmark(small_suite, entries, tmp_path / "dask", executor=executor, progress=False)
    dask_rows = load_runs(tmp_path / "dask")
    assert set(dask_rows["status"]) == {"max-iterations", "error", "failed", "timeout", "crashed"}
    pd.testing.assert_frame_equal(_comparable(dask_rows), _comparable(local))
