"""Cost of the harness itself (marker ``harness``; run WITHOUT taskset, see docs/performance.md).

All runs share one loaded quick suite, warmed by a first run of ``newton`` (worker start-up,
kernel cache, and the runner's equilibrium labels of the 11 cases, which are computed once per
suite object and recorded here as ``labelling``), so the figures are the per-run costs:

* overhead per run: ``newton`` (microsecond solves) on one worker, OVERHEAD_REPEATS repeats of
  every case; the runner's clock notes when each row reaches it, and the steady-state cycle
  (last arrival - first arrival, less the time inside Method.solve of the runs in between, over
  their number) is the harness's cost of one more run. Start-up, which varies by some 0.2 s from
  one benchmark to the next, comes before the first arrival and so cannot blur it;
* parallel efficiency: the whole quick suite (every method) SUITE_ROUNDS times on 1 and on 2
  workers, T1 / (2 T2) of the median wall times.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import pytest

from benchmarks.formats.storage import load_runs
from benchmarks.harness.executors import Executor
from benchmarks.harness.executors.local import LocalExecutor
from benchmarks.harness.records import RunSpec
from benchmarks.harness.runner import run_suite
from benchmarks.suites.loading import Suite, load_suite

pytestmark = pytest.mark.harness

#: repeats of every quick-suite case in the overhead benchmark (671 newton runs)
OVERHEAD_REPEATS = 61
#: runs of the whole quick suite per worker count (the efficiency uses the median wall times:
#: one run of the pair moves by 10 % when the virtual machine's host is busy)
SUITE_ROUNDS = 3


class ArrivalClock:
    """An executor that passes on another's rows and notes when each reached the runner (the
    runner stores a row before it asks for the next, so consecutive arrivals are one full cycle)."""

    def __init__(self, inner: Executor):
        self.inner = inner
        self.arrivals: list[float] = []

    def describe(self) -> dict[str, Any]:
        return self.inner.describe()

    def run(self, specs: Iterable[RunSpec]) -> Iterator[dict[str, Any]]:
        for row in self.inner.run(specs):
            self.arrivals.append(time.perf_counter())
            yield row


def _inside(runs) -> Any:
    """Seconds each run spent inside Method.solve (its solve plus any setup)."""
    return runs["wall_time"] + runs["setup_time"].fillna(0.0)


def _timed_suite(suite: Suite, out: Path, **options) -> tuple[float, float, int, float]:
    """(wall seconds of run_suite, seconds spent inside Method.solve, number of runs, the
    longest run's seconds inside Method.solve)."""
    start = time.perf_counter()
    folder = run_suite(suite, out=out, progress=False, command=["bench_harness"], **options)
    wall = time.perf_counter() - start
    inside = _inside(load_runs(folder))
    return wall, float(inside.sum()), len(inside), float(inside.max())


def _steady_overhead(suite: Suite, out: Path) -> tuple[float, int, float]:
    """(harness seconds per run in the steady state, runs, wall seconds outside that state)."""
    clock = ArrivalClock(LocalExecutor(jobs=1))
    start = time.perf_counter()
    folder = run_suite(
        suite,
        out=out,
        methods=["newton"],
        repeats=OVERHEAD_REPEATS,
        executor=clock,
        progress=False,
        command=["bench_harness"],
    )
    wall = time.perf_counter() - start
    inside = _inside(load_runs(folder))  # rows in arrival order: runs.csv is appended as they come
    cycles = len(clock.arrivals) - 1
    per_run = (clock.arrivals[-1] - clock.arrivals[0] - float(inside.iloc[1:].sum())) / cycles
    return per_run, len(inside), wall - float(inside.sum()) - cycles * per_run


@pytest.fixture(scope="module")
def quick(tmp_path_factory) -> tuple[Suite, float]:
    """The quick suite after a warm-up run, and that warm-up's wall time minus its solves."""
    suite = load_suite("quick")
    wall, inside, _, _ = _timed_suite(suite, tmp_path_factory.mktemp("warm-up"), methods=["newton"], jobs=1)
    return suite, wall - inside


def test_harness_overhead_per_run(benchmark, tmp_path, quick):
    suite, labelling = quick
    per_run, runs, fixed = benchmark.pedantic(_steady_overhead, args=(suite, tmp_path / "overhead"), rounds=1)
    benchmark.extra_info.update(
        figure="harness-overhead", overhead_per_run=per_run, runs=runs, fixed=fixed, labelling=labelling
    )


@pytest.mark.parametrize("jobs", [1, 2])
def test_quick_suite_wall_time(benchmark, tmp_path, quick, jobs):
    suite, _ = quick
    rounds: list[tuple[float, float, int, float]] = []

    def one_round() -> None:
        rounds.append(_timed_suite(suite, tmp_path / f"jobs{jobs}-{len(rounds)}", jobs=jobs))

    benchmark.pedantic(one_round, rounds=SUITE_ROUNDS)
    _, inside, runs, longest = zip(*rounds, strict=True)
    benchmark.extra_info.update(
        figure="quick-suite", jobs=jobs, runs=runs[0], inside=statistics.median(inside), longest=max(longest)
    )
