"""The bundled ``sensors`` suite: which sensors, and which method, for a pulley robot (issue 24 item 4).

``benchmarks/suites/sensors.csv`` holds, for each robot of :data:`ROBOTS` (the prototypes IRMA4U and
GRAB with their swivel pulleys, and ``pallet4-pulleys``, pallet4 over pulleys), :data:`CASES`
random equilibria from :data:`SENSORS_SEED` (``cdpr-bench poses``' cases), each read by every
sensor set of :data:`SENSOR_SETS` with the noise of ``sensors-noise.toml`` (IRMA-LAB's
assumptions) as ``cdpr-bench poses --sensors SET --noise sensors-noise.toml --seed SENSORS_SEED``
reads it: case k's noise from SeedSequence([SENSORS_SEED, 24, k]), so the sets of one pose share
its length noise. A case's id is its pose's, then its set's label
(``irma4u-s2026-0000-lengths+swivel``).

Then comes pallet4's ambiguous case :data:`AMBIGUOUS_START`: lengths at which the pallet rests
taut or tilted with one cable slack, both stable and feasible (the oracle checks it when the
suite is written), read by the sets without swivel angles (pallet4 has no pulleys), so the
report shows which sensors make the methods reach the generating pose. The sensor models assume
taut cables, and the cases ``cdpr-bench poses --robot pallet4 --scenario ambiguous`` writes take
the pose of lowest energy, which had a slack cable in each of 10 seeded candidates, so this one
pose (of a search with seed 7, rounded; tests/test_wls.py checks its two equilibria) stands for them.
pallet4-pulleys' own ambiguous lengths were sought through pallet4's: in all of 12 candidates the
pulley robot's energy minimum from pallet4's second pose was the generating pose's pulley twin,
so none are in the suite. Regenerate with::

    python3 -m benchmarks.suites.generate_sensors
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from benchmarks.formats.casefile import write_cases
from benchmarks.suites.generator_command import run_generator
from benchmarks.suites.loading import suites_folder
from problem import model
from problem.equilibria import all_equilibria
from problem.errors import PoseGenerationError
from problem.poses import Case, equilibrium_at
from problem.robot import Robot, load_robot
from problem.scenarios import generate_scenario
from problem.sensor_cases import SensorCase, sensor_cases
from problem.sensors import PULLEY_SENSORS, label, parse_sensors, read_noise

SUITE = "sensors"
#: the robots, in file order
ROBOTS = ("irma4u", "grab3", "pallet4-pulleys")
#: the sensor sets each pose is read by, in file order
SENSOR_SETS = tuple(parse_sensors(s) for s in (
    "lengths", "lengths,swivel", "lengths,inclinometer", "lengths,swivel,inclinometer,yaw",
    "lengths,swivel,inclinometer,yaw,loads",
))
#: random poses per robot, and the seed of the poses and of the noise
CASES, SENSORS_SEED = 3, 2026
#: the noise file beside the suite (IRMA-LAB's sensors; 2 N load cells, our assumption)
NOISE_FILE = "sensors-noise.toml"
#: pallet4's ambiguous case: the pose [X, theta, phi, psi] of AMBIGUOUS_START is held, the rest solved from the balance
AMBIGUOUS_ROBOT, AMBIGUOUS_ID = "pallet4", "pallet4-ambiguous-taut-0000"
AMBIGUOUS_START = (1.0564, 0.9605, 2.1864, 0.5, 0.7, -0.2134, 100.0, 400.0, 100.0, 500.0)
AMBIGUOUS_SOLVED = [3, 4, 6, 7, 8, 9]
#: the (robot, scenario) cells of the suite, in file order
CELLS = (*((name, "random") for name in ROBOTS), (AMBIGUOUS_ROBOT, "ambiguous"))


def sensor_sets(robot: Robot) -> list[tuple[str, ...]]:
    """The sets of SENSOR_SETS the robot can carry: without pulleys their swivel angles are left out
    (and a set that becomes another is read once)."""
    if robot.pulleys is not None:
        return list(SENSOR_SETS)
    return list(dict.fromkeys(tuple(s for s in sensor_set if s not in PULLEY_SENSORS) for sensor_set in SENSOR_SETS))


def _poses(robot: Robot, scenario: str) -> list[Case]:
    """A cell's poses: CASES random ones, or pallet4's ambiguous case (checked: two stable, feasible,
    in-bounds equilibria, the generating one taut)."""
    if scenario == "random":
        return generate_scenario(robot, scenario, CASES, SENSORS_SEED)
    truth = equilibrium_at(robot, np.array(AMBIGUOUS_START), AMBIGUOUS_SOLVED)
    lengths = model.given_lengths(robot, truth)
    check_ambiguous(robot, lengths, truth)
    return [Case(AMBIGUOUS_ID, lengths, truth)]


def check_ambiguous(robot: Robot, lengths: np.ndarray, truth: np.ndarray) -> None:
    """Refuse the ambiguous case unless its lengths have two or more stable, feasible, in-bounds
    equilibria (the oracle) and its truth is taut."""
    if len(all_equilibria(robot, lengths).physical) < 2 or min(truth[6:]) <= 0:
        raise PoseGenerationError(f"{AMBIGUOUS_ID} is no longer an ambiguous case with a taut truth")


def sensors_cases(
    cells: tuple[tuple[str, str], ...] = CELLS,
) -> tuple[list[SensorCase], list[Robot], list[str], list[str]]:
    """The cases of ``cells`` (default: the whole suite) with their robot, robot name and scenario,
    in file order (module docstring)."""
    cases, robots, names, scenarios = [], [], [], []
    for name, scenario in cells:
        robot = load_robot(name)
        poses = _poses(robot, scenario)
        for sensor_set in sensor_sets(robot):
            noise = read_noise(suites_folder() / NOISE_FILE, sensor_set)
            read = sensor_cases(robot, poses, sensor_set, noise, SENSORS_SEED)
            cases += [dataclasses.replace(case, case_id=f"{case.case_id}-{label(sensor_set)}", ambiguous=None)
                      for case in read]
            robots += [robot] * len(read)
            names += [name] * len(read)
            scenarios += [scenario] * len(read)
    return cases, robots, names, scenarios


def write_sensors_suite(folder: Path | None = None, cells: tuple[tuple[str, str], ...] = CELLS) -> Path:
    """Write ``sensors.csv`` of ``cells`` (default: the whole suite) into ``folder`` (default: the
    bundled suites' folder)."""
    cases, robots, names, scenarios = sensors_cases(cells)
    return write_cases(cases, (folder or suites_folder()) / f"{SUITE}.csv", robots, names, scenario=scenarios)


if __name__ == "__main__":
    run_generator("python3 -m benchmarks.suites.generate_sensors",
                  "Rewrite benchmarks/suites/sensors.csv from its seed (the committed suite).",
                  lambda: [write_sensors_suite()])
