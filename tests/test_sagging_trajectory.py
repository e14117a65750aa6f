"""Trajectories of sagging robots (issue 23 item 3): the verified equilibrium path of a move, its
file (attachment tensions f beside H and V, as case files have them) and tracking along it. The
truth is the sagging model written out in tests/test_sagging.py (``_model_error``)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from benchmarks.cli import main
from benchmarks.formats.trajectory_file import load_trajectory, write_trajectory
from problem.poses import generate_poses
from problem.robot import load_robot
from problem.trajectory import TrajectoryError, case_to_case
from tests.test_sagging import _model_error
from tests.test_sagging_oracle import _paper_data, _paper_sagging, _toml_lines


@pytest.fixture(scope="module")
def move():
    """A 0.2 s move at 100 Hz between two generated cases of the sagging paper robot."""
    robot = _paper_sagging()
    start, end = generate_poses(robot, 2, seed=11)
    return robot, start, end, case_to_case(robot, start, end, 100.0, 0.2)


def test_every_step_of_a_sagging_move_is_an_equilibrium_of_its_lengths(move):
    robot, start, end, path = move
    n = robot.n_cables
    assert path.truth.shape == (21, 6 + 2 * n)
    for lengths, z in zip(path.lengths, path.truth, strict=True):
        assert _model_error(robot, z[:6], z[6:6 + n], z[6 + n:], lengths) < 1e-8
    np.testing.assert_allclose(path.lengths[[0, -1]], [start.lengths, end.lengths], rtol=0, atol=1e-12)
    np.testing.assert_allclose(path.truth[-1][:6], end.truth[:6], atol=1e-6)


def _written(path, folder):
    """The move written as a trajectory file naming its robot, a TOML file beside it."""
    toml = folder / "paper-sagging.toml"
    toml.write_text("\n".join(_toml_lines(_paper_data(0.006))))
    return write_trajectory(path, folder / "move.csv", load_robot(str(toml)), str(toml))


def test_a_sagging_trajectory_file_round_trips_and_checks_its_tensions(move, tmp_path):
    _, _, _, path = move
    out = _written(path, tmp_path)
    robot, read = load_trajectory(out)
    np.testing.assert_allclose(read.truth, path.truth, rtol=0, atol=1e-12)
    rows = list(csv.reader(out.open()))
    assert rows[0][6:6 + 3 * 4 + 6] == ["x", "y", "z", "theta", "phi", "psi", *(f"{p}{i}" for p in "fhv"
                                                                                  for i in range(1, 5))]
    rows[3][rows[0].index("f2")] = repr(float(rows[3][rows[0].index("f2")]) + 1e-3)
    with (tmp_path / "bad.csv").open("w", newline="") as handle:
        csv.writer(handle, lineterminator="\n").writerows(rows)
    with pytest.raises(TrajectoryError, match="row 3, column 'f2'"):
        load_trajectory(tmp_path / "bad.csv")


def test_tracking_a_sagging_move_stays_on_its_path(move, tmp_path, capsys):
    out = _written(move[3], tmp_path)
    assert main(["track", "--trajectory", str(out), "--method", "newton", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["steps"] == 21 and summary["jumps"] == 0
    assert summary["max_position_error"] < 1e-8 and summary["max_orientation_error"] < 1e-8
