"""The bundled tracking suites ``tracking`` and ``tracking-sensors``: a few trajectories, one run of a
method tracking each.

``benchmarks/suites/tracking.csv`` is a case file (:mod:`benchmarks.formats.casefile`) whose rows each
start a trajectory: the row is the trajectory's step 0 (lengths and truth) and names its file,
``tracking/<case_id>.csv`` next to it, with the file's content hash. Each trajectory is a smooth
rest-to-rest move between two random cases of its robot (:func:`problem.trajectory.case_to_case`,
the poses blended), sampled at :data:`RATE` for :data:`SECONDS`: MOVES lists them. Each trajectory
file names its robot as the suite's rows do, so ``cdpr-bench track --trajectory`` reads one alone
without ``--robot``. ``tracking-sensors`` (:data:`SENSOR_MOVES`, short IRMA4U moves at :data:`SENSOR_RATE`)
has its rows name a sensor set, the sensors suite's noise file and a seed, so that every step is
read with seeded noise and tracked as an estimation problem (docs/sensors.md, "Tracking with
sensors"). Regenerate both with::

    python3 -m benchmarks.suites.generate_tracking
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from benchmarks.formats.casefile import SensorTrajectory, TrackingCase, write_cases
from benchmarks.formats.trajectory_file import write_trajectory
from benchmarks.suites.generator_command import run_generator
from benchmarks.suites.loading import SUITE_SEED, suites_folder
from problem.poses import generate_poses
from problem.robot import load_robot
from problem.sensors import parse_sensors, read_noise
from problem.trajectory import case_to_case

SUITE = "tracking"
#: (robot, index of the start case, index of the end case) among MOVE_CASES random cases of the robot
MOVES = (("paper", 0, 1), ("paper", 2, 3), ("gantry3", 0, 1))
MOVE_CASES = 4
#: steps per second and duration of each move: 301 steps
RATE = 250.0
SECONDS = 1.2
#: the suite with sensors: its moves (as MOVES), steps per second and duration (21 steps each)
SENSOR_SUITE = "tracking-sensors"
SENSOR_MOVES = (("irma4u", 0, 1), ("irma4u", 2, 3))
SENSOR_RATE = 50.0
SENSOR_SECONDS = 0.4
#: its sensor set and noise file (the sensors suite's, in the suites' folder); the noise seed is SUITE_SEED
SENSOR_SET = "lengths+swivel+inclinometer+yaw"
NOISE_FILE = "sensors-noise.toml"


def write_tracking_suite(
    folder: Path, suite: str, moves: tuple[tuple[str, int, int], ...], rate: float, seconds: float,
    sensor_set: str | None = None, noise_file: str = NOISE_FILE,
) -> Path:
    """Write the trajectories of ``moves`` and the suite file ``<suite>.csv`` that lists them.

    Parameters
    ----------
    folder
        Where the suite file and its ``<suite>/`` folder of trajectories go.
    suite
        The suite's name (and scenario).
    moves
        (robot, index of the start case, index of the end case) among MOVE_CASES random cases of
        the robot (from SUITE_SEED).
    rate, seconds
        Steps per second and duration of each move.
    sensor_set
        Given (``lengths+swivel``), every row tracks the readings of this set with the noise of
        ``noise_file`` (relative to ``folder``) seeded by SUITE_SEED.
    noise_file
        The noise file of the readings.

    Returns
    -------
    Path
        The suite file.
    """
    cases, robots = [], []
    for name, start, end in moves:
        robot = load_robot(name)
        pool = generate_poses(robot, MOVE_CASES, seed=SUITE_SEED)
        path = case_to_case(robot, pool[start], pool[end], rate, seconds)
        case_id = f"{name}-track-s{SUITE_SEED}-{start}to{end}"
        source = f"{suite}/{case_id}.csv"
        written = write_trajectory(path, folder / source, robot, name)
        digest = hashlib.sha256(written.read_bytes()).hexdigest()
        if sensor_set is not None:
            chosen = parse_sensors(sensor_set.split("+"))
            noise_digest = hashlib.sha256((folder / noise_file).read_bytes()).hexdigest()
            path = SensorTrajectory(path.t, path.lengths, path.truth, sensor_set=chosen,
                                    noise=read_noise(folder / noise_file, chosen), seed=SUITE_SEED,
                                    source=noise_file, digest=noise_digest)
        cases.append(TrackingCase(case_id, path.lengths[0], path.truth[0], trajectory=path, source=source,
                                  digest=digest))
        robots.append(robot)
    return write_cases(cases, folder / f"{suite}.csv", robots, [name for name, _, _ in moves], scenario=suite)


def regenerate_tracking_suite(folder: Path | None = None) -> Path:
    """Write the suite ``tracking`` (MOVES at RATE for SECONDS) in ``folder`` (default: the bundled suites')."""
    return write_tracking_suite(folder or suites_folder(), SUITE, MOVES, RATE, SECONDS)


def regenerate_tracking_sensors_suite(folder: Path | None = None) -> Path:
    """Write the suite ``tracking-sensors`` (SENSOR_MOVES read by SENSOR_SET) in ``folder`` (default: the
    bundled suites'), which must hold NOISE_FILE."""
    return write_tracking_suite(folder or suites_folder(), SENSOR_SUITE, SENSOR_MOVES, SENSOR_RATE, SENSOR_SECONDS,
                                SENSOR_SET)


if __name__ == "__main__":
    run_generator("python3 -m benchmarks.suites.generate_tracking",
                  "Rewrite benchmarks/suites/tracking.csv, tracking-sensors.csv and their trajectories from their "
                  "seeds (the committed suites).",
                  lambda: [regenerate_tracking_suite(), regenerate_tracking_sensors_suite()])
