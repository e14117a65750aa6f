"""The ``equilibrium`` column of a run's row: which equilibrium of its case the answer reached.

Labels come from :func:`problem.equilibria.classify_answer` (generating / other-stable-feasible
/ infeasible-root / none). The runner adds the column in the main process as rows come back
(:func:`with_equilibrium`), outside every run's timed section and kill deadline; the full
equilibrium set of a case is computed once, in a helper process (cached by robot object and
lengths). ``n/a`` marks cases the oracle cannot judge: a
robot without stored start roots (computing them would take minutes inside a timed run), a
robot it does not support, or degenerate lengths.
"""

from __future__ import annotations

import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from functools import lru_cache
from typing import Any

import numpy as np

from problem.equilibria import EquilibriumSet, all_equilibria, classify_answer
from problem.equilibria.classify import NONE
from problem.equilibria.polynomial import UnsupportedRobotError, check_supported
from problem.equilibria.startdata import cable_subsets, has_start_system
from problem.errors import CdprError
from problem.poses import Case
from problem.robot import Robot

NOT_AVAILABLE = "n/a"


def _oracle(robot: Robot, lengths: tuple[float, ...]) -> EquilibriumSet | None:
    """The case's equilibria, or None when the oracle cannot judge it (runs in the oracle process)."""
    try:
        check_supported(robot)
    except UnsupportedRobotError:
        return None
    if not all(has_start_system(robot, cables) for cables in cable_subsets(robot)):
        return None
    try:
        found = all_equilibria(robot, lengths)
    except CdprError:
        return None
    return None if found.degenerate else found


@lru_cache(maxsize=1)
def _oracle_process() -> ProcessPoolExecutor:
    """One helper process for the oracle: computing equilibria in the runner's own process was
    seen to perturb later same-seed results there in the last bit (pose generation in the same
    test session), so the runner's process only receives the finished sets."""
    return ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"))


@lru_cache(maxsize=1024)
def _equilibria(robot: Robot, lengths: tuple[float, ...]) -> EquilibriumSet | None:
    return _oracle_process().submit(_oracle, robot, lengths).result()


def equilibrium_label(robot: Robot, lengths: tuple[float, ...], answer: np.ndarray, truth: tuple[float, ...]) -> str:
    """The label of ``answer`` for the case (robot, lengths, truth), or ``n/a``."""
    found = _equilibria(robot, tuple(float(v) for v in lengths))
    if found is None:
        return NOT_AVAILABLE
    return classify_answer(found, np.asarray(answer, dtype=float), np.asarray(truth, dtype=float))




def with_equilibrium(row: dict[str, Any], robot: Robot, case: Case) -> dict[str, Any]:
    """``row`` with its ``equilibrium`` label (``none`` for a run that left no answer)."""
    answer = json.loads(row["z"]) if row.get("z") else []
    label = equilibrium_label(robot, tuple(case.lengths), np.asarray(answer), tuple(case.truth)) if answer else NONE
    return row | {"equilibrium": label}
