"""energy-ipopt: the potential-energy minimum recovers generated equilibria, the paper's exact
equilibrium, and slack-cable equilibria the all-taut equations cannot represent."""

import numpy as np
import pytest

from methods.core.base import CONVERGED, MAX_ITERATIONS, Budget
from methods.core.registry import make_method
from problem import energy, model, scoring
from problem.dk import DKProblem
from problem.poses import generate_poses
from problem.robot import load_robot
from problem.slack import generate_slack_cases
from tests.paper_reference import EXACT_EQUILIBRIUM, PAPER_LENGTHS


def _errors(z, truth):
    return scoring.position_error(z, truth), scoring.orientation_error(z, truth), scoring.tension_error(z, truth)


@pytest.fixture(scope="module")
def solver():
    return make_method("energy-ipopt")


def test_paper_case_reaches_the_exact_equilibrium_of_the_notes(paper, solver):
    sol = solver.solve(DKProblem(paper, PAPER_LENGTHS), seed=0)
    assert sol.converged and sol.status == CONVERGED
    # the notes print 7 digits
    np.testing.assert_allclose(sol.z, EXACT_EQUILIBRIUM, atol=2e-7)
    assert sol.delta < 1e-14  # all cables taut: the paper's Delta agrees with the judge
    assert sol.nfev > 0 and sol.njev > 0 and sol.iterations > 0


@pytest.mark.parametrize("robot_name", ["paper", "gantry3", "hall6"])
def test_recovers_the_generating_pose_of_random_equilibria(robot_name, solver):
    robot = load_robot(robot_name)
    for case in generate_poses(robot, 6, seed=11):
        sol = solver.solve(DKProblem(robot, case.lengths), seed=0)
        position, orientation, tension = _errors(sol.z, case.truth)
        assert sol.converged, (case.case_id, sol.message)
        assert position < 1e-6 and orientation < 1e-6, case.case_id
        assert tension < 1e-6 * robot.tension_max, case.case_id


@pytest.mark.parametrize("robot_name", ["paper", "hall6"])
def test_recovers_slack_equilibria_with_zero_tension_in_the_slack_cable(robot_name, solver):
    robot = load_robot(robot_name)
    for case in generate_slack_cases(robot, robot.n_cables, seed=5):
        slack = int(np.flatnonzero(case.truth[6:] == 0)[0])
        sol = solver.solve(DKProblem(robot, case.lengths), seed=0)
        position, orientation, tension = _errors(sol.z, case.truth)
        assert sol.converged, (case.case_id, sol.message)
        assert sol.tensions[slack] == 0.0
        assert np.all(np.delete(sol.tensions, slack) > 0)
        assert position < 1e-6 and orientation < 1e-6 and tension < 1e-6 * robot.tension_max, case.case_id
        # the paper's all-taut yardstick calls this physically right answer wrong
        assert sol.delta > 1e-4 and sol.judged_delta < sol.tolerance


def test_the_all_taut_judge_rejects_a_slack_equilibrium_the_complementarity_judge_accepts(paper, solver):
    case = generate_slack_cases(paper, 1, seed=3)[0]
    problem = DKProblem(paper, case.lengths)
    all_taut = model.residuals(paper, case.truth, case.lengths)
    assert np.sum(all_taut**2) > 1e-4
    judged = solver.judge(problem, case.truth)
    assert judged.judged_delta < 1e-20 and judged.solved and judged.delta == pytest.approx(np.sum(all_taut**2))
    assert not scoring.verdict(paper, case.truth, case.lengths, solver.tol).solved


def test_complementarity_residual_flags_tension_in_a_slack_cable_and_stretch(paper):
    case = generate_slack_cases(paper, 1, seed=3)[0]
    pulled = case.truth.copy()
    pulled[6] = 0.5  # cable 1 is the slack one (case 0): it cannot pull
    assert abs(energy.complementarity_residual(paper, pulled, case.lengths)[0]) > 0.04
    stretched = case.lengths.copy()
    stretched[1] -= 0.01  # a taut cable given shorter than the pose needs: stretched by 1 cm
    assert energy.complementarity_residual(paper, case.truth, stretched)[1] == pytest.approx(-0.01, abs=1e-12)


def test_hanging_start_stretches_no_cable(any_robot):
    for case in generate_poses(any_robot, 3, seed=2):
        start = energy.hanging_start(any_robot, case.lengths)
        assert np.all(model.inverse_kinematics(any_robot, start) <= case.lengths + 1e-12)


def test_iteration_cap_is_reported_and_not_a_success(paper):
    sol = make_method("energy-ipopt").solve(DKProblem(paper, PAPER_LENGTHS), seed=0, budget=Budget(max_iterations=2))
    assert sol.status == MAX_ITERATIONS and not sol.converged and sol.iterations <= 2


def test_restarts_are_seeded_and_keep_the_lowest_energy(paper):
    method = make_method("energy-ipopt", restarts=3)
    first = method.solve(DKProblem(paper, PAPER_LENGTHS), seed=7)
    again = method.solve(DKProblem(paper, PAPER_LENGTHS), seed=7)
    np.testing.assert_array_equal(first.z, again.z)
    assert len(first.history) == 4  # one point per start
    np.testing.assert_allclose(first.z, EXACT_EQUILIBRIUM, atol=2e-7)
