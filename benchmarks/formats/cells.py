"""The cells case files and trajectory files share: numbers, and the robot a file names.

A number cell is ASCII decimal or scientific notation (:func:`parse_number`). A file names its
robot in a ``robot`` column (a bundled robot's name, or the path of a robot TOML file relative to
the file's folder) with the robot's content hash in ``robot_hash``
(:func:`problem.robot.robot_digest`): :func:`named_robot` loads it and :func:`check_robot` refuses
a robot that changed since the file was written. The case-file reader
(:mod:`benchmarks.formats.casefile`) and the trajectory-file reader
(:mod:`benchmarks.formats.trajectory_file`) both use them, so neither imports the other's helpers.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

from problem.errors import CdprError
from problem.robot import Robot, bundled_robot_names, load_robot, robot_digest

#: the pose columns of a case or trajectory file, in the order of the unknown vector z
POSE_COLUMNS = ("x", "y", "z", "theta", "phi", "psi")
#: optional columns naming a file's robot (bundled name or TOML path) and its content hash
ROBOT_COLUMN = "robot"
ROBOT_HASH_COLUMN = "robot_hash"
#: a number cell: ASCII decimal or scientific notation, or inf / nan (refused as not finite)
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|[+-]?(?:inf|infinity|nan)", re.IGNORECASE)


class CaseFileError(CdprError):
    """A case/suite CSV file is malformed (missing column, bad value, wrong cable count)."""


def robot_reference(source: str | Path | None, path: str | Path) -> str:
    """What a case file at ``path`` writes in its ``robot`` column for the robot loaded from ``source``.

    Parameters
    ----------
    source
        A bundled robot's name, a robot TOML path, or None (the paper robot).
    path
        The case file.

    Returns
    -------
    str
        The bundled name, or the TOML path relative to the case file's folder (absolute if on another drive).
    """
    text = "paper" if source is None else str(source)
    if text in bundled_robot_names():
        return text
    try:
        return Path(os.path.relpath(Path(text).resolve(), Path(path).resolve().parent)).as_posix()
    except ValueError:  # another drive (Windows)
        return str(Path(text).resolve())


def parse_number(text: str, where: str, error: type[CdprError] = CaseFileError) -> float:
    """A finite number cell of a case or trajectory file, in the notation the writers use.

    Only ASCII decimal or scientific notation is a number (``-1.5``, ``.5``, ``2e-3``; spaces
    around it allowed): Python's :func:`float` also takes ``1_0`` and digits of other scripts,
    which no writer emits and which are a typo or another tool's file far more often than a
    value. ``inf`` and ``nan`` are read only to be refused as not finite.

    Parameters
    ----------
    text
        The cell.
    where
        How the message names the cell (file, row and column).
    error
        The exception type raised (the reader's own).

    Returns
    -------
    float
        Its value.

    Raises
    ------
    error
        ``<where>: '1_0' is not a number``, or ``... is not a finite number``.
    """
    if not _NUMBER.fullmatch(text.strip()):
        raise error(f"{where}: {text!r} is not a number (ASCII decimal or scientific notation)")
    value = float(text)
    if not math.isfinite(value):
        raise error(f"{where}: {text!r} is not a finite number")
    return value


def robot_target(path: Path, source: str) -> str:
    """What :func:`~problem.robot.load_robot` is given for a ``robot`` cell of the file at ``path``:
    a bundled name as it is, a TOML path joined to the file's folder (an absolute one unchanged)."""
    return source if source in bundled_robot_names() else str(path.parent / source)


def named_robot(
    path: Path, source: str, known: dict[str, tuple[Robot, str]], where: str, error: type[CdprError] = CaseFileError
) -> tuple[Robot, str]:
    """The robot a ``robot`` cell of the file at ``path`` names, and its content hash.

    Parameters
    ----------
    path
        The case or trajectory file (a TOML path in the cell is relative to its folder).
    source
        The cell: a bundled robot's name or a TOML path.
    known
        Robots already loaded for this file, by cell; the robot is added.
    where
        How a message names the cell's row.
    error
        The exception type raised (the reader's own).

    Returns
    -------
    tuple of Robot and str
        The robot and :func:`robot_digest` of it.
    """
    if source not in known:
        if not source:
            raise error(f"{where}, column '{ROBOT_COLUMN}': empty")
        try:
            robot = load_robot(robot_target(path, source))
        except CdprError as exc:
            raise error(f"{where}, column '{ROBOT_COLUMN}': {exc}") from None
        known[source] = robot, robot_digest(robot)
    return known[source]


def check_robot(
    named: Robot, digest: str, cell_hash: str | None, given: Robot | None, where: str,
    error: type[CdprError] = CaseFileError, subject: str = "the case",
) -> None:
    """Refuse a file's robot that changed since the file was written, or differs from the one the reader is given.

    Parameters
    ----------
    named
        The robot the file's ``robot`` cell names, as loaded now, and ``digest`` its content hash.
    digest
        Its :func:`robot_digest`.
    cell_hash
        The ``robot_hash`` cell (the hash when the file was written), or None / "" when absent.
    given
        The robot the user asked for (``--robot``), or None.
    where
        How a message names the row.
    error
        The exception type raised (the reader's own).
    subject
        What the file holds, as the message names it ("the case", "the trajectory").

    Raises
    ------
    error
        Naming both robots (and their content hashes) of a mismatch.
    """
    if cell_hash and cell_hash != digest:
        raise error(
            f"{where}: robot '{named.name}' is not the robot {subject} was written for "
            f"(content hash {digest[:12]}, the file records {cell_hash[:12]})"
        )
    if given is not None and robot_digest(given) != digest:
        raise error(
            f"{where}: {subject} is for robot '{named.name}' (content hash {digest[:12]}), "
            f"not robot '{given.name}' (content hash {robot_digest(given)[:12]})"
        )
