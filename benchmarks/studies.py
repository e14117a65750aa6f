"""The paper's parameter studies (Section IV), rerun with seeds and statistics.

A study varies one parameter of ``paper-ga`` (everything else at the paper's defaults) over a set
of values, and runs each value on the same cases (the paper case + ``random_cases`` seeded random
poses of the paper robot) with the same seeds 0..seeds-1 per case (common random numbers, so
settings differ only by the parameter). Every run gets the same budget: ``max_generations``
generations and a wall-time limit. The paper stops at Delta < 1e-4; we record whether that
happened, how many generations it took, the answer's errors against the true pose, the wall time,
and the population's best and mean fitness at generation ``observe_at`` (the paper's variety
measure for the crossover study: best 450.6 vs average 393.8 after 4000 iterations).

Runs are a plain sequential loop (one process, so pin it to one core with ``taskset``): the
harness's runner keys runs by method name, while a study runs one method under many parameter
settings and needs the population's fitness, which a Solution does not carry. Rows are appended
to ``<out>/<study>-runs.csv`` as runs finish; ``resume`` skips the rows already there.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from methods.base import Budget
from methods.paper_ga import PaperGA
from problem import scoring
from problem.dk import DKProblem
from problem.errors import CdprError
from problem.poses import Case, generate_poses, paper_case
from problem.robot import Robot, load_robot

#: seed of the random cases of the studies (the paper case comes first)
STUDY_CASE_SEED = 7
#: the paper's accuracy for "success" of the report: position and orientation within 1e-3
ACCURACY = 1e-3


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
        "population", "population", (20, 100, 200, 500, 2000),
        "IV.A: with 20 chromosomes the GA failed to converge; 200 produced good solutions; "
        "larger populations converged more slowly.",
    ),
    "mutation": Study(
        "mutation", "pm", (0.05, 0.1, 0.2, 0.3, 0.5),
        "IV.C: pm = 0.2 gave a better solution than pm = 0.1 but needed more iterations; "
        "with higher pm the GA failed to converge.",
    ),
    "crossover": Study(
        "crossover", "crossover", ("orientation-block", "split-after-6"),
        "IV.B: swapping the first six genes with the last four ('split-after-6') lost variety and "
        "failed to converge to a good solution: best 450.6 vs average 393.8 fitness after 4000 iterations.",
    ),
}

RUN_COLUMNS = (
    "study", "parameter", "value", "case_id", "seed", "status", "converged", "accurate", "generations",
    "delta", "position_error", "orientation_error", "tension_error", "wall_time", "ms_per_generation",
    "observed_generation", "best_fitness_observed", "mean_fitness_observed",
)


class ObservedGA(PaperGA):
    """paper-ga unchanged, remembering its population's best and mean fitness at one generation
    (the last one reached if the run ends earlier)."""

    def __init__(self, observe_at: int, **params: Any):
        super().__init__(**params)
        self.observe_at = observe_at
        self.observed: tuple[int, float, float] = (0, math.nan, math.nan)

    def after_evaluation(self, problem, population, delta, generation, rng):
        if generation <= self.observe_at:
            with np.errstate(divide="ignore"):
                fitness = 1.0 / delta
            self.observed = (generation, float(np.max(fitness)), float(np.mean(fitness)))
        return population, delta


def study_cases(robot: Robot, random_cases: int) -> list[Case]:
    """The paper case and ``random_cases`` seeded random poses of the paper robot."""
    return [paper_case(robot), *generate_poses(robot, random_cases, seed=STUDY_CASE_SEED)]


def _run_row(
    robot: Robot, study: Study, value: Any, case: Case, seed: int, budget: Budget, observe_at: int
) -> dict[str, Any]:
    method = ObservedGA(observe_at, **{study.parameter: value})
    sol = method.solve(DKProblem(robot, case.lengths), seed=seed, budget=budget)
    position = scoring.position_error(sol.z, case.truth)
    orientation = scoring.orientation_error(sol.z, case.truth)
    observed_at, best, mean = method.observed
    return dict(
        study=study.name, parameter=study.parameter, value=value, case_id=case.case_id, seed=seed,
        status=sol.status, converged=sol.converged, accurate=bool(position <= ACCURACY and orientation <= ACCURACY),
        generations=sol.iterations, delta=sol.delta, position_error=position, orientation_error=orientation,
        tension_error=scoring.tension_error(sol.z, case.truth), wall_time=sol.wall_time,
        ms_per_generation=1e3 * sol.wall_time / max(sol.iterations, 1), observed_generation=observed_at,
        best_fitness_observed=best, mean_fitness_observed=mean,
    )


def _done(path: Path) -> set[tuple[str, str, int]]:
    if not path.is_file():
        return set()
    with path.open(newline="") as handle:
        return {(row["value"], row["case_id"], int(row["seed"])) for row in csv.DictReader(handle)}


def _plan(study: Study, cases: list[Case], seeds: int) -> Iterator[tuple[Any, Case, int]]:
    for value in study.values:
        for case in cases:
            for seed in range(seeds):
                yield value, case, seed


def run_study(
    name: str,
    out: str | Path,
    *,
    seeds: int = 10,
    random_cases: int = 2,
    max_generations: int = 6000,
    time_limit: float = 60.0,
    observe_at: int = 4000,
    resume: bool = False,
) -> Path:
    """Run one study into ``out/<name>-runs.csv`` and return that path (see the module docs)."""
    if name not in STUDIES:
        raise StudyError(f"unknown study '{name}'; known studies: {', '.join(STUDIES)}")
    if seeds < 1 or random_cases < 0 or max_generations < 1 or not time_limit > 0:
        raise StudyError("seeds and max_generations must be >= 1, random_cases >= 0 and time_limit > 0")
    study = STUDIES[name]
    path = Path(out) / f"{name}-runs.csv"
    if path.exists() and not resume:
        raise StudyError(f"'{path}' exists; pass --resume to continue it or choose another --out")
    path.parent.mkdir(parents=True, exist_ok=True)
    done = _done(path)
    robot = load_robot("paper")  # one robot object, so its compiled model is built once
    todo = [item for item in _plan(study, study_cases(robot, random_cases), seeds) if (str(item[0]), item[1].case_id, item[2]) not in done]
    budget = Budget(max_iterations=max_generations, time_limit=time_limit)
    with path.open("a", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=RUN_COLUMNS, lineterminator="\n")
        if handle.tell() == 0:
            writer.writeheader()
        for value, case, seed in tqdm(todo, desc=f"study {name}", unit="run"):
            writer.writerow(_run_row(robot, study, value, case, seed, budget, observe_at))
            handle.flush()
    return path
