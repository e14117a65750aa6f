"""Which equilibrium each method reached, judged against every equilibrium of the case.

The ``equilibrium`` column (:mod:`benchmarks.harness.labels`) tells a wrong answer from
another valid equilibrium, which the errors against the generating pose cannot. The cases left
``unlabelled`` are named with why: labels turned off, a tracking run, or the oracle's reason
(:func:`benchmarks.harness.labels.unlabelled_reasons`, for the suite the folder ran).
"""

from __future__ import annotations

import pandas as pd

from benchmarks.harness.labels import UNLABELLED, named_few, unlabelled_reasons
from benchmarks.harness.plan import tracks
from benchmarks.report.base import Section, method_order
from benchmarks.report.suite_source import ran_suite
from benchmarks.suites.loading import Suite
from problem.equilibria.classify import LABELS

#: the reasons the report gives itself, when the oracle was not asked
LABELS_OFF = "labels were turned off (--no-labels)"
TRACKING = "a tracking run (its steps are not labelled)"
UNKNOWN = "not recorded (the suite that ran or this machine's label cache is not at hand)"
#: most case ids named per reason
SHOWN = 5

TEXT = (
    "Each answer matched to the nearest of all the case's equilibria (every real root of the all-taut "
    "equations and the equilibria with one or two slack cables, from `cdpr-bench equilibria`): "
    "`generating` is the case's own equilibrium; `other-stable-feasible` another stable equilibrium with "
    "tensions >= 0 inside the bounds (a valid answer the generating pose alone would call wrong); "
    "`infeasible-root` a root with a negative tension, outside the bounds or unstable; `none` no root "
    "within 0.02 m / 0.05 rad; `unlabelled` cases the oracle did not judge (named below with why). "
    "Shares of each method's runs."
)


def equilibrium_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per method: runs and the share of each label."""
    rows = []
    for method in method_order(runs):
        labels = runs.loc[runs["method"] == method, "equilibrium"].astype(str)
        row: dict[str, object] = {"method": method, "runs": len(labels)}
        row |= {label: f"{(labels == label).mean():.0%}" for label in (*LABELS, UNLABELLED)}
        rows.append(row)
    return pd.DataFrame(rows)


def _oracle_reasons(suite: Suite, wanted: set[str]) -> dict[str, str]:
    """The oracle's reason for each of the ``wanted`` case ids, from the cases it was given per robot."""
    reasons: dict[str, str] = {}
    for name, robot in suite.robots().items():
        mine = [case for case in suite.cases if not tracks(case) and suite.robot_of(case.case_id).name == name]
        if wanted & {case.case_id for case in mine}:
            reasons |= unlabelled_reasons(robot, mine)
    return reasons


def unlabelled_cases(runs: pd.DataFrame, meta: dict) -> dict[str, str]:
    """Why each case with an ``unlabelled`` run is unlabelled, by case id.

    Parameters
    ----------
    runs : pandas.DataFrame
        Rows of a results folder.
    meta : dict
        Its meta.json (the command, the suite).

    Returns
    -------
    dict of str to str
        Case id to reason, in the order the cases first appear.
    """
    rows = runs[runs["equilibrium"].astype(str) == UNLABELLED]
    cases = list(dict.fromkeys(rows["case_id"].astype(str)))
    if not cases:
        return {}
    if "--no-labels" in meta.get("command", []):
        return dict.fromkeys(cases, LABELS_OFF)
    steps = rows["steps"] if "steps" in rows.columns else pd.Series(float("nan"), index=rows.index)
    tracked = set(rows.loc[steps.notna(), "case_id"].astype(str))
    suite = ran_suite(meta)
    known = _oracle_reasons(suite, set(cases) - tracked) if suite is not None else {}
    return {case: TRACKING if case in tracked else known.get(case, UNKNOWN) for case in cases}


def describe_unlabelled(reasons: dict[str, str]) -> str:
    """One sentence per reason naming its cases (the first :data:`SHOWN`), or "" when every case is labelled."""
    grouped: dict[str, list[str]] = {}
    for case, why in reasons.items():
        grouped.setdefault(why, []).append(case)
    parts = [f"{len(ids)} case(s) ({named_few([f'`{c}`' for c in ids], SHOWN)}): {why}."
             for why, ids in grouped.items()]
    return f" **{UNLABELLED.capitalize()}:** " + " ".join(parts) if parts else ""


def build(runs: pd.DataFrame, meta: dict) -> Section | None:
    if "equilibrium" not in runs.columns:
        return None
    text = TEXT + describe_unlabelled(unlabelled_cases(runs, meta))
    return Section("equilibria", "Equilibrium reached", text, table=equilibrium_table(runs))
