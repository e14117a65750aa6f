"""Running a suite: cases x methods x repeats, each run isolated, rows stored as they finish.

The Python API behind ``cdpr-bench run``, the same in a notebook::

    from benchmarks.harness.runner import run_suite
    from benchmarks.formats.storage import load_runs
    folder = run_suite("quick", methods=["scipy-lsq"], out="results/try")
    runs = load_runs(folder)            # one row per run (pandas DataFrame)

Every run's seed comes from (case, method, repeat) alone (:mod:`benchmarks.harness.seeds`), so a run
reproduces by itself; ``resume=True`` continues the folder's plan, skipping the runs already in
it: another suite, robot, method list or budget is refused, naming what differs, and
``add_methods=True`` (``--add-methods``) extends the folder with new methods explicitly. Rows
that the plan does not hold are moved to ``runs.dropped.csv``
(:meth:`benchmarks.formats.storage.RunStore.keep_planned`).

A parameter grid (a study of one method's parameters, :mod:`benchmarks.studies.parameter_studies`) is a list of
entries of the same method, each with its own ``variant`` of parameters: such an entry's runs
carry the label ``name[key=value,...]`` in the ``method`` column, so the parameters are part of
each run's key and every report table shows each setting apart. Plain entries keep the label
``name``, as in every results folder written before grids existed.

A case that starts a trajectory (a tracking suite, :class:`benchmarks.formats.casefile.TrackingCase`) is
one run that tracks every step of it; a suite with such cases runs the local methods (the ones
that can warm-start, :func:`benchmarks.harness.tracking.can_track`) by default and refuses a named
method that cannot track.
"""

from __future__ import annotations

import ast
import datetime as dt
import multiprocessing
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tqdm import tqdm

from benchmarks.formats.storage import META_JSON, ResultsError, RunStore, read_meta, write_meta
from benchmarks.harness.calibration import calibrate
from benchmarks.harness.environment import environment
from benchmarks.harness.executors import Executor
from benchmarks.harness.executors.local import LocalExecutor
from benchmarks.harness.labels import UNLABELLED, physical_poses, prepare_labels, with_equilibrium
from benchmarks.harness.plan import MethodEntry, method_entries, plan_runs, tracks
from benchmarks.harness.records import any_equilibrium_reached
from benchmarks.suites.loading import Suite, load_suite
from methods.core.base import Method
from problem.keys import missing_key_message

RESULTS_FOLDER = Path("results")
#: the scenario whose cases have several valid answers (``cdpr-bench poses --scenario ambiguous``)
AMBIGUOUS_SCENARIO = "ambiguous"


class BenchmarkInterrupted(KeyboardInterrupt):
    """Ctrl-C during a benchmark: the rows stored so far are kept and ``resume=True`` continues.

    Parameters
    ----------
    folder
        The results folder.
    stored
        Runs recorded in it, from every session.
    planned
        Runs of the whole benchmark.
    """

    def __init__(self, folder: Path, stored: int, planned: int):
        super().__init__(f"interrupted with {stored} of {planned} runs stored in {folder}")
        self.folder, self.stored, self.planned = folder, stored, planned

    def advice(self, argv: Sequence[str]) -> str:
        """One line for the user: what is stored, and the command line that continues.

        Parameters
        ----------
        argv
            The interrupted command line; its ``--out`` and ``--resume`` are replaced.

        Returns
        -------
        str
            ``interrupted with S of P runs stored in DIR; continue with: ... --out DIR --resume``.
        """
        kept, skip = [], False
        for arg in argv:
            if skip:
                skip = False
            elif arg == "--out":
                skip = True
            elif arg != "--resume" and not arg.startswith("--out="):
                kept.append(arg)
        return f"{self}; continue with: {shlex.join([*kept, '--out', str(self.folder), '--resume'])}"


def _now() -> str:
    return dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")


def default_out_folder(kind: str = "run") -> Path:
    """A new folder results/<kind>-YYYYmmdd-HHMMSS (UTC), never a committed one (git ignores them).

    Parameters
    ----------
    kind
        What wrote it: ``run``, ``study-population``, ``ga-reliability``, ...

    Returns
    -------
    Path
        The folder's path (not yet created).
    """
    return RESULTS_FOLDER / dt.datetime.now(dt.timezone.utc).strftime(f"{kind}-%Y%m%d-%H%M%S")


def _fresh_meta(suite: Suite, entries: Sequence[MethodEntry], command: list[str], executor: Executor) -> dict[str, Any]:
    return dict(
        command=command,
        suite=dict(
            name=suite.name, hash=suite.digest, cases=len(suite.cases), robot=suite.robot.name,
            robots=suite.robot_hashes(),
        ),
        methods={e.label: e.describe() for e in entries},
        executor=executor.describe(),
        environment=environment(),
        calibration=calibrate(),  # before the runs, and not counted in any of them
        started=_now(),
        finished=None,
        resumed=[],
    )


def _resumed_meta(
    folder: Path, suite: Suite, entries: Sequence[MethodEntry], command: list[str], add_methods: bool = False
) -> dict[str, Any]:
    """meta.json of the folder, checked to describe the plan this resume would run, and extended by it.

    The same suite (cases), robots, methods and budgets are required; with ``add_methods`` the
    methods may be more than the folder's (all of its own among them).
    """
    meta = read_meta(folder)
    _check_meta_shape(folder, meta)
    if meta["suite"]["hash"] != suite.digest:
        raise ResultsError(
            f"cannot resume '{folder}': it holds suite '{meta['suite']['name']}' with other cases than '{suite.name}'"
        )
    _check_resumed_robots(folder, meta["suite"], suite)
    _check_resumed_methods(folder, meta["methods"], entries, add_methods)
    for entry in entries:
        meta["methods"][entry.label] = entry.describe()
    meta["resumed"].append(dict(command=command, at=_now()))
    meta["finished"] = None
    return meta


#: what a resume reads of meta.json: each field's type, and where it lies
_META_SHAPE = {"suite": dict, "methods": dict, "resumed": list}
_META_SUITE_SHAPE = {"name": str, "hash": str}


def _check_meta_shape(folder: Path, meta: dict[str, Any]) -> None:
    """Refuse a meta.json without the fields a resume reads, or with one of another type, naming it."""
    where = f"cannot resume '{folder}': its {META_JSON}"
    _check_fields(meta, _META_SHAPE, where)
    _check_fields(meta["suite"], _META_SUITE_SHAPE, f"{where} [suite]")
    for label, described in meta["methods"].items():
        if not isinstance(described, dict):
            raise ResultsError(f"{where} [methods]: method '{label}' is a {_json_type(described)}, not an object")


def _check_fields(table: dict[str, Any], shape: dict[str, type], where: str) -> None:
    """Refuse a table of meta.json that lacks a field of ``shape`` or holds one of another type."""
    for key, kind in shape.items():
        if key not in table:
            raise ResultsError(missing_key_message(key, table, [*shape, *_META_OTHER_KEYS], where))
        if not isinstance(table[key], kind):
            raise ResultsError(f"{where}: '{key}' is a {_json_type(table[key])}, not a {_json_type(kind())}")


#: the other fields meta.json of a run holds (what a misspelled field is compared with)
_META_OTHER_KEYS = (
    "command", "executor", "environment", "calibration", "started", "finished", "cases", "robot", "robots"
)


def _json_type(value: Any) -> str:
    """The JSON name of a parsed value's type (``object``, ``list``, ``string``, ...)."""
    names = {dict: "object", list: "list", str: "string", bool: "boolean", int: "number", float: "number"}
    return "null" if value is None else names.get(type(value), type(value).__name__)


def _check_resumed_methods(
    folder: Path, recorded: dict[str, dict[str, Any]], entries: Sequence[MethodEntry], add_methods: bool
) -> None:
    """Refuse a resume whose methods or budgets differ from the folder's, naming the difference."""
    labels = [entry.label for entry in entries]
    missing = [label for label in recorded if label not in labels]
    added = [label for label in labels if label not in recorded]
    problems = [f"its plan also runs {_quoted(missing)}, which this command leaves out"] if missing else []
    if missing and add_methods:
        problems.append("--add-methods extends its plan, so list its methods too")
    if added and not add_methods:
        problems.append(f"{_quoted(added)} not in its plan: pass --add-methods to extend the folder with them")
    if problems:
        raise ResultsError(f"cannot resume '{folder}' (its methods: {', '.join(recorded)}): {'; '.join(problems)}")
    for entry in entries:
        if entry.label in recorded and recorded[entry.label] != entry.describe():
            raise ResultsError(
                f"cannot resume '{folder}': method '{entry.label}' ran there with "
                f"{_differences(recorded[entry.label], entry.describe())}"
            )


def _quoted(labels: Sequence[str]) -> str:
    """``method 'a'`` or ``methods 'a', 'b'``."""
    return f"method{'s' if len(labels) > 1 else ''} {', '.join(repr(label) for label in labels)}"


def _differences(recorded: dict[str, Any], now: dict[str, Any]) -> str:
    """``repeats 2, not 3; time_limit 20.0, not 5.0``: each budget field where two descriptions differ."""
    keys = dict.fromkeys([*recorded, *now])
    return "; ".join(
        f"{key} {_brief(recorded, key)}, not {_brief(now, key)}" for key in keys if recorded.get(key) != now.get(key)
    )


def _brief(described: dict[str, Any], key: str, width: int = 120) -> str:
    """The repr of one field of a method's description, cut to ``width`` characters; ``unset`` if absent."""
    if key not in described:
        return "unset"
    text = repr(described[key])
    return text if len(text) <= width else f"{text[: width - 3]}..."


def _check_resumed_robots(folder: Path, recorded: dict[str, Any], suite: Suite) -> None:
    """Refuse to resume a folder whose runs used other robots than ``suite``'s (by content hash).

    A folder written before meta.json recorded the hashes (and runs.csv the ``robot`` column) is
    refused too: its robot's content cannot be compared, and its rows lack the new columns.
    """
    hashes = suite.robot_hashes()
    if "robots" not in recorded:
        raise ResultsError(
            f"cannot resume '{folder}': it was written by an older version that did not record its robot's "
            "content hash (nor the robot and scenario of each run); run into a new --out folder"
        )
    robots = recorded["robots"]
    if not (isinstance(robots, dict) and all(isinstance(digest, str) for digest in robots.values())):
        raise ResultsError(
            f"cannot resume '{folder}': its {META_JSON} [suite]: 'robots' is a {_json_type(robots)}, "
            "not an object of robot names and content hashes"
        )
    if robots != hashes:
        def shown(named: dict[str, str]) -> str:
            return ", ".join(f"'{name}' ({digest[:12]})" for name, digest in named.items())

        raise ResultsError(
            f"cannot resume '{folder}': its runs used robot(s) {shown(recorded['robots'])}, "
            f"not {shown(hashes)} (name and content hash)"
        )


def _inside_main_guard(line: int, tree: ast.Module) -> bool:
    """Whether line ``line`` of a script lies in an ``if __name__ == "__main__":`` block."""
    for node in tree.body:
        test = node.test if isinstance(node, ast.If) else None
        guard = (
            isinstance(test, ast.Compare)
            and isinstance(test.left, ast.Name)
            and test.left.id == "__name__"
            and any(isinstance(c, ast.Constant) and c.value == "__main__" for c in test.comparators)
        )
        if guard and node.lineno <= line <= (node.end_lineno or node.lineno):
            return True
    return False


def check_main_guard() -> None:
    """Refuse to start a benchmark that worker processes would start again.

    Helper processes started with ``spawn`` import the main script again; a script that starts a
    benchmark at its top level, outside ``if __name__ == "__main__":``, would start it again in
    every one of them. Checked before anything is created: inside such a process, and in a main
    script whose top-level statement running now lies outside the guard.
    """
    message = 'a script that starts a benchmark must do it under `if __name__ == "__main__":`'
    if multiprocessing.parent_process() is not None:
        raise ResultsError(f"a benchmark was started inside a worker process: {message}")
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if path is None:  # interactive, a notebook, python -c: nothing is imported again
        return
    top, frame = None, sys._getframe()
    while frame is not None:  # the outermost statement of the script that is running now
        if frame.f_globals is main.__dict__ and frame.f_code.co_name == "<module>":
            top = frame
        frame = frame.f_back
    if top is None:
        return
    try:
        tree = ast.parse(Path(path).read_text(encoding="utf-8"))
    except (OSError, SyntaxError, UnicodeDecodeError, ValueError):
        return
    if not _inside_main_guard(top.f_lineno, tree):
        raise ResultsError(f"{message} ('{path}', line {top.f_lineno})")


def run_benchmark(
    suite: Suite,
    entries: Sequence[MethodEntry],
    out: str | Path,
    *,
    executor: Executor | None = None,
    resume: bool = False,
    progress: bool = True,
    command: list[str] | None = None,
    label_equilibria: bool = True,
    add_methods: bool = False,
) -> Path:
    """Run every planned run not yet in ``out`` and store its row as it finishes.

    Everything is checked (the plan, the main-script guard, a resumed folder's suite and
    budgets) before the folder is created or changed.

    Parameters
    ----------
    suite
        The cases.
    entries
        Methods, budgets and grid points (:func:`benchmarks.harness.plan.method_entries`, or a study's grid).
    out
        The results folder: new (created exclusively) or, with ``resume``, one to continue.
    executor
        Where runs execute (default: local worker processes on every core).
    resume
        Continue ``out``, skipping the runs recorded there; with none left, says so.
    progress
        Show a progress bar on stderr.
    command
        The command line recorded in meta.json (default ``sys.argv``).
    label_equilibria
        Fill the ``equilibrium`` column: which equilibrium of the case each answer reached
        (:mod:`benchmarks.harness.labels`, computed for every case before the runs and
        cached); ``unlabelled`` when off. A case flagged ambiguous (or of the ambiguous scenario)
        then also counts as solved when its answer reached any of its stable, feasible,
        in-bounds equilibria (:func:`benchmarks.harness.records.any_equilibrium_reached`).
    add_methods
        With ``resume``: ``entries`` may add methods to the folder's (which must all be among
        them); without it a resume must plan exactly the folder's methods.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    ResultsError
        A resume of a folder whose suite, robots, methods or budgets differ from these (the
        message names the difference), or of a damaged folder.
    BenchmarkInterrupted
        On Ctrl-C, after the runs in flight were stopped; the stored rows stay valid.
    """
    check_main_guard()
    if not str(out).strip():
        raise ResultsError("the output folder name is empty; give --out a folder")
    folder = Path(out)
    executor = executor or LocalExecutor()
    command = command if command is not None else list(sys.argv)
    if add_methods and not resume:
        raise ResultsError("--add-methods extends an existing folder: pass it with --resume")
    plan = plan_runs(suite, entries)
    if resume:
        meta = _resumed_meta(folder, suite, entries, command, add_methods)
        store = RunStore.open(folder)
        store.keep_planned({spec.key for spec in plan})
    else:
        store = RunStore.create(folder)
        meta = _fresh_meta(suite, entries, command, executor)
    write_meta(folder, meta)
    done = store.completed_keys()
    pending = [spec for spec in plan if spec.key not in done]
    if resume and not pending:
        print(f"nothing left to do: all {len(plan)} planned runs are already recorded in {folder}", file=sys.stderr)
    cases = {case.case_id: case for case in suite.cases}
    rows = executor.run(pending)
    try:
        if label_equilibria and pending:  # every case's equilibria, in parallel helper processes (cached per suite)
            labelled = [case for case in suite.cases if not tracks(case)]  # a tracking run ends elsewhere
            for name, robot in suite.robots().items():
                mine = [case for case in labelled if suite.robot_of(case.case_id).name == name]
                if mine:
                    prepare_labels(robot, mine)
        with tqdm(total=len(pending), unit="run", desc=f"{suite.name}", disable=not progress, file=sys.stderr) as bar:
            for row in rows:
                case_id = row["case_id"]
                case, robot = cases[case_id], suite.robot_of(case_id)
                if label_equilibria and not tracks(case):
                    row = with_equilibrium(row, robot, case)
                    if case.ambiguous or suite.scenarios.get(case_id) == AMBIGUOUS_SCENARIO:
                        row = any_equilibrium_reached(row, physical_poses(robot, tuple(case.lengths)))
                    store.append(row)
                else:
                    store.append(row | {"equilibrium": UNLABELLED})
                bar.set_postfix_str(f"{row['method']} {row['status']}", refresh=False)
                bar.update()
    except KeyboardInterrupt:
        rows.close()
        # counted from the file: Ctrl-C may land between a row's append and any counter's update
        stored = len(store.completed_keys() & {spec.key for spec in plan})
        raise BenchmarkInterrupted(folder, stored, len(plan)) from None
    store.write_parquet()
    meta["finished"] = _now()
    write_meta(folder, meta)
    return folder


def run_suite(
    suite: str | Path | Suite = "quick",
    methods: Sequence[str | type[Method]] | None = None,
    *,
    out: str | Path | None = None,
    robot: str | None = None,
    repeats: int | None = None,
    time_limit: float | None = None,
    jobs: int | None = None,
    resume: bool = False,
    executor: Executor | None = None,
    progress: bool = True,
    command: list[str] | None = None,
    label_equilibria: bool = True,
    add_methods: bool = False,
) -> Path:
    """Load the suite, check methods and budgets, then :func:`run_benchmark` into ``out``.

    Parameters
    ----------
    suite
        ``quick``, ``standard``, a case CSV, or a loaded :class:`~benchmarks.suites.loading.Suite`.
    methods
        Registered names or Method classes (default: every registered method).
    out
        The results folder (default: a new folder results/run-YYYYmmdd-HHMMSS).
    robot
        Robot of a case CSV without a ``robot`` column (name or TOML file; default ``paper``);
        a suite whose cases name another robot is refused, naming both.
    repeats, time_limit
        Override the suite's budgets for every method.
    jobs
        Local worker processes (default: all cores), when no ``executor`` is given.
    resume
        Continue ``out`` (which must then be given).
    executor
        Where runs execute (:func:`benchmarks.harness.executors.make_executor`).
    progress
        Show a progress bar on stderr.
    command
        The command line recorded in meta.json.
    label_equilibria
        Fill the ``equilibrium`` column (see :func:`run_benchmark`).
    add_methods
        With ``resume``: extend the folder with methods it did not run (see :func:`run_benchmark`).

    Returns
    -------
    Path
        The results folder.
    """
    check_main_guard()
    if resume and out is None:
        raise ResultsError("--resume needs the --out folder to continue")
    loaded = suite if isinstance(suite, Suite) else load_suite(suite, robot)
    entries = method_entries(loaded, methods, repeats=repeats, time_limit=time_limit)
    return run_benchmark(
        loaded,
        entries,
        out if out is not None else default_out_folder(),
        executor=executor or LocalExecutor(jobs),
        resume=resume,
        progress=progress,
        command=command,
        label_equilibria=label_equilibria,
        add_methods=add_methods,
    )
