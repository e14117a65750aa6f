"""The table behind the per-robot and per-scenario sections: each method's figures on one group
of cases (its success rate with a 95 % Wilson interval, its median time to success with a seeded
bootstrap interval, its median tension error)."""

from __future__ import annotations

import pandas as pd

from benchmarks.report.base import median_iqr, method_order
from benchmarks.report.intervals import median_with_interval, rate_with_interval


def split_table(runs: pd.DataFrame, column: str) -> pd.DataFrame:
    """One row per value of ``column`` and method, in order of appearance.

    Parameters
    ----------
    runs : pandas.DataFrame
        Rows with the ``column`` to split by (robot or scenario).
    column : str
        The column.

    Returns
    -------
    pandas.DataFrame
        Columns: the group, method, cases, runs, success [95% CI], median time to success [95% CI],
        tension error median [IQR].
    """
    rows = []
    order = method_order(runs)
    for value, group in runs.groupby(column, sort=False):
        for method in [m for m in order if m in set(group["method"])]:
            mine = group[group["method"] == method]
            success = mine["success"].astype(bool)
            rows.append(
                {
                    column: value,
                    "method": method,
                    "cases": mine["case_id"].nunique(),
                    "runs": len(mine),
                    "success [95% CI]": rate_with_interval(int(success.sum()), len(mine)),
                    "median time to success (s) [95% CI]": median_with_interval(
                        mine.loc[success, "wall_time"].to_numpy()
                    ),
                    "tension error (N)": median_iqr(mine["tension_error"], "{:.2g}"),
                }
            )
    return pd.DataFrame(rows)
