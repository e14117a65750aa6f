"""The bundled tracking suite ``tracking``: a few trajectories, one run of a method tracking each.

``benchmarks/suites/tracking.csv`` is a case file (:mod:`benchmarks.formats.casefile`) whose rows each
start a trajectory: the row is the trajectory's step 0 (lengths and truth) and names its file,
``tracking/<case_id>.csv`` next to it, with the file's content hash. Each trajectory is a smooth
rest-to-rest move between two random cases of its robot (:func:`problem.trajectory.case_to_case`,
the poses blended), sampled at :data:`RATE` for :data:`SECONDS`: MOVES lists them. Each trajectory
file names its robot as the suite's rows do, so ``cdpr-bench track --trajectory`` reads one alone
without ``--robot``. Regenerate with::

    python3 -m benchmarks.suites.generate_tracking
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from benchmarks.formats.casefile import TrackingCase, write_cases
from benchmarks.formats.trajectory_file import write_trajectory
from benchmarks.suites.generator_command import run_generator
from benchmarks.suites.loading import SUITE_SEED, suites_folder
from problem.poses import generate_poses
from problem.robot import load_robot
from problem.trajectory import case_to_case

SUITE = "tracking"
#: (robot, index of the start case, index of the end case) among MOVE_CASES random cases of the robot
MOVES = (("paper", 0, 1), ("paper", 2, 3), ("gantry3", 0, 1))
MOVE_CASES = 4
#: steps per second and duration of each move: 301 steps
RATE = 250.0
SECONDS = 1.2


def regenerate_tracking_suite(folder: Path | None = None) -> Path:
    """Write the trajectories of MOVES and the suite file that lists them (random cases from SUITE_SEED).

    Parameters
    ----------
    folder
        Where ``tracking.csv`` and its ``tracking/`` folder go (default: the bundled suites' folder).

    Returns
    -------
    Path
        The suite file.
    """
    folder = folder or suites_folder()
    cases, robots = [], []
    for name, start, end in MOVES:
        robot = load_robot(name)
        pool = generate_poses(robot, MOVE_CASES, seed=SUITE_SEED)
        path = case_to_case(robot, pool[start], pool[end], RATE, SECONDS)
        case_id = f"{name}-track-s{SUITE_SEED}-{start}to{end}"
        source = f"{SUITE}/{case_id}.csv"
        written = write_trajectory(path, folder / source, robot, name)
        digest = hashlib.sha256(written.read_bytes()).hexdigest()
        cases.append(TrackingCase(case_id, path.lengths[0], path.truth[0], trajectory=path, source=source,
                                  digest=digest))
        robots.append(robot)
    return write_cases(cases, folder / f"{SUITE}.csv", robots, [name for name, _, _ in MOVES], scenario=SUITE)


if __name__ == "__main__":
    run_generator("python3 -m benchmarks.suites.generate_tracking",
                  "Rewrite benchmarks/suites/tracking.csv and its trajectories from their seeds (the committed suite).",
                  lambda: [regenerate_tracking_suite()])
