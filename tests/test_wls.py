"""The wls method (methods/wls.py) on the weighted estimation problem of problem/sensors.py: the
truth from noise-free readings, consistent chi-squares from noisy ones, and a sensor set that
settles pallet4's ambiguity."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmarks.suites.generate_sensors import AMBIGUOUS_SOLVED, AMBIGUOUS_START
from methods.core.base import CONVERGED
from methods.scipy_lsq import ScipyLeastSquares
from methods.wls import WeightedLeastSquares
from problem import model, scoring, sensors
from problem.dk import DKProblem
from problem.equilibria import all_equilibria
from problem.poses import equilibrium_at, generate_poses
from problem.robot import load_robot

#: IRMA-LAB's noise assumptions (../shared/real-robots.md), and 2 N for a load cell
SIGMAS = {"lengths": 0.01, "swivel": math.radians(3), "wrap": math.radians(3), "roll": math.radians(1),
          "pitch": math.radians(1), "yaw": math.radians(3), "loads": 2.0}


def _problem(robot, truth, sensor_set, noise_seed=None):
    """The weighted problem of ``sensor_set`` read at ``truth``: noise-free, or with Gaussian noise
    of SIGMAS from ``noise_seed``."""
    values = sensors.measure(robot, truth, sensor_set)
    if noise_seed is not None:
        noise = {s: sensors.Noise(SIGMAS[sensors.QUANTITIES[s][0]]) for s in sensor_set}
        values = sensors.noisy_readings(values, noise, np.random.default_rng(noise_seed))
    measurements = sensors.make_measurements(robot, sensor_set, values, SIGMAS)
    return DKProblem(robot, values["lengths"], measurements=measurements)


def _close(z, truth, tol):
    return bool(np.all(np.abs(np.asarray(z) - truth) <= tol * np.maximum(1.0, np.abs(truth))))


@pytest.fixture(scope="module")
def irma_cases():
    robot = load_robot("irma4u")
    return robot, generate_poses(robot, 5, 11)


def test_noise_free_readings_give_the_truth(irma_cases):
    """From the centre of the bounds, wls recovers the generating equilibrium to 1e-8 from exact
    readings (IRMA4U with pulley encoders, inclinometer and yaw; the paper robot with an
    inclinometer, yaw and load cells), and so does scipy-lsq on the same weighted problem."""
    robot, cases = irma_cases
    paper = load_robot("paper")
    runs = [(robot, case.truth, ("lengths", "swivel", "inclinometer", "yaw")) for case in cases[:2]]
    runs += [(paper, case.truth, ("lengths", "inclinometer", "yaw", "loads")) for case in generate_poses(paper, 1, 4)]
    for bot, truth, sensor_set in runs:
        for method in (WeightedLeastSquares(), ScipyLeastSquares()):
            solution = method.solve(_problem(bot, truth, sensor_set), seed=0)
            assert solution.status == CONVERGED, (method.name, solution.message)
            assert _close(solution.z, truth, 1e-8), (method.name, solution.z - truth)


def test_noisy_readings_give_a_consistent_chi_square(irma_cases):
    """With IRMA-LAB's noise the chi-square of the wls estimates is near its degrees of freedom
    (their ratio over five cases within a loose 0.4-1.8; 35 dof give it a spread of about 0.24),
    and the observed position errors match the predicted standard deviations (RMS ratio 0.4-2.5)."""
    robot, cases = irma_cases
    sensor_set = ("lengths", "swivel", "inclinometer", "yaw")
    chi, dof, errors, predicted = 0.0, 0, [], []
    for k, case in enumerate(cases):
        problem = _problem(robot, case.truth, sensor_set, noise_seed=100 + k)
        solution = WeightedLeastSquares().solve(problem, seed=0)
        assert solution.status == CONVERGED, solution.message
        stats = sensors.consistency(robot, solution.z, problem.lengths, problem.measurements)
        assert stats.chi_square == pytest.approx(float(problem.residual(solution.z) @ problem.residual(solution.z)))
        chi, dof = chi + stats.chi_square, dof + stats.dof
        errors.append(scoring.position_error(solution.z, case.truth))
        predicted.append(stats.position_sd)
    assert dof == 5 * 7
    assert 0.4 < chi / dof < 1.8
    assert 0.4 < math.sqrt(np.mean(np.square(errors)) / np.mean(np.square(predicted))) < 2.5


def test_inclinometer_settles_pallet4s_ambiguity():
    """A tilted pallet4 equilibrium (sampled position and yaw, the rest solved from the balance, as
    problem.poses does; seed 7's case 46 rounded: the sensors suite's ambiguous case) whose lengths
    have two stable, feasible equilibria (the oracle): their roll and pitch differ by tens of
    degrees, so with an inclinometer wls reaches the generating one from the centre of the bounds."""
    robot = load_robot("pallet4")
    truth = equilibrium_at(robot, np.array(AMBIGUOUS_START), AMBIGUOUS_SOLVED)
    assert scoring.stability(robot, truth).stable and scoring.is_feasible(robot, truth)
    physical = all_equilibria(robot, model.given_lengths(robot, truth)).physical
    others = [e.z for e in physical if scoring.position_error(e.z, truth) > 1e-6]
    assert len(physical) == 2 and len(others) == 1
    sensor_set = ("lengths", "inclinometer")
    read_true, read_other = (sensors.measure(robot, z, sensor_set) for z in (truth, others[0]))
    assert max(abs(read_true[q] - read_other[q]) for q in ("roll", "pitch")) > math.radians(20)
    solution = WeightedLeastSquares().solve(_problem(robot, truth, sensor_set), seed=0)
    assert solution.status == CONVERGED
    assert scoring.position_error(solution.z, truth) < 1e-8 and scoring.orientation_error(solution.z, truth) < 1e-8


def test_an_estimate_on_a_tension_bound_is_converged():
    """A load cell reading -1 N on the least loaded cable (lengths loosely, loads tightly weighted)
    puts the least-squares estimate on the bound f = 0: wls stops there converged, judged solved,
    where the chi-square's gradient is zero in every unknown no bound holds (f among the held)."""
    robot = load_robot("paper")
    truth = generate_poses(robot, 1, 4)[0].truth
    sensor_set = ("lengths", "loads")
    values = sensors.measure(robot, truth, sensor_set)
    k = int(np.argmin(truth[6:]))
    values["loads"][k] = -1.0
    measurements = sensors.make_measurements(robot, sensor_set, values, {"lengths": 0.05, "loads": 0.001})
    problem = DKProblem(robot, values["lengths"], measurements=measurements)
    solution = WeightedLeastSquares().solve(problem, seed=0)
    assert solution.status == CONVERGED and solution.verdict.solved, solution.message
    assert solution.z[6 + k] == 0.0
    # first-order optimality on the box (KKT): the gradient vanishes but where a bound holds z back
    gradient = problem.jacobian(solution.z).T @ problem.residual(solution.z)
    lower, upper = solution.z <= robot.bounds.lower, solution.z >= robot.bounds.upper
    held = (lower & (gradient > 0)) | (upper & (gradient < 0))
    assert held[6 + k] and np.max(np.abs(gradient[~held])) < 1e-6 * np.max(np.abs(gradient))
