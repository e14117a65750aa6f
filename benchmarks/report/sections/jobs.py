"""Which method for which job: per robot and scenario, the method to use, computed from the runs.

A job is one robot's cases of one scenario (and "all cases" of the folder; and, when the robots'
cables follow more than one model, all cases of each cable model, the model's jobs listed after
it, with a ``cable model`` column). The recommended
method has the highest success rate on the job; between equal rates, the lowest median time to
success. Each figure carries its 95 % interval (Wilson on rates, seeded bootstrap on medians,
see :mod:`benchmarks.report.intervals`) so a reader sees when the runner-up is not separated.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from benchmarks.report.base import Section
from benchmarks.report.groups import group_source, with_groups
from benchmarks.report.intervals import (
    bootstrap_median_interval,
    median_with_interval,
    rate_with_interval,
    wilson_interval,
)
from benchmarks.report.standing import ALL, job_groups, method_standing
from benchmarks.report.suite_source import ran_suite
from problem.cables import is_ideal
from problem.robot import Robot

#: fewer successful runs than this give a bootstrap interval too coarse to separate two methods
MIN_RUNS_TO_SEPARATE = 5


def _separated(best: pd.Series, second: pd.Series) -> str:
    """Whether the winner is ahead of the runner-up beyond the 95 % intervals: of the rates, or, at
    equal rates, of the median times."""
    if best["rate"] > second["rate"]:
        high = wilson_interval(second["successes"], second["runs"])[1]
        low = wilson_interval(best["successes"], best["runs"])[0]
        return "by success rate" if low > high else "no (rates' intervals overlap)"
    if not np.isfinite(second["median_time"]):
        return "equal rates: no success"
    if min(best["times"].size, second["times"].size) < MIN_RUNS_TO_SEPARATE:
        return "too few runs to tell"
    apart = bootstrap_median_interval(best["times"])[1] < bootstrap_median_interval(second["times"])[0]
    return "equal rates: by time" if apart else "no (equal rates, times' intervals overlap)"


def _origin_columns(runs: pd.DataFrame) -> list[str]:
    """The origin columns a merged table shows: the folder when several, the machine when those differ too."""
    if "origin" not in runs.columns or runs["origin"].nunique() < 2:
        return []
    return ["origin"] + (["origin_machine"] if runs["origin_machine"].nunique() > 1 else [])


def _origin_of(mine: pd.DataFrame, method: str, columns: list[str], prefix: str) -> dict[str, Any]:
    """Where ``method``'s runs of the job come from, under the table's names of ``columns``."""
    first = mine.loc[mine["method"] == method].iloc[0]
    return {f"{prefix}{column.replace('origin_', '')}": first[column] for column in columns}


def cable_model(robot: Robot) -> str:
    """A robot's cable model as the jobs table names it: ``ideal`` (inextensible cables to point anchors),
    ``pulleys`` (inextensible cables over swivel pulleys), or the cables' model with ``+ pulleys`` when it
    has them (``elastic``, ``elastic + pulleys``)."""
    if is_ideal(robot):
        return "ideal"
    if robot.cables.model == "ideal":
        return "pulleys"
    return robot.cables.model + (" + pulleys" if robot.pulleys is not None else "")


def _model_jobs(runs: pd.DataFrame, models: dict[str, str]) -> list[tuple[str, str, str, pd.DataFrame]]:
    """The jobs as (cable model, robot, scenario, rows): all cases first, then per cable model its
    cases and its robots' jobs, when the runs span several models; else the plain jobs, model ``-``
    unless ``models`` names it."""
    jobs = job_groups(runs)
    found = list(dict.fromkeys(models.get(str(robot), "-") for robot in runs["robot"]))
    if len(found) < 2:
        return [(found[0] if found else "-", robot, scenario, rows) for robot, scenario, rows in jobs]
    listed = [(ALL, ALL, ALL, runs)]
    for model in found:
        mine = runs[runs["robot"].astype(str).map(lambda name: models.get(name, "-")) == model]
        listed.append((model, f"all {model}", ALL, mine))
        listed += [(model, robot, scenario, rows) for robot, scenario, rows in jobs
                   if robot != ALL and models.get(robot, "-") == model]
    return listed


def jobs_table(runs: pd.DataFrame, models: dict[str, str] | None = None) -> pd.DataFrame:
    """One row per job (all cases first when there are several, then robot x scenario): the recommended method with its
    success rate and median time to success and the runner-up's.

    Parameters
    ----------
    runs : pandas.DataFrame
        Rows with ``robot`` and ``scenario`` columns (:func:`benchmarks.report.groups.with_groups`); rows merged
        from several folders (:func:`benchmarks.report.merge.merge_folders`) add where the winner's and the
        runner-up's runs come from (``its origin``; ``its machine`` when the machines differ, since the median
        times are then of different machines).
    models : dict, optional
        Each robot's cable model (:func:`cable_model`) by name; when the runs' robots span several, the
        table gains a ``cable model`` column and a job of all cases of each model (robot ``all <model>``).

    Returns
    -------
    pandas.DataFrame
        The table, empty when there are no runs.
    """
    rows: list[dict[str, Any]] = []
    origins = _origin_columns(runs)
    jobs = _model_jobs(runs, models or {})
    several = len({model for model, *_ in jobs} - {ALL}) > 1
    for model, robot, scenario, mine in jobs:
        standing = method_standing(mine)
        if standing.empty:
            continue
        best = standing.iloc[0]
        row: dict[str, Any] = ({"cable model": model} if several else {}) | {
            "robot": robot,
            "scenario": scenario,
            "cases": mine["case_id"].nunique(),
            "use": best["method"],
            "success [95% CI]": rate_with_interval(best["successes"], best["runs"]),
            "median time to success (s) [95% CI]": median_with_interval(best["times"]),
        } | _origin_of(mine, best["method"], origins, "its ")
        if len(standing) > 1:
            second = standing.iloc[1]
            row |= {
                "runner-up": second["method"],
                "its success": rate_with_interval(second["successes"], second["runs"]),
                "its median time (s)": median_with_interval(second["times"]),
                "ahead": _separated(best, second),
            } | _origin_of(mine, second["method"], origins, "runner-up's ")
        rows.append(row)
    return pd.DataFrame(rows)


def build(runs: pd.DataFrame, meta: dict) -> Section | None:
    if runs.empty:
        return None
    grouped = with_groups(runs, meta)
    suite = ran_suite(meta)
    models = {} if suite is None else {name: cable_model(robot) for name, robot in suite.robots().items()}
    text = (
        "For each job (a robot's cases of one scenario), the method with the highest success rate; between equal "
        "rates the one with the lowest median wall time over its successful runs. Brackets: 95 % intervals, Wilson "
        "score on rates, percentile bootstrap (2000 resamples, seeded) on medians. `ahead`: whether the winner's rate "
        "interval clears the runner-up's or, at equal rates, its median time's interval does. A method run with "
        "`start=random` (seeded starts in the box) is ranked as a method of its own. Robot "
        f"{group_source(runs, 'robot')}; scenario {group_source(runs, 'scenario')}.{_subsample_note(meta)}"
    )
    return Section("jobs", "Which method for which job", text, table=jobs_table(grouped, models))


def _subsample_note(meta: dict) -> str:
    """What the text says of methods that ran a seeded subsample of each cell (their budgets' ``cases_per_cell``)."""
    sampled = {label: described for label, described in meta.get("methods", {}).items()
               if isinstance(described, dict) and described.get("cases_per_cell") is not None}
    if not sampled:
        return ""
    listed = ", ".join(f"{label} {described['cases_per_cell']}" for label, described in sorted(sampled.items()))
    seeds = sorted({str(described.get("subsample_seed")) for described in sampled.values()})
    return (f" These methods ran a seeded subsample of each cell (cases per cell: {listed}; subsample seed "
            f"{', '.join(seeds)}; budgets' `cases_per_cell`), so their rates rest on fewer runs and their intervals "
            "are wider; `cases` counts the job's cases over all methods.")
