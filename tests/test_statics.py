"""The cvxpy tension distribution certifies equilibria and respects the limits."""

import numpy as np

from problem import model
from problem.statics import TensionSolver


def test_certifies_the_paper_equilibrium_and_recovers_its_tensions(paper, the_paper_case):
    result = TensionSolver(paper).solve(the_paper_case.truth[:6])
    assert result.certified and result.residual < 1e-7
    np.testing.assert_allclose(result.tensions, the_paper_case.truth[6:], atol=1e-6)


def test_one_compiled_problem_serves_many_poses(any_robot):
    from problem.poses import generate_poses

    solver = TensionSolver(any_robot)
    for case in generate_poses(any_robot, 3, seed=2):
        result = solver.solve(case.truth[:6])
        assert result.certified
        np.testing.assert_allclose(result.tensions, case.truth[6:], atol=1e-5)


def test_a_pose_off_equilibrium_is_not_certified_and_tensions_stay_in_limits(paper):
    pose = np.array([1.5, 1.5, 1.5, 0.4, 0.0, 0.0])  # tilted level-centre pose: no balance
    result = TensionSolver(paper).solve(pose)
    assert not result.certified
    assert np.all(result.tensions >= paper.tension_min) and np.all(result.tensions <= paper.tension_max)
    w, w_g = model.wrench(paper, pose)
    assert abs(np.linalg.norm(w @ result.tensions + w_g) - result.residual) < 1e-9
