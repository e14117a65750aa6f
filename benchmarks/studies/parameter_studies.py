"""The paper's parameter studies (Section IV), rerun with seeds and statistics.

A study varies one parameter of ``paper-ga`` (everything else at the paper's defaults) over a set
of values, and runs each value on the same cases (the paper case + ``random_cases`` seeded random
poses of the paper robot) with the same seeds 0..seeds-1 per case (common random numbers, so
settings differ only by the parameter). Every run gets the same budget: ``max_generations``
generations and a wall-time limit. The paper stops at Delta < 1e-4; the rows record whether that
happened (``converged``), how many generations it took, the answer's errors against the true
pose (``success``), the wall time, and the population's best and mean fitness at generation
``observe_at`` (the paper's variety measure for the crossover study: best 450.6 vs average 393.8
after 4000 iterations), which :class:`benchmarks.studies.observed_ga.ObservedGA` appends to each run's
message.

A study is a parameter grid run by the main runner (:func:`benchmarks.harness.runner.run_benchmark`):
one entry per value, labelled ``paper-ga[<parameter>=<value>]``, into an ordinary results folder
(runs.csv, meta.json, the report, ``--resume``); :mod:`benchmarks.studies.tables` writes its table.
Only the study definitions are imported at start (for the command line); the libraries of the
runs are imported when a study runs.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from problem.errors import CdprError

if TYPE_CHECKING:
    from benchmarks.harness.executors import Executor
    from benchmarks.harness.plan import MethodEntry
    from benchmarks.suites.loading import Suite
    from problem.robot import Robot

#: seed of the random cases of the studies (the paper case comes first)
STUDY_CASE_SEED = 7


class StudyError(CdprError):
    """A study name or budget that cannot be used."""


@dataclass(frozen=True)
class Study:
    """One Section IV study: the paper-ga parameter varied, its values, and what the paper says."""

    name: str
    parameter: str
    values: tuple[Any, ...]
    claim: str


STUDIES = {
    "population": Study(
        "population",
        "population",
        (20, 100, 200, 500, 2000),
        "IV.A: with 20 chromosomes the GA failed to converge; 200 produced good solutions; "
        "larger populations converged more slowly.",
    ),
    "mutation": Study(
        "mutation",
        "pm",
        (0.05, 0.1, 0.2, 0.3, 0.5),
        "IV.C: pm = 0.2 gave a better solution than pm = 0.1 but needed more iterations; "
        "with higher pm the GA failed to converge.",
    ),
    "crossover": Study(
        "crossover",
        "crossover",
        ("orientation-block", "split-after-6"),
        "IV.B: swapping the first six genes with the last four ('split-after-6') lost variety and "
        "failed to converge to a good solution: best 450.6 vs average 393.8 fitness after 4000 iterations.",
    ),
}


def study_suite(robot: Robot, random_cases: int) -> Suite:
    """The paper case and ``random_cases`` seeded random poses of the paper robot, as a suite
    whose digest names exactly these cases (a resume with other cases is refused)."""
    from benchmarks.suites.loading import MethodBudget, Suite
    from problem.poses import generate_poses, paper_case

    cases = [paper_case(robot), *generate_poses(robot, random_cases, seed=STUDY_CASE_SEED)]
    text = "\n".join(f"{c.case_id} {list(map(float, c.lengths))!r} {list(map(float, c.truth))!r}" for c in cases)
    digest = hashlib.sha256(text.encode()).hexdigest()
    return Suite(f"study-cases-{random_cases}", robot, cases, digest, {}, MethodBudget())


def study_entries(
    study: Study, seeds: int, max_generations: int, time_limit: float, observe_at: int
) -> list[MethodEntry]:
    """One grid point per value of the study's parameter, all with the seeds 0..seeds-1."""
    from benchmarks.harness.plan import MethodEntry, check_entries
    from benchmarks.studies.observed_ga import ObservedGA
    from benchmarks.suites.loading import MethodBudget
    from methods.paper_ga import PaperGA

    budget = MethodBudget(
        repeats=seeds, max_iterations=max_generations, time_limit=time_limit, params={"observe_at": observe_at}
    )
    entries = [
        MethodEntry(PaperGA.name, ObservedGA, budget, variant={study.parameter: value}, seeds=tuple(range(seeds)))
        for value in study.values
    ]
    check_entries(entries)
    return entries


def run_study(
    name: str,
    out: str | Path | None = None,
    *,
    seeds: int = 10,
    random_cases: int = 2,
    max_generations: int = 6000,
    time_limit: float = 60.0,
    observe_at: int = 4000,
    resume: bool = False,
    executor: Executor | None = None,
    progress: bool = False,
    command: list[str] | None = None,
) -> Path:
    """Run one study into a results folder.

    Parameters
    ----------
    name
        ``population``, ``mutation`` or ``crossover``.
    out
        The results folder (default: a new results/study-<name>-YYYYmmdd-HHMMSS).
    seeds
        Seeds per setting and case (the same for every setting).
    random_cases
        Seeded random poses after the paper case.
    max_generations, time_limit
        Budget of every run (the time limit is a safety net; the cap decides the rows).
    observe_at
        Generation whose population fitness is recorded.
    resume
        Continue ``out``, skipping its finished runs.
    executor
        Where the runs execute (default: one local worker process, so that runs do not share
        the cores and their times compare).
    progress
        Show a progress bar.
    command
        The command line recorded in meta.json.

    Returns
    -------
    Path
        The results folder.
    """
    from benchmarks.harness.executors.local import LocalExecutor
    from benchmarks.harness.plan import check_budget_overrides
    from benchmarks.harness.runner import default_out_folder, run_benchmark
    from problem.robot import load_robot

    if name not in STUDIES:
        raise StudyError(f"unknown study '{name}'; known studies: {', '.join(STUDIES)}")
    if seeds < 1 or random_cases < 0 or max_generations < 1 or observe_at < 0:
        raise StudyError("seeds and max_generations must be >= 1, random_cases and observe_at >= 0")
    check_budget_overrides(None, time_limit)
    if resume and out is None:
        raise StudyError("--resume needs the --out folder to continue")
    study = STUDIES[name]
    suite = study_suite(load_robot("paper"), random_cases)
    entries = study_entries(study, seeds, max_generations, time_limit, observe_at)
    folder = Path(out) if out is not None else default_out_folder(f"study-{name}")
    return run_benchmark(
        suite,
        entries,
        folder,
        executor=executor or LocalExecutor(1),
        resume=resume,
        progress=progress,
        command=command,
    )
