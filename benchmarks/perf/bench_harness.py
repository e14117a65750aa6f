"""Cost of the harness itself (marker ``harness``; run WITHOUT taskset, see docs/performance.md).

All runs share one loaded quick suite, warmed by a first run of ``newton`` (worker start-up,
kernel cache, and the runner's equilibrium labels of the 11 cases, which are computed once per
suite object and recorded here as ``labelling``), so the figures are the per-run costs:

* overhead per run: ``newton`` (microsecond solves) on one worker, with 1 and 5 repeats;
  (wall - time inside Method.solve) grows by the overhead of each extra run, so the slope
  excludes the fixed start-up;
* parallel efficiency: the whole quick suite (every method) on 1 and on 2 workers, T1 / (2 T2).
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from benchmarks.runner import run_suite
from benchmarks.storage import load_runs
from benchmarks.suites import Suite, load_suite

pytestmark = pytest.mark.harness

#: repeats of the cheap-method runs whose difference gives the per-run overhead
OVERHEAD_REPEATS = (1, 5)


def _timed_suite(suite: Suite, out: Path, **options) -> tuple[float, float, int, float]:
    """(wall seconds of run_suite, seconds spent inside Method.solve, number of runs, the
    longest run's seconds inside Method.solve)."""
    start = time.perf_counter()
    folder = run_suite(suite, out=out, progress=False, command=["bench_harness"], **options)
    wall = time.perf_counter() - start
    runs = load_runs(folder)
    inside = runs["wall_time"] + runs["setup_time"].fillna(0.0)
    return wall, float(inside.sum()), len(runs), float(inside.max())


@pytest.fixture(scope="module")
def quick(tmp_path_factory) -> tuple[Suite, float]:
    """The quick suite after a warm-up run, and that warm-up's wall time minus its solves."""
    suite = load_suite("quick")
    wall, inside, _, _ = _timed_suite(suite, tmp_path_factory.mktemp("warm-up"), methods=["newton"], jobs=1)
    return suite, wall - inside


def test_harness_overhead_per_run(benchmark, tmp_path, quick):
    suite, labelling = quick
    few = _timed_suite(suite, tmp_path / "few", methods=["newton"], repeats=OVERHEAD_REPEATS[0], jobs=1)
    many = benchmark.pedantic(
        _timed_suite, args=(suite, tmp_path / "many"), kwargs=dict(methods=["newton"], repeats=OVERHEAD_REPEATS[1], jobs=1), rounds=1
    )
    overhead = ((many[0] - many[1]) - (few[0] - few[1])) / (many[2] - few[2])
    benchmark.extra_info.update(
        figure="harness-overhead", overhead_per_run=overhead, runs=many[2], fixed=few[0] - few[1], labelling=labelling
    )


@pytest.mark.parametrize("jobs", [1, 2])
def test_quick_suite_wall_time(benchmark, tmp_path, quick, jobs):
    suite, _ = quick
    wall, inside, runs, longest = benchmark.pedantic(_timed_suite, args=(suite, tmp_path / f"jobs{jobs}"), kwargs=dict(jobs=jobs), rounds=1)
    benchmark.extra_info.update(figure="quick-suite", jobs=jobs, runs=runs, inside=inside, longest=longest)
