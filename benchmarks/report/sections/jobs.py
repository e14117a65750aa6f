"""Which method for which job: per robot and scenario, the method to use, computed from the runs.

A job is one robot's cases of one scenario (and "all cases" of the folder). The recommended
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
from benchmarks.report.standing import job_groups, method_standing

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


def jobs_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per job (all cases first when there are several, then robot x scenario): the recommended method with its
    success rate and median time to success and the runner-up's.

    Parameters
    ----------
    runs : pandas.DataFrame
        Rows with ``robot`` and ``scenario`` columns (:func:`benchmarks.report.groups.with_groups`); rows merged
        from several folders (:func:`benchmarks.report.merge.merge_folders`) add where the winner's and the
        runner-up's runs come from (``its origin``; ``its machine`` when the machines differ, since the median
        times are then of different machines).

    Returns
    -------
    pandas.DataFrame
        The table, empty when there are no runs.
    """
    rows: list[dict[str, Any]] = []
    origins = _origin_columns(runs)
    for robot, scenario, mine in job_groups(runs):
        standing = method_standing(mine)
        if standing.empty:
            continue
        best = standing.iloc[0]
        row: dict[str, Any] = {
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
    text = (
        "For each job (a robot's cases of one scenario), the method with the highest success rate; between equal "
        "rates the one with the lowest median wall time over its successful runs. Brackets: 95 % intervals, Wilson "
        "score on rates, percentile bootstrap (2000 resamples, seeded) on medians. `ahead`: whether the winner's rate "
        "interval clears the runner-up's or, at equal rates, its median time's interval does. A method run with "
        "`start=random` (seeded starts in the box) is ranked as a method of its own. Robot "
        f"{group_source(runs, 'robot')}; scenario {group_source(runs, 'scenario')}."
    )
    return Section("jobs", "Which method for which job", text, table=jobs_table(grouped))
