"""Cost of the methods on the paper case: GA generations at population 200, one solve of every
local method through ``Method.solve``, and the layers of ``newton`` (fast path, one kernel call)."""

from __future__ import annotations

import pytest

from methods.base import Budget
from methods.local import deterministic_start
from methods.newton import NewtonSolver
from methods.registry import available_methods, make_method

#: the GAs whose generation cost issue 5 compares
GENETIC = ["paper-ga", "pygad"]
#: every registered method that does not evolve populations
LOCAL = [name for name, cls in available_methods().items() if cls.iteration_meaning != "generations"]
#: generations per GA run: one, and eleven, so that (t11 - t1) / 10 is one generation's cost
#: without the initial population and the per-run set-up (figures.py)
GENERATIONS = (1, 11)
POPULATION = 200


@pytest.mark.parametrize("generations", GENERATIONS)
@pytest.mark.parametrize("name", GENETIC)
def test_ga_run(benchmark, paper_problem, name, generations):
    """A GA run capped at ``generations`` generations (population 200, seed 0)."""
    method = make_method(name, population=POPULATION)
    budget = Budget(max_iterations=generations)
    method.solve(paper_problem, seed=0, budget=budget)  # set-up outside the timing
    benchmark.extra_info.update(figure="ga-run", method=name, generations=generations, population=POPULATION)
    solution = benchmark(method.solve, paper_problem, seed=0, budget=budget)
    assert solution.iterations == generations


@pytest.mark.parametrize("name", LOCAL)
def test_local_solve(benchmark, paper_problem, name):
    """One solve of the paper case from the lengths alone, through Method.solve (seed 0)."""
    method = make_method(name)
    method.solve(paper_problem, seed=0)  # set-up (NLP building, compilation) outside the timing
    benchmark.extra_info.update(figure="local-solve", method=name)
    solution = benchmark(method.solve, paper_problem, seed=0)
    assert solution.success, solution.message


def test_newton_fast_path(benchmark, paper, paper_problem):
    """newton's lower-level door: NewtonSolver.solve from the shared deterministic start."""
    solver = NewtonSolver(paper)
    start = deterministic_start(paper_problem)
    found = solver.solve(paper_problem.lengths, start)
    assert found.root
    benchmark.extra_info.update(figure="newton-fast-path", calls=found.calls, iterations=found.iterations)
    benchmark(solver.solve, paper_problem.lengths, start)


def test_newton_kernel_call(benchmark, paper, paper_problem):
    """One call of newton's compiled kernel (residual, Jacobian, tensions, step): the arithmetic
    of one iteration, plus one ctypes call."""
    solver = NewtonSolver(paper)
    solver.solve(paper_problem.lengths, deterministic_start(paper_problem))  # kernel at the root
    benchmark.extra_info.update(figure="newton-kernel", compiled=solver.kernel.compiled)
    benchmark(solver.kernel.call)
