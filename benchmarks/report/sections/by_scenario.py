"""Results per scenario (random, edge, ill-conditioned, ambiguous, slack, noisy, the paper's case):
each method's success and time on each kind of case."""

from __future__ import annotations

import pandas as pd

from benchmarks.report.base import Section
from benchmarks.report.groups import group_source, with_groups
from benchmarks.report.split_table import split_table


def build(runs: pd.DataFrame, meta: dict) -> Section | None:
    if runs.empty:
        return None
    grouped = with_groups(runs, meta)
    text = (
        "Each method on each scenario's cases (`paper`: the paper's own case; `-`: cases whose scenario the folder "
        "does not record). Success rate with its 95 % Wilson interval; median wall time of the successful runs with "
        "a seeded bootstrap 95 % interval; tension error median [IQR]. Scenario "
        f"{group_source(runs, 'scenario')}."
    )
    return Section("by_scenario", "Per scenario", text, table=split_table(grouped, "scenario"))
