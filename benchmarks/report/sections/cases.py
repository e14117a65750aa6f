"""The per-case table: for every case and method, how many runs succeeded and the median
position error, so hard cases (and methods that fail on them) stand out."""

from __future__ import annotations

import pandas as pd

from benchmarks.report.base import Section, method_order


def _cell(group: pd.DataFrame) -> str:
    wins = int(group["success"].astype(bool).sum())
    error = group["position_error"].astype(float).median()
    shown = "-" if pd.isna(error) else f"{error:.2g} m"
    return f"{wins}/{len(group)} · {shown}"


def case_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Cases (in suite order) x methods: "successes/runs · median position error"."""
    cells = {
        method: {case: _cell(group) for case, group in runs[runs["method"] == method].groupby("case_id", sort=False)}
        for method in method_order(runs)
    }
    table = pd.DataFrame(cells).reindex(list(dict.fromkeys(runs["case_id"])))
    table.index.name = "case"
    return table.fillna("-").reset_index()


def build(runs: pd.DataFrame, meta: dict) -> Section:
    text = "Each cell: runs that succeeded / runs, and the median position error against the true pose."
    return Section("cases", "Per case", text, table=case_table(runs))
