"""The per-method summary table: how often each method finds the true pose, how accurately, at
what cost (medians with inter-quartile ranges)."""

from __future__ import annotations

from typing import Any

import pandas as pd

from benchmarks.report.base import CONVERGED_MEANING, Section, describe_failures, median_iqr, method_order
from benchmarks.report.iteration_units import zero_iteration_note
from methods.core.base import TIME_LIMIT
from methods.core.status import TIMEOUT
from problem.scoring import ORIENTATION_TOLERANCE, POSITION_TOLERANCE

#: statuses of runs ended by the clock rather than by their iteration cap or stop rule
CUT_BY_TIME = (TIME_LIMIT, TIMEOUT)

FIGURES = (
    ("position error (m)", "position_error"),
    ("Delta", "delta"),
    ("tension error (N)", "tension_error"),
    ("iterations", "iterations"),
    ("nfev", "nfev"),
    ("wall time (s)", "wall_time"),
)


def summary_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per method: runs, success and convergence rates, runs cut by a time limit, median
    [IQR] of the FIGURES."""
    rows = []
    for method in method_order(runs):
        mine = runs[runs["method"] == method]
        row: dict[str, Any] = {
            "method": method,
            "runs": len(mine),
            "success rate": f"{mine['success'].astype(bool).mean():.0%}",
            "converged rate": f"{mine['converged'].astype(bool).mean():.0%}",
            "cut by time limit": int(mine["status"].isin(CUT_BY_TIME).sum()),
        }
        # a folder written before a column existed (tension_error) lacks it
        row |= {label: median_iqr(mine[column]) for label, column in FIGURES if column in runs.columns}
        rows.append(row)
    return pd.DataFrame(rows)


def build(runs: pd.DataFrame, meta: dict) -> Section:
    text = (
        f"`success`: position error <= {POSITION_TOLERANCE:g} m, orientation error <= {ORIENTATION_TOLERANCE:g} rad "
        f"against the true pose, and feasible. {CONVERGED_MEANING} A run can converge and still miss the pose. "
        "`cut by time limit`: runs that "
        "stopped at their time limit or were killed past it; they depend on the machine's speed, not only "
        "on the seed (the iteration caps decide the other rows). Figures are median "
        f"[25th, 75th percentile] over all runs of the method. `tension error`: the largest cable-tension error "
        "against the truth. Iterations are in each method's own unit (see 'What one iteration is'). "
        f"{zero_iteration_note(runs)} {describe_failures(runs)}"
    )
    return Section("summary", "Summary per method", text, table=summary_table(runs))
