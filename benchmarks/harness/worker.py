"""Executing one :class:`~benchmarks.harness.records.RunSpec` inside a worker process.

A worker keeps one method instance per (method, parameters) and one robot object per distinct
robot, so one-off setup (e.g. building an NLP) is paid once per worker and recorded as the
``setup_time`` of that worker's first run, as :meth:`methods.core.base.Method.solve` intends.
A run of a case that starts a trajectory tracks all of it (:func:`benchmarks.harness.tracking.tracking_row`).
Exceptions never escape: they become a row with status ``error``. A worker's BLAS and OpenMP
pools are capped at THREADS_PER_RUN threads (recorded in meta.json under ``executor``).
"""

from __future__ import annotations

import json
import os
import pickle
import time
import traceback
from dataclasses import replace
from multiprocessing.connection import Connection
from typing import Any

from threadpoolctl import threadpool_limits

from benchmarks.harness.lifeline import die_with_parent
from benchmarks.harness.records import RunSpec, failure_row, solution_row
from benchmarks.harness.tracking import tracking_row
from methods.core.base import Method
from methods.core.status import ERROR
from problem.dk import DKProblem
from problem.robot import Robot

_methods: dict[tuple[str, str], Method] = {}
_robots: dict[bytes, Robot] = {}


def _shared_robot(robot: Robot) -> Robot:
    """The first robot object seen with the same content (methods prepare per robot object)."""
    return _robots.setdefault(pickle.dumps(robot), robot)


def _method(spec: RunSpec) -> Method:
    key = (spec.method, json.dumps(spec.params, sort_keys=True))
    if key not in _methods:
        _methods[key] = spec.factory(**spec.params)
    return _methods[key]


def execute(spec: RunSpec) -> dict[str, Any]:
    """Run ``spec`` and return its row; an exception anywhere becomes an ``error`` row."""
    start = time.perf_counter()
    try:
        # every unpickled spec brings its own robot object; scoring it would rebuild the robot's
        # CasADi model (cached by identity) at every run, ~40 ms, so the shared one is used
        spec = replace(spec, robot=_shared_robot(spec.robot))
        if spec.trajectory is not None:
            return tracking_row(spec, _method(spec))
        problem = DKProblem(spec.robot, spec.lengths, measurements=spec.measurements)
        solution = _method(spec).solve(problem, seed=spec.seed, budget=spec.budget)
        return solution_row(spec, solution)
    except Exception as exc:  # noqa: BLE001 - any failure of a method is a result to record
        where = traceback.extract_tb(exc.__traceback__)[-1]
        message = f"{type(exc).__name__}: {exc} (at {where.filename}:{where.lineno})"
        # an external program's failure says whether it crashed, hung or answered garbage
        status = getattr(exc, "status", ERROR)
        return failure_row(spec, status, message, time.perf_counter() - start)


STARTED = "started"


#: BLAS / OpenMP threads a run may use: one, so that N workers on N cores do not oversubscribe
#: them (OpenBLAS starts one thread per core in every process) and a method's time does not
#: depend on how many threads its worker's libraries happened to start
THREADS_PER_RUN = 1
_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def limit_threads() -> None:
    """Cap this process's BLAS / OpenMP thread pools, the loaded ones now and the ones that
    libraries start later (they read the environment)."""
    os.environ.update({name: str(THREADS_PER_RUN) for name in _THREAD_VARIABLES})
    threadpool_limits(limits=THREADS_PER_RUN)


def serve(conn: Connection) -> None:
    """Worker-process loop: receive a spec, answer STARTED (the run's clock starts now, after
    this process finished starting up), then send its row; stop on ``None`` or a closed pipe,
    and with the process that started this one (the forkserver, itself ended with the runner).

    Parameters
    ----------
    conn
        This worker's end of the pipe to its :class:`~benchmarks.harness.executors.local.IsolatedWorker`.
    """
    die_with_parent()
    limit_threads()
    while True:
        try:
            spec = conn.recv()
            if spec is None:
                return
            conn.send(STARTED)
            conn.send(execute(spec))
        except (EOFError, OSError):
            return
