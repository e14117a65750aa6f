"""The case CSV format shared by ``cdpr-bench poses`` and the suites.

Columns: ``case_id, l1..ln, x, y, z, theta, phi, psi, f1..fn`` (SI units, radians); extra
columns are allowed and ignored. Floats are written in Python's shortest round-trip form so a
file reproduces byte for byte and reads back to the same doubles. Reading validates everything
before any run starts: errors name the file, row and column.
"""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path

import numpy as np

from problem.dk import validate_lengths
from problem.errors import CdprError
from problem.poses import Case
from problem.robot import Robot

POSE_COLUMNS = ("x", "y", "z", "theta", "phi", "psi")
#: optional last column written when cases carry the ambiguity flag (``poses --mark-ambiguous``):
#: true / false, more than one stable feasible in-bounds equilibrium (problem.equilibria)
AMBIGUOUS_COLUMN = "ambiguous"


class CaseFileError(CdprError):
    """A case/suite CSV file is malformed (missing column, bad value, wrong cable count)."""


def case_columns(n_cables: int) -> list[str]:
    """The required header for a robot with ``n_cables`` cables."""
    return (
        ["case_id"]
        + [f"l{i}" for i in range(1, n_cables + 1)]
        + list(POSE_COLUMNS)
        + [f"f{i}" for i in range(1, n_cables + 1)]
    )


def write_cases(cases: list[Case], path: str | Path) -> Path:
    """Write ``cases`` (all of one robot) to ``path`` in the case CSV format."""
    path = Path(path)
    n = len(cases[0].lengths) if cases else 0
    if path.parent and not path.parent.exists():
        path.parent.mkdir(parents=True)
    flagged = any(case.ambiguous is not None for case in cases)
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow((case_columns(n) if cases else ["case_id"]) + ([AMBIGUOUS_COLUMN] if flagged else []))
        for case in cases:
            flag = [str(case.ambiguous).lower()] if flagged else []
            writer.writerow([case.case_id, *map(repr, map(float, case.lengths)), *map(repr, map(float, case.truth)), *flag])
    return path


def _parse_float(text: str, where: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise CaseFileError(f"{where}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise CaseFileError(f"{where}: {text!r} is not a finite number")
    return value


def read_cases(path: str | Path, robot: Robot) -> list[Case]:
    """Read and validate a case CSV for ``robot``; raise :class:`CaseFileError` naming the
    row (1 = first data row) and column of the first problem."""
    path = Path(path)
    if not path.is_file():
        raise CaseFileError(f"case file '{path}' does not exist")
    with path.open(newline="") as handle:
        rows = list(csv.reader(handle))
    if not rows:
        raise CaseFileError(f"case file '{path}' is empty")
    header = [h.strip() for h in rows[0]]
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
        values = {c: _parse_float(row[index[c]], f"case file '{path}' row {number}, column '{c}'") for c in required[1:]}
        lengths = np.array([values[f"l{i}"] for i in range(1, robot.n_cables + 1)])
        try:
            validate_lengths(robot, lengths)
        except CdprError as exc:
            raise CaseFileError(f"case file '{path}' row {number}: {exc}") from None
        truth = np.array([values[c] for c in required[1 + robot.n_cables :]])
        cases.append(Case(case_id, lengths, truth))
    if not cases:
        raise CaseFileError(f"case file '{path}' has no cases")
    return cases
