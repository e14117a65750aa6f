"""How every method handles slack-cable cases (from ``cdpr-bench poses --slack``).

At such a case the realised equilibrium has one cable slack with zero tension. The paper's
formulation demands l_i(q) = l_i for every cable, so at the true pose the slack cable's length
residual is its extra length and Delta > 0 whatever the tensions: no method minimising Delta
can reach it. energy-ipopt (minimum potential energy with |L_i| <= l_i) represents it.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from benchmarks.report.base import Section, median_iqr, method_order
from problem.slack import slack_cable_of

TEXT = (
    "Cases whose true equilibrium has one slack cable (f = 0; `cdpr-bench poses --slack`). The paper's "
    "all-taut formulation cannot represent them: it requires every cable at its given length, so at the true "
    "pose the slack cable's extra length stays in Delta and no tension vector brings Delta to 0; methods "
    "that minimise Delta converge elsewhere or not at all. energy-ipopt minimises the potential energy with "
    "|L_i| <= l_i, so a cable may go slack, and is judged by the complementarity residual. `slack f`: the "
    "tension the method reports for the slack cable (N)."
)


def _slack_tension(z: object, cable: int) -> float:
    """The tension an answer ``z`` (the row's JSON) gives the slack cable; NaN for a run that left
    no answer (``[]``: an error, a timeout or a crash)."""
    answer = json.loads(z) if isinstance(z, str) and z else []
    return float(answer[6 + cable]) if len(answer) > 6 + cable else np.nan


def slack_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per method over the slack cases: success, convergence, errors, slack tension."""
    rows = []
    for method in method_order(runs):
        mine = runs[runs["method"] == method]
        slack_f = pd.Series(
            [_slack_tension(z, slack_cable_of(case)) for z, case in zip(mine["z"], mine["case_id"], strict=True)],
            dtype=float,
        )
        rows.append(
            {
                "method": method,
                "runs": len(mine),
                "success (pose found)": f"{mine['success'].astype(bool).mean():.0%}",
                "converged (own rule)": f"{mine['converged'].astype(bool).mean():.0%}",
                "position error (m)": median_iqr(mine["position_error"], "{:.2g}"),
                "tension error (N)": median_iqr(mine["tension_error"], "{:.2g}"),
                "slack f (N)": median_iqr(slack_f, "{:.2g}"),
                "Delta": median_iqr(mine["delta"]),
                "statuses": ", ".join(f"{k} {v}" for k, v in mine["status"].value_counts().items()),
            }
        )
    return pd.DataFrame(rows)


def build(runs: pd.DataFrame, meta: dict) -> Section:
    slack_runs = runs[[slack_cable_of(str(case)) is not None for case in runs["case_id"]]]
    if slack_runs.empty:
        return Section(
            "slack", "Slack-cable cases", "This suite has no slack-cable cases (see `cdpr-bench poses --slack`)."
        )
    return Section("slack", "Slack-cable cases", TEXT, table=slack_table(slack_runs))
