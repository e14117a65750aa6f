"""The plan of a benchmark: which methods run (:class:`MethodEntry`, one per method and budget
variant, built once so that a bad method or parameter fails before any run), and the runs they make
on a suite's cases (:func:`plan_runs`: cases x entries x repeats, each with its seed from (case,
method, repeat)). The run loop that executes a plan is :mod:`benchmarks.harness.runner`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from benchmarks.formats.storage import ResultsError
from benchmarks.harness.records import UNKNOWN_SCENARIO, MethodFactory, RunSpec
from benchmarks.harness.seeds import run_seed
from benchmarks.harness.tracking import can_track
from benchmarks.suites.loading import MethodBudget, Suite, subsample
from methods.core.base import Budget, Method
from methods.core.budget import check_repeats, check_time_limit
from methods.core.registry import available_methods, method_class
from problem.poses import Case

#: the largest benchmark planned: more runs (e.g. a mistyped --repeats) are refused before any is built
MAX_PLANNED_RUNS = 1_000_000


@dataclass(frozen=True)
class MethodEntry:
    """A method as a benchmark runs it.

    Parameters
    ----------
    name
        The registered method name (its seeds derive from it).
    factory
        Builds the method from its parameters (the method class).
    budget
        Repeats, iteration cap, time limit and parameters on the suite.
    variant
        Parameters of one point of a parameter grid, on top of ``budget.params``; they become
        part of the runs' label (and so of their key).
    seeds
        Explicit seed of each repeat (a study's common seeds 0, 1, ...); None derives every
        seed from (case, method, repeat).
    """

    name: str
    factory: MethodFactory
    budget: MethodBudget
    variant: dict[str, Any] = field(default_factory=dict)
    seeds: tuple[int, ...] | None = None

    @property
    def label(self) -> str:
        """``name``, or ``name[key=value,...]`` (keys sorted) for a grid point."""
        if not self.variant:
            return self.name
        return f"{self.name}[{','.join(f'{k}={self.variant[k]}' for k in sorted(self.variant))}]"

    @property
    def params(self) -> dict[str, Any]:
        """The parameters the method is built with: the budget's, then the variant's."""
        return {**self.budget.params, **self.variant}

    def seed(self, case_id: str, repeat: int) -> int:
        """The seed of one run of this entry.

        Parameters
        ----------
        case_id
            The run's case.
        repeat
            The run's repeat index, 0-based.

        Returns
        -------
        int
            ``seeds[repeat]`` when the entry lists its seeds, else :func:`benchmarks.harness.seeds.run_seed`.
        """
        return self.seeds[repeat] if self.seeds is not None else run_seed(case_id, self.name, repeat)

    def describe(self) -> dict[str, Any]:
        """What meta.json records of the entry (and what a resume must match)."""
        b = self.budget
        described = dict(params=b.params, repeats=b.repeats, max_iterations=b.max_iterations, time_limit=b.time_limit)
        if b.cases_per_cell is not None:
            described |= dict(cases_per_cell=b.cases_per_cell, subsample_seed=b.subsample_seed)
        if self.variant:
            described["variant"] = dict(self.variant)
        if self.seeds is not None:
            described["seeds"] = list(self.seeds)
        return described


def check_budget_overrides(repeats: int | None, time_limit: float | None) -> None:
    """Refuse ``--repeats`` / ``--time-limit`` values no run could use.

    Parameters
    ----------
    repeats
        Runs per case and method, or None (the suite's).
    time_limit
        Seconds per run, or None (the suite's).
    """
    check_repeats(repeats, "--repeats", ResultsError)
    check_time_limit(time_limit, "--time-limit", ResultsError)


def method_entries(
    suite: Suite,
    methods: Sequence[str | type[Method]] | None = None,
    *,
    repeats: int | None = None,
    time_limit: float | None = None,
) -> list[MethodEntry]:
    """Entries for the named methods, with the suite's budgets.

    Each method is built once here, so unknown methods or bad parameters fail before any run
    starts. A method runs once per budget variant that fits it (:class:`~benchmarks.suites.loading.MethodBudget`),
    else once, plain.

    Parameters
    ----------
    suite
        The suite whose budgets apply.
    methods
        Registered names or Method classes; None: every registered method (for a suite with
        trajectories, every one that can track them).
    repeats, time_limit
        Override the suite's repeats and time limit of every method.

    Returns
    -------
    list of MethodEntry
        One per method and fitting variant, in the order given.
    """
    check_budget_overrides(repeats, time_limit)
    tracking = any(tracks(case) for case in suite.cases)
    chosen = list(available_methods()) if methods is None else list(methods)
    classes = [method_class(method) if isinstance(method, str) else method for method in chosen]
    if tracking and methods is None:
        classes = [cls for cls in classes if can_track(cls)]
    if not classes:
        raise ResultsError("no methods to run")
    entries = []
    for cls in classes:
        if tracking and not can_track(cls):
            raise ResultsError(
                f"method '{cls.name}' cannot track the trajectories of suite '{suite.name}': "
                "tracking warm-starts a local method from the previous answer"
            )
        budget = suite.budget_for(cls.name)
        if repeats is not None:
            budget = replace(budget, repeats=int(repeats))
        if time_limit is not None:
            budget = replace(budget, time_limit=float(time_limit))
        fitting = [variant for variant in budget.variants if set(variant) <= set(getattr(cls, "params", {}))]
        entries += [MethodEntry(cls.name, cls, budget, dict(variant)) for variant in fitting] or [
            MethodEntry(cls.name, cls, budget)
        ]
    check_entries(entries)
    return entries


def check_entries(entries: Sequence[MethodEntry]) -> None:
    """Build every entry's method once (bad parameters fail now) and refuse repeated labels.

    Parameters
    ----------
    entries
        The entries of one benchmark.
    """
    for entry in entries:
        entry.factory(**entry.params)
        if entry.seeds is not None and len(entry.seeds) != entry.budget.repeats:
            raise ResultsError(f"{entry.label}: {len(entry.seeds)} seeds for {entry.budget.repeats} repeats")
    labels = [e.label for e in entries]
    if len(set(labels)) != len(labels):
        raise ResultsError(f"methods listed more than once: {', '.join(labels)}")


def tracks(case: Case) -> bool:
    """Whether a run of ``case`` tracks a trajectory.

    Parameters
    ----------
    case
        A suite's case.

    Returns
    -------
    bool
        True for a case that starts a trajectory (:class:`benchmarks.formats.casefile.TrackingCase`).
    """
    return getattr(case, "trajectory", None) is not None


def entry_cases(suite: Suite, entry: MethodEntry) -> list[Case]:
    """The cases one entry runs: every case of the suite, or its budget's seeded subsample of each cell.

    Parameters
    ----------
    suite
        The cases.
    entry
        The method and its budget (``cases_per_cell``, ``subsample_seed``).

    Returns
    -------
    list of Case
        The entry's cases, in suite order (:func:`benchmarks.suites.loading.subsample`).
    """
    return subsample(suite, entry.budget.cases_per_cell, entry.budget.subsample_seed)


def count_runs(suite: Suite, entries: Sequence[MethodEntry]) -> int:
    """How many runs the benchmark plans, computed without building them.

    Parameters
    ----------
    suite
        The cases.
    entries
        The methods and their budgets.

    Returns
    -------
    int
        The sum over the entries of their cases (:func:`entry_cases`) times their repeats.
    """
    return sum(len(entry_cases(suite, entry)) * entry.budget.repeats for entry in entries)


def plan_runs(suite: Suite, entries: Sequence[MethodEntry]) -> list[RunSpec]:
    """Every run of the benchmark, case by case (so a partial benchmark covers every method).

    Parameters
    ----------
    suite
        The cases.
    entries
        The methods, budgets and grid points.

    Returns
    -------
    list of RunSpec
        The runs of each entry on its cases (:func:`entry_cases`); a plan of more than
        MAX_PLANNED_RUNS is refused, naming its size, before any run is built.
    """
    planned = count_runs(suite, entries)
    if planned > MAX_PLANNED_RUNS:
        raise ResultsError(f"the benchmark would plan {planned:,} runs, more than the limit of {MAX_PLANNED_RUNS:,}")
    chosen = [{case.case_id for case in entry_cases(suite, entry)} for entry in entries]
    return [
        RunSpec(
            case_id=case.case_id,
            lengths=tuple(float(v) for v in case.lengths),
            truth=tuple(float(v) for v in case.truth),
            robot=suite.robot_of(case.case_id),
            method=entry.label,
            factory=entry.factory,
            params=entry.params,
            repeat=repeat,
            seed=entry.seed(case.case_id, repeat),
            budget=Budget(max_iterations=entry.budget.max_iterations, time_limit=entry.budget.time_limit),
            scenario=suite.scenarios.get(case.case_id, UNKNOWN_SCENARIO),
            nominal=_nominal(case),
            noise_sigma=getattr(case, "sigma", None) if _nominal(case) is not None else None,
            trajectory=getattr(case, "trajectory", None),
            measurements=getattr(case, "measurements", None),
        )
        for case in suite.cases
        for entry, cases in zip(entries, chosen, strict=True)
        if case.case_id in cases
        for repeat in range(entry.budget.repeats)
    ]


def _nominal(case: Case) -> tuple[float, ...] | None:
    """The noise-free pose of a noisy case (:class:`problem.scenarios.NoisyCase`), None for another case."""
    nominal = getattr(case, "nominal", None)
    return None if nominal is None else tuple(float(v) for v in nominal[:6])
