"""The conformance kit: what every registered method must satisfy, as plain check functions.

``tests/test_method_conformance.py`` runs them for every method the registry finds, and
``tests/test_adding_a_method.py`` for the docs' example method, so a new method file is checked
without writing a test. Budgets are small: a GA gets a few dozen generations.
"""

from __future__ import annotations

import math

import numpy as np

from methods.core.base import MAX_ITERATIONS, STATUSES, TIME_LIMIT, Budget, Solution
from methods.core.registry import make_method, method_class
from problem import model
from problem.dk import DKProblem
from problem.robot import Robot

#: the iteration cap of the "small budget" runs (GA generations or solver iterations)
SMALL_CAP = 20
#: the wall-time limit of the time-limit check and the slack allowed past it (s)
TIME_LIMIT_S = 0.3
TIME_SLACK_S = 2.0


def check_well_formed(name: str, solution: Solution, problem: DKProblem) -> None:
    """Types, shapes, statuses, counters and history are sane, Delta is that of the answer, and
    convergence is never claimed with the judged residual above the tolerance or an answer
    outside the bounds."""
    cls = method_class(name)
    assert isinstance(solution, Solution)
    assert solution.method == name
    assert set(solution.params) == set(cls.params)
    assert solution.status in STATUSES
    assert solution.z.shape == (problem.n_unknowns,) and solution.z.dtype == float
    assert isinstance(solution.iterations, int) and solution.iterations >= 0
    assert solution.nfev > 0 and solution.njev >= 0
    assert solution.wall_time >= 0 and solution.setup_time >= 0 and solution.overhead_time >= 0
    assert solution.tolerance > 0
    assert len(solution.history) == len(solution.history_nfev) >= 1
    assert np.all(np.diff(solution.history) <= 0), "history must be the best Delta so far"
    assert np.all(np.diff(solution.history_nfev) >= 0) and solution.history_nfev[-1] <= solution.nfev
    if np.all(np.isfinite(solution.z)):
        # the numpy path of the equations, independent of the compiled one the verdict uses
        numpy_delta = float(model.deltas(problem.robot, solution.z, problem.lengths))
        assert math.isclose(solution.delta, numpy_delta, rel_tol=1e-6, abs_tol=1e-20)
    if solution.converged:
        assert solution.judged_delta < solution.tolerance
        assert solution.in_bounds and np.all(solution.tensions >= 0)
        assert problem.bounds.contains(solution.z)


def check_reproducible(name: str, robot: Robot, lengths: np.ndarray) -> None:
    """The same seed gives the same answer; the run is well formed."""
    runs = []
    for _ in range(2):
        problem = DKProblem(robot, lengths)
        solution = make_method(name).solve(problem, seed=3, budget=Budget(max_iterations=SMALL_CAP))
        check_well_formed(name, solution, problem)
        runs.append(solution)
    first, second = runs
    np.testing.assert_array_equal(first.z, second.z)
    assert (first.status, first.iterations, first.nfev, first.njev) == (
        second.status, second.iterations, second.nfev, second.njev
    )
    assert first.history == second.history


def check_iteration_cap(name: str, robot: Robot, lengths: np.ndarray) -> None:
    """With a cap of one iteration the method stops there and says so (unless it converged); a
    parameter holding the default cap shows the cap applied."""
    problem = DKProblem(robot, lengths)
    solution = make_method(name).solve(problem, seed=0, budget=Budget(max_iterations=1))
    check_well_formed(name, solution, problem)
    assert solution.iterations <= 1
    assert solution.converged or solution.status == MAX_ITERATIONS, (solution.status, solution.message)
    cap_param = method_class(name).cap_param
    assert cap_param is None or solution.params[cap_param] == 1


def check_time_limit(name: str, robot: Robot, lengths: np.ndarray) -> None:
    """With a short time limit and a huge iteration cap the method stops in time and says so
    (unless it converged). The limit applies to the run; one-off setup is timed apart."""
    problem = DKProblem(robot, lengths)
    method = make_method(name)
    solution = method.solve(problem, seed=0, budget=Budget(max_iterations=10**6, time_limit=TIME_LIMIT_S))
    check_well_formed(name, solution, problem)
    assert solution.wall_time < TIME_LIMIT_S + TIME_SLACK_S
    assert solution.converged or solution.status == TIME_LIMIT, (solution.status, solution.message)


ALL_CHECKS = (check_reproducible, check_iteration_cap, check_time_limit)
