"""One meaning of ``converged``: the method's own stop rule held and the judge confirmed the answer.

The judge (:func:`problem.scoring.verdict`, by the method's ``tol``) only refuses a claim: a
method's own ``failed`` is recorded ``failed`` even when its answer lies within the judge's
tolerance (issue 22: a new method's ``failed`` at Delta ~6e-5 and a 1.5 cm pose error was
recorded ``converged``). A local method's starts are tried until one converges in that sense.
"""

from __future__ import annotations

import numpy as np
import pytest

from methods.core.base import CONVERGED, FAILED, MAX_TOLERANCE, Method, Outcome
from methods.core.local import LocalMethod
from problem import model
from problem.dk import DKProblem
from problem.poses import paper_case
from problem.robot import load_robot


@pytest.fixture(scope="module")
def paper():
    """The paper's robot and case (lengths and exact equilibrium)."""
    robot = load_robot("paper")
    return robot, paper_case(robot)


def _near_miss(robot, case) -> np.ndarray:
    """The true answer with its first tension off by 7.7 mN: Delta within the default tolerance
    1e-4 but above 1e-5, so a claim could pass the judge while the method itself said failed."""
    z = np.array(case.truth, dtype=float)
    z[6] += 7.7e-3
    r = model.residual_at(robot, z, case.lengths)
    assert 1e-5 < r @ r < MAX_TOLERANCE  # the premise of the tests below, checked independently
    return z


class SaysFailed(Method):
    """Returns a fixed answer with the status it is given (a method whose own rule did not hold)."""

    name = "toy-says-failed"
    answer: np.ndarray = np.zeros(0)
    status = FAILED

    def run(self, problem, rng, progress):
        r = problem.residual(self.answer)
        progress.offer(self.answer, float(r @ r))
        progress.iteration_done()
        return Outcome(self.answer, self.status, "my own stop rule did not hold")


class TwoStarts(LocalMethod):
    """From the first start: the near miss with its own ``failed``; from the next: the truth, converged."""

    name = "toy-two-starts"
    answers: tuple[np.ndarray, np.ndarray] = (np.zeros(0), np.zeros(0))

    def solve_from(self, problem, z0, progress):
        first = progress.iterations == 0
        z = self.answers[0] if first else self.answers[1]
        r = problem.residual(z)
        progress.offer(z, float(r @ r))
        progress.iteration_done()
        return Outcome(z, FAILED if first else CONVERGED, "near miss" if first else "root")


def test_a_methods_failed_within_the_tolerance_stays_failed(paper):
    robot, case = paper
    method = SaysFailed()
    method.answer = _near_miss(robot, case)
    solution = method.solve(DKProblem(robot, case.lengths), seed=0)
    assert solution.verdict.solved  # the judge alone would accept the answer ...
    assert solution.status == FAILED and not solution.converged  # ... but the method said failed
    assert solution.message == "my own stop rule did not hold"


def test_a_claim_the_judge_refuses_still_becomes_failed(paper):
    robot, case = paper
    method = SaysFailed()
    method.answer = np.array(case.truth, dtype=float) + 0.01
    method.status = CONVERGED
    solution = method.solve(DKProblem(robot, case.lengths), seed=0)
    assert solution.status == FAILED and "claimed convergence" in solution.message


def test_a_confirmed_claim_is_converged(paper):
    robot, case = paper
    method = SaysFailed()
    method.answer = np.array(case.truth, dtype=float)
    method.status = CONVERGED
    assert method.solve(DKProblem(robot, case.lengths), seed=0).status == CONVERGED


def test_local_starts_go_on_past_a_start_the_method_called_failed(paper):
    robot, case = paper
    method = TwoStarts(restarts=1)
    method.answers = (_near_miss(robot, case), np.array(case.truth, dtype=float))
    solution = method.solve(DKProblem(robot, case.lengths), seed=0)
    assert solution.status == CONVERGED and solution.iterations == 2  # the second start was tried
    np.testing.assert_allclose(solution.z, case.truth, atol=1e-12)


class Stalls(SaysFailed):
    """A solver that stopped for lack of progress and takes that, within its tolerance, as converged."""

    name = "toy-stalls"

    def run(self, problem, rng, progress):
        outcome = super().run(problem, rng, progress)
        return Outcome(outcome.z, self.stalled_status(problem, outcome.z, progress), "step below machine precision")


def test_a_stalled_solver_may_claim_convergence_within_its_tolerance_only(paper):
    robot, case = paper
    method = Stalls()
    method.answer = _near_miss(robot, case)
    assert method.solve(DKProblem(robot, case.lengths), seed=0).status == CONVERGED
    method.answer = np.array(case.truth, dtype=float) + 0.01
    assert method.solve(DKProblem(robot, case.lengths), seed=0).status == FAILED


@pytest.mark.parametrize("name", ["casadi-ipopt", "scipy-root"])
def test_bundled_solvers_that_stall_at_the_root_still_converge(name, paper):
    """On the paper's case IPOPT ends with Search_Direction_Becomes_Too_Small and hybr with its
    xtol stop, both at the root: their own stop rule says converged, as in the reference results."""
    from methods.core.registry import method_class

    robot, case = paper
    solution = method_class(name)().solve(DKProblem(robot, case.lengths), seed=0)
    assert solution.status == CONVERGED and solution.verdict.solved
    assert "Too_Small" in solution.message or "xtol" in solution.message  # the stop this rule is about
