"""The standard suite, second version: several robots x the scenarios of :mod:`problem.scenarios`.

``benchmarks/suites/standard.csv`` holds the paper's own case and then, for every bundled robot
and every scenario, CASES_PER_CELL cases from STANDARD_SEED, exactly the rows that::

    cdpr-bench poses --robot ROBOT --scenario SCENARIO --count CASES_PER_CELL --seed STANDARD_SEED --out FILE

writes, in the order of :data:`CELLS` (an ambiguous cell without that command's ``ambiguous``
column: its ``scenario`` column already tells the harness to accept any of the case's stable,
feasible, in-bounds equilibria, and the column would have changed every earlier row). Cells a
robot cannot have are left out and named in :data:`SKIPPED`: 3 cables cannot hold a pose with
one slack cable; only pallet4, whose centre of gravity lies above its attachments, has ambiguous
lengths (a seeded search found none for the others, see :mod:`problem.scenarios`); and
pallet4's edge and slack cases often have a second stable equilibrium that the file could not
flag. pallet4 comes last, so the rows of the five robots before it stay as they were. Both
start policies of the local methods
come from the budgets (``benchmarks/suites/budgets.toml``, table ``[standard]``), not from the
cases. The first version (the paper case and 100 random poses of the paper robot) stays as
``standard-v1.csv``, since committed results refer to it. Rewrite the file with::

    python3 -m benchmarks.suites.generate_standard
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from benchmarks.formats.casefile import write_cases
from benchmarks.suites.generator_command import run_generator
from benchmarks.suites.loading import suites_folder
from problem.poses import Case, paper_case
from problem.robot import Robot, load_robot
from problem.scenarios import generate_scenario

#: the robots of the suite, in file order (every bundled robot)
ROBOTS = ("paper", "gantry3", "hall6", "camera4", "lift5", "pallet4")
#: the scenarios of each robot, in file order
SCENARIOS = ("random", "edge", "ill-conditioned", "ambiguous", "slack", "noisy")
#: cases per (robot, scenario) cell
CASES_PER_CELL = 5
#: the seed of every cell (the seed of the first version's random poses)
STANDARD_SEED = 2026
#: cells left out, and why
NO_AMBIGUITY = "no lengths with two stable, feasible, in-bounds equilibria were found (problem/scenarios.py)"
SKIPPED = {
    ("gantry3", "slack"): "3 cables cannot hold a pose with one cable slack",
    **{(robot, "ambiguous"): NO_AMBIGUITY for robot in ("paper", "gantry3", "hall6", "camera4", "lift5")},
    ("pallet4", "edge"): "2 of its 5 cases have a second stable equilibrium, which the file cannot flag",
    ("pallet4", "slack"): "2 of its 5 cases have a second stable equilibrium, which the file cannot flag",
}
#: the (robot, scenario) cells, in file order
CELLS = tuple((robot, scenario) for robot in ROBOTS for scenario in SCENARIOS if (robot, scenario) not in SKIPPED)


def standard_cases() -> tuple[list[Case], list[Robot], list[str], list[str]]:
    """Every case of the suite with its robot, robot source and scenario.

    Returns
    -------
    tuple
        (cases, their robots, the robots' names as the file writes them, their scenarios), in
        file order: the paper case, then the cells of :data:`CELLS`.
    """
    robots = {name: load_robot(name) for name in ROBOTS}
    cases, owners, sources, scenarios = [paper_case(robots["paper"])], [robots["paper"]], ["paper"], ["paper"]
    for name, scenario in CELLS:
        cell = [dataclasses.replace(case, ambiguous=None) if scenario == "ambiguous" else case
                for case in generate_scenario(robots[name], scenario, CASES_PER_CELL, STANDARD_SEED)]
        cases += cell
        owners += [robots[name]] * len(cell)
        sources += [name] * len(cell)
        scenarios += [scenario] * len(cell)
    return cases, owners, sources, scenarios


def write_standard_suite(path: Path | None = None) -> Path:
    """Write the suite (default: ``benchmarks/suites/standard.csv``).

    Parameters
    ----------
    path
        Where to write it.

    Returns
    -------
    Path
        The file written.
    """
    cases, owners, sources, scenarios = standard_cases()
    return write_cases(cases, path or suites_folder() / "standard.csv", owners, sources, scenario=scenarios)


if __name__ == "__main__":
    run_generator("python3 -m benchmarks.suites.generate_standard",
                  "Rewrite benchmarks/suites/standard.csv from its seeds (the committed suite).",
                  lambda: [write_standard_suite()])
