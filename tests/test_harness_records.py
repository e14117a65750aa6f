"""A run's record: ``converged`` is the method's claim verified by the verdict, ``success`` the
true pose reached, and ``params`` the resolved configuration whether the run finished or failed."""

from __future__ import annotations

import dataclasses
import json

import numpy as np

from benchmarks.records import ERROR, failure_row, solution_row
from benchmarks.runner import method_entries, plan_runs
from benchmarks.suites import load_suite
from methods.base import CONVERGED, FAILED, Budget, Method, Outcome
from methods.paper_ga import PaperGA
from problem import scoring
from problem.dk import DKProblem
from problem.slack import generate_slack_cases
from tests.toy_methods import Midpoint


def _spec(method=Midpoint):
    suite = load_suite("quick")
    return plan_runs(suite, method_entries(suite, [method]))[0]


class Claims(Method):
    """Claims convergence with whatever answer it is given."""

    name = "toy-claims"
    answer: np.ndarray = np.zeros(0)

    def run(self, problem, rng, progress):
        progress.offer(self.answer, 0.0)
        return Outcome(self.answer, CONVERGED, "trust me")


def _row(spec, answer):
    method = Claims()
    method.answer = np.asarray(answer, dtype=float)
    solution = method.solve(DKProblem(spec.robot, spec.lengths), seed=spec.seed)
    return solution, solution_row(spec, solution)


def test_a_claimed_convergence_with_a_wrong_answer_is_neither_converged_nor_successful():
    spec = _spec()
    wrong = np.array(spec.truth) + 0.05
    solution, row = _row(spec, wrong)
    assert row["status"] == FAILED and not row["converged"] and not row["success"]
    assert row["delta"] == solution.delta > 1e-4
    assert row["delta"] == scoring.verdict(spec.robot, wrong, np.asarray(spec.lengths), 1e-4).delta


def test_the_truth_is_converged_and_successful():
    spec = _spec()
    _, row = _row(spec, spec.truth)
    assert row["status"] == CONVERGED and row["converged"] and row["success"] and row["position_error"] == 0.0


def test_converged_is_not_success_when_the_answer_is_another_equilibrium():
    """A slightly moved truth claimed at a loose tolerance: the stop rule holds, the pose is wrong."""
    spec = _spec()
    moved = np.array(spec.truth)
    moved[0] += 0.01
    solution, row = _row(spec, moved)
    if solution.converged:  # Delta of a 1 cm move is below 1e-4 for the paper robot
        assert row["converged"] and not row["success"]
    assert row["position_error"] > scoring.POSITION_TOLERANCE


def test_failed_and_finished_rows_record_the_same_resolved_params():
    spec = dataclasses.replace(_spec(PaperGA), params={"pc": 0.5}, budget=Budget(max_iterations=3))
    solution = PaperGA(**spec.params).solve(DKProblem(spec.robot, spec.lengths), seed=spec.seed, budget=spec.budget)
    finished = json.loads(solution_row(spec, solution)["params"])
    failed = json.loads(failure_row(spec, ERROR, "boom", 0.1)["params"])
    assert finished == failed
    assert set(finished) == set(PaperGA.params) and finished["pc"] == 0.5
    assert finished["max_generations"] == 3  # the cap applied, not the default 20000


class SlackClaims(Claims):
    """Claims convergence, judged slack-aware (as energy-ipopt is)."""

    name = "toy-slack-claims"
    slack_aware = True


def test_a_claimed_convergence_with_a_pushing_cable_fails_and_says_why(paper):
    case = generate_slack_cases(paper, 1, seed=3)[0]
    pushing = case.truth.copy()
    pushing[6] = -1e-10  # the slack cable pushes, a hair inside the bounds' tolerance
    method = SlackClaims()
    method.answer = pushing
    solution = method.solve(DKProblem(paper, case.lengths), seed=0)
    assert solution.judged_delta < solution.tolerance and solution.in_bounds
    assert solution.status == FAILED and "negative tension" in solution.message
