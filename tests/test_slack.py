"""Slack-cable cases: checked against the equations directly, not against the energy solver."""

import csv

import numpy as np
import pytest

from benchmarks.cli import main
from benchmarks.formats.casefile import read_cases
from benchmarks.suites.loading import suites_folder
from problem import model, scoring
from problem.errors import PoseGenerationError
from problem.robot import load_robot
from problem.slack import generate_slack_cases, without_cable
from tests.regenerated import assert_same_row


def test_slack_truth_is_a_stable_equilibrium_with_one_cable_slack(any_robot):
    if any_robot.n_cables < 4:
        with pytest.raises(PoseGenerationError, match="at least 4"):
            generate_slack_cases(any_robot, 1, seed=0)
        return
    cases = generate_slack_cases(any_robot, any_robot.n_cables, seed=9)
    n = any_robot.n_cables
    for k, case in enumerate(cases):
        slack = k % n
        r = model.residuals(any_robot, case.truth, case.lengths)
        assert np.linalg.norm(r[n:]) < 1e-9, "wrench balance with f_slack = 0"
        assert np.max(np.abs(np.delete(r[:n], slack))) < 1e-12, "taut cables at their lengths"
        assert case.truth[6 + slack] == 0.0 and -r[slack] >= 0.05, "slack cable shorter than given"
        assert np.all(np.delete(case.truth[6:], slack) > 0)
        sub = without_cable(any_robot, slack)
        assert scoring.stability(sub, np.delete(case.truth, 6 + slack)).stable


def test_same_seed_same_cases_and_the_slack_cable_cycles(paper):
    a, b = generate_slack_cases(paper, 4, seed=4), generate_slack_cases(paper, 4, seed=4)
    assert [c.case_id for c in a] == [c.case_id for c in b]
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.lengths, y.lengths)
        np.testing.assert_array_equal(x.truth, y.truth)
    assert [int(np.flatnonzero(c.truth[6:] == 0)[0]) for c in a] == [0, 1, 2, 3]


def test_without_cable_keeps_the_other_cables_and_their_tension_bounds():
    hall = load_robot("hall6")
    sub = without_cable(hall, 2)
    np.testing.assert_array_equal(sub.anchors, np.delete(hall.anchors, 2, axis=0))
    assert sub.n_cables == 5 and sub.bounds.lower.shape == (11,)


def test_committed_slack_suite_is_what_its_command_regenerates(tmp_path, paper):
    out = tmp_path / "slack.csv"
    assert main(["poses", "--count", "12", "--seed", "2026", "--slack", "--out", str(out)]) == 0
    committed = suites_folder() / "slack.csv"
    made, shipped = (list(csv.DictReader(path.open())) for path in (out, committed))
    assert [row["case_id"] for row in made] == [row["case_id"] for row in shipped]
    for mine, theirs in zip(made, shipped, strict=True):
        assert_same_row(mine, theirs, mine["case_id"])
    assert len(read_cases(committed, paper)) == 12


@pytest.mark.parametrize(
    "count, seed, words", [(1, -1, "seed"), (10**40, 0, "count"), (-1, 0, "count"), (1, 1.5, "seed")],
    ids=["seed-1", "count-1e40", "count-1", "seed-1.5"],
)
def test_a_bad_count_or_seed_is_refused_by_name(count, seed, words, paper):
    with pytest.raises(PoseGenerationError, match=words):
        generate_slack_cases(paper, count, seed=seed)


def test_poses_slack_with_a_negative_seed_is_one_line_exit_2(capsys, tmp_path):
    argv = ["poses", "--count", "1", "--seed", "-1", "--robot", "paper", "--slack", "--out", str(tmp_path / "x.csv")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "seed" in err
