"""Trajectory files, and tracking a method along one (``cdpr-bench trajectory`` / ``track``).

A trajectory file is a CSV with the columns ``step, t, l1..ln`` and, optionally, the true pose
and tensions per step ``x, y, z, theta, phi, psi, f1..fn`` (SI units, radians), floats in
Python's shortest round-trip form (read back in ASCII decimal or scientific notation only, as
case files are); steps are numbered 0, 1, ... and times increase. A file may name its robot in
two last columns ``robot, robot_hash`` (the same in every row), as case files name theirs
(:mod:`benchmarks.casefile`): ``cdpr-bench trajectory`` writes them, ``track`` then needs no
``--robot`` and refuses a ``--robot`` of another content hash. A file without them is read for
the robot given, the paper robot by default.

Tracking solves every step warm-started from the previous step's answer (step 0 from the true
pose of step 0 when the file has it, else from the method's deterministic start), as a control
loop would. Only the method's own work is timed: for ``newton`` one call of the compiled
:meth:`methods.newton.NewtonSolver.descend`, for any other local method its
:meth:`~methods.local.LocalMethod.solve_from` on the step's problem (built before the clock
starts), timed by the step's own :class:`~methods.base.Progress`. A step *jumps* when the
previous answer was on the true path (position and orientation errors within the success
tolerances of :mod:`problem.scoring`) and this one solves the equations (Delta below the
method's tolerance) but lies off it: it moved to another equilibrium branch. Without a true
path in the file, errors and jumps are unknown (None).

In a suite, a case that starts a trajectory (:class:`benchmarks.casefile.TrackingCase`) makes one
run track the whole of it (:func:`tracking_row`); the harness times, isolates and records it like
any other run.
"""

from __future__ import annotations

import csv
import io
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path as FilePath

import numpy as np

from benchmarks.atomic import write_atomic
from benchmarks.casefile import (
    POSE_COLUMNS,
    ROBOT_COLUMN,
    ROBOT_HASH_COLUMN,
    check_robot,
    named_robot,
    parse_number,
    robot_digest,
    robot_reference,
    truth_problem,
)
from benchmarks.records import STEP_BUDGET_S, RunSpec, base_row, nominal_errors
from methods.base import CONVERGED, FAILED, TIME_LIMIT, Budget, Method, MethodError, Progress
from methods.local import LocalMethod, deterministic_start
from methods.newton import Newton, NewtonSolver
from problem import model, scoring
from problem.dk import DKProblem, validate_lengths
from problem.errors import CdprError
from problem.keys import check_keys
from problem.robot import Robot, load_robot
from problem.tracking import Path, TrajectoryError

#: a tracked step that takes longer than this is stopped (s); a control loop's budget is far below
STEP_TIME_LIMIT = 1.0
#: keys of ``cdpr-bench track --json`` (the public contract)
SUMMARY_KEYS = ("steps", "median_step_s", "p99_step_s", "within_budget", "max_position_error",
                "max_orientation_error", "jumps")
#: columns of the per-step file ``cdpr-bench track --out``
STEP_COLUMNS = ("step", "t", "wall_time", "position_error", "orientation_error", "delta", "jump")
#: the last columns of a trajectory file that names its robot, as a case file names the robot of its cases
ROBOT_COLUMNS = (ROBOT_COLUMN, ROBOT_HASH_COLUMN)
#: what a step that does not fit the default robot suggests when the file names no robot
NO_ROBOT_HINT = "give its robot with --robot (a bundled name or a robot TOML file)"


def trajectory_columns(n_cables: int, with_truth: bool = True) -> list[str]:
    """The header of a trajectory file for ``n_cables`` cables (without the robot columns)."""
    lengths = [f"l{i}" for i in range(1, n_cables + 1)]
    truth = [*POSE_COLUMNS, *(f"f{i}" for i in range(1, n_cables + 1))] if with_truth else []
    return ["step", "t", *lengths, *truth]


def write_trajectory(
    path: Path, out: str | FilePath, robot: Robot | None = None, robot_source: str | FilePath | None = None
) -> FilePath:
    """Write ``path`` (with its truth, if any) as a trajectory file.

    Parameters
    ----------
    path
        The trajectory.
    out
        The CSV file; its folder is created if missing, and it is replaced in one step.
    robot
        Given, every row names it in the last columns ``robot`` and ``robot_hash``, as a case
        file does (:func:`benchmarks.casefile.robot_reference`), so that reading the file needs
        no ``--robot``.
    robot_source
        Where ``robot`` was loaded from (bundled name or TOML path; None: the paper robot).

    Returns
    -------
    pathlib.Path
        ``out``.

    Raises
    ------
    OutputError
        The file cannot be written (a folder, a path below a file, a device, no permission).
    """
    named = [robot_reference(robot_source, out), robot_digest(robot)] if robot is not None else []
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([*trajectory_columns(path.lengths.shape[1], path.truth is not None), *ROBOT_COLUMNS[: len(named)]])
    for k, (t, lengths) in enumerate(zip(path.t, path.lengths, strict=True)):
        truth = [] if path.truth is None else list(map(repr, map(float, path.truth[k])))
        writer.writerow([k, repr(float(t)), *map(repr, map(float, lengths)), *truth, *named])
    return write_atomic(out, buffer.getvalue(), make_folder=True)


def _read_rows(source: FilePath, where: str) -> tuple[list[str], list[list[str]]]:
    """The header (names stripped) and the data rows of a trajectory file, at least one."""
    try:
        with source.open(newline="", encoding="utf-8") as handle:
            rows = [row for row in csv.reader(handle) if row]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise TrajectoryError(f"{where} cannot be read: {exc}") from None
    if len(rows) < 2:
        raise TrajectoryError(f"{where} has no steps")
    return [h.strip() for h in rows[0]], rows[1:]


def _file_robot(source: FilePath, header: list[str], rows: list[list[str]], given: Robot | None,
                where: str) -> Robot | None:
    """The robot the file's ``robot`` column names (the same in every row), checked against its
    recorded hash and against the ``given`` robot; None when the file names none."""
    if header[-2:] != list(ROBOT_COLUMNS):
        return None
    cell, cell_hash = (text.strip() for text in rows[0][-2:])
    for number, row in enumerate(rows, start=1):
        if [text.strip() for text in row[-2:]] != [cell, cell_hash]:
            raise TrajectoryError(f"{where} row {number}: another robot than row 1's; a trajectory is of one robot")
    robot, digest = named_robot(source, cell, {}, where, TrajectoryError)
    check_robot(robot, digest, cell_hash, given, where, TrajectoryError, subject="the trajectory")
    return robot


def _check_header(header: list[str], robot: Robot, where: str, hint: str) -> bool:
    """Whether a trajectory header (robot columns removed) for ``robot`` has the true path."""
    n = robot.n_cables
    found = sum(1 for h in header if h[:1] == "l" and h[1:].isdigit())
    if found != n:
        raise TrajectoryError(f"{where} has {found} length columns but robot '{robot.name}' has {n} cables{hint}")
    check_keys(dict.fromkeys(header), [*trajectory_columns(n), *ROBOT_COLUMNS], where, TrajectoryError)
    with_truth = header == trajectory_columns(n)
    if not with_truth and header != trajectory_columns(n, with_truth=False):
        raise TrajectoryError(
            f"{where}: header must be '{','.join(trajectory_columns(n, False))}', "
            "optionally followed by the true pose and tensions, then 'robot,robot_hash'"
        )
    return with_truth


def _values(header: list[str], rows: list[list[str]], where: str) -> np.ndarray:
    """The numbers of a trajectory's rows (columns of ``header``; the robot columns are not in it)."""
    values = np.empty((len(rows), len(header)))
    for number, row in enumerate(rows, start=1):
        for col, name in enumerate(header):
            values[number - 1, col] = parse_number(row[col], f"{where} row {number}, column '{name}'", TrajectoryError)
    if not np.array_equal(values[:, 0], np.arange(len(values))):
        raise TrajectoryError(f"{where}: column 'step' must count 0, 1, 2, ...")
    if np.any(np.diff(values[:, 1]) <= 0):
        raise TrajectoryError(f"{where}: column 't' must increase from step to step")
    return values


def _fitted_path(values: np.ndarray, robot: Robot, with_truth: bool, where: str, hint: str) -> Path:
    """The trajectory of ``values``, every step's lengths valid for ``robot`` and its truth an equilibrium of them."""
    n = robot.n_cables
    lengths, truth = values[:, 2 : 2 + n], values[:, 2 + n :] if with_truth else None
    for number, row_lengths in enumerate(lengths, start=1):
        try:
            validate_lengths(robot, row_lengths)
        except CdprError as exc:
            raise TrajectoryError(f"{where} row {number}: {exc}{hint}") from None
        problem = truth_problem(robot, row_lengths, truth[number - 1]) if truth is not None else None
        if problem:
            raise TrajectoryError(f"{where} row {number}, robot '{robot.name}': {problem}{hint}")
    return Path(values[:, 1], lengths, truth)


def load_trajectory(source: str | FilePath, robot: Robot | None = None) -> tuple[Robot, Path]:
    """Read and validate a trajectory file, with the robot it is for (``cdpr-bench track``).

    Parameters
    ----------
    source
        The trajectory file.
    robot
        The robot the user asked for (``--robot``), or None. A file that names its robot (columns
        ``robot``, ``robot_hash``) is of that robot: a given robot with another content hash is
        refused, naming both, as is a named robot that changed since the file was written. A file
        that names none is read for the given robot (None: the paper robot), and a step that does
        not fit it says the file names no robot and suggests ``--robot``.

    Returns
    -------
    tuple of Robot and Path
        The trajectory's robot and its steps.

    Raises
    ------
    TrajectoryError
        Naming the file, row and column of the first problem. A true path must solve the
        equations of the robot at every step, as a case file's truth must
        (:func:`benchmarks.casefile.truth_problem`): a trajectory of another robot with as many
        cables is refused.
    """
    source = FilePath(source)
    where = f"trajectory file '{source}'"
    header, rows = _read_rows(source, where)
    for number, row in enumerate(rows, start=1):
        if len(row) != len(header):
            raise TrajectoryError(f"{where} row {number}: {len(row)} fields, header has {len(header)}")
    named = _file_robot(source, header, rows, robot, where)
    if named is not None:
        header, robot, hint = header[:-2], named, ""
    elif robot is None:
        robot = load_robot(None)
        hint = f"; the file names no robot, so it was read for robot '{robot.name}': {NO_ROBOT_HINT}"
    else:
        hint = ""
    with_truth = _check_header(header, robot, where, hint)
    return robot, _fitted_path(_values(header, rows, where), robot, with_truth, where, hint)


def read_trajectory(source: str | FilePath, robot: Robot) -> Path:
    """Read and validate a trajectory file of ``robot`` (:func:`load_trajectory`; a file that names
    another robot is refused)."""
    return load_trajectory(source, robot)[1]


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


def _worst(errors: list[float]) -> float:
    """The largest error; a step without an answer (NaN) counts as infinitely far."""
    return float(np.max(np.nan_to_num(np.asarray(errors, dtype=float), nan=math.inf)))


def summary(records: list[StepRecord], budget_s: float) -> dict[str, object]:
    """The JSON object of ``cdpr-bench track`` (keys SUMMARY_KEYS): ``within_budget`` is the
    fraction of steps whose wall time is at most ``budget_s``; errors and jumps are None when
    the trajectory has no truth."""
    times = [r.wall_time for r in records]
    known = bool(records) and all(r.position_error is not None for r in records)
    return {
        "steps": len(records),
        "median_step_s": _percentile(times, 50),
        "p99_step_s": _percentile(times, 99),
        "within_budget": float(np.mean(np.array(times) <= budget_s)) if times else math.nan,
        "max_position_error": _worst([r.position_error for r in records]) if known else None,
        "max_orientation_error": _worst([r.orientation_error for r in records]) if known else None,
        "jumps": sum(bool(r.jump) for r in records) if known else None,
    }


Stepper = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, float]]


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
    """The function that solves one tracked step, with the method's one-off setup for ``robot`` done.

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
    if isinstance(method, Newton):
        solver = NewtonSolver(robot, method.config["ftol"], method.config["iterations_per_start"])

        def newton_step(lengths: np.ndarray, previous: np.ndarray) -> tuple[np.ndarray, float]:
            start = time.perf_counter()
            found = solver.descend(previous, lengths)
            return found.z, time.perf_counter() - start

        return newton_step
    if not can_track(method):
        raise MethodError(
            f"method '{method.name}' is not a local method: tracking warm-starts from the previous answer"
        )
    model.casadi_model(robot)
    method.setup(robot)

    cap = method.max_iterations(Budget())

    def local_step(lengths: np.ndarray, previous: np.ndarray) -> tuple[np.ndarray, float]:
        problem = DKProblem(robot, lengths)
        progress = Progress(problem, cap, STEP_TIME_LIMIT)  # its clock, minus its paused bookkeeping
        outcome = method.solve_from(problem, previous, progress)
        seconds = progress.elapsed()
        z = outcome.z if outcome.z is not None else progress.best_z
        return (np.full(robot.n_unknowns, np.nan) if z is None else np.asarray(z, dtype=float)), seconds

    return local_step


def track(
    robot: Robot, path: Path, method: Method, step: Stepper | None = None, time_limit: float = math.inf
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
        z, seconds = step(lengths, previous)
        residual = model.residual_at(robot, z, lengths)
        delta = float(residual @ residual)
        position = orientation = jump = None
        if path.truth is not None:
            position = scoring.position_error(z, path.truth[k])
            orientation = scoring.orientation_error(z, path.truth[k])
            now_on = position <= scoring.POSITION_TOLERANCE and orientation <= scoring.ORIENTATION_TOLERANCE
            jump = k > 0 and on_branch and not now_on and delta < method.tol
            on_branch = now_on
        records.append(StepRecord(k, float(path.t[k]), seconds, position, orientation, delta, jump, z))
        previous = z
    return records


def write_steps(records: list[StepRecord], out: str | FilePath) -> FilePath:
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

    The row holds the figures of :func:`summary` at :data:`~benchmarks.records.STEP_BUDGET_S`
    per step; ``position_error`` and ``orientation_error`` are the largest over the steps, ``delta``
    the largest Delta; the residuals, tension error, feasibility and stability are those of the
    answer last tracked against its true equilibrium. ``converged`` (status ``converged``): every
    step's Delta is below the method's tolerance (else status ``failed``); a run that reached its
    time limit before the last step has status ``time-limit`` and the steps it tracked.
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
    records = track(spec.robot, path, method, step, spec.time_limit)
    figures = summary(records, STEP_BUDGET_S)
    last, tracked = records[-1].z, len(records)
    scores = scoring.score(spec.robot, last, path.truth[tracked - 1], path.lengths[tracked - 1])
    unsolved = sum(not r.delta < method.tol for r in records)
    position, orientation = figures["max_position_error"], figures["max_orientation_error"]
    wall = float(sum(r.wall_time for r in records))
    whole = tracked == len(path.t)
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
    )
