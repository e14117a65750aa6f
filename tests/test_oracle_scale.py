"""The oracle at every scale (issue 27 item 8): the paper robot with every length multiplied by
k has the paper's equilibria with positions times k, the same rotations and the same cable
forces (the balances are homogeneous in the lengths). Before the oracle solved in a unit of
its own (problem.equilibria.units), k = 1e5 put every root "at infinity" (no solution,
complete: True), k = 1e3 lost them all, and k = 1e-3, 1e-5 called the lengths degenerate."""

import dataclasses

import numpy as np
import pytest

from problem import model
from problem.equilibria import all_equilibria
from problem.equilibria.units import length_scale, nondimensional
from problem.robot import Bounds
from tests.paper_reference import PAPER_LENGTHS


def _scaled(robot, k):
    per_unknown = np.ones(robot.n_unknowns)
    per_unknown[:3] = k
    return dataclasses.replace(
        robot, name=f"{robot.name}-x{k:g}", anchors=robot.anchors * k, attachments=robot.attachments * k,
        center_of_gravity=robot.center_of_gravity * k,
        bounds=Bounds(robot.bounds.lower * per_unknown, robot.bounds.upper * per_unknown),
        sampling_position_min=robot.sampling_position_min * k, sampling_position_max=robot.sampling_position_max * k)


@pytest.mark.parametrize("k", [1e5, 1e3, 1e-3, 1e-5])
def test_the_paper_robot_scaled_has_the_papers_equilibria_scaled(paper, k):
    truth = all_equilibria(paper, PAPER_LENGTHS, slack=False)
    robot = _scaled(paper, k)
    found = all_equilibria(robot, PAPER_LENGTHS * k, slack=False)
    assert found.complete and not found.degenerate and len(found.solutions) == len(truth.solutions) > 0
    expected = np.array([s.z for s in truth.solutions])
    expected[:, :3] *= k
    for root in found.solutions:
        gap = np.abs(expected - root.z)
        gap[:, :3] /= k  # positions compared in units of the robot's size
        assert np.min(gap.max(axis=1)) < 1e-8
        # and each is an equilibrium of the scaled robot itself, to rounding of its lengths
        residual = model.residual_at(robot, root.z, PAPER_LENGTHS * k)
        assert np.max(np.abs(residual[: paper.n_cables])) < 1e-12 * k
        assert root.residual == pytest.approx(np.max(np.abs(residual)), rel=1e-6, abs=1e-12 * k)
    assert {r.stability for r in found.solutions} == {r.stability for r in truth.solutions}
    assert sum(r.in_bounds for r in found.solutions) == sum(r.in_bounds for r in truth.solutions)


def test_the_unit_is_a_power_of_ten_that_leaves_robots_of_metres_alone(any_robot):
    assert length_scale(any_robot) == 1.0 and nondimensional(any_robot) is any_robot
    big = _scaled(any_robot, 1e5)
    assert length_scale(big) == 1e5
    np.testing.assert_allclose(nondimensional(big).anchors, any_robot.anchors, rtol=1e-15)
