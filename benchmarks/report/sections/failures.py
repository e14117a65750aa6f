"""Why methods fail: for each job where a method succeeds in fewer than half its runs, how those
runs ended and the likely cause the rows show.

A job is what :mod:`benchmarks.report.sections.jobs` ranks (all cases, then one robot's cases of one
scenario). Each unsuccessful run gets one cause, the first of :data:`CAUSES` its row shows (its
status, its message, its answer's feasibility and equilibrium label, its start policy); the table
names the most frequent. It also names a variant of the same method in the same job that did
better (``newton (start=random)`` beside ``newton``) and the jobs where the method is the one
recommended, so a winner on one suite that fails on another is seen at once.
"""

from __future__ import annotations

import json
import re
from typing import Any

import pandas as pd

from benchmarks.harness.labels import named_few
from benchmarks.report.base import Section, method_order
from benchmarks.report.groups import with_groups
from benchmarks.report.standing import ALL, job_groups, method_standing
from methods.core.status import CRASHED, ERROR, TIMEOUT

#: a method below this success rate on a job gets a row
MIN_RATE = 0.5
#: the prefix of the message the judge writes when it refuses a claim (methods.core.base.Method._checked_claim)
REFUSED = "solver claimed convergence but"
#: the causes a row can show, in the order they are tested
CAUSES = {
    ERROR: "raised an error",
    CRASHED: "its process crashed",
    TIMEOUT: "killed past its time limit",
    "time-limit": "stopped at its time limit",
    "max-iterations": "stopped at its iteration cap",
    "refused": "claimed convergence refused by the judge",
    "no-answer": "left no answer",
    "outside": "answers outside the bounds or with a negative tension",
    "no-root": "no root from its start policy",
    "gave-up": "its own stop rule never held (failed)",
    "elsewhere": "converged to another equilibrium",
    "missed": "converged away from the true pose",
}
#: equilibrium labels that say the answer is a root of the case other than the truth
OTHER_ROOTS = ("other-stable-feasible", "infeasible-root")


def base_method(method: str) -> str:
    """The registered name of a method label: ``newton`` for ``newton (start=random)`` or ``newton[start=random]``."""
    return re.split(r"[\[ ]", method, maxsplit=1)[0]


def _start_policy(params: str) -> str | None:
    """``start=..., restarts=...`` of a local method's run, or None for a method without a start policy."""
    values = json.loads(params) if isinstance(params, str) and params else {}
    if "start" not in values:
        return None
    return f"start={values['start']}, restarts={values.get('restarts', 0)}"


def cause_of(row: pd.Series) -> str:
    """The key in :data:`CAUSES` of an unsuccessful run's likely cause, from what its row records."""
    status = str(row["status"])
    if status in (ERROR, CRASHED, TIMEOUT, "time-limit", "max-iterations"):
        return status
    if status == "failed" and str(row.get("message", "")).startswith(REFUSED):
        return "refused"
    if pd.isna(row.get("position_error")):
        return "no-answer"
    if not bool(row.get("feasible")):
        return "outside"
    if status == "failed":
        return "no-root" if _start_policy(str(row.get("params", ""))) else "gave-up"
    return "elsewhere" if str(row.get("equilibrium", "")) in OTHER_ROOTS else "missed"


def _mix(values: pd.Series) -> str:
    """``"12 max-iterations, 3 failed"``: counts, most frequent first."""
    return ", ".join(f"{n} {value}" for value, n in values.value_counts().items())


def _likely_cause(failed: pd.DataFrame) -> str:
    """The most frequent cause of the unsuccessful runs with its count, and the start policy when it
    is the start policy's fault."""
    causes = failed.apply(cause_of, axis=1)
    top = str(causes.value_counts().index[0])
    text = f"{CAUSES[top]} ({int((causes == top).sum())} of {len(failed)})"
    if top == "no-root":
        policies = failed.loc[causes == top, "params"].map(_start_policy)
        text += f": {', '.join(dict.fromkeys(policies))}"
    return text


def _better_variant(job: pd.DataFrame, method: str, rate: float) -> str:
    """The best variant of ``method`` in the same job with a higher success rate, as ``name (rate)``, or ``-``."""
    base = base_method(method)
    variants = job[(job["method"] != method) & (job["method"].map(base_method) == base)]
    if variants.empty:
        return "-"
    rates = variants.groupby("method", sort=False)["success"].apply(lambda s: s.astype(bool).mean())
    best = rates.sort_values(ascending=False, kind="stable")
    return f"{best.index[0]} ({best.iloc[0]:.0%})" if best.iloc[0] > rate else "-"


def _recommended(runs: pd.DataFrame) -> dict[str, list[str]]:
    """Per method, the jobs (``robot/scenario``) where it is the recommended one."""
    wins: dict[str, list[str]] = {}
    for robot, scenario, job in job_groups(runs):
        if robot != ALL:
            wins.setdefault(str(method_standing(job).iloc[0]["method"]), []).append(f"{robot}/{scenario}")
    return wins


def failures_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per job and method with a success rate below :data:`MIN_RATE`.

    Parameters
    ----------
    runs : pandas.DataFrame
        Rows with ``robot`` and ``scenario`` columns and methods named with their start policy
        (:func:`benchmarks.report.groups.with_groups`).

    Returns
    -------
    pandas.DataFrame
        ``robot, scenario, method, success, statuses, likely cause, better variant,
        recommended for``; empty when every method reaches the rate everywhere.
    """
    wins = _recommended(runs)
    rows: list[dict[str, Any]] = []
    for robot, scenario, job in job_groups(runs):
        for method in method_order(job):
            mine = job[job["method"] == method]
            success = mine["success"].astype(bool)
            rate = float(success.mean())
            if rate >= MIN_RATE:
                continue
            rows.append({
                "robot": robot, "scenario": scenario, "method": method,
                "success": f"{int(success.sum())}/{len(mine)} ({rate:.0%})",
                "statuses": _mix(mine.loc[~success, "status"].astype(str)),
                "likely cause": _likely_cause(mine[~success]),
                "better variant": _better_variant(job, method, rate),
                "recommended for": named_few(wins.get(method, [])) or "-",
            })  # fmt: skip
    return pd.DataFrame(rows)


def build(runs: pd.DataFrame, meta: dict) -> Section | None:
    if runs.empty:
        return None
    table = failures_table(with_groups(runs, meta))
    if table.empty:
        return None
    text = (
        f"Each method that succeeded in fewer than {MIN_RATE:.0%} of its runs on a job (jobs as in 'Which method "
        "for which job'), with the statuses of its unsuccessful runs and the most frequent cause their rows show: "
        "stopped at its iteration cap or time limit; claimed convergence refused by the judge (Delta not below its "
        "tolerance, or outside the bounds); answers outside the bounds; no root from its start policy (a local "
        "method's own `failed` from the starts it had); converged to another equilibrium (by the `equilibrium` "
        "label) or away from the true pose. `better variant`: the same method with another start policy that did "
        "better on the job; `recommended for`: the jobs where this method is the one to use."
    )
    return Section("failures", "Why methods fail", text, table=table)
