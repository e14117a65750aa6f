"""Tracking a method along a trajectory (``cdpr-bench track``, and a suite's tracking runs).

The trajectory file format is :mod:`benchmarks.formats.trajectory_file`.

Tracking solves every step warm-started from the previous step's answer (step 0 from the true
pose of step 0 when the file has it, else from the method's deterministic start), as a control
loop would, through the method's own :meth:`~methods.core.local.LocalMethod.stepper`: only the
method's own work is timed (for ``newton`` one call of its compiled descent, for any other local
method its ``solve_from`` on the step's problem, metered as a run is). A step *jumps* when the
previous answer was on the true path (:func:`problem.scoring.at_true_pose`: position and
orientation errors within the success tolerances) and this one solves the equations (Delta below the
method's tolerance) but lies off it: it moved to another equilibrium branch. Without a true
path in the file, errors and jumps are unknown (None).

With sensors (``cdpr-bench track --sensors ... --noise FILE``; docs/sensors.md, "Tracking with
sensors") every step is read at its true equilibrium by the sensor set, with seeded noise
(:func:`step_readings`), and solved as the weighted estimation problem from the previous answer:
the method is a warm-started estimator, or a filter (``ekf``) that carries its covariance from
step to step. Noisy readings keep Delta away from 0 and the errors near the noise (centimetres
with IRMA-LAB's sensors), so a step then jumps when the previous answer was within the gross-error
bounds SENSOR_POSITION_TOLERANCE and SENSOR_ORIENTATION_TOLERANCE of the truth (10 cm, 100 mrad:
ten times the loose target of 1 cm / 10 mrad) and this one is not: another branch, not the noise.

In a suite, a case that starts a trajectory (:class:`benchmarks.formats.casefile.TrackingCase`) makes one
run track the whole of it (:func:`tracking_row`); the harness times, isolates and records it like
any other run. A suite row that names sensors, a noise file and a seed (a
:class:`~benchmarks.formats.casefile.SensorTrajectory`) tracks the readings :func:`step_readings`
draws with them, as ``cdpr-bench track --sensors`` does, and its row's ``sensors`` names the set.
"""

from __future__ import annotations

import csv
import io
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from benchmarks.formats.atomic import write_atomic
from benchmarks.formats.casefile import SensorTrajectory
from benchmarks.harness.records import STEP_DEADLINE_S, RunSpec, base_row, nominal_errors
from methods.core.base import CONVERGED, FAILED, TIME_LIMIT, Budget, Method, MethodError
from methods.core.local import LocalMethod, Stepper, deterministic_start
from problem import model, scoring, sensors
from problem.dk import DKProblem
from problem.poses import Case
from problem.robot import Robot
from problem.sensor_cases import SensorCase, sensor_cases
from problem.trajectory import Trajectory, TrajectoryError

#: a tracked step that takes longer than this is stopped (s); a control loop's deadline is far below
STEP_TIME_LIMIT = 1.0
#: keys of ``cdpr-bench track --json`` (the public contract)
SUMMARY_KEYS = ("steps", "median_step_s", "p99_step_s", "within_budget", "max_position_error",
                "max_orientation_error", "jumps")
#: columns of the per-step file ``cdpr-bench track --out``
STEP_COLUMNS = ("step", "t", "wall_time", "position_error", "orientation_error", "delta", "jump")
#: with sensors, a step is on the true path when its errors are within these (m, rad), since noisy
#: readings keep every estimate off the truth by about the noise (module docstring)
SENSOR_POSITION_TOLERANCE, SENSOR_ORIENTATION_TOLERANCE = 0.1, 0.1


@dataclass(frozen=True)
class StepRecord:
    """One tracked step: the method's wall time, its errors against the truth, Delta, a jump, the answer."""

    step: int
    t: float
    wall_time: float
    position_error: float | None
    orientation_error: float | None
    delta: float
    jump: bool | None
    z: np.ndarray


def _percentile(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else math.nan


def _rms(errors: list[float | None]) -> float:
    """The root mean square of the steps' errors; a step without an answer (NaN) makes it infinite."""
    values = np.nan_to_num(np.asarray(errors, dtype=float), nan=math.inf)
    return float(np.sqrt(np.mean(values**2)))


def _worst(errors: list[float]) -> float:
    """The largest error; a step without an answer (NaN) counts as infinitely far."""
    return float(np.max(np.nan_to_num(np.asarray(errors, dtype=float), nan=math.inf)))


def summary(records: list[StepRecord], deadline_s: float) -> dict[str, object]:
    """The JSON object of ``cdpr-bench track`` (keys SUMMARY_KEYS): ``within_budget`` is the
    fraction of steps whose wall time is at most the step deadline ``deadline_s``; errors and jumps
    are None when the trajectory has no truth."""
    times = [r.wall_time for r in records]
    known = bool(records) and all(r.position_error is not None for r in records)
    return {
        "steps": len(records),
        "median_step_s": _percentile(times, 50),
        "p99_step_s": _percentile(times, 99),
        "within_budget": float(np.mean(np.array(times) <= deadline_s)) if times else math.nan,
        "max_position_error": _worst([r.position_error for r in records]) if known else None,
        "max_orientation_error": _worst([r.orientation_error for r in records]) if known else None,
        "jumps": sum(bool(r.jump) for r in records) if known else None,
    }


def can_track(method: type[Method] | Method) -> bool:
    """Whether a method can track a trajectory.

    Parameters
    ----------
    method
        A method class or instance.

    Returns
    -------
    bool
        True for a local method (it refines a given start, so each step can start from the
        previous answer).
    """
    return issubclass(method if isinstance(method, type) else type(method), LocalMethod)


def stepper(method: Method, robot: Robot) -> Stepper:
    """The function that solves one tracked step, with the method's one-off setup for ``robot`` done:
    the method's own :meth:`~methods.core.local.LocalMethod.stepper`, each step limited to STEP_TIME_LIMIT.

    Parameters
    ----------
    method
        A local method (:func:`can_track`; else a MethodError).
    robot
        The robot of the trajectory.

    Returns
    -------
    Stepper
        (lengths, previous answer) -> (answer, seconds of the method's own work).
    """
    if not can_track(method):
        raise MethodError(
            f"method '{method.name}' is not a local method: tracking warm-starts from the previous answer"
        )
    return method.stepper(robot, Budget(time_limit=STEP_TIME_LIMIT))


def step_readings(
    robot: Robot, path: Trajectory, sensor_set: tuple[str, ...], noise: dict[str, sensors.Noise], seed: int
) -> list[SensorCase]:
    """Every step of ``path`` read by ``sensor_set`` at its true equilibrium with ``noise``, step k's
    drawn from SeedSequence([seed, NOISE_KEY, k]) (:func:`problem.sensor_cases.sensor_cases`).

    Raises
    ------
    TrajectoryError
        The trajectory has no true path to read.
    SensorError
        The robot cannot carry the set, or a step has a slack cable.
    """
    if path.truth is None:
        raise TrajectoryError("tracking with sensors needs a trajectory with its true path (x .. f columns) to read")
    steps = [Case(f"step-{k}", lengths, truth) for k, (lengths, truth) in enumerate(zip(path.lengths, path.truth,
                                                                                     strict=True))]
    return sensor_cases(robot, steps, sensor_set, noise, seed)


def _on_path(position: float, orientation: float, with_sensors: bool) -> bool:
    """Whether a step's answer is on the true path: within the success tolerances, or with sensors
    within SENSOR_POSITION_TOLERANCE and SENSOR_ORIENTATION_TOLERANCE."""
    if with_sensors:
        return position <= SENSOR_POSITION_TOLERANCE and orientation <= SENSOR_ORIENTATION_TOLERANCE
    return scoring.at_true_pose(position, orientation)


def track(
    robot: Robot, path: Trajectory, method: Method, step: Stepper | None = None, time_limit: float = math.inf,
    readings: list[SensorCase] | None = None,
) -> list[StepRecord]:
    """Solve every step of ``path`` with ``method``, each from the previous answer (module docstring).

    Parameters
    ----------
    robot
        The robot of the trajectory.
    path
        Its lengths per step, and its true path if known.
    method
        A local method (:func:`can_track`).
    step
        The method's :func:`stepper` for ``robot``, if already made (its setup then is not repeated).
    time_limit
        Seconds of wall time (from the first step on) after which no further step starts.
    readings
        Each step's sensor readings (:func:`step_readings`): the step solves their weighted
        problem, its measured lengths for the path's (module docstring).

    Returns
    -------
    list of StepRecord
        One per step tracked, in order: all of them unless the time limit stopped the tracking.
    """
    step = step if step is not None else stepper(method, robot)
    started = time.perf_counter()
    previous = path.truth[0] if path.truth is not None else deterministic_start(DKProblem(robot, path.lengths[0]))
    records: list[StepRecord] = []
    on_branch = True
    for k, lengths in enumerate(path.lengths):
        if k > 0 and time.perf_counter() - started >= time_limit:
            break
        if readings is None:
            z, seconds = step(lengths, previous)
        else:
            lengths = readings[k].lengths
            z, seconds = step(lengths, previous, readings[k].measurements)
        residual = model.residual_at(robot, z, lengths)
        delta = float(residual @ residual)
        position = orientation = jump = None
        if path.truth is not None:
            position = scoring.position_error(z, path.truth[k])
            orientation = scoring.orientation_error(z, path.truth[k])
            now_on = _on_path(position, orientation, readings is not None)
            jump = k > 0 and on_branch and not now_on and (readings is not None or delta < method.tol)
            on_branch = now_on
        records.append(StepRecord(k, float(path.t[k]), seconds, position, orientation, delta, jump, z))
        previous = z
    return records


def write_steps(records: list[StepRecord], out: str | Path) -> Path:
    """The per-step records as a CSV with the columns STEP_COLUMNS (unknown values empty),
    written as :func:`write_trajectory` writes (an unwritable ``out`` is an OutputError)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(STEP_COLUMNS)
    for r in records:
        jump = "" if r.jump is None else str(r.jump).lower()
        errors = ("" if v is None else repr(v) for v in (r.position_error, r.orientation_error))
        writer.writerow([r.step, repr(r.t), repr(r.wall_time), *errors, repr(r.delta), jump])
    return write_atomic(out, buffer.getvalue(), make_folder=True)


def tracking_row(spec: RunSpec, method: Method) -> dict[str, object]:
    """Track ``spec.trajectory`` with ``method`` and return the run's row (keys RECORD_COLUMNS but ``equilibrium``).

    The row holds the figures of :func:`summary` at :data:`~benchmarks.harness.records.STEP_DEADLINE_S`
    per step; ``position_error`` and ``orientation_error`` are the largest over the steps, ``delta``
    the largest Delta; the residuals, tension error, feasibility and stability are those of the
    answer last tracked against its true equilibrium. ``converged`` (status ``converged``): every
    step's Delta is below the method's tolerance (else status ``failed``); a run that reached its
    time limit before the last step has status ``time-limit`` and the steps it tracked. With
    sensors (a :class:`~benchmarks.formats.casefile.SensorTrajectory`) noisy readings keep Delta
    from 0 and a filter's answer is not a stationary point of the step's own problem, so a step
    counts as solved when it has a finite estimate; ``sensors`` names the set and
    ``rms_position_error``, ``rms_orientation_error`` are the errors' RMS over the steps.
    ``success``: every step tracked, the largest errors within the success tolerances and the
    last answer feasible, so the method never left the true path. ``wall_time`` adds up the
    steps' own times, ``setup_time`` is the method's one-off setup for the robot.

    Parameters
    ----------
    spec
        A run whose ``trajectory`` has its true path.
    method
        A local method, built with the run's parameters.

    Returns
    -------
    dict
        The row.
    """
    path = spec.trajectory
    assert path is not None and path.truth is not None, "a tracking run has a trajectory with its true path"
    started = time.perf_counter()
    step = stepper(method, spec.robot)
    setup_time = time.perf_counter() - started
    sensed = isinstance(path, SensorTrajectory)
    readings = step_readings(spec.robot, path, path.sensor_set, path.noise, path.seed) if sensed else None
    records = track(spec.robot, path, method, step, spec.time_limit, readings)
    figures = summary(records, STEP_DEADLINE_S)
    last, tracked = records[-1].z, len(records)
    scores = scoring.score(spec.robot, last, path.truth[tracked - 1], path.lengths[tracked - 1])
    position, orientation = figures["max_position_error"], figures["max_orientation_error"]
    wall = float(sum(r.wall_time for r in records))
    whole = tracked == len(path.t)
    if sensed:
        unsolved = sum(not np.all(np.isfinite(r.z)) for r in records)
        message = f"tracked {tracked} of {len(path.t)} steps read by {path.label}: {unsolved} without an estimate, "
    else:
        unsolved = sum(not r.delta < method.tol for r in records)
        message = f"tracked {tracked} of {len(path.t)} steps: {unsolved} with Delta >= {method.tol:g}, "
    message += f"{figures['jumps']} jump(s)"
    if not whole:
        message += f"; stopped at the time limit of {spec.time_limit:g} s"
    return base_row(spec, dict(method.config)) | scores | nominal_errors(spec, last) | dict(
        status=(CONVERGED if unsolved == 0 else FAILED) if whole else TIME_LIMIT,
        message=message,
        converged=whole and unsolved == 0,
        success=whole and scoring.true_pose_reached(position, orientation, bool(scores["feasible"])),
        delta=max(r.delta for r in records),
        position_error=position,
        orientation_error=orientation,
        iterations=math.nan, nfev=math.nan, njev=math.nan,
        wall_time=wall,
        setup_time=setup_time,
        solve_time=wall,
        z=json.dumps([float(v) for v in last]),
        history="[]",
        steps=figures["steps"],
        median_step_s=figures["median_step_s"],
        p99_step_s=figures["p99_step_s"],
        within_budget=figures["within_budget"],
        jumps=figures["jumps"],
    ) | (dict(sensors=path.label, rms_position_error=_rms([r.position_error for r in records]),
              rms_orientation_error=_rms([r.orientation_error for r in records])) if sensed else {})
