"""Square-system root finders (scipy-root, casadi-rootfinder) on a problem with sensors: its
weighted residual has more rows than unknowns, so they refuse it in one line with status
``failed`` instead of failing inside the library; without sensors they still solve."""

from __future__ import annotations

import math

import numpy as np
import pytest

from methods.core.base import FAILED
from methods.core.registry import make_method
from problem import sensors
from problem.dk import DKProblem
from problem.poses import generate_poses
from problem.robot import load_robot

#: IRMA-LAB's assumed noise (docs/sensors.md) for lengths and the inclinometer
SIGMAS = {"lengths": 0.01, "roll": math.radians(1), "pitch": math.radians(1)}


@pytest.fixture(scope="module")
def irma4u_case():
    robot = load_robot("irma4u")
    return robot, generate_poses(robot, 1, seed=3)[0]


@pytest.mark.parametrize("name", ["scipy-root", "casadi-rootfinder"])
def test_a_root_finder_refuses_an_over_determined_problem_naming_it(irma4u_case, name):
    robot, case = irma4u_case
    chosen = ("lengths", "inclinometer")
    values = sensors.measure(robot, case.truth, chosen)
    problem = DKProblem(robot, values["lengths"], measurements=sensors.make_measurements(robot, chosen, values, SIGMAS))
    solution = make_method(name).solve(problem, seed=0)
    assert solution.status == FAILED and not np.any(np.isfinite(solution.z))
    assert "\n" not in solution.message and "over-determined" in solution.message
    assert "lengths+inclinometer" in solution.message
    assert f"{robot.n_cables + 2 + 6} equations in {robot.n_unknowns} unknowns" in solution.message
    assert solution.iterations == 0 and problem.nfev == 0


@pytest.mark.parametrize("name", ["scipy-root", "casadi-rootfinder"])
def test_a_tracked_step_with_sensors_is_refused_and_one_without_is_solved(irma4u_case, name):
    robot, case = irma4u_case
    chosen = ("lengths", "inclinometer")
    values = sensors.measure(robot, case.truth, chosen)
    step = make_method(name).stepper(robot)
    refused, _ = step(values["lengths"], case.truth, sensors.make_measurements(robot, chosen, values, SIGMAS))
    solved, _ = step(case.lengths, case.truth + 1e-4)
    assert np.all(np.isnan(refused))
    assert np.allclose(solved, case.truth, atol=1e-7)
