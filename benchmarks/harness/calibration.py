"""A short calibration measurement of the machine, recorded in every run folder's meta.json.

Wall times of two folders are comparable only on the same machine at the same load. Before its
runs, a benchmark times a fixed set of reference solves (scipy-root and newton from the centre on
the first cases of the quick suite, each solve repeated and its fastest time kept): the ratio of
two folders' calibrations scales one folder's times to the other's machine
(:mod:`benchmarks.report.merge`). The calibration is not counted in any run's time.
"""

from __future__ import annotations

import time
from typing import Any

from benchmarks.suites.loading import load_suite
from methods.core.registry import method_class
from problem.dk import DKProblem

#: what is solved: the same for every folder, so two calibrations measure the same work
CALIBRATION_SUITE = "quick"
CALIBRATION_CASES = 6
CALIBRATION_METHODS = ("scipy-root", "newton")
#: each solve is repeated and its fastest time kept, the least disturbed by other work
CALIBRATION_REPEATS = 5


def _fastest_solve(method: Any, problem: DKProblem) -> float:
    """The fastest of CALIBRATION_REPEATS solves of ``problem`` by ``method``, in seconds."""
    times = []
    for _ in range(CALIBRATION_REPEATS):
        start = time.perf_counter()
        method.solve(problem, seed=0)
        times.append(time.perf_counter() - start)
    return min(times)


def calibrate() -> dict[str, Any]:
    """Time the reference solves on this machine now.

    Returns
    -------
    dict
        ``seconds`` (the sum of the fastest time of each solve: what two folders' ratio
        compares), ``solves`` (methods x cases), and what was solved (``suite``, ``cases``,
        ``methods``, ``repeats``), as meta.json's ``calibration`` records it.
    """
    suite = load_suite(CALIBRATION_SUITE)
    cases = suite.cases[:CALIBRATION_CASES]
    seconds = 0.0
    for name in CALIBRATION_METHODS:
        method = method_class(name)()
        for case in cases:
            problem = DKProblem(suite.robot_of(case.case_id), case.lengths)
            method.solve(problem, seed=0)  # the first solve pays the method's one-time set-up
            seconds += _fastest_solve(method, problem)
    return dict(
        seconds=seconds,
        solves=len(CALIBRATION_METHODS) * len(cases),
        suite=CALIBRATION_SUITE,
        cases=[case.case_id for case in cases],
        methods=list(CALIBRATION_METHODS),
        repeats=CALIBRATION_REPEATS,
    )
