"""Random feasible poses: truths are equilibria, within limits, stable; seeds reproduce."""

import csv
import dataclasses
import io
import subprocess
import sys

import numpy as np
import pytest

from benchmarks.formats.casefile import read_cases, write_cases
from benchmarks.formats.cells import CaseFileError
from problem import model, scoring
from problem.errors import PoseGenerationError
from problem.poses import MAX_CASES, Case, check_tension_margin, generate_poses
from problem.slack import generate_slack_cases
from problem.truth import TRUTH_TOLERANCE
from tests.regenerated import assert_same_row


def test_every_generated_case_is_a_stable_feasible_equilibrium(any_robot):
    cases = generate_poses(any_robot, 15, seed=4)
    assert len({c.case_id for c in cases}) == 15
    span = any_robot.tension_max - any_robot.tension_min
    for case in cases:
        r = model.residuals(any_robot, case.truth, case.lengths)
        assert np.max(np.abs(r)) < 1e-10
        np.testing.assert_allclose(model.inverse_kinematics(any_robot, case.truth[:6]), case.lengths, atol=1e-14)
        f = case.truth[6:]
        assert np.all(f >= any_robot.tension_min + 0.01 * span) and np.all(f <= any_robot.tension_max - 0.01 * span)
        assert scoring.is_feasible(any_robot, case.truth)
        assert scoring.stability(any_robot, case.truth).stable
        box_lo, box_hi = any_robot.sampling_position_min, any_robot.sampling_position_max
        assert np.all(case.truth[:3] >= box_lo) and np.all(case.truth[:3] <= box_hi)


def _poses_csv(tmp_path, name: str, seed: int) -> bytes:
    """The CSV of ``cdpr-bench poses`` run as its own process, as a user runs it."""
    out = tmp_path / name
    subprocess.run(
        [sys.executable, "-m", "benchmarks.cli", "poses", "--count", "8", "--seed", str(seed), "--out", str(out)],
        check=True, capture_output=True,
    )
    return out.read_bytes()


def _poses_rows(tmp_path, name: str, seed: int) -> list[dict[str, str]]:
    """The rows of :func:`_poses_csv`'s file."""
    return list(csv.DictReader(io.StringIO(_poses_csv(tmp_path, name, seed).decode())))


def test_the_same_seed_gives_the_same_cases(tmp_path):
    """Two processes, one seed: the same cases, every number to the accuracy of the data (the
    last bit may differ, README, Reproducibility; seen once in a full test run at load 1), and
    another seed other cases."""
    first, second = (_poses_rows(tmp_path, name, 21) for name in ("a.csv", "b.csv"))
    assert [row["case_id"] for row in first] == [row["case_id"] for row in second]
    for mine, theirs in zip(first, second, strict=True):
        assert_same_row(mine, theirs, mine["case_id"])
    other = _poses_rows(tmp_path, "c.csv", 22)
    assert {row["case_id"] for row in other}.isdisjoint(row["case_id"] for row in first)
    assert all(row["l1"] != mine["l1"] for row, mine in zip(other, first, strict=True))


def test_csv_round_trip_is_exact(tmp_path, any_robot):
    cases = generate_poses(any_robot, 4, seed=3)
    back = read_cases(write_cases(cases, tmp_path / "p.csv"), any_robot)
    for a, b in zip(cases, back, strict=True):
        assert a.case_id == b.case_id
        assert np.array_equal(a.lengths, b.lengths) and np.array_equal(a.truth, b.truth)


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda lines: [lines[0].replace(",f3", ",fthree")] + lines[1:], "lacks column"),
        (lambda ls: [ls[0], ls[1].replace(ls[1].split(",")[2], "nan", 1), *ls[2:]], "row 1, column 'l2'"),
        (lambda lines: lines[:2] + [lines[2].replace(lines[2].split(",")[6], "abc", 1)], "row 2, column 'y'"),
        (lambda lines: lines + [lines[1]], "duplicate id"),
    ],
)
def test_malformed_case_files_name_row_and_column(tmp_path, paper, edit, message):
    path = write_cases(generate_poses(paper, 2, seed=3), tmp_path / "p.csv")
    lines = path.read_text().splitlines()
    path.write_text("\n".join(edit(lines)) + "\n")
    with pytest.raises(CaseFileError, match=message):
        read_cases(path, paper)


def test_wrong_cable_count_is_named(tmp_path, paper):
    from problem.robot import load_robot

    path = write_cases(generate_poses(load_robot("gantry3"), 2, seed=3), tmp_path / "g.csv")
    with pytest.raises(CaseFileError, match="3 length columns but robot 'paper' has 4 cables"):
        read_cases(path, paper)


@pytest.mark.parametrize("count, seed", [(-1, 0), (3, -2), (2.5, 0), (10**40, 0), (MAX_CASES + 1, 0), (1, 2**200 * -1)])
def test_bad_generator_arguments(paper, count, seed):
    with pytest.raises(PoseGenerationError):
        generate_poses(paper, count, seed)


@pytest.mark.parametrize("margin", [float("nan"), -0.1, 0.5, float("inf"), "0.1", True])
def test_bad_tension_margins_are_refused(paper, margin):
    with pytest.raises(PoseGenerationError, match="tension_margin"):
        check_tension_margin(margin)
    with pytest.raises(PoseGenerationError, match="tension_margin"):
        generate_poses(paper, 1, 0, tension_margin=margin)


def _paper_file(tmp_path, paper):
    return write_cases(generate_poses(paper, 2, seed=3), tmp_path / "p.csv")


@pytest.mark.parametrize(
    "content, message",
    [
        (b"case_id,l1\n\xff\xfe\x00\x01binary", "line 2 is not UTF-8 text"),
        (b"\x89PNG\r\n\x1a\n\x00\x00", "not UTF-8"),
        (b"case_id,l1\nx," + b"9" * (129 * 1024) + b"\n", "line 2: field larger than field limit"),
        (b'case_id,l1\nx,"' + b"9\n" * (100 * 1024) + b"\n", "line 2: field larger than field limit"),
    ],
    ids=["binary", "png", "long-field", "long-quoted-field"],
)
def test_binary_or_oversized_case_files_are_clean_errors(tmp_path, paper, content, message):
    path = tmp_path / "bad.csv"
    path.write_bytes(content)
    with pytest.raises(CaseFileError, match=message):
        read_cases(path, paper)


def test_a_duplicate_column_is_refused(tmp_path, paper):
    path = _paper_file(tmp_path, paper)
    lines = path.read_text().splitlines()
    path.write_text("\n".join([lines[0] + ",x"] + [line + ",1" for line in lines[1:]]) + "\n")
    with pytest.raises(CaseFileError, match="column\\(s\\) 'x' more than once"):
        read_cases(path, paper)


@pytest.mark.parametrize(
    "column, shift, message",
    [
        ("x", 1e-3, "row 2 .*does not fit length l1"),
        ("psi", 1e-4, "row 2 .*does not fit length"),
        ("f2", 1e-3, "row 2 .*not an equilibrium"),
        ("l3", 1e-5, "row 2 .*does not fit length l3"),
    ],
)
def test_a_truth_that_contradicts_its_lengths_is_refused_naming_the_row(tmp_path, paper, column, shift, message):
    """Success is judged against the truth: a truth that does not solve its own case is an error."""
    path = _paper_file(tmp_path, paper)
    lines = path.read_text().splitlines()
    header, row = lines[0].split(","), lines[2].split(",")
    k = header.index(column)
    row[k] = repr(float(row[k]) + shift)
    path.write_text("\n".join(lines[:2] + [",".join(row)]) + "\n")
    with pytest.raises(CaseFileError, match=message):
        read_cases(path, paper)


def test_a_truth_within_the_tolerance_is_accepted(tmp_path, paper):
    path = _paper_file(tmp_path, paper)
    lines = path.read_text().splitlines()
    row = lines[1].split(",")
    row[1] = repr(float(row[1]) + TRUTH_TOLERANCE / 10)
    path.write_text("\n".join([lines[0], ",".join(row)]) + "\n")
    assert len(read_cases(path, paper)) == 1


def test_slack_cases_read_back(tmp_path, paper):
    """A cable of zero true tension may be slack: longer than its distance at the true pose."""
    cases = generate_slack_cases(paper, 4, seed=5)
    assert len(read_cases(write_cases(cases, tmp_path / "s.csv"), paper)) == 4


def test_extra_columns_of_a_case_type_are_written_after_the_standard_ones(tmp_path, paper):
    @dataclasses.dataclass(frozen=True)
    class Tagged(Case):
        extra_columns: dict = dataclasses.field(default_factory=dict)

    cases = [Tagged(c.case_id, c.lengths, c.truth, extra_columns={"noise_sigma": 0.01 * k, "tag": 3.0})
             for k, c in enumerate(generate_poses(paper, 2, seed=3))]
    path = write_cases(cases, tmp_path / "extra.csv")
    lines = path.read_text().splitlines()
    assert lines[0].endswith(",f4,noise_sigma,tag") and lines[2].endswith(",0.01,3.0")
    back = read_cases(path, paper)
    assert [np.array_equal(a.truth, b.truth) for a, b in zip(cases, back, strict=True)] == [True, True]
