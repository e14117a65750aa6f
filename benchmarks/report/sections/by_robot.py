"""Results per robot: each method's success and time on each robot's cases (shown when the
folder holds more than one robot; with one, the summary says it all)."""

from __future__ import annotations

import pandas as pd

from benchmarks.report.base import Section
from benchmarks.report.groups import group_source, with_groups
from benchmarks.report.split_table import split_table


def build(runs: pd.DataFrame, meta: dict) -> Section | None:
    grouped = with_groups(runs, meta)
    if grouped["robot"].nunique() < 2:
        return None
    text = (
        "Each method on each robot's cases. Success rate with its 95 % Wilson interval; median wall time of the "
        "successful runs with a seeded bootstrap 95 % interval; tension error median [IQR]. Robot "
        f"{group_source(runs, 'robot')}."
    )
    return Section("by_robot", "Per robot", text, table=split_table(grouped, "robot"))
