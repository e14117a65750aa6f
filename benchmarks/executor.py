"""Executors: where runs execute. The runner only needs ``executor.run(specs)``, an iterator of
rows in the order the runs finish, so other back-ends (e.g. Dask) plug in behind the same call.

:class:`LocalExecutor` keeps ``jobs`` worker processes; each run executes in one of them. A
worker that exceeds the run's time limit plus ``kill_grace`` seconds is killed (SIGKILL) and
the run recorded as ``timeout``; a worker that dies is recorded as ``crashed``; either way a
fresh worker takes its place and the other runs go on.
"""

from __future__ import annotations

import multiprocessing
import os
import time
from collections import deque
from collections.abc import Iterable, Iterator
from multiprocessing.connection import wait
from typing import Any, Protocol

from .records import CRASHED, TIMEOUT, RunSpec, failure_row
from .worker import STARTED, serve

#: seconds a run may overrun its own time limit (scoring, setup) before it is killed
DEFAULT_KILL_GRACE = 5.0


class Executor(Protocol):
    """Anything that runs specs and yields their rows as they finish."""

    def run(self, specs: Iterable[RunSpec]) -> Iterator[dict[str, Any]]: ...


def default_jobs() -> int:
    """All cores this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def _context() -> multiprocessing.context.BaseContext:
    """forkserver (workers start from a clean, preloaded server process, safe with threads),
    else spawn where forkserver does not exist."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(["benchmarks.worker"])
        return ctx
    return multiprocessing.get_context("spawn")


class _Worker:
    """One worker process, its pipe, and the run it is busy with."""

    def __init__(self, ctx: multiprocessing.context.BaseContext):
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=serve, args=(child,), daemon=True)
        self.process.start()
        child.close()
        self.spec: RunSpec | None = None
        self.started = 0.0
        self.deadline = float("inf")

    def assign(self, spec: RunSpec) -> None:
        """Send a run; its clock starts when the worker answers STARTED (see :meth:`start_clock`)."""
        self.spec, self.started, self.deadline = spec, time.monotonic(), float("inf")
        self.conn.send(spec)

    def start_clock(self, kill_grace: float) -> None:
        assert self.spec is not None
        self.started = time.monotonic()
        self.deadline = self.started + self.spec.time_limit + kill_grace

    def elapsed(self) -> float:
        return time.monotonic() - self.started

    def stop(self, kill: bool) -> None:
        if not kill and self.process.is_alive():
            try:
                self.conn.send(None)
            except OSError:
                pass
            self.process.join(timeout=2.0)
        if self.process.is_alive():
            self.process.kill()
        self.process.join()
        self.conn.close()


class LocalExecutor:
    """Runs on ``jobs`` local worker processes (default: all cores)."""

    def __init__(self, jobs: int | None = None, kill_grace: float = DEFAULT_KILL_GRACE):
        self.jobs = max(1, int(jobs or default_jobs()))
        self.kill_grace = kill_grace

    def describe(self) -> dict[str, Any]:
        return dict(kind="local", jobs=self.jobs, kill_grace=self.kill_grace)

    def run(self, specs: Iterable[RunSpec]) -> Iterator[dict[str, Any]]:
        queue = deque(specs)
        if not queue:
            return
        ctx = _context()
        workers = [_Worker(ctx) for _ in range(min(self.jobs, len(queue)))]
        try:
            while True:
                for worker in workers:
                    if worker.spec is None and queue:
                        worker.assign(queue.popleft())
                busy = [w for w in workers if w.spec is not None]
                if not busy:
                    return
                timeout = min(max(0.0, min(w.deadline for w in busy) - time.monotonic()), 60.0)
                wait([w.conn for w in busy] + [w.process.sentinel for w in busy], timeout=timeout)
                for index, worker in enumerate(workers):
                    row, replace = self._collect(worker)
                    if row is not None:
                        yield row
                    if replace:
                        worker.stop(kill=True)
                        workers[index] = _Worker(ctx)
        finally:
            for worker in workers:
                worker.stop(kill=worker.spec is not None)

    def _collect(self, worker: _Worker) -> tuple[dict[str, Any] | None, bool]:
        """(finished row or None, whether the worker must be replaced)."""
        spec = worker.spec
        if spec is None:
            return None, False
        while worker.conn.poll():
            try:
                message = worker.conn.recv()
            except (EOFError, OSError):
                break
            if message == STARTED:
                worker.start_clock(self.kill_grace)
                continue
            worker.spec = None
            return message, False
        if not worker.process.is_alive():
            worker.spec = None
            code = worker.process.exitcode
            return failure_row(spec, CRASHED, f"the worker process died (exit code {code})", worker.elapsed()), True
        if time.monotonic() >= worker.deadline:
            worker.spec = None
            message = f"killed after {worker.elapsed():.1f} s: the run ignored its time limit of {spec.time_limit:g} s"
            return failure_row(spec, TIMEOUT, message, worker.elapsed()), True
        return None, False
