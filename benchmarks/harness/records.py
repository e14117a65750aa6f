"""What one benchmark run is (:class:`RunSpec`) and the row it leaves behind.

A row holds everything the report needs and nothing it must recompute: the method's own verdict
(``status``, ``converged``: its stop rule, verified by :func:`problem.scoring.verdict` in
:meth:`methods.core.base.Method.solve`) next to the verdict against the truth (``success``:
:func:`problem.scoring.true_pose_reached`), the scores of :func:`problem.scoring.score` (from
the Solution's verdict, not evaluated again), the cost counters and a compact convergence
history. ``params`` is the method's full resolved configuration, the same whether the run
finished or failed.
``robot`` and ``scenario`` name the case's robot and the generator of its case (as the suite file
says; ``-`` when it does not, the report's label of an unrecorded scenario).
The row's columns, in the public order of ``runs.csv`` / ``runs.parquet``, are
:data:`benchmarks.formats.columns.RECORD_COLUMNS`.

A noisy case's row (:class:`~problem.scenarios.NoisyCase`) also records ``noise_sigma`` and the
errors of the answer against the noise-free pose, ``nominal_position_error`` and
``nominal_orientation_error``: next to ``position_error`` (against the equilibrium of the noisy
lengths) they show how far the noise alone moves the answer. A tracking run (one run = one
trajectory, :func:`benchmarks.harness.tracking.tracking_row`) records the figures of
``cdpr-bench track --json``: ``steps, median_step_s, p99_step_s, within_budget`` (the share of
steps within the step deadline ``step_budget_s``) and ``jumps``, with ``position_error`` and
``orientation_error`` the largest over its steps. These columns are empty in the rows of other
runs. Every row names its case's sensor set in ``sensors`` (``lengths``, or
``lengths+swivel+inclinometer``, ... for a :class:`~problem.sensor_cases.SensorCase`, whose run solves
the weighted problem of docs/sensors.md); such a row also records the estimate's consistency
(:func:`problem.sensors.consistency`): ``chi_square`` with its ``chi_square_dof`` and the predicted
standard deviations of its position (m) and orientation (rad), ``predicted_position_sd`` and
``predicted_orientation_sd``, to set beside the observed errors. A case flagged ambiguous (more
than one stable, feasible, in-bounds equilibrium) counts as solved when the answer reached any
of them (:func:`any_equilibrium_reached`); its ``equilibrium`` label says which.
"""

from __future__ import annotations

import json
import math
import socket
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from methods.core.base import Budget, Method, MethodError, Solution
from problem import scoring, sensors
from problem.robot import Robot
from problem.trajectory import Trajectory

#: at most this many points of a run's convergence history are kept
HISTORY_POINTS = 48

#: the ``scenario`` of a run whose case file does not name the scenario of its cases
UNKNOWN_SCENARIO = "-"
#: the deadline of one tracked step in a suite's tracking run (s): a 1 kHz control loop, as
#: ``cdpr-bench track --budget-us`` assumes by default (the row records it as ``step_budget_s``, and
#: ``within_budget`` is the share of steps that met it: the public names)
STEP_DEADLINE_S = 1e-3


MethodFactory = Callable[..., Method]


@dataclass(frozen=True)
class RunSpec:
    """One run: a case, a method (factory + parameters), a repeat index, its seed and budget, and
    the scenario of the case (UNKNOWN_SCENARIO when its suite does not say). A noisy case brings
    its noise-free pose ``nominal`` (6,) and ``noise_sigma``; a tracking run its ``trajectory``
    (lengths and truth are then its step 0)."""

    case_id: str
    lengths: tuple[float, ...]
    truth: tuple[float, ...]
    robot: Robot
    method: str
    factory: MethodFactory
    params: dict[str, Any]
    repeat: int
    seed: int
    budget: Budget
    scenario: str = UNKNOWN_SCENARIO
    nominal: tuple[float, ...] | None = None
    noise_sigma: float | None = None
    trajectory: Trajectory | None = None
    measurements: sensors.Measurements | None = None

    @property
    def key(self) -> tuple[str, str, int]:
        return (self.case_id, self.method, self.repeat)

    @property
    def time_limit(self) -> float:
        return math.inf if self.budget.time_limit is None else float(self.budget.time_limit)


def compact_history(history: list[float], history_nfev: list[int]) -> str:
    """Best Delta so far vs iteration and nfev, as JSON ``[[iteration, nfev, delta], ...]``:
    every point of a history of at most HISTORY_POINTS, else that many log-spaced in the
    iteration (first and last kept)."""
    if not history:
        return "[]"
    best = np.minimum.accumulate(np.asarray(history, dtype=float))
    nfev = list(history_nfev) + [history_nfev[-1] if history_nfev else 0] * (len(best) - len(history_nfev))
    if len(best) <= HISTORY_POINTS:
        picks = range(len(best))
    else:
        picks = np.unique(np.geomspace(1, len(best), num=HISTORY_POINTS).round().astype(int)) - 1
    return json.dumps([[int(i + 1), int(nfev[i]), float(best[i])] for i in picks])


def resolved_params(spec: RunSpec) -> dict[str, Any]:
    """The configuration the run's method uses (defaults filled in, the iteration cap applied),
    resolved from the method class without making it; the given parameters if they cannot be."""
    factory = spec.factory
    if isinstance(factory, type) and issubclass(factory, Method):
        try:
            return factory.resolve_params(spec.params, spec.budget)
        except MethodError:
            pass
    return dict(spec.params)


def base_row(spec: RunSpec, params: dict[str, Any]) -> dict[str, Any]:
    """The columns every row of ``spec`` has, whatever the run left: its key, budget, robot and case.

    Parameters
    ----------
    spec : RunSpec
        The run.
    params : dict
        The method's resolved parameters.

    Returns
    -------
    dict
        Key, parameters (JSON), seed, budget, host, robot, scenario, noise sigma and step deadline.
    """
    return dict(
        case_id=spec.case_id,
        method=spec.method,
        params=json.dumps(params, sort_keys=True),
        repeat=spec.repeat,
        seed=spec.seed,
        max_iterations=spec.budget.max_iterations,
        time_limit=spec.budget.time_limit,
        host=socket.gethostname(),
        robot=spec.robot.name,
        scenario=spec.scenario,
        noise_sigma=spec.noise_sigma,
        step_budget_s=STEP_DEADLINE_S if spec.trajectory is not None else None,
        sensors="lengths" if spec.measurements is None else spec.measurements.label,
    )


def sensor_figures(spec: RunSpec, z: np.ndarray) -> dict[str, float | int | None]:
    """The consistency of an answer to a case with sensors (:func:`problem.sensors.consistency`).

    Parameters
    ----------
    spec : RunSpec
        The run; its ``measurements`` are None for a case without sensors.
    z : numpy.ndarray
        The answer (NaN or empty: the run left none).

    Returns
    -------
    dict
        ``chi_square``, ``chi_square_dof``, ``predicted_position_sd`` (m), ``predicted_orientation_sd``
        (rad): None without sensors, NaN (the dof known) without an answer.
    """
    names = ("chi_square", "chi_square_dof", "predicted_position_sd", "predicted_orientation_sd")
    if spec.measurements is None:
        return dict.fromkeys(names)
    dof = spec.measurements.dof(spec.robot.n_cables)
    if not (len(z) == spec.robot.n_unknowns and np.all(np.isfinite(z))):
        return dict(zip(names, (math.nan, dof, math.nan, math.nan), strict=True))
    stats = sensors.consistency(spec.robot, z, np.asarray(spec.lengths), spec.measurements)
    return dict(zip(names, (stats.chi_square, stats.dof, stats.position_sd, stats.orientation_sd), strict=True))


def nominal_errors(spec: RunSpec, z: np.ndarray) -> dict[str, float | None]:
    """The errors of an answer against the noise-free pose of a noisy case.

    Parameters
    ----------
    spec : RunSpec
        The run; its ``nominal`` is the noise-free pose, None for a case without noise.
    z : numpy.ndarray
        The answer (NaN or empty: the run left none).

    Returns
    -------
    dict
        ``nominal_position_error`` (m) and ``nominal_orientation_error`` (rad): None for a case
        without noise, NaN when there is no answer.
    """
    if spec.nominal is None:
        return dict(nominal_position_error=None, nominal_orientation_error=None)
    nominal = np.asarray(spec.nominal)
    finite = bool(np.all(np.isfinite(z))) and len(z) >= 6
    return dict(
        nominal_position_error=scoring.position_error(z, nominal) if finite else math.nan,
        nominal_orientation_error=scoring.orientation_error(z, nominal) if finite else math.nan,
    )


def solution_row(spec: RunSpec, solution: Solution) -> dict[str, Any]:
    """The record of a run that returned a Solution, scored against the truth.

    Parameters
    ----------
    spec : RunSpec
        The run.
    solution : Solution
        What :meth:`methods.core.base.Method.solve` returned (its verdict is used as it is).

    Returns
    -------
    dict
        The row, with the keys of RECORD_COLUMNS but ``equilibrium``.
    """
    figures = scoring.score(spec.robot, solution.z, np.asarray(spec.truth), np.asarray(spec.lengths), solution.verdict)
    success = scoring.true_pose_reached(figures["position_error"], figures["orientation_error"], figures["feasible"])
    return base_row(spec, solution.params) | figures | nominal_errors(spec, solution.z) | sensor_figures(
        spec, solution.z) | dict(
        status=solution.status,
        message=solution.message,
        converged=solution.converged,
        success=success,
        iterations=solution.iterations,
        nfev=solution.nfev,
        njev=solution.njev,
        wall_time=solution.wall_time,
        setup_time=solution.setup_time,
        z=json.dumps([float(v) for v in solution.z]),
        history=compact_history(solution.history, solution.history_nfev),
        # the solver's own clock: what an external program reported (methods.core.external_method), NaN if it
        # reported none; for an in-process method there is no other clock than wall_time
        solve_time=getattr(solution, "solve_time", solution.wall_time),
    )


def any_equilibrium_reached(row: dict[str, Any], poses: np.ndarray | None) -> dict[str, Any]:
    """The row of an ambiguous case, successful when its answer reached any of the case's equilibria.

    Parameters
    ----------
    row : dict
        A run's row (its ``z`` and ``feasible``).
    poses : numpy.ndarray or None
        The poses (k, 6) of the case's stable, feasible, in-bounds equilibria; None when unknown.

    Returns
    -------
    dict
        ``row``, with ``success`` true when the answer is feasible and within the success
        tolerances of one of ``poses`` (:func:`problem.scoring.true_pose_reached`).
    """
    z = np.asarray(json.loads(row["z"]) if row.get("z") else [], dtype=float)
    if poses is None or z.size < 6 or not np.all(np.isfinite(z)):
        return row
    reached = any(
        scoring.true_pose_reached(scoring.position_error(z, pose), scoring.orientation_error(z, pose),
                                  bool(row["feasible"]))
        for pose in poses
    )
    return row | {"success": bool(row["success"]) or reached}


def failure_row(spec: RunSpec, status: str, message: str, wall_time: float) -> dict[str, Any]:
    """The record of a run that left no Solution: it raised, hung past its limit or crashed.

    Parameters
    ----------
    spec : RunSpec
        The run.
    status : str
        ERROR, TIMEOUT or CRASHED.
    message : str
        What happened.
    wall_time : float
        Seconds the run took until it was given up.

    Returns
    -------
    dict
        The row, with the keys of RECORD_COLUMNS but ``equilibrium``.
    """
    nan = math.nan
    return base_row(spec, resolved_params(spec)) | nominal_errors(spec, np.array([])) | sensor_figures(
        spec, np.array([])) | dict(
        status=status, message=message, converged=False, success=False,
        delta=math.inf, length_residual=nan, wrench_residual=nan,
        position_error=nan, orientation_error=nan, tension_error=nan,
        feasible=False, stable=False, stability="none",
        iterations=nan, nfev=nan, njev=nan, wall_time=wall_time, setup_time=nan,
        z="[]", history="[]",
    )
