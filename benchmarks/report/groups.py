"""The robot and the scenario of each run, for the tables that split the results by them.

A row names its robot and scenario when the runs have ``robot`` / ``scenario`` columns. Until
then they are read from what a results folder does record: the case ids the pose generators
write (``<robot>-s<seed>-<k>`` for random poses, ``<robot>-<tag>-s<seed>-<k>`` for a scenario,
the tag starting with the scenario's name: ``edge``, ``slack1``, ``noisy100um``; ``paper`` is
the paper's own case) and the suite's robot in meta.json, which names the robot the runs
used (a case id only names the robot its lengths were generated for). Ids a generator did not
write (a user's case file) get scenario ``-``.
"""

from __future__ import annotations

import json
import re

import pandas as pd

from problem.scenarios import SCENARIOS

#: the scenario label of the paper's own case
PAPER_CASE = "paper"
UNKNOWN = "-"

_GENERATED = re.compile(r"^(?P<head>.+)-s\d+-\d+$")


def parse_case_id(case_id: str) -> tuple[str | None, str]:
    """The robot (None if the id does not say) and the scenario a generated case id encodes."""
    if case_id == PAPER_CASE:
        return None, PAPER_CASE
    match = _GENERATED.match(case_id)
    if match is None:
        return None, UNKNOWN
    head = match["head"]
    # the rightmost "-<scenario><suffix>" with a lowercase/digit suffix ("slack1", "noisy100um")
    found = [
        (cut, name)
        for name in SCENARIOS
        for cut in [head.rfind(f"-{name}")]
        if cut > 0 and re.fullmatch(r"[0-9a-z]*", head[cut + len(name) + 1 :])
    ]
    if not found:
        return head, "random"
    cut, name = max(found)
    return head[:cut], name


def start_label(method: str, params: str) -> str:
    """The method's name, with ``(start=random)`` when its run started from a seeded random point
    rather than the default centre of the bounds (the start policy of the local methods), unless
    the name already says it (a suite's variant label, ``name[start=random]``)."""
    start = json.loads(params).get("start") if params else None
    if start in (None, "centre") or f"start={start}" in method:
        return method
    return f"{method} (start={start})"


def with_groups(runs: pd.DataFrame, meta: dict) -> pd.DataFrame:
    """``runs`` with ``robot`` and ``scenario`` columns (kept when present, else derived), and each
    method named with its start policy when that is not the default (:func:`start_label`).

    Parameters
    ----------
    runs : pandas.DataFrame
        Rows of a results folder.
    meta : dict
        Its meta.json (the suite's robot name).

    Returns
    -------
    pandas.DataFrame
        A copy with both columns filled and ``method`` relabelled.
    """
    suite_robot = meta.get("suite", {}).get("robot")
    parsed = [parse_case_id(str(c)) for c in runs["case_id"]]
    out = runs.copy()
    if "robot" not in out.columns:
        out["robot"] = [str(suite_robot or robot or UNKNOWN) for robot, _ in parsed]
    if "scenario" not in out.columns:
        out["scenario"] = [scenario for _, scenario in parsed]
    out["method"] = [start_label(str(m), str(p)) for m, p in zip(out["method"], out["params"], strict=True)]
    return out


def group_source(runs: pd.DataFrame, column: str) -> str:
    """How the report knows the runs' ``column`` (robot or scenario), for a table's caption."""
    if column in runs.columns:
        return f"from the runs' `{column}` column"
    if column == "robot":
        return "the suite's robot in meta.json (else the robot a generated case id names)"
    return "from the case ids the generators write (a user's own case ids give `-`)"
