"""The local executor's hand-out of runs: a second run sent ahead to a worker busy with a quick
method is never lost when that worker dies, and slow methods are handed out one at a time; and
every run gets one BLAS / OpenMP thread."""

from __future__ import annotations

import os
from collections import deque
from multiprocessing.connection import wait

from threadpoolctl import threadpool_info, threadpool_limits

from benchmarks.harness.executors.local import IsolatedWorker, LocalExecutor
from benchmarks.harness.plan import method_entries, plan_runs
from benchmarks.harness.worker import THREADS_PER_RUN, limit_threads
from methods.core.status import CRASHED
from tests.toy_methods import KILL_GRACE, Crashes, Midpoint, SecondMidpoint

pytest_plugins = ["tests.harness_fixtures"]


def _specs(suite, methods, repeats):
    return plan_runs(suite, method_entries(suite, methods, repeats=repeats))


def test_a_run_sent_ahead_to_a_dying_worker_is_taken_back(small_suite):
    crash, behind = _specs(small_suite, [Crashes], 1)
    worker = IsolatedWorker(KILL_GRACE)
    try:
        worker.assign(crash)
        worker.assign(behind)
        rows, replace = [], False
        while not replace:
            wait(worker.waitables(), timeout=30)
            finished, replace = worker.collect()
            rows += finished
        assert [(r["case_id"], r["status"]) for r in rows] == [(crash.case_id, CRASHED)]
        assert worker.unstarted() == [behind] and not worker.busy
    finally:
        worker.stop(force=True)


def test_every_run_is_recorded_once_when_quick_runs_crash_between_others(small_suite):
    specs = _specs(small_suite, [Midpoint, Crashes, SecondMidpoint], 4)
    rows = list(LocalExecutor(1, kill_grace=KILL_GRACE).run(specs))
    assert sorted((r["case_id"], r["method"], r["repeat"]) for r in rows) == sorted(s.key for s in specs)
    for row in rows:
        assert (row["status"] == CRASHED) == (row["method"] == Crashes.name), row["message"]


class HeldRuns:
    """Stands in for an IsolatedWorker in the hand-out: only holds the runs it is sent."""

    def __init__(self, *specs):
        self.specs = list(specs)

    @property
    def busy(self):
        return bool(self.specs)

    def assign(self, spec):
        self.specs.append(spec)


def test_only_a_worker_busy_with_a_quick_method_gets_a_second_run(small_suite):
    quick_spec, slow_spec, *pending = _specs(small_suite, [Midpoint, SecondMidpoint], 1)
    quick_worker, slow_worker = HeldRuns(quick_spec), HeldRuns(slow_spec)
    queue = deque(pending)
    LocalExecutor._assign([quick_worker, slow_worker], queue, {Midpoint.name})
    assert quick_worker.specs == [quick_spec, pending[0]] and slow_worker.specs == [slow_spec]
    assert list(queue) == pending[1:]


def test_a_worker_caps_every_thread_pool_at_one(monkeypatch):
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        monkeypatch.setenv(name, "2")  # restored after the test, as are the pools below
    with threadpool_limits(limits=2):  # as OpenBLAS starts on a 2-core machine
        assert max(pool["num_threads"] for pool in threadpool_info()) == 2
        limit_threads()
        assert {pool["num_threads"] for pool in threadpool_info()} == {THREADS_PER_RUN} == {1}
        assert os.environ["OMP_NUM_THREADS"] == os.environ["OPENBLAS_NUM_THREADS"] == "1"
