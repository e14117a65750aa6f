"""Scoring and stability against direct checks."""

import numpy as np
import pytest

from problem import model, scoring
from problem.robot import Bounds
from problem.slack import generate_slack_cases
from tests.paper_reference import PAPER_LENGTHS, PAPER_STABILITY_EIGENVALUE


def test_euler_aliases_score_zero(the_paper_case):
    z = the_paper_case.truth
    alias = z.copy()
    alias[3:6] = [z[3] + np.pi, np.pi - z[4], z[5] + np.pi]
    assert not np.allclose(alias[3:6], z[3:6])
    assert scoring.orientation_error(alias, z) < 1e-12


def test_orientation_error_is_the_rotation_angle(the_paper_case):
    z = the_paper_case.truth
    for angle in (1e-6, 0.3, 2.5):
        turned = z.copy()
        rot = model.rotation_matrix(z[3:6]) @ model.rotation_matrix(np.array([0.0, 0.0, angle]))
        # extract Euler angles of rot (R = Rx Ry Rz): phi from r02, theta, psi from the rest
        phi = np.arcsin(rot[0, 2])
        turned[3:6] = [np.arctan2(-rot[1, 2], rot[2, 2]), phi, np.arctan2(-rot[0, 1], rot[0, 0])]
        assert scoring.orientation_error(turned, z) == pytest.approx(angle, rel=1e-6)


def test_position_and_tension_errors(the_paper_case):
    z = the_paper_case.truth
    moved = z + np.r_[0.003, -0.004, 0, 0, 0, 0, 0.1, -0.25, 0, 0]
    assert scoring.position_error(moved, z) == pytest.approx(0.005)
    assert scoring.tension_error(moved, z) == pytest.approx(0.25)


def test_feasibility_checks_bounds_and_tensions(paper, the_paper_case):
    z = the_paper_case.truth
    assert scoring.is_feasible(paper, z)
    slack = z.copy()
    slack[7] = -0.1
    assert not scoring.is_feasible(paper, slack)
    tilted = z.copy()
    tilted[4] = 1.2
    assert not scoring.is_feasible(paper, tilted)


def _project_to_lengths(robot, pose, lengths):
    """Minimum-norm Gauss-Newton correction back onto l(q) = lengths."""
    cm = model.casadi_model(robot)
    for _ in range(20):
        z = np.r_[pose, np.zeros(robot.n_cables)]
        gap = model.inverse_kinematics(robot, pose) - lengths
        pose = pose - np.linalg.pinv(np.array(cm.length_jacobian(z))) @ gap
    return pose


def test_paper_equilibrium_is_stable_and_moving_along_the_null_space_raises_the_platform(paper, the_paper_case):
    z = the_paper_case.truth
    stab = scoring.stability(paper, z)
    assert stab.classification == scoring.STABLE
    assert stab.min_eigenvalue == pytest.approx(PAPER_STABILITY_EIGENVALUE, abs=0.01)
    hess = np.array(model.casadi_model(paper).lagrangian_hessian(z, z[6:]))
    step = 1e-3
    for k in range(stab.null_space.shape[1]):
        direction = stab.null_space[:, k]
        for sign in (1, -1):
            moved = _project_to_lengths(paper, z[:6] + sign * step * direction, PAPER_LENGTHS)
            np.testing.assert_allclose(model.inverse_kinematics(paper, moved), PAPER_LENGTHS, atol=1e-12)
            rise = moved[2] - z[2]
            assert rise > 0
            # energy gained = second-order term of the Lagrangian along the manifold
            expected = 0.5 * step**2 * direction @ hess @ direction / paper.weight
            assert rise == pytest.approx(expected, rel=0.02)


def test_generated_equilibria_are_stable_on_every_robot(any_robot):
    from problem.poses import generate_poses

    for case in generate_poses(any_robot, 3, seed=1):
        assert scoring.stability(any_robot, case.truth).stable


def test_score_reports_every_figure(paper, the_paper_case):
    z = the_paper_case.truth
    figures = scoring.score(paper, z + 1e-4, z, PAPER_LENGTHS)
    assert figures["position_error"] == pytest.approx(np.sqrt(3) * 1e-4)
    assert figures["delta"] > 0 and figures["feasible"] and figures["stability"] == "stable"
    broken = scoring.score(paper, np.full(10, np.nan), z, PAPER_LENGTHS)
    assert broken["delta"] == np.inf and not broken["feasible"]


def test_verdict_at_the_truth_matches_the_numpy_equations_and_is_solved(paper, the_paper_case):
    z = the_paper_case.truth
    judged = scoring.verdict(paper, z + 1e-3, PAPER_LENGTHS, 1e-4)
    r = model.residuals(paper, z + 1e-3, PAPER_LENGTHS)  # the numpy path, independent of the compiled one
    assert judged.delta == pytest.approx(float(r @ r), rel=1e-10) == judged.judged_delta
    assert judged.length_residual == pytest.approx(np.linalg.norm(r[:4]), rel=1e-10)
    assert judged.wrench_residual == pytest.approx(np.linalg.norm(r[4:]), rel=1e-10)
    assert scoring.verdict(paper, z, PAPER_LENGTHS, 1e-4).solved
    assert not scoring.verdict(paper, z, PAPER_LENGTHS, 0.0).solved  # nothing is below a zero tolerance


def test_verdict_refuses_malformed_out_of_bounds_and_pushing_answers(paper, the_paper_case):
    z = the_paper_case.truth
    for bad in (np.full(10, np.nan), z[:9]):
        judged = scoring.verdict(paper, bad, PAPER_LENGTHS, 1e-4)
        assert judged.delta == np.inf and not judged.solved
    pushing = z.copy()
    pushing[7] = -0.1
    judged = scoring.verdict(paper, pushing, PAPER_LENGTHS, 1e9)
    assert not judged.tensions_admissible and not judged.solved
    box = Bounds(paper.bounds.lower, np.r_[z[:6] - 0.1, paper.bounds.upper[6:]])
    judged = scoring.verdict(paper, z, PAPER_LENGTHS, 1e-4, bounds=box)
    assert judged.judged_delta < 1e-4 and not judged.in_bounds and not judged.solved


def test_slack_aware_verdict_accepts_a_slack_equilibrium_the_all_taut_one_rejects(paper):
    case = generate_slack_cases(paper, 1, seed=3)[0]
    taut = scoring.verdict(paper, case.truth, case.lengths, 1e-12)
    slack = scoring.verdict(paper, case.truth, case.lengths, 1e-12, slack_aware=True)
    assert slack.delta == taut.delta > 1e-4
    assert slack.judged_delta < 1e-20 and slack.solved and not taut.solved


def test_true_pose_reached_is_both_tolerances_and_feasibility():
    at = (scoring.POSITION_TOLERANCE, scoring.ORIENTATION_TOLERANCE)
    assert scoring.true_pose_reached(*at, True)
    assert not scoring.true_pose_reached(*at, False)
    assert not scoring.true_pose_reached(np.nextafter(at[0], 1), at[1], True)
    assert not scoring.true_pose_reached(at[0], np.nextafter(at[1], 1), True)
