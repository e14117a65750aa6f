"""The per-method summary table: how often each method finds the true pose, how accurately, at
what cost (medians with inter-quartile ranges)."""

from __future__ import annotations

from typing import Any

import pandas as pd

from .base import Section, describe_failures, median_iqr, method_order

FIGURES = (
    ("position error (m)", "position_error"),
    ("Delta", "delta"),
    ("iterations", "iterations"),
    ("nfev", "nfev"),
    ("wall time (s)", "wall_time"),
)


def summary_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per method: runs, success and convergence rates, median [IQR] of the FIGURES."""
    rows = []
    for method in method_order(runs):
        mine = runs[runs["method"] == method]
        row: dict[str, Any] = {
            "method": method,
            "runs": len(mine),
            "success rate": f"{mine['success'].astype(bool).mean():.0%}",
            "converged rate": f"{mine['converged'].astype(bool).mean():.0%}",
        }
        row |= {label: median_iqr(mine[column]) for label, column in FIGURES}
        rows.append(row)
    return pd.DataFrame(rows)


def build(runs: pd.DataFrame, meta: dict) -> Section:
    text = (
        "`success`: position error <= 1e-3 m, orientation error <= 1e-3 rad against the true pose, "
        "and inside the bounds. `converged`: the method's own stop rule, checked against the "
        "recomputed Delta; a run can converge and still miss the pose. Figures are median "
        f"[25th, 75th percentile] over all runs of the method. {describe_failures(runs)}"
    )
    return Section("summary", "Summary per method", text, table=summary_table(runs))
