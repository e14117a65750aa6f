"""Tracking along trajectories (suites whose cases start one, e.g. ``--suite tracking``).

One run tracked a whole trajectory, each step warm-started from the previous answer; its row holds
the figures of ``cdpr-bench track --json`` (:func:`benchmarks.harness.tracking.tracking_row`).
Runs read by sensors (``--suite tracking-sensors``) have their own section,
:mod:`benchmarks.report.sections.tracking_sensors`.
"""

from __future__ import annotations

import pandas as pd

from benchmarks.report.base import Section, median_iqr, method_order
from benchmarks.report.tracking_rows import read_by_sensors, step_time, tracked_runs

TEXT = (
    "Each run tracked one trajectory, every step warm-started from the previous step's answer (a control "
    "loop). `steps`: steps tracked, summed over the runs; `median step` and `p99 step`: of the step times, "
    "median [IQR] over the runs; `within budget`: the share of steps that took at most the step budget; "
    "`max errors`: the largest position (m) and orientation (rad) error of any step against the true path; "
    "`jumps`: steps where the answer left the true path for another equilibrium branch, summed over the runs; "
    "`tracked`: runs that never left the path."
)


def tracking_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per method over its tracking runs."""
    rows = []
    for method in method_order(runs):
        mine = runs[runs["method"] == method]
        budgets = sorted({f"{b * 1e6:g} us" for b in mine["step_budget_s"].dropna()})
        rows.append(
            {
                "method": method,
                "runs": len(mine),
                "steps": f"{int(mine['steps'].sum()) if mine['steps'].notna().any() else 0}",
                "median step": step_time(mine["median_step_s"]),
                "p99 step": step_time(mine["p99_step_s"]),
                f"within budget ({', '.join(budgets) or '-'})": median_iqr(mine["within_budget"], "{:.0%}"),
                "max position error (m)": _largest(mine["position_error"]),
                "max orientation error (rad)": _largest(mine["orientation_error"]),
                "jumps": f"{int(mine['jumps'].sum())}" if mine["jumps"].notna().any() else "-",
                "tracked": f"{int(mine['success'].astype(bool).sum())} of {len(mine)}",
                "statuses": ", ".join(f"{k} {v}" for k, v in mine["status"].value_counts().items()),
            }
        )
    return pd.DataFrame(rows)


def _largest(values: pd.Series) -> str:
    finite = values.astype(float).dropna()
    return f"{finite.max():.2g}" if not finite.empty else "-"


def build(runs: pd.DataFrame, meta: dict) -> Section | None:
    tracked = tracked_runs(runs)
    tracked = tracked[~read_by_sensors(tracked)]
    if tracked.empty:
        return None
    return Section("tracking", "Tracking along trajectories", TEXT, table=tracking_table(tracked))
