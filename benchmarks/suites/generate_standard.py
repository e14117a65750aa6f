"""The standard suite: several robots x the scenarios of :mod:`problem.scenarios`, in versions.

``benchmarks/suites/standard.csv`` (the third version, :data:`V3`) holds the paper's own case and
then, for every robot and scenario of its cells, :attr:`StandardVersion.cases_per_cell` cases from
STANDARD_SEED, exactly the rows that::

    cdpr-bench poses --robot ROBOT --scenario SCENARIO --count CASES_PER_CELL --seed STANDARD_SEED --out FILE

writes, in the order of the version's cells (an ambiguous cell without that command's ``ambiguous``
column: its ``scenario`` column already tells the harness to accept any of the case's stable,
feasible, in-bounds equilibria, and the column would have changed every earlier row). Cells a
robot cannot have are left out and named in :data:`SKIPPED`: 3 cables cannot hold a pose with
one slack cable; only pallet4, whose centre of gravity lies above its attachments, has ambiguous
lengths (a seeded search found none for the others, see :mod:`problem.scenarios`); and
pallet4's edge and slack cases often have a second stable equilibrium that the file could not
flag. The third version has 25 cases per cell, so that a method's success rate on a cell has a
95 % interval narrow enough to separate the leaders, and adds the real prototypes' cells
(IRMA4U and GRAB, with swivel pulleys, each with ideal and elastic cables, and with sagging
cables to point anchors: random, edge and noisy; GRAB has no edge cells). The slow evolutionary
methods run a seeded subsample of each cell (``cases_per_cell`` in ``budgets.toml``,
:func:`benchmarks.suites.loading.subsample`). The sagging cells come last, so the cells before
them are those of the file without them.
The second version (5 cases per cell, the five ideal robots and pallet4) stays as
``standard-v2.csv`` and the first (the paper case and 100 random poses of the paper robot) as
``standard-v1.csv``, since committed results refer to them. Both start policies of the local
methods come from the budgets, not from the cases. Rewrite the files of both versions with::

    python3 -m benchmarks.suites.generate_standard
"""

from __future__ import annotations

import dataclasses
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from benchmarks.formats.casefile import write_cases
from benchmarks.suites.generator_command import run_generator
from benchmarks.suites.loading import suites_folder
from problem.poses import Case, paper_case
from problem.robot import Robot, load_robot
from problem.scenarios import generate_scenario

#: the ideal-cable robots of the second version, in file order
IDEAL_ROBOTS = ("paper", "gantry3", "hall6", "camera4", "lift5", "pallet4")
#: the real prototypes' robots the third version adds (swivel pulleys with ideal and elastic cables,
#: then sagging cables to point anchors)
REAL_ROBOTS = ("irma4u", "irma4u-elastic", "grab3", "grab3-elastic", "irma4u-sagging", "grab3-sagging")
#: the scenarios of each robot, in file order
SCENARIOS = ("random", "edge", "ill-conditioned", "ambiguous", "slack", "noisy")
#: the scenarios of the real prototypes' cells
REAL_SCENARIOS = ("random", "edge", "noisy")
#: the seed of every cell (the seed of the first version's random poses)
STANDARD_SEED = 2026
#: why GRAB has no edge cells: its equilibria keep every tension well above zero
_NO_EDGE = "a seeded search found no equilibrium with a tension below 5 % of m g / n in 5,100 poses"
#: cells left out, and why
NO_AMBIGUITY = "no lengths with two stable, feasible, in-bounds equilibria were found (problem/scenarios.py)"
SKIPPED = {
    ("gantry3", "slack"): "3 cables cannot hold a pose with one cable slack",
    **{(robot, "ambiguous"): NO_AMBIGUITY for robot in ("paper", "gantry3", "hall6", "camera4", "lift5")},
    ("pallet4", "edge"): "2 of its 5 cases have a second stable equilibrium, which the file cannot flag",
    ("pallet4", "slack"): "2 of its 5 cases have a second stable equilibrium, which the file cannot flag",
    ("grab3", "edge"): _NO_EDGE,
    ("grab3-elastic", "edge"): _NO_EDGE,
    ("grab3-sagging", "edge"): "GRAB's search (above) found none, and its cables' weight, 0.06 N/m (0.18 N for 3 m), "
                               "is small beside the threshold of 1.3 N (5 % of m g / n); not searched on its own",
}
#: the (robot, scenario) cells of the ideal robots, in file order
IDEAL_CELLS = tuple(
    (robot, scenario) for robot in IDEAL_ROBOTS for scenario in SCENARIOS if (robot, scenario) not in SKIPPED
)


@dataclasses.dataclass(frozen=True)
class StandardVersion:
    """One version of the standard suite: its file, robots, cells and cases per cell."""

    file: str
    robots: tuple[str, ...]
    cells: tuple[tuple[str, str], ...]
    cases_per_cell: int


#: the second version: 5 cases per cell of the ideal robots (results/standard-v2 ran it)
V2 = StandardVersion("standard-v2.csv", IDEAL_ROBOTS, IDEAL_CELLS, 5)
#: the third version (``--suite standard``): 25 cases per cell, the real prototypes' cells of every cable model added
V3 = StandardVersion(
    "standard.csv",
    IDEAL_ROBOTS + REAL_ROBOTS,
    IDEAL_CELLS + tuple((robot, scenario) for robot in REAL_ROBOTS for scenario in REAL_SCENARIOS
                        if (robot, scenario) not in SKIPPED),
    25,
)
#: every version this module writes
VERSIONS = (V2, V3)


def standard_cases(version: StandardVersion = V3) -> tuple[list[Case], list[Robot], list[str], list[str]]:
    """Every case of one version of the suite with its robot, robot source and scenario.

    Parameters
    ----------
    version
        The version (default: the current one, ``standard.csv``).

    Returns
    -------
    tuple
        (cases, their robots, the robots' names as the file writes them, their scenarios), in
        file order: the paper case, then the version's cells.
    """
    robots = {name: load_robot(name) for name in version.robots}
    cases, owners, sources, scenarios = [paper_case(robots["paper"])], [robots["paper"]], ["paper"], ["paper"]
    # each cell is generated from its own seed alone, so the cells are independent jobs; the last
    # cells (the pulley robots' edge searches, minutes each) are submitted first
    with ProcessPoolExecutor(max_workers=max(1, min(len(os.sched_getaffinity(0)), 4))) as pool:
        futures = {cell: pool.submit(_cell, cell[0], cell[1], version.cases_per_cell) for cell in version.cells[::-1]}
    for name, scenario in version.cells:
        cell = futures[name, scenario].result()
        cases += cell
        owners += [robots[name]] * len(cell)
        sources += [name] * len(cell)
        scenarios += [scenario] * len(cell)
    return cases, owners, sources, scenarios


def _cell(robot: str, scenario: str, count: int) -> list[Case]:
    """One cell's cases, as ``cdpr-bench poses`` writes them (an ambiguous cell without its flag)."""
    return [dataclasses.replace(case, ambiguous=None) if scenario == "ambiguous" else case
            for case in generate_scenario(load_robot(robot), scenario, count, STANDARD_SEED)]


def write_standard_suite(version: StandardVersion = V3, folder: Path | None = None) -> Path:
    """Write one version of the suite into ``folder`` (default: ``benchmarks/suites/``).

    Parameters
    ----------
    version
        The version to write.
    folder
        Where to write its file.

    Returns
    -------
    Path
        The file written.
    """
    cases, owners, sources, scenarios = standard_cases(version)
    return write_cases(cases, (folder or suites_folder()) / version.file, owners, sources, scenario=scenarios)


if __name__ == "__main__":
    run_generator("python3 -m benchmarks.suites.generate_standard",
                  "Rewrite benchmarks/suites/standard.csv and standard-v2.csv from their seeds (the committed suites).",
                  lambda: [write_standard_suite(version) for version in VERSIONS])
