"""The Dask executor: the benchmark on a Dask distributed cluster (the optional ``dask`` extra).

Each run is one Dask task. Inside the task the run still executes in an isolated worker process
(:class:`benchmarks.harness.executors.local.IsolatedWorker`, one per Dask worker thread, reused across tasks), so
a hang is killed at its time limit and a crash is recorded exactly as with the local executor;
the rows are the same for the same seeds, apart from timings and host names.

Dask worker processes must be allowed to start child processes: a LocalCluster made here is
configured so; for a real cluster start the workers with ``DASK_DISTRIBUTED__WORKER__DAEMON=False``
(see README). A LocalCluster listens on 127.0.0.1 only and has no dashboard unless asked for; a
remote scheduler is reached over ``tls://`` with distributed's security configuration (Dask
configuration from the environment or ``~/.config/dask/``, or a YAML file given as ``security``).
"""

from __future__ import annotations

import logging
import signal
import socket
import threading
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from benchmarks.harness.executors.local import DEFAULT_KILL_GRACE, IsolatedWorker, wait_for
from benchmarks.harness.records import RunSpec, failure_row
from benchmarks.harness.worker import THREADS_PER_RUN
from methods.core.status import CRASHED
from problem.errors import CdprError

#: where a LocalCluster's dashboard listens when ``dashboard`` is asked for
DASHBOARD_ADDRESS = "127.0.0.1:8787"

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

    Parameters
    ----------
    scheduler
        Address of a running scheduler (``tcp://`` or ``tls://``); otherwise a LocalCluster of
        ``workers`` single-threaded worker processes bound to 127.0.0.1, closed after the runs.
    workers
        Workers of that LocalCluster (default 2).
    kill_grace
        Seconds a run may overrun its time limit before its worker process is killed.
    dashboard
        Start the LocalCluster's dashboard on DASHBOARD_ADDRESS (off by default).
    security
        A YAML file of Dask configuration (e.g. ``distributed.comm.tls.ca-file``, ``.client.cert``,
        ``.client.key``) applied while connecting, for a ``tls://`` scheduler.
    """

    def __init__(
        self,
        scheduler: str | None = None,
        workers: int | None = None,
        kill_grace: float = DEFAULT_KILL_GRACE,
        dashboard: bool = False,
        security: str | Path | None = None,
    ):
        if scheduler is not None and workers is not None:
            raise CdprError("give either --scheduler (an existing cluster) or --workers (a local one), not both")
        if workers is not None and workers < 1:
            raise CdprError(f"--workers must be >= 1, got {workers}")
        if security is not None and scheduler is None:
            raise CdprError("--security configures the connection to a --scheduler; a local cluster needs none")
        if dashboard and scheduler is not None:
            raise CdprError("--dashboard starts the dashboard of a local cluster; a --scheduler has its own")
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise CdprError("the dask executor needs the optional extra: pip install 'cdpr-bench[dask]'") from None
        self.config = read_security(security) if security is not None else {}
        if scheduler is not None:
            check_reachable(scheduler)
        self.scheduler = scheduler
        self.workers = workers or 2
        self.kill_grace = kill_grace
        self.dashboard = dashboard

    def describe(self) -> dict[str, Any]:
        """What meta.json records of this executor: kind, limits, where the runs went."""
        if self.scheduler:
            where: dict[str, Any] = dict(scheduler=self.scheduler, security_config=bool(self.config))
        else:
            where = dict(local_cluster_workers=self.workers, dashboard=self.dashboard)
        return dict(kind="dask", kill_grace=self.kill_grace, threads_per_run=THREADS_PER_RUN, **where)

    def _client(self):
        import dask
        from distributed import Client, LocalCluster

        if self.scheduler:
            try:
                with dask.config.set(self.config):
                    return Client(self.scheduler, timeout="10s"), None
            except (OSError, ValueError, TypeError) as exc:
                raise CdprError(f"cannot reach the Dask scheduler at {self.scheduler}: {exc}") from None
        with dask.config.set({"distributed.worker.daemon": False}), _children_leave_interrupts_to_us():
            cluster = LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=DASHBOARD_ADDRESS if self.dashboard else None,
                silence_logs=logging.CRITICAL,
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
                    yield failure_row(
                        futures[future], CRASHED, f"the Dask task failed: {type(exc).__name__}: {exc}", 0.0
                    )
        finally:
            client.close()
            if cluster is not None:
                cluster.close()


def check_reachable(address: str, timeout: float = 5.0) -> None:
    """Refuse a scheduler address that does not parse or where nothing accepts a connection, so a
    mistyped ``--scheduler`` is refused before the results folder is created (the Dask handshake
    itself, TLS included, happens when the runs start).

    Parameters
    ----------
    address
        ``tcp://HOST:PORT`` or ``tls://HOST:PORT``.
    timeout
        Seconds to wait for the connection.
    """
    from distributed.comm import get_address_host_port

    try:
        host, port = get_address_host_port(address)
    except ValueError as exc:
        raise CdprError(f"--scheduler {address!r} is not a scheduler address: {exc}") from None
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except OSError as exc:
        raise CdprError(f"cannot reach the Dask scheduler at {address}: {exc.strerror or exc}") from None


@contextmanager
def _children_leave_interrupts_to_us() -> Iterator[None]:
    """Start child processes that ignore SIGINT: Ctrl-C in a terminal reaches the whole process
    group, and this process, not every Dask worker printing its traceback, decides what it does.
    A child started with SIGINT ignored keeps it so (Python and asyncio install their handler only
    where SIGINT has its default action); this process ignores it for as long as they start."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def read_security(path: str | Path) -> dict[str, Any]:
    """The Dask configuration in the YAML file ``path`` (a mapping, e.g. ``distributed: comm: tls:``).

    Parameters
    ----------
    path
        A YAML file in the format of Dask's own configuration files.

    Returns
    -------
    dict
        Its leaves by dotted key (``distributed.comm.tls.ca-file``), for ``dask.config.set``,
        which would replace a whole nested table given as a value.
    """
    import yaml

    try:
        data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise CdprError(f"--security file '{path}' cannot be read: {exc}") from None
    if not isinstance(data, dict):
        raise CdprError(f"--security file '{path}' must hold a mapping of Dask configuration")
    return _dotted(data)


def _dotted(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    leaves: dict[str, Any] = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        leaves.update(_dotted(value, f"{name}.") if isinstance(value, dict) else {name: value})
    return leaves
