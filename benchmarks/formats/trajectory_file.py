"""Trajectory files (``cdpr-bench trajectory`` writes them, ``track`` and the tracking suite read them).

A trajectory file is a CSV with the columns ``step, t, l1..ln`` and, optionally, the true pose
and tensions per step ``x, y, z, theta, phi, psi, f1..fn`` (SI units, radians; a sagging robot's
add ``h1..hn, v1..vn``, its forces H and V, the ``f`` being its tensions at the attachment), floats in
Python's shortest round-trip form (read back in ASCII decimal or scientific notation only, as
case files are); steps are numbered 0, 1, ... and times increase. A file may name its robot in
two last columns ``robot, robot_hash`` (the same in every row), as case files name theirs
(:mod:`benchmarks.formats.cells`): ``cdpr-bench trajectory`` writes them, ``track`` then needs no
``--robot`` and refuses a ``--robot`` of another content hash. A file without them is read for
the robot given, the paper robot by default. Tracking a method along one is
:mod:`benchmarks.harness.tracking`.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from benchmarks.formats.atomic import write_atomic
from benchmarks.formats.cells import (
    POSE_COLUMNS,
    ROBOT_COLUMN,
    ROBOT_HASH_COLUMN,
    check_robot,
    named_robot,
    parse_number,
    robot_reference,
)
from problem import model
from problem.dk import validate_lengths
from problem.errors import CdprError
from problem.keys import check_keys
from problem.robot import Robot, load_robot, robot_digest
from problem.trajectory import Trajectory, TrajectoryError
from problem.truth import TRUTH_TOLERANCE, truth_mismatch

#: the last columns of a trajectory file that names its robot, as a case file names the robot of its cases
ROBOT_COLUMNS = (ROBOT_COLUMN, ROBOT_HASH_COLUMN)
#: what a step that does not fit the default robot suggests when the file names no robot
NO_ROBOT_HINT = "give its robot with --robot (a bundled name or a robot TOML file)"


def trajectory_columns(n_cables: int, with_truth: bool = True, sagging: bool = False) -> list[str]:
    """The header of a trajectory file for ``n_cables`` cables (without the robot columns); a
    sagging robot's truth adds ``h1..hn, v1..vn`` (H and V) after the attachment tensions ``f``,
    as its case files do."""
    cables = range(1, n_cables + 1)
    forces = [*(f"h{i}" for i in cables), *(f"v{i}" for i in cables)] if sagging else []
    truth = [*POSE_COLUMNS, *(f"f{i}" for i in cables), *forces] if with_truth else []
    return ["step", "t", *(f"l{i}" for i in cables), *truth]


def _written_truth(robot: Robot | None, truth: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """The truth cells of one step: z itself, or a sagging robot's [pose, f, H, V] (f at the attachment)."""
    if robot is None or not robot.cables.sagging:
        return truth
    return np.concatenate([truth[:6], model.attachment_tensions(robot, truth, lengths), truth[6:]])


def write_trajectory(
    path: Trajectory, out: str | Path, robot: Robot | None = None, robot_source: str | Path | None = None
) -> Path:
    """Write ``path`` (with its truth, if any) as a trajectory file.

    Parameters
    ----------
    path
        The trajectory.
    out
        The CSV file; its folder is created if missing, and it is replaced in one step.
    robot
        Given, every row names it in the last columns ``robot`` and ``robot_hash``, as a case
        file does (:func:`benchmarks.formats.cells.robot_reference`), so that reading the file needs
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
    sagging = robot is not None and robot.cables.sagging
    columns = trajectory_columns(path.lengths.shape[1], path.truth is not None, sagging)
    writer.writerow([*columns, *ROBOT_COLUMNS[: len(named)]])
    for k, (t, lengths) in enumerate(zip(path.t, path.lengths, strict=True)):
        truth = [] if path.truth is None else list(map(repr, map(float, _written_truth(robot, path.truth[k], lengths))))
        writer.writerow([k, repr(float(t)), *map(repr, map(float, lengths)), *truth, *named])
    return write_atomic(out, buffer.getvalue(), make_folder=True)


def _read_rows(source: Path, where: str) -> tuple[list[str], list[list[str]]]:
    """The header (names stripped) and the data rows of a trajectory file, at least one."""
    try:
        with source.open(newline="", encoding="utf-8") as handle:
            rows = [row for row in csv.reader(handle) if row]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise TrajectoryError(f"{where} cannot be read: {exc}") from None
    if len(rows) < 2:
        raise TrajectoryError(f"{where} has no steps")
    return [h.strip() for h in rows[0]], rows[1:]


def _file_robot(source: Path, header: list[str], rows: list[list[str]], given: Robot | None,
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
    sagging = robot.cables.sagging
    check_keys(dict.fromkeys(header), [*trajectory_columns(n, sagging=sagging), *ROBOT_COLUMNS], where, TrajectoryError)
    with_truth = header == trajectory_columns(n, sagging=sagging)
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


def _fitted_path(values: np.ndarray, robot: Robot, with_truth: bool, where: str, hint: str) -> Trajectory:
    """The trajectory of ``values``, every step's lengths valid for ``robot`` and its truth an equilibrium of them."""
    n = robot.n_cables
    lengths, truth = values[:, 2 : 2 + n], values[:, 2 + n :] if with_truth else None
    if truth is not None and robot.cables.sagging:
        truth = _sagging_truth(robot, lengths, truth, where)
    for number, row_lengths in enumerate(lengths, start=1):
        try:
            validate_lengths(robot, row_lengths)
        except CdprError as exc:
            raise TrajectoryError(f"{where} row {number}: {exc}{hint}") from None
        mismatch = truth_mismatch(robot, row_lengths, truth[number - 1]) if truth is not None else None
        if mismatch:
            raise TrajectoryError(f"{where} row {number}, robot '{robot.name}': {mismatch}{hint}")
    return Trajectory(values[:, 1], lengths, truth)


def _sagging_truth(robot: Robot, lengths: np.ndarray, written: np.ndarray, where: str) -> np.ndarray:
    """A sagging robot's steps [pose, H, V] from the cells [pose, f, H, V], each ``f`` checked
    against the attachment tension of H, V and the step's lengths (to TRUTH_TOLERANCE, relative
    to m g)."""
    n = robot.n_cables
    truth = np.delete(written, np.s_[6:6 + n], axis=1)
    gap = np.abs(written[:, 6:6 + n] - model.attachment_tensions(robot, truth, lengths))
    wrong = np.argwhere(~(gap <= TRUTH_TOLERANCE * max(1.0, robot.weight)))
    if len(wrong):
        row, cable = wrong[0]
        raise TrajectoryError(f"{where} row {row + 1}, column 'f{cable + 1}': not the attachment tension of its "
                              f"h{cable + 1}, v{cable + 1} and l{cable + 1} (off by {gap[row, cable]:.3g} N)")
    return truth


def load_trajectory(source: str | Path, robot: Robot | None = None) -> tuple[Robot, Trajectory]:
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
    tuple of Robot and Trajectory
        The trajectory's robot and its steps.

    Raises
    ------
    TrajectoryError
        Naming the file, row and column of the first problem. A true path must solve the
        equations of the robot at every step, as a case file's truth must
        (:func:`problem.truth.truth_mismatch`): a trajectory of another robot with as many
        cables is refused.
    """
    source = Path(source)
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


def read_trajectory(source: str | Path, robot: Robot) -> Trajectory:
    """Read and validate a trajectory file of ``robot`` (:func:`load_trajectory`; a file that names
    another robot is refused)."""
    return load_trajectory(source, robot)[1]
