"""Running the benchmark on a Dask distributed cluster (the optional ``dask`` extra).

Each run is one Dask task. Inside the task the run still executes in an isolated worker process
(:class:`benchmarks.executor.IsolatedWorker`, one per Dask worker thread, reused across tasks), so
a hang is killed at its time limit and a crash is recorded exactly as with the local executor;
the rows are the same for the same seeds, apart from timings and host names.

Dask worker processes must be allowed to start child processes: a LocalCluster made here is
configured so; for a real cluster start the workers with ``DASK_DISTRIBUTED__WORKER__DAEMON=False``
(see README).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Iterable, Iterator
from typing import Any

from problem.errors import CdprError

from .executor import DEFAULT_KILL_GRACE, IsolatedWorker, wait_for
from .records import CRASHED, RunSpec, failure_row
from .worker import THREADS_PER_RUN

_local = threading.local()


def run_isolated(spec: RunSpec, kill_grace: float = DEFAULT_KILL_GRACE) -> dict[str, Any]:
    """Execute one run in this thread's isolated worker process (started on first use,
    replaced after a kill or crash) and return its row."""
    worker = getattr(_local, "worker", None)
    if worker is None or worker.kill_grace != kill_grace:
        worker = _local.worker = IsolatedWorker(kill_grace)
    worker.assign(spec)
    while True:
        wait_for([worker])
        rows, replace = worker.collect()
        if replace:
            worker.stop(force=True)
            _local.worker = None
        if rows:
            return rows[0]


class DaskExecutor:
    """Submits every run to a Dask cluster and yields rows as tasks complete.

    ``scheduler``: address of a running scheduler; otherwise a LocalCluster of ``workers``
    single-threaded worker processes bound to 127.0.0.1 (default 2), closed after the runs.
    """

    def __init__(self, scheduler: str | None = None, workers: int | None = None, kill_grace: float = DEFAULT_KILL_GRACE):
        if scheduler is not None and workers is not None:
            raise CdprError("give either --scheduler (an existing cluster) or --workers (a local one), not both")
        if workers is not None and workers < 1:
            raise CdprError(f"--workers must be >= 1, got {workers}")
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise CdprError("the dask executor needs the optional extra: pip install 'cdpr-bench[dask]'") from None
        self.scheduler = scheduler
        self.workers = workers or 2
        self.kill_grace = kill_grace

    def describe(self) -> dict[str, Any]:
        where = dict(scheduler=self.scheduler) if self.scheduler else dict(local_cluster_workers=self.workers)
        return dict(kind="dask", kill_grace=self.kill_grace, threads_per_run=THREADS_PER_RUN, **where)

    def _client(self):
        import dask
        from distributed import Client, LocalCluster

        if self.scheduler:
            try:
                return Client(self.scheduler, timeout="10s"), None
            except OSError as exc:
                raise CdprError(f"cannot reach the Dask scheduler at {self.scheduler}: {exc}") from None
        with dask.config.set({"distributed.worker.daemon": False}):
            cluster = LocalCluster(
                n_workers=self.workers, threads_per_worker=1, processes=True,
                host="127.0.0.1", dashboard_address=None, silence_logs=logging.CRITICAL,
            )
        return Client(cluster), cluster

    def run(self, specs: Iterable[RunSpec]) -> Iterator[dict[str, Any]]:
        specs = list(specs)
        if not specs:
            return
        from distributed import as_completed

        client, cluster = self._client()
        try:
            futures = {client.submit(run_isolated, spec, self.kill_grace, pure=False): spec for spec in specs}
            for future in as_completed(futures):
                try:
                    yield future.result()
                except Exception as exc:  # noqa: BLE001 - a lost Dask task is a recorded failure
                    yield failure_row(futures[future], CRASHED, f"the Dask task failed: {type(exc).__name__}: {exc}", 0.0)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
