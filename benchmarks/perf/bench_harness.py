"""Cost of the harness itself (marker ``harness``; run WITHOUT taskset, see docs/performance.md).

* overhead per run: the quick suite with ``newton`` (microsecond solves) on one worker, with 1
  and 5 repeats, after a warm-up run; (wall - time inside Method.solve) grows by the overhead of
  each extra run, so the slope excludes the fixed start-up (worker process, imports, set-up);
* parallel efficiency: the whole quick suite (every method) on 1 and on 2 workers,
  T1 / (2 T2).
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from benchmarks.runner import run_suite
from benchmarks.storage import load_runs

pytestmark = pytest.mark.harness

#: repeats of the cheap-method runs whose difference gives the per-run overhead
OVERHEAD_REPEATS = (1, 5)


def _timed_suite(out: Path, **options) -> tuple[float, float, int, float]:
    """(wall seconds of run_suite, seconds spent inside Method.solve, number of runs, the
    longest run's seconds inside Method.solve)."""
    start = time.perf_counter()
    folder = run_suite("quick", out=out, progress=False, command=["bench_harness"], **options)
    wall = time.perf_counter() - start
    runs = load_runs(folder)
    inside = runs["wall_time"] + runs["setup_time"].fillna(0.0)
    return wall, float(inside.sum()), len(runs), float(inside.max())


def test_harness_overhead_per_run(benchmark, tmp_path):
    _timed_suite(tmp_path / "warm-up", methods=["newton"], repeats=1, jobs=1)  # forkserver, kernel cache
    few = _timed_suite(tmp_path / "few", methods=["newton"], repeats=OVERHEAD_REPEATS[0], jobs=1)
    many = benchmark.pedantic(
        _timed_suite, args=(tmp_path / "many",), kwargs=dict(methods=["newton"], repeats=OVERHEAD_REPEATS[1], jobs=1), rounds=1
    )
    overhead = ((many[0] - many[1]) - (few[0] - few[1])) / (many[2] - few[2])
    benchmark.extra_info.update(figure="harness-overhead", overhead_per_run=overhead, runs=many[2], fixed=few[0] - few[1])


@pytest.mark.parametrize("jobs", [1, 2])
def test_quick_suite_wall_time(benchmark, tmp_path, jobs):
    wall, inside, runs, longest = benchmark.pedantic(_timed_suite, args=(tmp_path / f"jobs{jobs}",), kwargs=dict(jobs=jobs), rounds=1)
    benchmark.extra_info.update(figure="quick-suite", jobs=jobs, runs=runs, inside=inside, longest=longest)
