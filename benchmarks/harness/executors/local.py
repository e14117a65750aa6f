"""The local executor: every run executes in a worker process on this machine.

Each worker is an :class:`IsolatedWorker`. A worker that exceeds the run's time limit plus
``kill_grace`` seconds is killed (SIGKILL) and the run recorded as ``timeout``; a worker that dies
is recorded as ``crashed``; either way a fresh worker takes its place and the other runs go on.
:class:`LocalExecutor` keeps ``jobs`` such workers. Workers end with the forkserver that forked
them and the forkserver with the runner that started it, even when it is SIGKILLed
(:mod:`benchmarks.harness.lifeline`, :mod:`benchmarks.harness.executors.forkserver_lifeline`). The forkserver
and the resource tracker start with SIGINT blocked: Ctrl-C is the runner's to handle.
"""

from __future__ import annotations

import multiprocessing
import signal
import time
from collections import deque
from collections.abc import Iterable, Iterator
from multiprocessing.connection import wait
from typing import Any

from benchmarks.harness.environment import usable_cores
from benchmarks.harness.records import RunSpec, failure_row
from benchmarks.harness.worker import STARTED, THREADS_PER_RUN, serve
from methods.core.status import CRASHED, TIMEOUT
from problem.errors import CdprError

#: seconds a run may overrun its own time limit (scoring, setup) before it is killed
DEFAULT_KILL_GRACE = 5.0


def _start_forkserver() -> None:
    """Start the forkserver if it is not running, with SIGINT blocked: it inherits the blocked
    signal, so a Ctrl-C while it imports the workers' libraries reaches the runner alone (which
    then ends it) instead of printing its KeyboardInterrupt traceback; a Ctrl-C meanwhile waits
    for the runner, it is not lost. The resource tracker is started first, by itself: it blocks
    SIGINT while it starts, then unblocks it, which would undo the block here."""
    from multiprocessing import forkserver, resource_tracker

    resource_tracker.ensure_running()
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        forkserver.ensure_running()
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)


def _context() -> multiprocessing.context.BaseContext:
    """forkserver (workers start from a clean, preloaded server process, safe with threads,
    bound to this process), else spawn where forkserver does not exist."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(["benchmarks.harness.executors.forkserver_lifeline", "benchmarks.harness.worker"])
        _start_forkserver()
        return ctx
    return multiprocessing.get_context("spawn")


class IsolatedWorker:
    """One worker process, its pipe, and the runs sent to it: the first is running (or about
    to), any others wait in the pipe (see :class:`LocalExecutor` on when a second is sent)."""

    def __init__(self, kill_grace: float = DEFAULT_KILL_GRACE):
        ctx = _context()
        self.kill_grace = kill_grace
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=serve, args=(child,), daemon=True)
        self.process.start()
        child.close()
        self.specs: deque[RunSpec] = deque()
        self.started = 0.0
        self.deadline = float("inf")

    @property
    def busy(self) -> bool:
        return bool(self.specs)

    def assign(self, spec: RunSpec) -> None:
        """Send a run; its clock starts when the worker answers STARTED, after start-up and
        after the runs sent before it."""
        if not self.specs:
            self._clock_next()
        self.specs.append(spec)
        self.conn.send(spec)

    def _clock_next(self) -> None:
        """The next run has not started yet: its start-up counts towards a crash's elapsed
        time but not towards its time limit."""
        self.started, self.deadline = time.monotonic(), float("inf")

    def elapsed(self) -> float:
        return time.monotonic() - self.started

    def waitables(self) -> list[Any]:
        return [self.conn, self.process.sentinel]

    def collect(self) -> tuple[list[dict[str, Any]], bool]:
        """(the rows of the runs that finished, whether this worker is dead or killed and must
        be replaced, see :meth:`unstarted`). Call after
        :func:`multiprocessing.connection.wait` on :meth:`waitables`."""
        rows: list[dict[str, Any]] = []
        while self.specs and self.conn.poll():
            try:
                message = self.conn.recv()
            except (EOFError, OSError):
                break
            if message == STARTED:
                self.started = time.monotonic()
                self.deadline = self.started + self.specs[0].time_limit + self.kill_grace
                continue
            self.specs.popleft()
            self._clock_next()
            rows.append(message)
        if not self.specs:
            return rows, False
        spec = self.specs[0]
        if not self.process.is_alive():
            message = f"the worker process died (exit code {self.process.exitcode})"
            status = CRASHED
        elif time.monotonic() >= self.deadline:
            message = (
                f"killed: the run ignored its time limit of {spec.time_limit:g} s (and {self.kill_grace:g} s of grace)"
            )
            status = TIMEOUT
        else:
            return rows, False
        self.specs.popleft()
        rows.append(failure_row(spec, status, message, self.elapsed()))
        return rows, True

    def unstarted(self) -> list[RunSpec]:
        """The runs sent but never started, taken back from a dead worker to run elsewhere."""
        specs, self.specs = list(self.specs), deque()
        return specs

    def stop(self, force: bool = False) -> None:
        """End the process: politely when idle, by SIGKILL when ``force``d or busy."""
        if not force and not self.busy and self.process.is_alive():
            try:
                self.conn.send(None)
            except OSError:
                pass
            self.process.join(timeout=2.0)
        if self.process.is_alive():
            self.process.kill()
        self.process.join()
        self.conn.close()


def wait_for(workers: list[IsolatedWorker]) -> None:
    """Block until a busy worker has news or the nearest deadline passes (at most a minute)."""
    busy = [w for w in workers if w.busy]
    timeout = min(max(0.0, min(w.deadline for w in busy) - time.monotonic()), 60.0)
    wait([item for w in busy for item in w.waitables()], timeout=timeout)


class LocalExecutor:
    """Runs on ``jobs`` local worker processes (default: all cores).

    A worker busy with a run of a method whose last run took under ``PREFETCH_BELOW`` seconds
    is sent its next run as well, so microsecond methods do not wait for the pipe round trip
    between runs; other runs are handed out one at a time, so the last runs of a benchmark
    spread over all workers instead of queueing behind a slow one."""

    PREFETCH_BELOW = 0.01

    def __init__(self, jobs: int | None = None, kill_grace: float = DEFAULT_KILL_GRACE):
        if jobs is not None and jobs < 1:
            raise CdprError(f"--jobs must be >= 1, got {jobs}")
        self.jobs = int(jobs or usable_cores())
        self.kill_grace = kill_grace

    def describe(self) -> dict[str, Any]:
        return dict(kind="local", jobs=self.jobs, kill_grace=self.kill_grace, threads_per_run=THREADS_PER_RUN)

    def run(self, specs: Iterable[RunSpec]) -> Iterator[dict[str, Any]]:
        queue = deque(specs)
        workers = [IsolatedWorker(self.kill_grace) for _ in range(min(self.jobs, len(queue)))]
        quick: set[str] = set()  # methods whose last run took under PREFETCH_BELOW
        try:
            while True:
                self._assign(workers, queue, quick)
                if not any(w.busy for w in workers):
                    return
                wait_for(workers)
                rows = []
                for index, worker in enumerate(workers):
                    finished, replace = worker.collect()
                    rows.extend(finished)
                    if replace:
                        queue.extendleft(reversed(worker.unstarted()))
                        worker.stop(force=True)
                        workers[index] = IsolatedWorker(self.kill_grace)
                for row in rows:
                    if row["wall_time"] < self.PREFETCH_BELOW:
                        quick.add(row["method"])
                    else:
                        quick.discard(row["method"])
                # hand out the next runs first, so the workers run while the caller stores rows
                self._assign(workers, queue, quick)
                yield from rows
        finally:
            for worker in workers:
                worker.stop()

    @staticmethod
    def _assign(workers: list[IsolatedWorker], queue: deque[RunSpec], quick: set[str]) -> None:
        """Give every idle worker the next pending run, then a second one to every worker whose
        only run is of a quick method."""
        for worker in workers:
            if not worker.busy and queue:
                worker.assign(queue.popleft())
        for worker in workers:
            if len(worker.specs) == 1 and worker.specs[0].method in quick and queue:
                worker.assign(queue.popleft())
