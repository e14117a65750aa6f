"""Equal evaluation budget: success rate and the best Delta against residual evaluations, for a
results folder written by ``python3 -m benchmarks.studies.equal_budget`` (its suite name ends in
``-equal-budget``; other folders get no such section).

The table gives per method the share of runs that reached the true pose (success), the share
that met its own stop rule (converged), the final Delta and the evaluations spent. The figure is
the best Delta so far against evaluations, median and 25-75 % band over the method's runs, on a
common grid up to the budget; a run that stopped early keeps its final value, a run has no value
(infinite Delta) before its first recorded point.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from benchmarks.report.base import (
    CONVERGED_MEANING,
    PAPER_GENERATIONS,
    PAPER_POPULATION,
    Section,
    history_points,
    median_iqr,
    method_order,
    new_figure,
)
from benchmarks.report.delta_axes import best_delta_on_grid, finish_delta_axes

SUITE_SUFFIX = "-equal-budget"
GRID_POINTS = 200


def evaluations_allowed(meta: dict, runs: pd.DataFrame) -> int:
    """The residual evaluations each run was allowed (the study's ``--budget``): the
    ``max_evaluations`` given to the methods that take one, else the most any run spent."""
    given = [budget.get("params", {}).get("max_evaluations") for budget in meta.get("methods", {}).values()]
    given = [int(value) for value in given if value]
    return max(given) if given else int(runs["nfev"].max())


def summary_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per method: runs, success and converged rates, final Delta and evaluations."""
    rows = []
    for method in method_order(runs):
        mine = runs[runs["method"] == method]
        rows.append(
            {
                "method": method,
                "runs": len(mine),
                "success %": f"{100 * mine['success'].astype(bool).mean():.0f}",
                "converged %": f"{100 * mine['converged'].astype(bool).mean():.0f}",
                "final Delta median [IQR]": median_iqr(mine["delta"]),
                "evaluations median [IQR]": median_iqr(mine["nfev"], "{:.0f}"),
                "wall time s median [IQR]": median_iqr(mine["wall_time"]),
            }
        )
    return pd.DataFrame(rows)


def build(runs: pd.DataFrame, meta: dict) -> Section | None:
    if not str(meta.get("suite", {}).get("name", "")).endswith(SUITE_SUFFIX) or runs.empty:
        return None
    allowed = evaluations_allowed(meta, runs)
    grid = np.geomspace(100, allowed, GRID_POINTS)
    fig, ax = new_figure()
    for method in method_order(runs):
        histories = [h for h in map(history_points, runs.loc[runs["method"] == method, "history"]) if h.size]
        if not histories:
            continue
        # a run has no answer before its first history point: infinite best Delta, so every
        # curve is over all the method's runs and never rises
        values = np.nan_to_num(best_delta_on_grid(histories, grid), nan=np.inf)
        q1, med, q3 = (np.where(np.isfinite(q), q, np.nan) for q in np.percentile(
            values, [25, 50, 75], axis=0, method="nearest"))
        line = ax.plot(grid, med, label=f"{method} ({len(histories)} runs)")[0]
        ax.fill_between(grid, q1, q3, color=line.get_color(), alpha=0.15)
    finish_delta_axes(ax, "residual evaluations")
    ax.legend(fontsize=8)
    ax.set_title(f"Equal budget of {allowed:,} evaluations: best Delta (median, IQR band)")
    cases = runs["case_id"].nunique()
    text = (
        f"Every method had the same budget of {allowed:,} residual evaluations per run on the same {cases} cases "
        f"({len(runs)} runs; the paper's own run used {PAPER_GENERATIONS} x {PAPER_POPULATION} = "
        f"{PAPER_GENERATIONS * PAPER_POPULATION:,}), expressed through each method's "
        "own cap (python3 -m benchmarks.studies.equal_budget). 'success' is the true pose within 1e-3 m and 1e-3 rad, "
        f"{CONVERGED_MEANING} "
        "The figure shows the best Delta so far against evaluations, median and 25-75 % band over the runs; a run "
        "that stopped early keeps its final value; before its first recorded point a run counts as having no answer. "
        "The dotted line is the paper's stop rule."
    )
    return Section("equal-budget", "Equal evaluation budget", text, table=summary_table(runs), figure=fig)
