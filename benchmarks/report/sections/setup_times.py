"""Setup time per method: what a method spends before its first iteration (compiling a kernel,
building a CasADi graph), recorded apart from the solve in the ``setup_time`` column. A one-off
cost such as a first compile shows in the maximum, a per-run cost in the median."""

from __future__ import annotations

import pandas as pd

from benchmarks.report.base import Section, median_iqr, method_order


def setup_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per method: runs with a setup time, its median [IQR], maximum and sum, in seconds."""
    rows = []
    for method in method_order(runs):
        times = runs.loc[runs["method"] == method, "setup_time"].astype(float).dropna()
        rows.append(
            {
                "method": method,
                "runs timed": len(times),
                "setup time (s)": median_iqr(times),
                "max (s)": f"{times.max():.3g}" if len(times) else "-",
                "total (s)": f"{times.sum():.3g}" if len(times) else "-",
            }
        )
    return pd.DataFrame(rows)


def build(runs: pd.DataFrame, meta: dict) -> Section | None:
    if runs.empty:
        return None
    text = (
        "Seconds a method spent in its one-off setup for the robot, per run (`wall_time` does not include it). "
        "A method that caches its setup (a compiled kernel) pays it once per worker process, or not at all when "
        "the cache is warm: a large maximum over a zero median; runs that left no answer have no setup time."
    )
    return Section("setup_times", "Setup time per method", text, table=setup_table(runs))
