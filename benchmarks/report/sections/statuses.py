"""How each method's runs ended: a count per status, every status always shown (a zero is news
too: no time limit was hit, nothing crashed)."""

from __future__ import annotations

import pandas as pd

from benchmarks.report.base import CONVERGED_MEANING, Section, method_order
from methods.core.base import STATUSES
from methods.core.status import CRASHED, ERROR, TIMEOUT

#: the methods' own statuses, then those the harness adds for a run that left no Solution
ALL_STATUSES = tuple(dict.fromkeys((*STATUSES, ERROR, TIMEOUT, CRASHED)))


def status_counts(runs: pd.DataFrame) -> pd.DataFrame:
    """Methods x statuses table of run counts (ALL_STATUSES, then any other status seen), with totals.

    Parameters
    ----------
    runs : pandas.DataFrame
        Rows of a results folder.

    Returns
    -------
    pandas.DataFrame
        One row per method: ``method``, a count per status, ``runs``.
    """
    seen = [s for s in dict.fromkeys(runs["status"].astype(str)) if s not in ALL_STATUSES]
    columns = [*ALL_STATUSES, *seen]
    counts = runs.groupby(["method", "status"]).size().unstack("status").reindex(columns=columns)
    counts = counts.reindex(method_order(runs)).fillna(0).astype(int)
    counts["runs"] = counts.sum(axis=1)
    return counts.rename_axis(None, axis=1).reset_index()


def build(runs: pd.DataFrame, meta: dict) -> Section | None:
    if runs.empty:
        return None
    text = (
        f"Runs per method by how they ended. {CONVERGED_MEANING} `max-iterations` and "
        "`time-limit`: its budget ran out; `failed`: it stopped without meeting its rule, or its claim was refused; "
        "`error`: it raised; "
        "`timeout`: the harness killed it past its time limit; `crashed`: its worker process died."
    )
    return Section("statuses", "Statuses per method", text, table=status_counts(runs))
