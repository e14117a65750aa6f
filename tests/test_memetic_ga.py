"""memetic-ga: the paper GA plus an LM polish reaches the exact equilibrium where the plain GA stalls."""

import numpy as np
import pytest

from methods.core import base
from methods.core.base import CONVERGED, TIME_LIMIT, Budget, Progress
from methods.core.registry import make_method
from methods.memetic_ga import levenberg_marquardt
from problem import scoring
from problem.dk import DKProblem
from problem.poses import generate_poses
from tests.paper_reference import EXACT_EQUILIBRIUM, PAPER_LENGTHS


def test_paper_case_reaches_the_exact_equilibrium_of_the_notes(paper):
    sol = make_method("memetic-ga").solve(DKProblem(paper, PAPER_LENGTHS), seed=3, budget=Budget(max_iterations=500))
    assert sol.converged and sol.status == CONVERGED and sol.delta < 1e-20
    np.testing.assert_allclose(sol.z, EXACT_EQUILIBRIUM, atol=2e-7)


def test_exact_where_the_plain_ga_stalls_on_the_same_budget(paper):
    budget = Budget(max_iterations=300)
    for seed, case in enumerate(generate_poses(paper, 4, seed=21)):
        plain = make_method("paper-ga").solve(DKProblem(paper, case.lengths), seed=seed, budget=budget)
        memetic = make_method("memetic-ga").solve(DKProblem(paper, case.lengths), seed=seed, budget=budget)
        assert not plain.converged and plain.delta > 1e-5  # the paper's GA is nowhere near in 300 generations
        assert memetic.converged, (case.case_id, seed, memetic.message)
        assert scoring.position_error(memetic.z, case.truth) < 1e-8
        assert scoring.orientation_error(memetic.z, case.truth) < 1e-8


def test_same_seed_same_answer(paper):
    method = make_method("memetic-ga", polish_every=5)
    a = method.solve(DKProblem(paper, PAPER_LENGTHS), seed=11, budget=Budget(max_iterations=200))
    b = method.solve(DKProblem(paper, PAPER_LENGTHS), seed=11, budget=Budget(max_iterations=200))
    np.testing.assert_array_equal(a.z, b.z)
    assert a.iterations == b.iterations and a.nfev == b.nfev


def test_levenberg_marquardt_converges_quadratically_near_a_root_and_never_raises_delta(the_paper_case, paper):
    problem = DKProblem(paper, the_paper_case.lengths)
    rng = np.random.default_rng(0)
    near = the_paper_case.truth + rng.normal(scale=1e-3, size=(5, 10))
    start = problem.batch_delta(near)
    _, after_two = levenberg_marquardt(problem, near, 2)
    _, after_six = levenberg_marquardt(problem, near, 6)
    assert np.all(after_two < 1e-3 * start)
    assert np.all(after_six < 1e-24)
    far = paper.bounds.lower + rng.random((20, 10)) * paper.bounds.width
    _, polished = levenberg_marquardt(problem, far, 3)
    assert np.all(polished <= problem.batch_delta(far))


def test_polish_counts_its_evaluations(paper):
    problem = DKProblem(paper, PAPER_LENGTHS)
    levenberg_marquardt(problem, np.tile(EXACT_EQUILIBRIUM, (3, 1)), 4)
    assert problem.nfev == 3 * (1 + 4) and problem.njev == 3 * 4


@pytest.mark.parametrize("name", ["polish_every", "polish_count", "polish_steps"])
def test_polish_parameters_must_be_positive(name):
    with pytest.raises(ValueError, match=name):
        make_method("memetic-ga", **{name: 0})


def _jacobians_advance_the_clock(monkeypatch, problem, seconds):
    """A fake clock that moves ``seconds`` at every batch Jacobian of ``problem`` (the polish's work)."""
    clock = [0.0]
    monkeypatch.setattr(base.time, "perf_counter", lambda: clock[0])
    jacobian = problem.batch_jacobian

    def slow_jacobian(population):
        clock[0] += seconds
        return jacobian(population)

    monkeypatch.setattr(problem, "batch_jacobian", slow_jacobian)


def test_the_polish_takes_no_step_after_the_deadline(monkeypatch, paper):
    problem = DKProblem(paper, PAPER_LENGTHS)
    _jacobians_advance_the_clock(monkeypatch, problem, 2.0)
    progress = Progress(problem, max_iterations=10, time_limit=5.0)
    far = paper.bounds.lower + np.random.default_rng(3).random((3, 10)) * paper.bounds.width
    levenberg_marquardt(problem, far, 100, progress)
    assert problem.njev == 3 * 3  # steps begun at 0, 2 and 4 s; at 6 s the 5 s deadline has passed


def test_a_long_polish_ends_at_the_time_limit(monkeypatch, paper):
    problem = DKProblem(paper, PAPER_LENGTHS)
    _jacobians_advance_the_clock(monkeypatch, problem, 1.0)
    method = make_method("memetic-ga", population=50, polish_count=50, polish_steps=1000, tol=0.0)
    solution = method.solve(problem, seed=0, budget=Budget(max_iterations=5, time_limit=20.0))
    assert solution.status == TIME_LIMIT and solution.iterations == 0
    assert problem.njev == 20 * 50  # the polish of generation 0 stopped at the deadline, not after 1000 steps
