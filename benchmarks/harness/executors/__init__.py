"""Executors: where the runs of a benchmark execute, and the choice between them.

The runner only needs ``executor.run(specs)``, an iterator of rows in the order the runs finish,
and ``executor.describe()``, what meta.json records about it. Two back-ends plug in behind that
call: :mod:`benchmarks.harness.executors.local` (worker processes on this machine) and
:mod:`benchmarks.harness.executors.dask` (a Dask distributed cluster, the optional ``dask`` extra).
This module is the dispatcher the command line uses; it imports a back-end only when one is
made, so listing the choices costs nothing.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from problem.errors import CdprError

if TYPE_CHECKING:
    from benchmarks.harness.records import RunSpec

EXECUTORS = ("local", "dask")


class Executor(Protocol):
    """Anything that runs specs, yields their rows as they finish and describes itself."""

    def run(self, specs: Iterable[RunSpec]) -> Iterator[dict[str, Any]]: ...

    def describe(self) -> dict[str, Any]: ...


def make_executor(
    kind: str = "local",
    *,
    jobs: int | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    dashboard: bool = False,
    security: str | Path | None = None,
) -> Executor:
    """The executor the command line asks for.

    Parameters
    ----------
    kind
        ``local`` (``jobs`` worker processes) or ``dask``.
    jobs
        Local worker processes (default: all cores); only with ``local``.
    scheduler
        With ``dask``: address of a running scheduler (``tcp://`` or ``tls://``); without it a
        loopback LocalCluster of ``workers`` workers is started.
    workers
        With ``dask`` and no scheduler: workers of the LocalCluster (default 2).
    dashboard
        With ``dask``: start the LocalCluster's dashboard (off by default).
    security
        With ``dask``: a YAML file of Dask configuration holding the TLS settings
        (``distributed.comm.tls``) to reach the scheduler with.

    Returns
    -------
    Executor
        A :class:`~benchmarks.harness.executors.local.LocalExecutor` or
        :class:`~benchmarks.harness.executors.dask.DaskExecutor`.
    """
    if kind == "local":
        if scheduler is not None or workers is not None or dashboard or security is not None:
            raise CdprError("--scheduler, --workers, --dashboard and --security need --executor dask")
        from benchmarks.harness.executors.local import LocalExecutor

        return LocalExecutor(jobs)
    if kind == "dask":
        if jobs is not None:
            raise CdprError("--jobs sets local processes; with --executor dask use --workers")
        from benchmarks.harness.executors.dask import DaskExecutor

        return DaskExecutor(scheduler=scheduler, workers=workers, dashboard=dashboard, security=security)
    raise CdprError(f"unknown executor '{kind}'; known executors: {', '.join(EXECUTORS)}")
