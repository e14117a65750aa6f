"""A run's record: ``converged`` is checked against Delta recomputed from the answer, ``success``
against the truth."""

from __future__ import annotations

import dataclasses

import numpy as np

from benchmarks.records import solution_row
from benchmarks.runner import method_entries, plan_runs
from benchmarks.suites import load_suite
from methods.base import CONVERGED, Solution
from tests.toy_methods import Midpoint


def _spec():
    suite = load_suite("quick")
    return plan_runs(suite, method_entries(suite, [Midpoint]))[0]


def _solution(z, delta, judged_delta):
    return Solution(
        method="toy-midpoint", params={}, z=np.asarray(z), delta=delta, status=CONVERGED, success=True,
        message="", iterations=1, nfev=1, njev=0, wall_time=0.1, setup_time=0.0, history=[delta],
        history_nfev=[1], in_bounds=True, tolerance=1e-4, judged_delta=judged_delta,
    )


def test_a_claimed_convergence_with_a_large_recomputed_delta_is_not_converged():
    spec = _spec()
    wrong = np.array(spec.truth) + 0.05
    row = solution_row(spec, _solution(wrong, 0.0, 0.0))
    assert row["status"] == CONVERGED and not row["converged"] and not row["success"]
    assert row["delta"] > 1e-4


def test_the_truth_is_converged_and_successful():
    spec = _spec()
    row = solution_row(spec, _solution(spec.truth, 0.0, 0.0))
    assert row["converged"] and row["success"] and row["position_error"] == 0.0


class OwnJudge(Midpoint):
    """A method judging convergence by a residual of its own (as slack-aware methods do)."""

    name = "toy-own-judge"

    def judge_residual(self, problem, z):
        return np.zeros(1)


def test_a_method_with_its_own_residual_is_judged_by_it():
    spec = _spec()
    wrong = np.array(spec.truth) + 0.05
    own = dataclasses.replace(spec, factory=OwnJudge, method=OwnJudge.name)
    assert solution_row(own, _solution(wrong, 0.5, 1e-9))["converged"]
    assert not solution_row(own, _solution(wrong, 0.5, 0.5))["converged"]
    assert not solution_row(spec, _solution(wrong, 0.5, 1e-9))["converged"]
