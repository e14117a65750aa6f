"""energy-ipopt on sagging cables: the catenary's energy terms in closed form against quadrature,
the total potential energy stationary at the suite's sagging equilibria, and the method solving
some of them from its own start."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import least_squares

from benchmarks.suites.loading import load_suite
from methods.core.registry import make_method
from problem import energy, model
from problem.cables import catenary_span
from problem.dk import DKProblem
from problem.ops import NumpyOps

#: (H, V, L0, EA, w): a taut rope, one whose attachment end pulls downwards (V < w L0), a soft one
CATENARIES = [(60.0, 30.0, 1.6, 2.0e5, 0.0589), (0.4, 0.05, 1.9, 2.0e5, 0.0589), (5.0, -2.0, 3.0, 50.0, 2.0)]


@pytest.fixture(scope="module")
def sagging_cases():
    suite = load_suite("standard")
    chosen = {}
    for case in suite.cases:
        robot = suite.robot_of(case.case_id)
        if robot.cables.sagging:
            chosen.setdefault(robot.name, []).append(case)
    return {name: (suite.robot_of(cases[0].case_id), cases) for name, cases in chosen.items()}


@pytest.mark.parametrize("horizontal, vertical, length, stiffness, weight", CATENARIES)
def test_catenary_energy_matches_quadrature(horizontal, vertical, length, stiffness, weight):
    def tension(s):
        return math.hypot(horizontal, vertical - weight * (length - s))

    def slope(s):  # dz/ds of the stretched element at the unstrained coordinate s from the attachment
        return (vertical - weight * (length - s)) / tension(s) * (1 + tension(s) / stiffness)

    def height(s):
        return quad(slope, 0, s, epsabs=1e-13, epsrel=1e-13)[0]

    strain, area = energy.catenary_energy(NumpyOps, horizontal, vertical, length, stiffness, weight)
    expected_strain = quad(lambda s: tension(s) ** 2 / (2 * stiffness), 0, length, epsabs=1e-13, epsrel=1e-13)[0]
    expected_area = quad(height, 0, length, epsabs=1e-13, epsrel=1e-13)[0]
    assert strain == pytest.approx(expected_strain, rel=1e-11)
    assert area == pytest.approx(expected_area, rel=1e-9, abs=1e-10)
    _, rise = catenary_span(NumpyOps, horizontal, vertical, length, stiffness, weight)
    assert height(length) == pytest.approx(rise, rel=1e-10, abs=1e-12)


def _reduced_energy(robot, pose, lengths, forces):
    """Pi at ``pose`` with each cable's (H, V) solved for its chord (from ``forces``)."""
    n = robot.n_cables
    chord = robot.anchors - model.attachment_world(robot, pose)
    solved = np.empty(2 * n)
    for i in range(n):
        args = (lengths[i], robot.cables.stiffness[i], robot.cable_weights[i])
        target = (math.hypot(*chord[i, :2]), chord[i, 2])
        fit = least_squares(lambda p, a=args, t=target: np.subtract(catenary_span(NumpyOps, *p, *a), t),
                            [forces[i], forces[n + i]], xtol=1e-15, ftol=1e-15, gtol=1e-15, method="lm")
        solved[i], solved[n + i] = fit.x
    return energy.total_potential_energy(robot, np.concatenate([pose, solved]), lengths)


@pytest.mark.parametrize("name", ["irma4u-sagging", "grab3-sagging"])
def test_the_total_potential_energy_is_stationary_at_a_sagging_equilibrium(name, sagging_cases):
    """Central differences of Pi(q), the forces eliminated per cable, vanish at the truth: its
    stationarity is the wrench balance the residual checks."""
    robot, cases = sagging_cases[name]
    case = cases[0]
    step = 1e-5
    gradient = np.empty(6)
    for j in range(6):
        offset = np.zeros(6)
        offset[j] = step
        up = _reduced_energy(robot, case.truth[:6] + offset, case.lengths, case.truth[6:])
        down = _reduced_energy(robot, case.truth[:6] - offset, case.lengths, case.truth[6:])
        gradient[j] = (up - down) / (2 * step)
    assert np.max(np.abs(gradient)) < 1e-6 * robot.weight, gradient


@pytest.mark.parametrize("name", ["irma4u-sagging", "grab3-sagging"])
def test_the_energy_minimum_near_the_truth_is_the_truth(name, sagging_cases):
    robot, cases = sagging_cases[name]
    case = cases[1]
    nlp = energy.SaggingEnergyNLP(robot)
    result = nlp.solve(case.lengths, case.truth[:6] + np.r_[2e-3, -2e-3, 1e-3, 1e-3, -1e-3, 1e-3])
    assert result.solved
    np.testing.assert_allclose(result.z[:6], case.truth[:6], rtol=0, atol=1e-8)  # m, rad
    np.testing.assert_allclose(result.z[6:], case.truth[6:], rtol=0, atol=1e-6)  # N
    assert result.energy == pytest.approx(energy.total_potential_energy(robot, result.z, case.lengths), rel=1e-12)


@pytest.mark.parametrize("name, index", [("irma4u-sagging", 0), ("irma4u-sagging", 30), ("grab3-sagging", 5)])
def test_energy_ipopt_solves_sagging_cases_of_the_suite(name, index, sagging_cases):
    """From its own start (hanging_start, straight cables' forces): 30 is an edge case, one cable
    nearly slack."""
    robot, cases = sagging_cases[name]
    case = cases[index]
    solution = make_method("energy-ipopt").solve(DKProblem(robot, case.lengths), seed=0)
    assert solution.converged and solution.delta < 1e-12, solution.message
    np.testing.assert_allclose(solution.z[:6], case.truth[:6], rtol=0, atol=1e-8)
    assert "total potential energy" in solution.message
