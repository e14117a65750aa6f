"""Property: mutations of a trajectory file that names its robot (cells, columns, rows, raw bytes)
read as a trajectory of a robot or are refused with a one-line CdprError; every accepted file is
one of steps counted 0, 1, ... at increasing times, of valid lengths for the robot it is read
for, whose truth solves them at every step, and that robot is the one the file names (with the
content hash it records) or, for a file naming none, the paper robot (so tracking is never
scored against a truth of another robot)."""

from __future__ import annotations

import csv
import io
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmarks.formats.trajectory_file import ROBOT_COLUMNS, load_trajectory, trajectory_columns, write_trajectory
from problem import model
from problem.dk import validate_lengths
from problem.poses import generate_poses
from problem.robot import load_robot, robot_digest
from problem.trajectory import case_to_case
from problem.truth import TRUTH_TOLERANCE
from tests.property_kit import bounded, examples, outcome
from tests.test_property_casefiles import cells, mutated_bytes, mutated_table

ROBOT = load_robot("paper")
#: another bundled robot of four cables, which a mutated robot cell may name (with its hash)
OTHER = load_robot("camera4")
FOLDER = Path(tempfile.mkdtemp(prefix="cdpr-property-trajectories-"))
ORIGINAL = write_trajectory(
    case_to_case(ROBOT, *generate_poses(ROBOT, 2, seed=11), rate=50, seconds=0.2), FOLDER / "original.csv",
    ROBOT, "paper",
).read_text()
NAMES = (*trajectory_columns(4), *ROBOT_COLUMNS, "l5", "robots", "")
VALUES = st.one_of(
    cells, st.sampled_from(["camera4", "gantry3", "paper", robot_digest(OTHER), robot_digest(ROBOT)[:12], "0.0_2"])
)


def _check(data: bytes) -> None:
    path = FOLDER / "mutant.csv"
    path.write_bytes(data)
    with bounded(10):
        read = outcome("trajectory files", lambda: load_trajectory(path))
    if isinstance(read, tuple):
        robot, trajectory = read
        rows = [row for row in csv.reader(io.StringIO(data.decode(), newline="")) if row]
        if [name.strip() for name in rows[0][-2:]] == list(ROBOT_COLUMNS):
            recorded = rows[1][-1].strip()
            assert robot_digest(robot) == recorded, "a robot other than the one the file records accepted"
        else:
            assert robot_digest(robot) == robot_digest(ROBOT), "a file naming no robot read for another robot"
        steps = len(trajectory.t)
        assert steps >= 1 and np.all(np.diff(trajectory.t) > 0) and trajectory.lengths.shape == (steps, robot.n_cables)
        for k in range(steps):
            validate_lengths(robot, trajectory.lengths[k])
        if trajectory.truth is not None:
            for lengths, truth in zip(trajectory.lengths, trajectory.truth, strict=True):
                gap = model.inverse_kinematics(robot, truth[:6]) - lengths
                taut = truth[6:] != 0
                assert np.all(np.abs(gap[taut]) <= TRUTH_TOLERANCE), "a truth that misses its lengths accepted"
                assert np.all(gap <= TRUTH_TOLERANCE), "a slack cable longer than its length accepted"
                wrench = model.residuals(robot, truth, lengths)[robot.n_cables :]
                assert np.linalg.norm(wrench) <= TRUTH_TOLERANCE * robot.weight, "a truth out of balance accepted"


@settings(max_examples=examples(150))
@given(mutated_table(ORIGINAL, NAMES, VALUES))
def test_mutated_trajectory_tables_read_or_are_refused_cleanly(text):
    _check(text.encode())


@settings(max_examples=examples(80))
@given(mutated_bytes(ORIGINAL))
def test_mutated_trajectory_bytes_read_or_are_refused_cleanly(data):
    _check(data)
