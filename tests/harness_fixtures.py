"""Session fixtures shared by the harness tests: a two-case suite and one benchmark of the honest
toy method next to the broken ones (run once, inspected by several tests)."""

from __future__ import annotations

import dataclasses

import pytest

from benchmarks.formats.storage import load_runs
from benchmarks.harness.executors.local import LocalExecutor
from benchmarks.harness.plan import method_entries
from benchmarks.harness.runner import run_benchmark
from benchmarks.suites.loading import load_suite
from tests.toy_methods import BROKEN_RUN_METHODS, KILL_GRACE, TIME_LIMIT


@pytest.fixture(scope="session")
def small_suite():
    suite = load_suite("quick")
    return dataclasses.replace(suite, cases=suite.cases[:2])


@pytest.fixture(scope="session")
def broken_run(small_suite, tmp_path_factory):
    """(folder, rows) of a local benchmark of BROKEN_RUN_METHODS on the two cases."""
    folder = tmp_path_factory.mktemp("broken") / "out"
    entries = method_entries(small_suite, BROKEN_RUN_METHODS, time_limit=TIME_LIMIT)
    executor = LocalExecutor(2, kill_grace=KILL_GRACE)
    run_benchmark(small_suite, entries, folder, executor=executor, progress=False, command=["test"])
    return folder, load_runs(folder)
