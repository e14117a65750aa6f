"""The local methods beside wls on the weighted estimation problem of problem/sensors.py
(issue 24 item 2): casadi-ipopt (both formulations), newton as Gauss-Newton and energy-ipopt with
the pose sensors as a penalty recover the generating equilibrium from exact readings, and behave
as before without sensors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from methods.casadi_ipopt import CasadiIpopt
from methods.core.base import CONVERGED
from methods.energy_ipopt import EnergyIpopt
from methods.newton import Newton
from methods.wls import WeightedLeastSquares
from problem import model, scoring, sensors
from problem.dk import DKProblem
from problem.poses import generate_poses
from problem.robot import load_robot

#: IRMA-LAB's noise assumptions (../shared/real-robots.md), and 2 N for a load cell
SIGMAS = {"lengths": 0.01, "swivel": math.radians(3), "wrap": math.radians(3), "roll": math.radians(1),
          "pitch": math.radians(1), "yaw": math.radians(3), "loads": 2.0}
PULLEY_SET = ("lengths", "swivel", "inclinometer", "yaw")
LOADS_SET = ("lengths", "inclinometer", "loads")


def weighted_problem(robot, truth, sensor_set, noise_seed=None):
    """The weighted problem of ``sensor_set`` read at ``truth``: exact readings, or with Gaussian
    noise of SIGMAS drawn from ``noise_seed``."""
    values = sensors.measure(robot, truth, sensor_set)
    if noise_seed is not None:
        noise = {s: sensors.Noise(SIGMAS[sensors.QUANTITIES[s][0]]) for s in sensor_set}
        values = sensors.noisy_readings(values, noise, np.random.default_rng(noise_seed))
    measurements = sensors.make_measurements(robot, sensor_set, values, SIGMAS)
    return DKProblem(robot, values["lengths"], measurements=measurements)


def assert_truth(z, truth, robot, tol=1e-6):
    """Pose within ``tol`` (m, rad) of the truth, tensions within ``tol`` m g."""
    z = np.asarray(z)
    assert scoring.position_error(z, truth) < tol and scoring.orientation_error(z, truth) < tol, z - truth
    assert np.max(np.abs(z[6:] - truth[6:])) < tol * robot.weight, z[6:] - truth[6:]


@pytest.fixture(scope="module")
def irma():
    robot = load_robot("irma4u")
    return robot, [case.truth for case in generate_poses(robot, 2, 11)]


METHODS = [CasadiIpopt(), CasadiIpopt(formulation="equality"), Newton(), EnergyIpopt()]


@pytest.mark.parametrize("method", METHODS, ids=lambda m: f"{m.name}-{m.config.get('formulation', '')}")
def test_exact_readings_give_the_truth(irma, method):
    """From its default start each method converges to the generating equilibrium (1e-6 m, rad and
    m g) on IRMA4U with pulley encoders, inclinometer and yaw, and with an inclinometer and load
    cells; the same method object then solves the plain problem of the same lengths as a fresh
    one does, status, iterations and answer (the weighted NLPs leave the square problem's path
    untouched; casadi-ipopt's equality form fails on IRMA4U's plain problem as before,
    Infeasible_Problem_Detected)."""
    robot, truths = irma
    for truth in truths:
        for sensor_set in (PULLEY_SET, LOADS_SET):
            solution = method.solve(weighted_problem(robot, truth, sensor_set), seed=0)
            assert solution.status == CONVERGED, (sensor_set, solution.message)
            assert_truth(solution.z, truth, robot)
    lengths = sensors.measure(robot, truths[0], ("lengths",))["lengths"]
    after = method.solve(DKProblem(robot, lengths), seed=0)
    fresh = type(method)(**method.config).solve(DKProblem(robot, lengths), seed=0)
    assert after.status == fresh.status and after.iterations == fresh.iterations
    assert np.allclose(after.z, fresh.z, rtol=0, atol=1e-12 * robot.weight)


def test_noisy_readings(irma):
    """With IRMA-LAB's noise: newton (Gauss-Newton, from its balanced start) reaches wls's estimate
    within 1e-8 m and 1e-8 rad, casadi-ipopt's least-squares form within 1e-7 m and 1e-6 rad (the
    same chi-square minimum); casadi-ipopt's equality form (statics exact) lies
    within 1e-5 m and 1e-4 rad of it; energy-ipopt's answer is an equilibrium of the measured
    lengths, the one it finds without the sensors (IRMA4U has one), judged so."""
    robot, truths = irma
    for k, truth in enumerate(truths):
        problem = weighted_problem(robot, truth, PULLEY_SET, noise_seed=50 + k)
        reference = WeightedLeastSquares().solve(problem, seed=0)
        assert reference.status == CONVERGED
        gauss_newton = Newton().solve(problem, seed=0)
        assert gauss_newton.status == CONVERGED and "Gauss-Newton" in gauss_newton.message
        assert scoring.position_error(gauss_newton.z, reference.z) < 1e-8
        assert scoring.orientation_error(gauss_newton.z, reference.z) < 1e-8
        least_squares = CasadiIpopt().solve(problem, seed=0)
        assert least_squares.status == CONVERGED, least_squares.message
        assert scoring.position_error(least_squares.z, reference.z) < 1e-7
        assert scoring.orientation_error(least_squares.z, reference.z) < 1e-6
        equality = CasadiIpopt(formulation="equality").solve(problem, seed=0)
        assert scoring.position_error(equality.z, reference.z) < 1e-5
        assert scoring.orientation_error(equality.z, reference.z) < 1e-4
        assert np.max(np.abs(model.residual_at(robot, equality.z, problem.lengths)[-6:])) < 1e-9 * robot.weight
        guided = EnergyIpopt().solve(problem, seed=0)
        plain = EnergyIpopt().solve(DKProblem(robot, problem.lengths), seed=0)
        assert guided.status == plain.status == CONVERGED, guided.message
        assert scoring.position_error(guided.z, plain.z) < 1e-9 and scoring.orientation_error(guided.z, plain.z) < 1e-9
