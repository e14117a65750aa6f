"""How the harness scales: end-to-end wall time of one benchmark against the number of cases
and the number of workers, on the local and the Dask executor.

Each measurement runs the first N cases of the first standard suite (``standard-v1``, 101 cases
of the paper robot, so every run has the same robot) with one fixed-cost method
(default paper-ga capped at 100 generations, so every run costs about the same), start-up and
storage included, into a scratch folder. The table is stored under the key ``scaling`` of a
results folder's meta.json, where the report's scaling section finds it.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from benchmarks.formats.storage import ResultsError, read_meta, write_meta
from benchmarks.harness.executors import make_executor
from benchmarks.harness.plan import method_entries
from benchmarks.harness.runner import run_benchmark
from benchmarks.suites.loading import load_suite

DEFAULT_CASES = (10, 30, 100)
DEFAULT_WORKERS = (1, 2)
DEFAULT_EXECUTORS = ("local", "dask")


def measure_scaling(
    method: str = "paper-ga",
    max_iterations: int = 100,
    cases: Sequence[int] = DEFAULT_CASES,
    workers: Sequence[int] = DEFAULT_WORKERS,
    executors: Sequence[str] = DEFAULT_EXECUTORS,
) -> list[dict[str, Any]]:
    """One row per (executor, workers, cases): runs and end-to-end wall time in seconds."""
    suite = load_suite("standard-v1")
    if max(cases) > len(suite.cases):
        raise ResultsError(f"the standard-v1 suite has {len(suite.cases)} cases, fewer than {max(cases)}")
    rows = []
    for kind in executors:
        for count in workers:
            for n_cases in cases:
                subset = dataclasses.replace(suite, cases=suite.cases[:n_cases])
                entries = method_entries(subset, [method], repeats=1)
                entries = [
                    dataclasses.replace(e, budget=dataclasses.replace(e.budget, max_iterations=max_iterations))
                    for e in entries
                ]
                executor = make_executor(kind, jobs=count) if kind == "local" else make_executor(kind, workers=count)
                with tempfile.TemporaryDirectory() as scratch:
                    start = time.perf_counter()
                    run_benchmark(
                        subset,
                        entries,
                        Path(scratch) / "out",
                        executor=executor,
                        progress=False,
                        command=["scaling"],
                        label_equilibria=False,  # labelling in the main process would distort the wall time
                    )
                    wall = time.perf_counter() - start
                rows.append(dict(executor=kind, workers=count, cases=n_cases, runs=n_cases, wall_time=wall))
    return rows


def record_scaling(folder: str | Path, rows: list[dict[str, Any]], method: str, max_iterations: int) -> None:
    """Store the measurement in ``folder``'s meta.json (key ``scaling``)."""
    meta = read_meta(folder)
    meta["scaling"] = dict(
        method=method,
        max_iterations=max_iterations,
        measured=dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
        rows=rows,
    )
    write_meta(folder, meta)
