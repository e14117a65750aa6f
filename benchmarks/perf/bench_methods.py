"""Cost of the methods on the paper case: GA generations at population 200, one solve of every
local method through ``Method.solve``, the layers of ``newton`` (fast path, one kernel call), and
the honest clock (the wall_time ``Method.solve`` records for newton against the solve itself)."""

from __future__ import annotations

import statistics
import time

import pytest

from methods.core.base import Budget
from methods.core.local import deterministic_start
from methods.core.registry import available_methods, make_method
from methods.newton import NewtonSolver

#: the GAs whose cost per generation is compared
GENETIC = ["paper-ga", "pygad"]
#: every registered method that does not evolve populations
LOCAL = [name for name, cls in available_methods().items() if cls.iteration_meaning != "generations"]
#: the honest clock's target: newton's recorded wall_time at most this times NewtonSolver.solve
HONEST_CLOCK_TARGET = 1.25
#: alternating pairs of the honest-clock measurement
HONEST_CLOCK_ROUNDS = 3000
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
    assert solution.converged, solution.message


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


def test_newton_honest_clock(benchmark, paper, paper_problem, capsys):
    """newton's recorded ``wall_time`` against ``NewtonSolver.solve`` on the same case and start.

    The two are measured alternately, each after a whole ``Method.solve`` (starts, judging,
    result), so that both meet the same state of the caches; the ratio of the medians is printed."""
    method = make_method("newton")
    method.solve(paper_problem, seed=0)
    solver = NewtonSolver(paper)
    start = deterministic_start(paper_problem)
    recorded: list[float] = []
    direct: list[float] = []

    def alternate() -> None:
        recorded.append(method.solve(paper_problem, seed=0).wall_time)
        method.solve(paper_problem, seed=0)
        began = time.perf_counter()
        solver.solve(paper_problem.lengths, start)
        direct.append(time.perf_counter() - began)

    benchmark.pedantic(alternate, rounds=HONEST_CLOCK_ROUNDS, iterations=1)
    ratio = statistics.median(recorded) / statistics.median(direct)
    verdict = "met" if ratio <= HONEST_CLOCK_TARGET else "missed"
    benchmark.extra_info.update(
        figure="honest-clock", recorded_s=statistics.median(recorded), direct_s=statistics.median(direct), ratio=ratio
    )
    with capsys.disabled():
        print(
            f"\nhonest clock: newton wall_time {statistics.median(recorded) * 1e6:.2f} us, NewtonSolver.solve "
            f"{statistics.median(direct) * 1e6:.2f} us (medians of {len(recorded)}): ratio {ratio:.2f}, "
            f"target <= {HONEST_CLOCK_TARGET} {verdict}"
        )
