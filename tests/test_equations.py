"""The equations against independent truth: the paper's numbers, central differences, CasADi."""

import casadi as ca
import numpy as np
import pytest

from problem import model
from problem.robot import load_robot
from tests.paper_reference import EXACT_EQUILIBRIUM, PAPER_GA_ANSWERS, PAPER_LENGTHS, PAPER_LENGTHS_5_DIGITS, PAPER_POSE


def _random_points(robot, count, seed):
    """Points spread over the robot's bounds (angles, tensions) around its sampling box."""
    rng = np.random.default_rng(seed)
    z = rng.uniform(robot.bounds.lower, robot.bounds.upper, size=(count, robot.n_unknowns))
    z[:, :3] = rng.uniform(robot.sampling_position_min, robot.sampling_position_max, size=(count, 3))
    return z


def _given_lengths(robot, z):
    return model.inverse_kinematics(robot, z[:6]) * 1.01


def test_paper_pose_gives_the_paper_lengths(paper):
    lengths = model.inverse_kinematics(paper, PAPER_POSE)
    # the notes' five-digit values, and the paper's four decimals to within one unit of the last
    # (the paper prints 2.9890 for 2.98892, its pose being rounded itself)
    np.testing.assert_allclose(lengths, PAPER_LENGTHS_5_DIGITS, atol=5e-6)
    np.testing.assert_allclose(lengths, PAPER_LENGTHS, atol=1e-4)


def test_residual_vanishes_at_the_exact_equilibrium(the_paper_case, paper):
    np.testing.assert_allclose(the_paper_case.truth, EXACT_EQUILIBRIUM, atol=1e-7)
    r = model.residuals(paper, the_paper_case.truth, PAPER_LENGTHS)
    assert np.max(np.abs(r)) < 1e-12


def test_delta_of_the_paper_ga_answers_matches_the_notes(paper):
    for z, delta in PAPER_GA_ANSWERS:
        assert model.deltas(paper, z, PAPER_LENGTHS) == pytest.approx(delta, rel=0.05)


def test_rotation_is_a_proper_rotation_in_the_papers_order():
    angles = np.array([0.3, -0.5, 1.1])
    rot = model.rotation_matrix(angles)
    np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-14)
    assert np.linalg.det(rot) == pytest.approx(1.0)
    rx = np.array([[1, 0, 0], [0, np.cos(0.3), -np.sin(0.3)], [0, np.sin(0.3), np.cos(0.3)]])
    ry = np.array([[np.cos(-0.5), 0, np.sin(-0.5)], [0, 1, 0], [-np.sin(-0.5), 0, np.cos(-0.5)]])
    rz = np.array([[np.cos(1.1), -np.sin(1.1), 0], [np.sin(1.1), np.cos(1.1), 0], [0, 0, 1]])
    np.testing.assert_allclose(rot, rx @ ry @ rz, atol=1e-15)


@pytest.mark.parametrize("robot_name", ["paper", "gantry3", "hall6"])
def test_analytic_jacobian_matches_central_differences(robot_name):
    robot = load_robot(robot_name)
    points = _random_points(robot, 100, seed=11)
    lengths = _given_lengths(robot, points[0])
    jac = model.jacobians(robot, points)
    step = 1e-6
    eye = np.eye(robot.n_unknowns)
    for z, analytic in zip(points, jac, strict=True):
        forward = [model.residuals(robot, z + step * e, lengths) for e in eye]
        backward = [model.residuals(robot, z - step * e, lengths) for e in eye]
        numeric = (np.stack(forward, axis=1) - np.stack(backward, axis=1)) / (2 * step)
        scale = np.maximum(1.0, np.abs(numeric))
        assert np.max(np.abs(analytic - numeric) / scale) < 1e-6


def test_batched_equals_single_evaluation(any_robot):
    points = _random_points(any_robot, 25, seed=3)
    lengths = _given_lengths(any_robot, points[0])
    batch_r = model.residuals(any_robot, points, lengths)
    batch_j = model.jacobians(any_robot, points)
    batch_d = model.deltas(any_robot, points, lengths)
    for k, z in enumerate(points):
        np.testing.assert_allclose(batch_r[k], model.residuals(any_robot, z, lengths), rtol=0, atol=1e-14)
        np.testing.assert_allclose(batch_j[k], model.jacobians(any_robot, z), rtol=0, atol=1e-14)
        assert batch_d[k] == pytest.approx(model.deltas(any_robot, z, lengths), rel=1e-14)


def test_numpy_equals_casadi_evaluation(any_robot):
    cm = model.casadi_model(any_robot)
    # CasADi's algorithmic derivative of the residual is an independent check of the analytic one
    ad_jacobian = ca.Function("ad_jacobian", [cm.z, cm.lengths], [ca.jacobian(cm.residual_expr, cm.z)])
    points = _random_points(any_robot, 20, seed=5)
    lengths = _given_lengths(any_robot, points[0])
    for z in points:
        r_np = model.residuals(any_robot, z, lengths)
        j_np = model.jacobians(any_robot, z)
        np.testing.assert_allclose(np.array(cm.residual(z, lengths)).ravel(), r_np, rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.array(cm.jacobian(z)), j_np, rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.array(ad_jacobian(z, lengths)), j_np, rtol=0, atol=1e-11)
        np.testing.assert_allclose(model.residual_at(any_robot, z, lengths), r_np, rtol=0, atol=1e-12)


def test_wrench_matrix_reproduces_the_balance_rows(any_robot):
    z = _random_points(any_robot, 1, seed=8)[0]
    w, w_g = model.wrench(any_robot, z[:6])
    n = any_robot.n_cables
    np.testing.assert_allclose(w @ z[6:] + w_g, model.residuals(any_robot, z, np.ones(n))[n:], atol=1e-13)
