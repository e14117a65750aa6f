"""Scenarios of sagging robots (issue 23 item 3): edge and noisy cases, the ambiguity flag by the
sagging oracle, and one-line refusals of what a sagging robot has not (slack cases, the
ambiguous search). The truths are checked against the sagging model written out in
tests/test_sagging.py (``_model_error``), not against the generator's own residual."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from benchmarks.cli import main
from problem.errors import PoseGenerationError
from problem.poses import generate_poses
from problem.scenarios import generate_scenario, smallest_tension_share
from tests.test_sagging import _model_error
from tests.test_sagging_oracle import _paper_data, _paper_sagging, _toml_lines


def _attachment_tensions(robot, case) -> np.ndarray:
    n = robot.n_cables
    return np.hypot(case.truth[6:6 + n], case.truth[6 + n:] - robot.cable_weights * case.lengths)


def _check_truth(robot, case) -> None:
    n = robot.n_cables
    z = case.truth
    assert _model_error(robot, z[:6], z[6:6 + n], z[6 + n:], case.lengths) < 1e-8
    assert robot.bounds.contains(z)


def test_the_edge_scenario_judges_a_sagging_robot_by_its_attachment_tensions():
    """Edge cases are rare (minutes of generation), so the test checks the measure they are
    chosen by: the smallest tension at the attachment, written out here, over m g / n."""
    robot = _paper_sagging()
    (case,) = generate_poses(robot, 1, 3)
    share = np.min(_attachment_tensions(robot, case)) / (robot.weight / robot.n_cables)
    assert smallest_tension_share(robot, case.truth, case.lengths) == pytest.approx(share, rel=1e-12)
    assert share != pytest.approx(np.min(case.truth[6:]) / (robot.weight / robot.n_cables), rel=1e-3)


def test_noisy_cases_of_a_sagging_robot_are_equilibria_of_their_noisy_lengths():
    robot = _paper_sagging()
    (case,) = generate_scenario(robot, "noisy", 1, 3)
    _check_truth(robot, case)
    assert case.sigma == 1e-4
    assert 0 < np.max(np.abs(case.truth[:3] - case.nominal[:3])) < 0.1  # moved by the noise, not elsewhere


@pytest.mark.parametrize("scenario", ["slack", "ambiguous"])
def test_what_a_sagging_robot_has_not_is_refused_in_one_line(scenario, tmp_path, capsys):
    with pytest.raises(PoseGenerationError, match="sagging cables"):
        generate_scenario(_paper_sagging(), scenario, 1, 0)
    common = ["poses", "--robot", "irma4u-sagging", "--count", "1", "--seed", "0", "--out", str(tmp_path / "c.csv")]
    assert main([*common, "--scenario", scenario]) == 2
    message = capsys.readouterr().err.strip()
    assert "\n" not in message and "sagging cables" in message
    if scenario == "slack":
        assert main([*common, "--slack"]) == 2
        message = capsys.readouterr().err.strip()
        assert "\n" not in message and "never goes slack" in message


def test_mark_ambiguous_flags_a_sagging_robot_s_cases_by_its_oracle(tmp_path, capsys):
    path = tmp_path / "paper-sagging.toml"
    path.write_text("\n".join(_toml_lines(_paper_data(0.006))))
    out = tmp_path / "cases.csv"
    assert main(["poses", "--robot", str(path), "--count", "1", "--seed", "3", "--mark-ambiguous",
                 "--out", str(out)]) == 0
    capsys.readouterr()
    (row,) = list(csv.DictReader(out.open()))
    assert row["ambiguous"] in ("true", "false", "True", "False", "1", "0")
