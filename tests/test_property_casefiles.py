"""Property: mutations of a case file (cells, columns, rows, raw bytes) read as cases or are
refused with a CaseFileError; every accepted case has valid lengths and a truth that solves
them (so success is never judged against a wrong truth)."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmarks.formats.casefile import case_columns, read_cases, write_cases
from problem import model
from problem.dk import validate_lengths
from problem.poses import generate_poses, paper_case
from problem.robot import load_robot
from problem.slack import generate_slack_cases
from problem.truth import TRUTH_TOLERANCE
from tests.property_kit import bounded, examples, outcome

ROBOT = load_robot("paper")
FOLDER = Path(tempfile.mkdtemp(prefix="cdpr-property-cases-"))
ORIGINAL = write_cases(
    [paper_case(ROBOT), *generate_poses(ROBOT, 3, seed=11), *generate_slack_cases(ROBOT, 2, seed=11)],
    FOLDER / "original.csv",
).read_text()

cells = st.one_of(
    st.sampled_from(["", "nan", "inf", "-1", "0", "1e400", "1e-320", "paper", "x", "3.0", '"', "\x00", "1_0",
                     "\u0661.5"]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.floats(-1e-4, 1e-4).map(lambda d: f"shift:{d!r}"),
    st.text(max_size=8),
)


#: names a renamed column of the case file takes
NAMES = (*case_columns(4), "l5", "f5", "ambiguous", "")


@st.composite
def mutated_table(draw, original: str = ORIGINAL, names: tuple[str, ...] = NAMES, values=cells) -> str:
    """``original`` (a CSV text) with one to three mutations of its cells (drawn from ``values``),
    columns (dropped, repeated, renamed to one of ``names``, swapped) or rows."""
    rows = [line.split(",") for line in original.splitlines()]
    for _ in range(draw(st.integers(1, 3))):
        if not rows:
            break
        kind = draw(st.sampled_from(["cell", "cell", "drop column", "repeat column", "rename column",
                                     "swap columns", "drop row", "repeat row", "short row", "empty"]))
        r, c = draw(st.integers(0, len(rows) - 1)), draw(st.integers(0, max(len(rows[0]) - 1, 0)))
        if kind == "cell" and c < len(rows[r]):
            value = draw(values)
            if value.startswith("shift:"):
                try:
                    value = repr(float(rows[r][c]) + float(value[6:]))
                except ValueError:
                    value = "0"
            rows[r][c] = value
        elif kind == "drop column":
            rows = [row[:c] + row[c + 1 :] for row in rows]
        elif kind == "repeat column":
            rows = [row + row[c : c + 1] for row in rows]
        elif kind == "rename column" and rows[0]:
            rows[0][c] = draw(st.sampled_from(names))
        elif kind == "swap columns":
            d = draw(st.integers(0, max(len(rows[0]) - 1, 0)))
            for row in rows:
                if max(c, d) < len(row):
                    row[c], row[d] = row[d], row[c]
        elif kind == "drop row" and len(rows) > 1:
            rows.pop(draw(st.integers(1, len(rows) - 1)))
        elif kind == "repeat row":
            rows.append(list(rows[r]))
        elif kind == "short row":
            rows[r] = rows[r][:c]
        elif kind == "empty":
            rows = rows[:1] if draw(st.booleans()) else []
    return "".join(",".join(row) + "\n" for row in rows)


@st.composite
def mutated_bytes(draw, original: str = ORIGINAL) -> bytes:
    """``original`` encoded, with up to 30 bytes replaced by up to 20 others (or by a field too long for csv)."""
    data = original.encode()
    at = draw(st.integers(0, len(data)))
    end = draw(st.integers(at, min(len(data), at + 30)))
    insert = draw(st.binary(max_size=20) | st.sampled_from([b"\xff\xfe", b'"', b"\r", b"\x00", b"9" * (140 * 1024)]))
    return data[:at] + insert + data[end:]


def _check(data: bytes) -> None:
    path = FOLDER / "mutant.csv"
    path.write_bytes(data)
    with bounded(10):
        cases = outcome("case files", lambda: read_cases(path, ROBOT))
    if isinstance(cases, list):
        assert cases and len({case.case_id for case in cases}) == len(cases)
        for case in cases:
            validate_lengths(ROBOT, case.lengths)
            assert case.truth.shape == (ROBOT.n_unknowns,) and np.all(np.isfinite(case.truth))
            gap = model.inverse_kinematics(ROBOT, case.truth[:6]) - case.lengths
            taut = case.truth[6:] != 0
            assert np.all(np.abs(gap[taut]) <= TRUTH_TOLERANCE), "a truth that misses its lengths accepted"
            assert np.all(gap <= TRUTH_TOLERANCE), "a slack cable longer than its length accepted"
            wrench = model.residuals(ROBOT, case.truth, case.lengths)[ROBOT.n_cables :]
            assert np.linalg.norm(wrench) <= TRUTH_TOLERANCE * ROBOT.weight, "a truth out of balance accepted"


@settings(max_examples=examples(450))
@given(mutated_table())
def test_mutated_case_tables_read_or_are_refused_cleanly(text):
    _check(text.encode())


@settings(max_examples=examples(200))
@given(mutated_bytes())
def test_mutated_case_bytes_read_or_are_refused_cleanly(data):
    _check(data)
