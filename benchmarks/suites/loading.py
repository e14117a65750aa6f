"""Benchmark suites: which cases, and what budget each method gets on them.

The named suites are versioned files in ``benchmarks/suites/``: ``quick.csv`` (the paper case and
10 random poses), ``standard.csv`` (the paper case and, for every bundled robot, five cases of each
scenario: :mod:`benchmarks.suites.generate_standard`) and ``standard-v1.csv`` (the first standard suite: the
paper case and 100 random poses, the first 10 being quick's), in the case-file format of
:mod:`benchmarks.formats.casefile`; any other CSV put in that folder is a named suite too. Per-method
budgets live in ``benchmarks/suites/budgets.toml`` (a table per suite; suites without one, and any
file written by ``cdpr-bench poses`` given as ``--suite FILE.csv``, get the ``[file]`` budgets:
per-run caps sized like the quick suite's, so a GA's generation cap, not its 20000-generation
default or the time limit, decides a row). A suite
names the robot of each case (the ``robot`` column of :mod:`benchmarks.formats.casefile`; the named
suites do), and may mix robots; a ``--robot`` that differs from a case's robot is refused naming
both. A budgets file of one's own in the same schema (``--budgets FILE.toml``) replaces the
bundled one; in any budgets file a key that is not a suite, a budget key or a known method's name
is refused naming the nearest known one, as is a method's unknown parameter. A ``--methods``
list may name variants of a method, ``name[key=value,...]`` (:func:`with_method_variants`).
Regenerate quick and standard-v1 with::

    python3 -m benchmarks.suites

and standard with ``python3 -m benchmarks.suites.generate_standard``.
"""

from __future__ import annotations

import hashlib
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

from benchmarks.formats.casefile import SuiteCase, read_suite_cases, write_cases
from methods.core.base import Method
from methods.core.budget import check_iteration_cap, check_repeats, check_time_limit
from methods.core.registry import available_methods, checked_params
from problem.errors import CdprError
from problem.input_files import read_text
from problem.keys import check_keys
from problem.poses import Case, generate_poses, paper_case
from problem.robot import Robot, load_robot, robot_digest

#: generated suite -> number of random poses after the paper case
GENERATED_SUITES = {"quick": 10, "standard-v1": 100}
#: the seed of the random poses of the named suites
SUITE_SEED = 2026
BUDGETS_FILE = "budgets.toml"
FILE_SUITE_BUDGETS = "file"
_BUDGET_KEYS = ("repeats", "max_iterations", "time_limit", "params", "variants", "cases_per_cell", "subsample_seed")


class SuiteError(CdprError):
    """A suite name, suite file or budget file that cannot be used; the message names it."""


@dataclass(frozen=True)
class MethodBudget:
    """How one method runs on a suite: repeats (seeds), iteration cap, wall-time limit, parameters,
    and ``variants``: parameter sets the method runs with one after the other, each as an entry of
    its own (``name[key=value]``, :class:`benchmarks.harness.plan.MethodEntry`; an empty set is the
    plain entry ``name``, as :func:`with_method_variants` lists it); a variant applies to a
    method that has all its parameters, and a method that no variant fits runs once, plain.
    ``cases_per_cell``: the method runs only a seeded subsample of that many cases of each cell (a
    robot's cases of one scenario, :func:`subsample`, drawn with ``subsample_seed``), so a slow
    method costs a bounded share of a suite whose cells are large; None runs every case."""

    repeats: int = 1
    max_iterations: int | None = None
    time_limit: float = 60.0
    params: dict[str, Any] = field(default_factory=dict)
    variants: tuple[dict[str, Any], ...] = ()
    cases_per_cell: int | None = None
    subsample_seed: int = 0


@dataclass(frozen=True)
class Suite:
    """Cases with a content hash, and the per-method budgets to run them with.

    ``robot`` is the robot of the first case; ``case_robots`` and ``scenarios`` give each case's
    own (by case id), for suites that name them; a case not listed there is of ``robot``.
    """

    name: str
    robot: Robot
    cases: list[Case]
    digest: str
    budgets: dict[str, MethodBudget]
    default_budget: MethodBudget
    case_robots: dict[str, Robot] = field(default_factory=dict)
    scenarios: dict[str, str] = field(default_factory=dict)

    def budget_for(self, method: str) -> MethodBudget:
        return self.budgets.get(method, self.default_budget)

    def robot_of(self, case_id: str) -> Robot:
        """The robot of one case.

        Parameters
        ----------
        case_id
            A case of the suite.

        Returns
        -------
        Robot
            Its robot (``robot`` for a case ``case_robots`` does not list).
        """
        return self.case_robots.get(case_id, self.robot)

    def robots(self) -> dict[str, Robot]:
        """Every robot of the suite.

        Returns
        -------
        dict
            Name -> robot, in the order of their first case (names are unique within a suite file).
        """
        found: dict[str, Robot] = {}
        for case in self.cases:
            found.setdefault(self.robot_of(case.case_id).name, self.robot_of(case.case_id))
        return found

    def robot_hashes(self) -> dict[str, str]:
        """Each robot's content hash by name (:func:`problem.robot.robot_digest`), as meta.json records it."""
        return {name: robot_digest(robot) for name, robot in self.robots().items()}


def suites_folder() -> Path:
    return Path(str(resources.files(__package__)))


def named_suites() -> list[str]:
    """Names of the suite files shipped in ``benchmarks/suites/``."""
    return sorted(path.stem for path in suites_folder().glob("*.csv"))


def _budget(table: Any, where: str, default: MethodBudget) -> MethodBudget:
    if not isinstance(table, dict):
        raise SuiteError(f"{where} must be a table")
    check_keys(table, _BUDGET_KEYS, where, SuiteError)
    repeats = table.get("repeats", default.repeats)
    cap = table.get("max_iterations", default.max_iterations)
    limit = table.get("time_limit", default.time_limit)
    params = table.get("params", default.params)
    variants = table.get("variants", list(default.variants))
    per_cell = table.get("cases_per_cell", default.cases_per_cell)
    seed = table.get("subsample_seed", default.subsample_seed)
    check_repeats(repeats, f"{where}: 'repeats'", SuiteError)
    _check_count(per_cell, f"{where}: 'cases_per_cell'", minimum=1, optional=True)
    _check_count(seed, f"{where}: 'subsample_seed'", minimum=0)
    check_iteration_cap(cap, f"{where}: 'max_iterations'", SuiteError)
    check_time_limit(limit, f"{where}: 'time_limit'", SuiteError)
    if not isinstance(params, dict):
        raise SuiteError(f"{where}: 'params' must be a table")
    if not isinstance(variants, list) or not all(isinstance(v, dict) and v for v in variants):
        raise SuiteError(f"{where}: 'variants' must be a list of non-empty tables of parameters")
    return MethodBudget(repeats, cap, float(limit), dict(params), tuple(dict(v) for v in variants), per_cell, seed)


def _check_count(value: Any, where: str, minimum: int, optional: bool = False) -> None:
    """Refuse a budget count (cases per cell, a seed) that is not an integer of at least ``minimum``."""
    if optional and value is None:
        return
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise SuiteError(f"{where} must be an integer >= {minimum}, got {value!r}")


def _method_budget(table: Any, method: type[Method], where: str, default: MethodBudget) -> MethodBudget:
    """One method's budget, its ``params`` and ``variants`` checked against the method's parameters."""
    budget = _budget(table, where, default)
    for given in (table.get("params", {}), *table.get("variants", ())):
        try:
            checked_params(method, given, where)
        except CdprError as exc:
            raise SuiteError(str(exc)) from None
    return budget


def _section(table: Any, file: str, section: str) -> tuple[dict[str, MethodBudget], MethodBudget]:
    """(method -> budget, default budget) of the table ``section`` of the budgets file ``file``:
    its own budget keys, then a sub-table per method; any other key is refused, naming the
    nearest budget key or method."""
    where = f"{file} [{section}]"
    if not isinstance(table, dict):
        raise SuiteError(f"{where} must be a table")
    methods = available_methods()
    check_keys(table, [*_BUDGET_KEYS, *methods], where, SuiteError)
    default = _budget({k: v for k, v in table.items() if k in _BUDGET_KEYS}, where, MethodBudget())
    return {
        name: _method_budget(value, methods[name], f"{file} [{section}.{name}]", default)
        for name, value in table.items()
        if name not in _BUDGET_KEYS
    }, default


def load_budgets(section: str, path: Path | None = None) -> tuple[dict[str, MethodBudget], MethodBudget]:
    """(method -> budget, default budget) of one section of a budgets file.

    Parameters
    ----------
    section
        The suite's table (``[file]`` when the file has none).
    path
        The budgets file (default: the bundled ``budgets.toml``).

    Returns
    -------
    tuple
        The section's budget per method that has a table, and its default budget.

    Raises
    ------
    SuiteError
        The file is unreadable, larger than 1 MiB or not TOML; it has neither the section nor
        ``[file]``; or any of its tables holds an unknown key (the nearest known one named: a
        suite, a budget key, a method), a bad budget, or a method parameter the method does not
        have or cannot take. Every section is checked, not only the one used.
    """
    path = path or suites_folder() / BUDGETS_FILE
    where = f"budget file '{path}'"
    try:
        data = tomllib.loads(read_text(path, where, SuiteError))
    except (tomllib.TOMLDecodeError, RecursionError) as exc:
        raise SuiteError(f"{where}: not valid TOML ({exc})") from None
    check_keys(data, dict.fromkeys([*named_suites(), FILE_SUITE_BUDGETS, section]), where, SuiteError)
    sections = {name: _section(table, where, name) for name, table in data.items()}
    chosen = sections.get(section, sections.get(FILE_SUITE_BUDGETS))
    if chosen is None:
        raise SuiteError(f"{where} has no table [{section}] (nor [{FILE_SUITE_BUDGETS}])")
    return chosen


def cell_of(suite: Suite, case: Case) -> tuple[str, str]:
    """The cell of one case of ``suite``: (its robot's name, its scenario; ``-`` when the suite names none)."""
    return suite.robot_of(case.case_id).name, suite.scenarios.get(case.case_id, "-")


def subsample(suite: Suite, per_cell: int | None, seed: int) -> list[Case]:
    """A seeded subsample of ``per_cell`` cases of each cell of the suite, in suite order.

    A case's rank in its cell is the SHA-256 of ``"<seed>/<case_id>"``: the choice depends only on
    the seed and the case ids, not on a random generator's version or on the other cells, and the
    cases of a cell with at most ``per_cell`` cases are all kept.

    Parameters
    ----------
    suite
        The suite.
    per_cell
        Cases kept per cell (:func:`cell_of`); None keeps every case.
    seed
        The subsample's seed (a budget's ``subsample_seed``).

    Returns
    -------
    list of Case
        The kept cases, in the suite's order.
    """
    if per_cell is None:
        return list(suite.cases)
    cells: dict[tuple[str, str], list[Case]] = {}
    for case in suite.cases:
        cells.setdefault(cell_of(suite, case), []).append(case)
    kept = {
        case.case_id
        for members in cells.values()
        for case in sorted(members, key=lambda c: hashlib.sha256(f"{seed}/{c.case_id}".encode()).hexdigest())[:per_cell]
    }
    return [case for case in suite.cases if case.case_id in kept]


def with_method_variants(
    suite: Suite, chosen: Sequence[tuple[type[Method], dict[str, Any] | None]]
) -> tuple[Suite, list[str]]:
    """The suite with the variants a ``--methods`` list names, and the methods to run.

    A method listed only by its name runs as the suite's budgets say (its ``variants`` included).
    A method listed with variants (``newton[start=random,restarts=10]``) runs exactly the entries
    listed: each variant, and its plain entry where the plain name is listed too, each labelled
    as budgets variants are (``newton[restarts=10,start=random]``) on top of its budget's
    ``params``.

    Parameters
    ----------
    suite
        The loaded suite.
    chosen
        (method, variant or None for the plain name) pairs, from
        :func:`methods.core.registry.parse_method_list`.

    Returns
    -------
    tuple
        The suite (its budgets replaced for the methods given variants) and the method names, in
        the order of their first mention.
    """
    names = list(dict.fromkeys(cls.name for cls, _ in chosen))
    budgets = dict(suite.budgets)
    for name in names:
        variants = [variant for cls, variant in chosen if cls.name == name]
        if any(variant is not None for variant in variants):
            entries = tuple({} if variant is None else dict(variant) for variant in variants)
            budgets[name] = replace(suite.budget_for(name), variants=entries)
    return replace(suite, budgets=budgets), names


def load_suite(
    suite: str | Path = "quick", robot: Robot | str | None = None, budgets: str | Path | None = None
) -> Suite:
    """A named suite or a case file, fully validated before anything runs.

    Parameters
    ----------
    suite
        A named suite ("quick", "standard", ...) or a case file (path ending in .csv).
    robot
        The robot the user asked for (``--robot``: a Robot, bundled name or TOML path), or None.
        It is the robot of a file without a ``robot`` column (None: the paper robot); a suite
        whose cases name another robot is refused, naming both.
    budgets
        A budgets file in the schema of ``budgets.toml`` (``--budgets``), or None: the bundled one.

    Returns
    -------
    Suite
        Its cases, their robots and scenarios, and the budgets of its section of the budgets file.

    Raises
    ------
    CaseFileError, SuiteError
        Bad columns, NaN, a wrong cable count or a robot mismatch, with row and column.
    """
    robot = robot if isinstance(robot, Robot) or robot is None else load_robot(robot)
    text = str(suite)
    if text in named_suites():
        path, name, section = suites_folder() / f"{text}.csv", text, text
    elif text.endswith(".csv"):
        path, name, section = Path(text), Path(text).stem, FILE_SUITE_BUDGETS
        if not path.is_file():
            raise SuiteError(f"suite file '{path}' does not exist")
    else:
        raise SuiteError(f"unknown suite '{text}': use {', '.join(named_suites())} or a .csv case file")
    entries: list[SuiteCase] = read_suite_cases(path, robot)
    cases = [entry.case for entry in entries]
    if not cases:
        raise SuiteError(f"suite '{text}' has no cases")
    ids = [case.case_id for case in cases]
    repeated = sorted({i for i in ids if ids.count(i) > 1})
    if repeated:
        raise SuiteError(f"suite '{text}' repeats case_id {', '.join(repeated)}")
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    by_method, default = load_budgets(section, None if budgets is None else Path(budgets))
    case_robots = {entry.case.case_id: entry.robot for entry in entries}
    scenarios = {entry.case.case_id: entry.scenario for entry in entries if entry.scenario}
    return Suite(name, entries[0].robot, cases, digest, by_method, default, case_robots, scenarios)


def regenerate_named_suites(folder: Path | None = None) -> list[Path]:
    """Rewrite the GENERATED_SUITES (quick.csv, standard-v1.csv) for the paper robot from SUITE_SEED."""
    folder = folder or suites_folder()
    robot = load_robot("paper")
    written = []
    for name, count in GENERATED_SUITES.items():
        path = folder / f"{name}.csv"
        cases = [paper_case(robot), *generate_poses(robot, count, seed=SUITE_SEED)]
        write_cases(cases, path, robot, "paper", scenario=["paper"] + ["random"] * count)
        written.append(path)
    return written
