"""The mature libraries' methods (cma-es, scipy-de, nevergrad, scipy-root, casadi-rootfinder)
beyond the conformance kit: their batching, caps, seeding and the judge over their claims."""

import json

import numpy as np
import pandas as pd
import pytest

from benchmarks.report.sections import evaluations
from benchmarks.studies.equal_budget import method_budget
from methods.core.base import FAILED, MAX_ITERATIONS, Budget, MethodError
from methods.core.registry import available_methods, make_method
from problem import model
from problem.dk import DKProblem
from tests.paper_reference import EXACT_EQUILIBRIUM, PAPER_LENGTHS

MATURE = ("cma-es", "scipy-de", "nevergrad", "scipy-root", "casadi-rootfinder")


@pytest.fixture
def problem(paper):
    return DKProblem(paper, PAPER_LENGTHS)


def test_the_registry_finds_the_mature_methods():
    assert set(MATURE) <= set(available_methods())


@pytest.mark.parametrize("algorithm", ["hybr", "lm"])
def test_scipy_root_reaches_the_papers_exact_equilibrium(problem, algorithm):
    solution = make_method("scipy-root", algorithm=algorithm).solve(problem, seed=0)
    assert solution.converged
    np.testing.assert_allclose(solution.z, EXACT_EQUILIBRIUM, atol=1e-6)


def test_casadi_newton_claim_at_a_non_root_is_recorded_as_failed(problem):
    """CasADi's newton plugin, reused across runs, keeps a stale "success" status when it stops on
    its step test at a non-root: the judge must record such a run as failed."""
    method = make_method("casadi-rootfinder", start="random", restarts=0)
    for seed in range(300):
        solution = method.solve(problem, seed=seed)
        if "claimed convergence but Delta" in solution.message:
            break
    else:
        pytest.fail("newton never claimed success at a non-root")
    residual = model.residual_at(problem.robot, solution.z, PAPER_LENGTHS)
    assert residual @ residual > 1e-2  # not a root, by the equations themselves
    assert "success (stats success=False)" in solution.message
    assert solution.status == FAILED and not solution.converged


def test_scipy_de_evaluates_each_generation_in_one_batch_and_polish_only_improves(problem):
    cap = Budget(max_iterations=5)
    pure = make_method("scipy-de").solve(problem, seed=2, budget=cap)
    members = 15 * problem.n_unknowns
    assert pure.iterations == 5 and pure.nfev == members * 6  # the initial population and 5 generations
    polished = make_method("scipy-de", polish=True).solve(DKProblem(problem.robot, PAPER_LENGTHS), seed=2, budget=cap)
    assert polished.nfev > pure.nfev
    assert polished.delta < pure.delta


def test_cma_es_draws_from_the_runs_seed_only(problem):
    runs = []
    for global_seed in (1, 2):
        np.random.seed(global_seed)
        state = np.random.get_state()[1].copy()
        runs.append(make_method("cma-es").solve(DKProblem(problem.robot, PAPER_LENGTHS), seed=5,
                                                budget=Budget(max_iterations=30)))
        np.testing.assert_array_equal(np.random.get_state()[1], state)  # numpy's global state untouched
    np.testing.assert_array_equal(runs[0].z, runs[1].z)


@pytest.mark.parametrize("name", ["cma-es", "scipy-de"])
def test_evaluation_cap_stops_within_one_population(problem, name):
    solution = make_method(name, max_evaluations=500).solve(problem, seed=0)
    population = 10 if name == "cma-es" else 15 * problem.n_unknowns
    assert solution.status == MAX_ITERATIONS and "evaluation cap 500" in solution.message
    assert 500 <= solution.nfev < 500 + population


def test_nevergrad_asks_in_batches_within_its_budget_and_restores_nevergrad(problem):
    from nevergrad.optimization import metamodel, optimizerlib

    original = metamodel.learn_on_k_best
    solution = make_method("nevergrad", batch=20, max_evaluations=50).solve(problem, seed=0)
    assert solution.iterations == 3 and solution.nfev == 50  # 20 + 20 + the 10 left
    assert solution.status == MAX_ITERATIONS and "budget of 50 evaluations spent" in solution.message
    assert metamodel.learn_on_k_best is original and optimizerlib.learn_on_k_best is original


def test_nevergrad_batch_is_capped_where_the_time_limit_still_cuts(problem):
    # a batch of 100,000 asks ran past a 0.05 s limit by more than 20 s (found by the long property profile)
    with pytest.raises(MethodError, match="batch"):
        make_method("nevergrad", batch=100_000)
    solution = make_method("nevergrad", batch=1000).solve(problem, seed=0, budget=Budget(time_limit=0.05))
    assert solution.iterations == 1 and solution.nfev == 1000  # one batch, then the limit stops it
    assert solution.status == "time-limit"


def test_nevergrad_unknown_optimizer_is_refused(problem):
    with pytest.raises(MethodError, match="no optimiser 'NoSuchOptimizer'"):
        make_method("nevergrad", optimizer="NoSuchOptimizer").solve(problem, seed=0)


@pytest.mark.parametrize("name", ["paper-ga", "memetic-ga", "cma-es", "scipy-de"])
def test_equal_budget_caps_spend_about_the_budget(problem, name):
    budget = method_budget(name, 2000, repeats=1, time_limit=60.0)
    params = {**budget.params, "tol": 0.0}
    solution = make_method(name, **params).solve(problem, seed=1, budget=Budget(max_iterations=budget.max_iterations))
    if name == "paper-ga":
        assert solution.nfev == 2000
    else:  # within one generation (or memetic-ga's polish) of the budget
        assert 1800 <= solution.nfev < 2000 + 15 * problem.n_unknowns


def test_equal_budget_section_reports_only_equal_budget_folders():
    history = json.dumps([[0, 100, 1.0], [5, 1000, 1e-5]])
    runs = pd.DataFrame({
        "case_id": ["a", "b", "a", "b"], "method": ["x", "x", "y", "y"], "history": [history] * 4,
        "success": [True, False, False, False], "converged": [True, True, False, False],
        "delta": [1e-5, 2e-5, 0.1, 0.2], "nfev": [1000, 1200, 5000, 5000], "wall_time": [0.1, 0.2, 0.3, 0.4],
    })
    assert evaluations.build(runs, {"suite": {"name": "quick"}}) is None
    meta = {"suite": {"name": "quick-equal-budget"}, "methods": {"y": {"params": {"max_evaluations": 5000}}}}
    section = evaluations.build(runs, meta)
    assert "5,000 residual evaluations" in section.text
    table = section.table.set_index("method")
    assert table.loc["x", "success %"] == "50" and table.loc["x", "converged %"] == "100"
    assert table.loc["y", "success %"] == "0"
