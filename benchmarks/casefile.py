"""The case CSV format shared by ``cdpr-bench poses`` and the suites.

Columns: ``case_id, l1..ln, x, y, z, theta, phi, psi, f1..fn`` (SI units, radians); extra
columns are allowed and ignored. Floats are written in Python's shortest round-trip form so a
file reproduces byte for byte and reads back to the same doubles. Reading validates everything
before any run starts: errors name the file, row and column. A file must be UTF-8 text, its
column names distinct, no field longer than the csv module's limit (128 KiB), and every row's
truth must solve the equations at its own lengths to ``TRUTH_TOLERANCE``: each cable's distance
at the true pose matches its length within 1e-6 m (a cable with zero true tension may be slack:
its distance at most its length plus 1e-6 m), and the force and moment balance holds within
1e-6 m g (N, N m). Files written by ``cdpr-bench poses`` meet this to rounding error.
"""

from __future__ import annotations

import csv
import io
import math
import re
from pathlib import Path

import numpy as np

from problem import model
from problem.dk import validate_lengths
from problem.errors import CdprError
from problem.poses import Case
from problem.robot import Robot

from .atomic import write_atomic

POSE_COLUMNS = ("x", "y", "z", "theta", "phi", "psi")
#: optional last column written when cases carry the ambiguity flag (``poses --mark-ambiguous``):
#: true / false, more than one stable feasible in-bounds equilibrium (problem.equilibria)
AMBIGUOUS_COLUMN = "ambiguous"
#: how far a row's truth may be from solving the equations at its lengths (m; times m g for the
#: balance, in N and N m)
TRUTH_TOLERANCE = 1e-6


class CaseFileError(CdprError):
    """A case/suite CSV file is malformed (missing column, bad value, wrong cable count)."""


def case_columns(n_cables: int) -> list[str]:
    """The required header for a robot with ``n_cables`` cables.

    Parameters
    ----------
    n_cables
        The robot's number of cables n.

    Returns
    -------
    list of str
        ``case_id, l1..ln, x, y, z, theta, phi, psi, f1..fn``.
    """
    return (
        ["case_id"]
        + [f"l{i}" for i in range(1, n_cables + 1)]
        + list(POSE_COLUMNS)
        + [f"f{i}" for i in range(1, n_cables + 1)]
    )


def write_cases(cases: list[Case], path: str | Path) -> Path:
    """Write ``cases`` (all of one robot) to ``path`` in the case CSV format.

    Parameters
    ----------
    cases
        Cases of one robot. A case type may offer ``extra_columns`` (name -> number, the same
        names for every case), written after the standard columns (and ``ambiguous``), in order.
    path
        The CSV file; its folder is created if missing. It is replaced in one step, so a
        failure leaves no partial file.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OutputError
        The file cannot be written (full disk, read-only, not a folder, not a regular file).
    """
    n = len(cases[0].lengths) if cases else 0
    flagged = any(case.ambiguous is not None for case in cases)
    extra = list(getattr(cases[0], "extra_columns", {})) if cases else []
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow((case_columns(n) if cases else ["case_id"]) + ([AMBIGUOUS_COLUMN] if flagged else []) + extra)
    for case in cases:
        flag = [str(case.ambiguous).lower()] if flagged else []
        values = getattr(case, "extra_columns", {})
        writer.writerow([
            case.case_id, *map(repr, map(float, case.lengths)), *map(repr, map(float, case.truth)), *flag,
            *(repr(float(values[name])) for name in extra),
        ])
    return write_atomic(path, buffer.getvalue(), make_folder=True)


def _parse_float(text: str, where: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise CaseFileError(f"{where}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise CaseFileError(f"{where}: {text!r} is not a finite number")
    return value


def _read_rows(path: Path) -> list[list[str]]:
    """The CSV records of a case file; a missing, unreadable, non-UTF-8 or malformed file is refused."""
    try:
        exists = path.is_file()
    except (OSError, ValueError):  # ValueError: a NUL byte in the path
        exists = False
    if not exists:
        raise CaseFileError(f"case file '{path}' does not exist")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise CaseFileError(f"case file '{path}' cannot be read: {exc.strerror or exc}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise CaseFileError(f"case file '{path}' line {line} is not UTF-8 text; is it a case file?") from None
    reader = csv.reader(text.splitlines(keepends=True))
    rows = []
    while True:
        first_line = reader.line_num + 1
        try:
            row = next(reader)
        except StopIteration:
            return rows
        except csv.Error as exc:
            raise CaseFileError(f"case file '{path}' line {first_line}: {exc}") from None
        rows.append(row)


def truth_problem(robot: Robot, lengths: np.ndarray, truth: np.ndarray) -> str | None:
    """Why ``truth`` is not a solution of the equations at ``lengths`` (see TRUTH_TOLERANCE), or None.

    Parameters
    ----------
    robot
        The robot of the case.
    lengths
        The case's cable lengths (n,).
    truth
        Its true unknowns z = [X, Y, Z, theta, phi, psi, f_1..f_n].

    Returns
    -------
    str or None
        A sentence naming the first violated equation, None when the truth solves them all.
    """
    n = robot.n_cables
    residual = model.residual_at(robot, truth, lengths)
    excess = residual[:n]  # distance at the true pose minus the given length
    slack = truth[6:] == 0.0
    wrong = ~(np.abs(excess) <= TRUTH_TOLERANCE) & ~(slack & (excess <= TRUTH_TOLERANCE))
    if wrong.any():
        i = int(np.flatnonzero(wrong)[0])
        return (
            f"the truth does not fit length l{i + 1}: the cable spans {lengths[i] + excess[i]:.9g} m at the true pose, "
            f"not {lengths[i]:.9g} m (tolerance {TRUTH_TOLERANCE:g} m)"
        )
    imbalance = float(np.linalg.norm(residual[n:]))
    if not imbalance <= TRUTH_TOLERANCE * robot.weight:
        return (
            f"the truth is not an equilibrium: its force and moment balance is off by {imbalance:.3g} "
            f"(tolerance {TRUTH_TOLERANCE:g} m g)"
        )
    return None


def read_cases(path: str | Path, robot: Robot) -> list[Case]:
    """Read and validate a case CSV for ``robot`` (see the module docstring for the rules).

    Parameters
    ----------
    path
        The case file.
    robot
        The robot its cases are for (its cable count fixes the columns).

    Returns
    -------
    list of Case
        Its cases in file order, at least one.

    Raises
    ------
    CaseFileError
        Naming the row (1 = first data row) or line and the column of the first problem.
    """
    path = Path(path)
    rows = _read_rows(path)
    if not rows:
        raise CaseFileError(f"case file '{path}' is empty")
    header = [h.strip() for h in rows[0]]
    repeated = sorted({h for h in header if header.count(h) > 1})
    if repeated:
        raise CaseFileError(f"case file '{path}' has column(s) {', '.join(map(repr, repeated))} more than once")
    n_lengths = sum(1 for h in header if re.fullmatch(r"l\d+", h))
    if n_lengths and n_lengths != robot.n_cables:
        raise CaseFileError(
            f"case file '{path}' has {n_lengths} length columns but robot '{robot.name}' has {robot.n_cables} cables"
        )
    required = case_columns(robot.n_cables)
    missing = [c for c in required if c not in header]
    if missing:
        raise CaseFileError(f"case file '{path}' lacks column(s) {', '.join(missing)}")
    index = {name: header.index(name) for name in required}
    cases, seen = [], set()
    for number, row in enumerate(rows[1:], start=1):
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != len(header):
            raise CaseFileError(f"case file '{path}' row {number}: {len(row)} fields, header has {len(header)}")
        case_id = row[index["case_id"]].strip()
        if not case_id:
            raise CaseFileError(f"case file '{path}' row {number}, column 'case_id': empty")
        if case_id in seen:
            raise CaseFileError(f"case file '{path}' row {number}, column 'case_id': duplicate id {case_id!r}")
        seen.add(case_id)
        where = f"case file '{path}' row {number}"
        values = {c: _parse_float(row[index[c]], f"{where}, column '{c}'") for c in required[1:]}
        lengths = np.array([values[f"l{i}"] for i in range(1, robot.n_cables + 1)])
        try:
            validate_lengths(robot, lengths)
        except CdprError as exc:
            raise CaseFileError(f"case file '{path}' row {number}: {exc}") from None
        truth = np.array([values[c] for c in required[1 + robot.n_cables :]])
        problem = truth_problem(robot, lengths, truth)
        if problem:
            raise CaseFileError(f"case file '{path}' row {number} (case {case_id!r}): {problem}")
        cases.append(Case(case_id, lengths, truth))
    if not cases:
        raise CaseFileError(f"case file '{path}' has no cases")
    return cases
