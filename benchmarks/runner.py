"""Running a suite: cases x methods x repeats, each run isolated, rows stored as they finish.

The Python API behind ``cdpr-bench run``, the same in a notebook::

    from benchmarks.runner import run_suite
    from benchmarks.storage import load_runs
    folder = run_suite("quick", methods=["scipy-lsq"], out="results/try")
    runs = load_runs(folder)            # one row per run (pandas DataFrame)

Every run's seed comes from (case, method, repeat) alone (:mod:`benchmarks.seeds`), so a run
reproduces by itself; ``resume=True`` skips the runs already in the folder.
"""

from __future__ import annotations

import datetime as dt
import sys
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from tqdm import tqdm

from methods.base import Budget, Method
from methods.registry import available_methods, method_class

from .environment import environment
from .equilibrium_labels import NOT_AVAILABLE, with_equilibrium
from .executors import Executor
from .executors.local import LocalExecutor
from .records import MethodFactory, RunSpec
from .seeds import run_seed
from .storage import ResultsError, RunStore, read_meta, write_meta
from .suites import MethodBudget, Suite, load_suite

RESULTS_FOLDER = Path("results")


@dataclass(frozen=True)
class MethodEntry:
    """A method as a benchmark runs it: its name, how to build it, and its budget on the suite."""

    name: str
    factory: MethodFactory
    budget: MethodBudget

    def describe(self) -> dict[str, Any]:
        b = self.budget
        return dict(params=b.params, repeats=b.repeats, max_iterations=b.max_iterations, time_limit=b.time_limit)


def method_entries(
    suite: Suite,
    methods: Sequence[str | type[Method]] | None = None,
    *,
    repeats: int | None = None,
    time_limit: float | None = None,
) -> list[MethodEntry]:
    """Entries for the named methods (default: every registered one) or Method classes, with the
    suite's budgets; ``repeats`` and ``time_limit`` override them. Each method is built once here,
    so unknown methods or bad parameters fail before any run starts."""
    if repeats is not None and (isinstance(repeats, bool) or int(repeats) != repeats or repeats < 1):
        raise ResultsError(f"--repeats must be an integer >= 1, got {repeats!r}")
    if time_limit is not None and not time_limit > 0:
        raise ResultsError(f"--time-limit must be a positive number of seconds, got {time_limit!r}")
    chosen = list(available_methods()) if methods is None else list(methods)
    if not chosen:
        raise ResultsError("no methods to run")
    entries = []
    for method in chosen:
        cls = method_class(method) if isinstance(method, str) else method
        budget = suite.budget_for(cls.name)
        if repeats is not None:
            budget = replace(budget, repeats=int(repeats))
        if time_limit is not None:
            budget = replace(budget, time_limit=float(time_limit))
        cls(**budget.params)
        entries.append(MethodEntry(cls.name, cls, budget))
    names = [e.name for e in entries]
    if len(set(names)) != len(names):
        raise ResultsError(f"methods listed more than once: {', '.join(names)}")
    return entries


def plan_runs(suite: Suite, entries: Sequence[MethodEntry]) -> list[RunSpec]:
    """Every run of the benchmark, case by case (so a partial benchmark covers every method)."""
    return [
        RunSpec(
            case_id=case.case_id,
            lengths=tuple(float(v) for v in case.lengths),
            truth=tuple(float(v) for v in case.truth),
            robot=suite.robot,
            method=entry.name,
            factory=entry.factory,
            params=dict(entry.budget.params),
            repeat=repeat,
            seed=run_seed(case.case_id, entry.name, repeat),
            budget=Budget(max_iterations=entry.budget.max_iterations, time_limit=entry.budget.time_limit),
        )
        for case in suite.cases
        for entry in entries
        for repeat in range(entry.budget.repeats)
    ]


def _now() -> str:
    return dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")


def default_out_folder() -> Path:
    """A new folder results/run-YYYYmmdd-HHMMSS (UTC)."""
    return RESULTS_FOLDER / dt.datetime.now(dt.timezone.utc).strftime("run-%Y%m%d-%H%M%S")


def _fresh_meta(suite: Suite, entries: Sequence[MethodEntry], command: list[str], executor: Executor) -> dict[str, Any]:
    return dict(
        command=command,
        suite=dict(name=suite.name, hash=suite.digest, cases=len(suite.cases), robot=suite.robot.name),
        methods={e.name: e.describe() for e in entries},
        executor=getattr(executor, "describe", lambda: type(executor).__name__)(),
        environment=environment(),
        started=_now(),
        finished=None,
        resumed=[],
    )


def _resumed_meta(folder: Path, suite: Suite, entries: Sequence[MethodEntry], command: list[str]) -> dict[str, Any]:
    """meta.json of the folder, checked against what this resume would run and extended by it."""
    meta = read_meta(folder)
    if meta["suite"]["hash"] != suite.digest:
        raise ResultsError(f"cannot resume '{folder}': it holds suite '{meta['suite']['name']}' with other cases than '{suite.name}'")
    for entry in entries:
        recorded = meta["methods"].get(entry.name)
        if recorded is not None and recorded != entry.describe():
            raise ResultsError(f"cannot resume '{folder}': method '{entry.name}' ran there with {recorded}, not {entry.describe()}")
        meta["methods"][entry.name] = entry.describe()
    meta["resumed"].append(dict(command=command, at=_now()))
    meta["finished"] = None
    return meta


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
) -> Path:
    """Run every planned run not yet in ``out`` and store its row as it finishes; returns ``out``.

    ``label_equilibria`` fills the ``equilibrium`` column (which equilibrium of the case each
    answer reached, about a second per case in this process; ``n/a`` when off)."""
    folder = Path(out)
    executor = executor or LocalExecutor()
    command = command if command is not None else list(sys.argv)
    if resume:
        store = RunStore.open(folder)
        meta = _resumed_meta(folder, suite, entries, command)
    else:
        store = RunStore.create(folder)
        meta = _fresh_meta(suite, entries, command, executor)
    write_meta(folder, meta)
    done = store.completed_keys()
    pending = [spec for spec in plan_runs(suite, entries) if spec.key not in done]
    cases = {case.case_id: case for case in suite.cases}
    with tqdm(total=len(pending), unit="run", desc=f"{suite.name}", disable=not progress, file=sys.stderr) as bar:
        for row in executor.run(pending):
            if label_equilibria:
                store.append(with_equilibrium(row, suite.robot, cases[row["case_id"]]))
            else:
                store.append(row | {"equilibrium": NOT_AVAILABLE})
            bar.set_postfix_str(f"{row['method']} {row['status']}", refresh=False)
            bar.update()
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
) -> Path:
    """Load the suite, check methods and budgets, then :func:`run_benchmark` into ``out``
    (default a new folder under results/)."""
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
    )
