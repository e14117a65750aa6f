"""The four methods of the paper comparison against independent truth: the exact equilibrium of
the paper's rounded lengths (tests/paper_reference.py), generated equilibria of every bundled
robot (problem.poses), and the GA operators' defining properties (roulette frequencies, which
genes crossover exchanges); the shared start policy of the local methods."""

import numpy as np
import pygad
import pytest

from methods.core import base
from methods.core.base import MAX_ITERATIONS, TIME_LIMIT, Budget, MethodError
from methods.core.local import deterministic_start, random_starts, start_points
from methods.core.registry import make_method
from methods.paper_ga import PAPER_TOLERANCE, PaperGA, crossover_mask
from problem import scoring
from problem.dk import DKProblem
from problem.poses import generate_poses
from problem.robot import load_robot
from tests.conformance import check_well_formed
from tests.paper_reference import EXACT_EQUILIBRIUM, PAPER_LENGTHS

EXACT_SOLVERS = [
    ("scipy-lsq", {}),
    ("casadi-ipopt", {"formulation": "least-squares"}),
    ("casadi-ipopt", {"formulation": "equality"}),
]
GAS = ["paper-ga", "pygad"]


def assert_exact(solution, truth):
    assert solution.converged, solution.message
    assert solution.delta < 1e-20
    assert scoring.position_error(solution.z, truth) < 1e-8
    assert scoring.orientation_error(solution.z, truth) < 1e-8
    assert scoring.tension_error(solution.z, truth) < 1e-8


@pytest.mark.parametrize("name, params", EXACT_SOLVERS)
def test_local_solvers_reach_the_papers_exact_equilibrium(name, params, paper, the_paper_case):
    problem = DKProblem(paper, PAPER_LENGTHS)
    solution = make_method(name, **params).solve(problem, seed=0)
    check_well_formed(name, solution, problem)
    assert_exact(solution, the_paper_case.truth)
    np.testing.assert_allclose(solution.z, EXACT_EQUILIBRIUM, atol=5e-8)  # the notes print 7 digits
    assert scoring.stability(paper, solution.z).stable
    assert 0 < solution.iterations < 100 and solution.nfev >= solution.iterations


@pytest.mark.parametrize("name, params", EXACT_SOLVERS + [("scipy-lsq", {"algorithm": "lm"})])
@pytest.mark.parametrize("robot_name", ["gantry3", "hall6"])
def test_local_solvers_find_generated_equilibria(name, params, robot_name):
    robot = load_robot(robot_name)
    method = make_method(name, **params)
    for case in generate_poses(robot, 2, seed=5):
        problem = DKProblem(robot, case.lengths)
        solution = method.solve(problem, seed=0)
        check_well_formed(name, solution, problem)
        assert_exact(solution, case.truth)


def test_casadi_ipopt_builds_its_nlp_once_per_robot(paper, the_paper_case):
    method = make_method("casadi-ipopt")
    first = method.solve(DKProblem(paper, PAPER_LENGTHS), seed=0)
    other = generate_poses(paper, 1, seed=9)[0]
    second = method.solve(DKProblem(paper, other.lengths), seed=0)
    assert first.setup_time > 0 and second.setup_time == 0
    assert_exact(first, the_paper_case.truth)
    assert_exact(second, other.truth)  # the reused NLP took the new lengths as parameters


def test_casadi_counts_come_from_its_own_call_counters(paper):
    solution = make_method("casadi-ipopt", formulation="equality").solve(DKProblem(paper, PAPER_LENGTHS), seed=0)
    # every IPOPT iteration evaluates the constraints (residual) and their Jacobian at least once
    assert solution.nfev > solution.iterations and solution.njev >= solution.iterations


def test_lm_ignores_the_bounds_and_is_judged_for_it(paper):
    """From the deterministic start 'lm' wanders off to another stationary point; whatever it
    returns, convergence requires Delta below tolerance inside the bounds."""
    problem = DKProblem(paper, PAPER_LENGTHS)
    solution = make_method("scipy-lsq", algorithm="lm").solve(problem, seed=0)
    check_well_formed("scipy-lsq", solution, problem)
    assert solution.converged == (solution.delta < solution.tolerance and problem.in_bounds(solution.z))


def test_deterministic_start_is_the_centre_with_shared_weight(paper):
    problem = DKProblem(paper, PAPER_LENGTHS)
    np.testing.assert_allclose(deterministic_start(problem), [1.5, 1.5, 1.5, 0, 0, 0] + [0.3 * 9.8 / 4] * 4)


def test_random_starts_are_seeded_and_inside_the_bounds(paper):
    problem = DKProblem(paper, PAPER_LENGTHS)
    starts = random_starts(problem, np.random.default_rng(4), 50)
    assert starts.shape == (50, 10) and all(problem.in_bounds(z) for z in starts)
    np.testing.assert_array_equal(starts, random_starts(problem, np.random.default_rng(4), 50))


def test_restarts_recover_from_a_failing_start(paper, the_paper_case):
    """Unbounded 'lm' fails from the deterministic start; seeded restarts keep going until one
    start reaches the (unique feasible) equilibrium, and the answer is that best one."""
    problem = DKProblem(paper, PAPER_LENGTHS)
    single = make_method("scipy-lsq", algorithm="lm").solve(problem, seed=0)
    assert not single.converged
    solution = make_method("scipy-lsq", algorithm="lm", restarts=20).solve(problem, seed=0)
    assert_exact(solution, the_paper_case.truth)
    assert solution.iterations > single.iterations


@pytest.mark.parametrize("name", GAS)
def test_ga_delta_falls_and_the_cap_is_reported(name, paper):
    problem = DKProblem(paper, PAPER_LENGTHS)
    solution = make_method(name).solve(problem, seed=1, budget=Budget(max_iterations=40))
    check_well_formed(name, solution, problem)
    assert solution.status == MAX_ITERATIONS and not solution.converged
    assert solution.iterations == 40 and len(solution.history) == 40  # the best Delta after each generation
    assert solution.history[-1] < solution.history[0] / 10
    assert solution.delta == pytest.approx(solution.history[-1])
    assert solution.nfev == 41 * 200  # one evaluation per chromosome of generation 0 and each of 40 more
    assert solution.history_nfev == [200 * (k + 2) for k in range(40)]


@pytest.mark.parametrize("name", GAS)
def test_ga_seeds_reproduce_and_differ(name, paper):
    runs = [
        make_method(name, population=50).solve(
            DKProblem(paper, PAPER_LENGTHS), seed=s, budget=Budget(max_iterations=15)
        )
        for s in (7, 7, 8)
    ]
    np.testing.assert_array_equal(runs[0].z, runs[1].z)
    assert runs[0].history == runs[1].history
    assert not np.array_equal(runs[0].z, runs[2].z)


@pytest.mark.parametrize("name", GAS)
@pytest.mark.parametrize("robot_name", ["gantry3", "hall6"])
def test_gas_run_on_every_robot(name, robot_name):
    robot = load_robot(robot_name)
    case = generate_poses(robot, 1, seed=2)[0]
    problem = DKProblem(robot, case.lengths)
    solution = make_method(name, population=60).solve(problem, seed=0, budget=Budget(max_iterations=25))
    check_well_formed(name, solution, problem)
    assert solution.z.shape == (6 + robot.n_cables,) and problem.in_bounds(solution.z)
    assert solution.history[-1] < solution.history[0]


class _TruthAtGeneration(PaperGA):
    """paper-ga into whose population the exact equilibrium is planted at generation 5."""

    def after_evaluation(self, problem, population, delta, generation, rng):
        if generation == 5:
            population, delta = population.copy(), delta.copy()
            population[0], delta[0] = EXACT_EQUILIBRIUM, problem.batch_delta(EXACT_EQUILIBRIUM[None])[0]
        return population, delta


def test_paper_ga_stops_at_the_first_generation_below_the_papers_rule(paper):
    solution = _TruthAtGeneration().solve(DKProblem(paper, PAPER_LENGTHS), seed=0, budget=Budget(max_iterations=50))
    assert solution.converged and solution.iterations == 5 and solution.delta < PAPER_TOLERANCE
    assert all(h >= PAPER_TOLERANCE for h in solution.history[:-1]) and len(solution.history) == 5


def test_roulette_selects_in_proportion_to_fitness():
    ga = make_method("paper-ga")
    delta = np.array([1.0, 1.0 / 3.0, np.inf])  # fitness 1, 3, 0
    picks = ga._select(delta, 200_000, np.random.default_rng(0))
    shares = np.bincount(picks, minlength=3) / picks.size
    np.testing.assert_allclose(shares, [0.25, 0.75, 0.0], atol=0.005)


@pytest.mark.parametrize("scheme, exchanged", [("orientation-block", [3, 4, 5]), ("split-after-6", [6, 7, 8, 9])])
def test_crossover_exchanges_exactly_the_papers_genes(scheme, exchanged):
    ga = make_method("paper-ga", pc=1.0, crossover=scheme)
    population = np.arange(40, dtype=float).reshape(4, 10) + 100 * np.arange(4)[:, None]
    children = ga._breed(population, np.ones(4), 4, crossover_mask(10, scheme), np.random.default_rng(1))
    kept = [k for k in range(10) if k not in exchanged]
    for child in children:
        mother = np.flatnonzero(np.all(population[:, kept] == child[kept], axis=1))
        father = np.flatnonzero(np.all(population[:, exchanged] == child[exchanged], axis=1))
        assert mother.size == 1 and father.size == 1  # every gene block comes whole from one parent


def test_no_crossover_when_pc_is_zero():
    ga = make_method("paper-ga", pc=0.0)
    population = np.arange(60, dtype=float).reshape(6, 10)
    children = ga._breed(population, np.ones(6), 6, crossover_mask(10, "orientation-block"), np.random.default_rng(2))
    assert all(any(np.array_equal(child, row) for row in population) for child in children)


@pytest.mark.parametrize("mutation", ["uniform", "gaussian"])
def test_mutation_stays_in_range_and_follows_pm(mutation, paper):
    lower, width = paper.bounds.lower, paper.bounds.width
    children = np.tile((lower + paper.bounds.upper) / 2, (2000, 1))
    ga = make_method("paper-ga", pm=0.1, mutation=mutation)
    mutated = ga._mutate(children.copy(), lower, width, np.random.default_rng(3))
    changed = mutated != children
    assert changed.mean() == pytest.approx(0.1, abs=0.01)
    assert np.all(mutated >= lower) and np.all(mutated <= lower + width)
    none = make_method("paper-ga", pm=0.0)._mutate(children.copy(), lower, width, np.random.default_rng(3))
    np.testing.assert_array_equal(none, children)


def test_an_all_elite_population_never_changes(paper):
    """Elites pass unchanged: with elitism = population there are no offspring at all."""
    problem = DKProblem(paper, PAPER_LENGTHS)
    method = make_method("paper-ga", population=20, elitism=20)
    solution = method.solve(problem, seed=5, budget=Budget(max_iterations=10))
    check_well_formed("paper-ga", solution, problem)
    assert solution.iterations == 10 and len(set(solution.history)) == 1


@pytest.mark.parametrize(
    "name, params", [("pygad", {}), ("casadi-ipopt", {}), ("casadi-ipopt", {"formulation": "equality"})]
)
def test_solvers_are_silent(name, params, paper, capfd):
    """PyGAD's logging and IPOPT's banner/iteration output must not reach stdout or stderr."""
    make_method(name, **params).solve(DKProblem(paper, PAPER_LENGTHS), seed=0, budget=Budget(max_iterations=5))
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_start_policy_random_draws_the_first_start_from_the_seed(paper):
    problem = DKProblem(paper, PAPER_LENGTHS)
    config = {"start": "random", "restarts": 2}
    starts = start_points(problem, np.random.default_rng(6), config, deterministic_start(problem))
    np.testing.assert_array_equal(starts, random_starts(problem, np.random.default_rng(6), 3))
    centre = {"start": "centre", "restarts": 2}
    centred = start_points(problem, np.random.default_rng(6), centre, deterministic_start(problem))
    np.testing.assert_array_equal(centred[0], deterministic_start(problem))
    np.testing.assert_array_equal(centred[1:], starts[:2])


@pytest.mark.parametrize("name", ["scipy-lsq", "casadi-ipopt", "newton", "energy-ipopt"])
def test_every_local_method_solves_from_seeded_random_starts(name, paper, the_paper_case):
    problem = DKProblem(paper, PAPER_LENGTHS)
    method = make_method(name, start="random", restarts=10)
    first, again = (method.solve(problem, seed=4) for _ in range(2))
    np.testing.assert_array_equal(first.z, again.z)
    assert first.converged, first.message
    assert scoring.position_error(first.z, the_paper_case.truth) < 1e-6


def test_pygad_stops_at_the_deadline_once_its_parents_are_selected(monkeypatch, paper):
    clock = [0.0]
    monkeypatch.setattr(base.time, "perf_counter", lambda: clock[0])
    select = pygad.GA.roulette_wheel_selection
    selections = []

    def slow_selection(ga, fitness, num_parents):  # PyGAD's roulette: quadratic in the population
        clock[0] += 2.0
        selections.append(num_parents)
        return select(ga, fitness, num_parents)

    monkeypatch.setattr(pygad.GA, "roulette_wheel_selection", slow_selection)
    problem = DKProblem(paper, PAPER_LENGTHS)
    solution = make_method("pygad", tol=0.0).solve(problem, seed=0, budget=Budget(max_iterations=50, time_limit=3.0))
    # generation 1 selected at 2 s and finished; generation 2 selected at 4 s, past the 3 s limit, is
    # abandoned there, and PyGAD selects no parents again after its loop
    assert solution.status == TIME_LIMIT and solution.iterations == 1 and len(selections) == 2
    assert problem.nfev == 2 * 200


@pytest.mark.parametrize(
    "name, params, largest",
    [
        ("paper-ga", {"population": 10_001}, 10_000),
        ("paper-ga", {"elitism": 10_001}, 10_000),
        ("memetic-ga", {"polish_count": 10_001}, 10_000),
        ("pygad", {"population": 2001}, 2000),
        ("pygad", {"elitism": 2001}, 2000),
    ],
)
def test_ga_sizes_are_capped_where_a_time_limit_is_still_honoured(name, params, largest):
    (key,) = params
    with pytest.raises(MethodError, match=f"'{key}' must lie in \\[.*, {largest}\\]"):
        make_method(name, **params)
    assert make_method(name, **{key: largest}).config[key] == largest
