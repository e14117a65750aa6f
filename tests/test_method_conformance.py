"""The conformance kit run over every registered method (methods/ and the entry points): adding
a method file gets it tested here without writing a test. The checks live in tests/conformance.py.
Also the contract itself: the run's clock and its meter."""

import numpy as np
import pytest

from methods.core import base
from methods.core.base import CONVERGED, MAX_ITERATIONS, MAX_SEED, TIME_LIMIT, Method, MethodError, Param, Progress
from methods.core.registry import available_methods
from problem.dk import DKProblem
from tests import conformance
from tests.paper_reference import PAPER_LENGTHS

METHODS = sorted(available_methods())


@pytest.mark.parametrize("check", conformance.ALL_CHECKS, ids=lambda check: check.__name__)
@pytest.mark.parametrize("name", METHODS)
def test_method_conforms_on_the_paper_case(name, check, paper):
    check(name, paper, PAPER_LENGTHS)


def test_the_kit_sees_the_papers_methods():
    assert {"paper-ga", "pygad", "casadi-ipopt", "scipy-lsq"} <= set(METHODS)


class _Clock:
    """A stand-in for time.perf_counter that moves only when told to."""

    def __init__(self):
        self.now = 1000.0

    def __call__(self):
        return self.now


class _Worker(Method):
    """Works 5 s of the fake clock per iteration and spends 100 s of it on paused bookkeeping."""

    name = "toy-worker"
    default_max_iterations = 3
    clock: _Clock

    def run(self, problem, rng, progress):
        while not progress.should_stop():
            with progress.paused():
                self.clock.now += 100.0
            self.clock.now += 5.0
            z = problem.bounds.lower + rng.random(problem.n_unknowns) * problem.bounds.width
            progress.offer(z, float(problem.batch_delta(z[None])[0]))
            progress.iteration_done()
        return progress.outcome("worked")


def test_the_clock_covers_the_methods_own_work_only(monkeypatch, paper):
    clock = _Clock()
    monkeypatch.setattr(base.time, "perf_counter", clock)
    method = _Worker()
    method.clock = clock
    solution = method.solve(DKProblem(paper, PAPER_LENGTHS), seed=0)
    assert solution.iterations == 3 and solution.status == MAX_ITERATIONS
    assert solution.wall_time == 15.0 and solution.overhead_time == 300.0


def test_the_meter_stops_at_the_cap_then_the_deadline_and_spreads_reported_evaluations(monkeypatch, paper):
    clock = _Clock()
    monkeypatch.setattr(base.time, "perf_counter", clock)
    problem = DKProblem(paper, PAPER_LENGTHS)
    progress = Progress(problem, max_iterations=2, time_limit=10.0)
    assert not progress.should_stop() and progress.stop_reason is None and progress.left == 2
    assert progress.should_stop(solved=True) and progress.stop_reason == CONVERGED
    progress.offer(np.ones(10), 3.0)
    progress.offer(np.zeros(10), 4.0)  # worse: not kept
    progress.iteration_done()
    clock.now += 10.0
    assert progress.should_stop() and progress.stop_reason == TIME_LIMIT
    progress.iteration_done()
    assert progress.should_stop() and progress.stop_reason == MAX_ITERATIONS and progress.left == 0
    np.testing.assert_array_equal(progress.best_z, np.ones(10))
    assert progress.history == [3.0, 3.0] and progress.history_nfev == [0, 0]
    progress.record_external(nfev=10, njev=4, since=0)
    assert problem.nfev == 10 and problem.njev == 4 and progress.history_nfev == [5, 10]


def test_one_step_offers_counts_and_answers_stop_by_the_methods_tolerance(paper):
    """Issue 25: ``step`` is offer + iteration_done + should_stop in one call; without ``solved``
    its stop rule is the best Delta below the method's tolerance given to the meter."""
    problem = DKProblem(paper, PAPER_LENGTHS)
    progress = Progress(problem, max_iterations=5, tol=1e-6)
    assert not progress.step(np.ones(10), 1e-3) and progress.iterations == 1 and progress.stop_reason is None
    population = np.stack([np.zeros(10), np.full(10, 2.0)])
    assert progress.step(population, np.array([5.0, 1e-7])) and progress.stop_reason == CONVERGED
    np.testing.assert_array_equal(progress.best_z, np.full(10, 2.0))
    assert progress.history == [1e-3, 1e-7] and progress.iterations == 2
    assert not progress.step(np.ones(10), 1.0, solved=False)  # the method's own rule replaces tol's
    assert progress.step(np.ones(10), 1.0, solved=True) and progress.stop_reason == CONVERGED


def test_a_run_hands_the_meter_the_methods_tolerance(paper):
    """``Method.solve`` gives the meter ``self.tol``, so that ``step``'s default rule is the judge's."""
    seen = []

    class Looser(Method):
        name = "toy-looser"
        params = {"tol": Param(1e-8, "tolerance", low=0.0, high=1e-4)}

        def run(self, problem, rng, progress):
            seen.append(progress.tol)
            return progress.outcome("looked")

    Looser(tol=1e-9).solve(DKProblem(paper, PAPER_LENGTHS), seed=0)
    assert seen == [1e-9]


def test_the_iteration_cap_is_set_in_one_place():
    """Issue 25: ``default_max_iterations`` sets the cap; ``cap_param`` only names the parameter the
    class adds to show it (after the method's own, or where an inherited one stands)."""

    class Capped(Method):
        name = "toy-capped"
        default_max_iterations = 7
        cap_param = "max_steps"
        params = {"x": Param(1.0, "a number")}

    class Longer(Capped):
        default_max_iterations = 9
        params = {**Capped.params, "y": Param(2.0, "another")}

    assert list(Capped.params) == ["x", "max_steps"] and Capped.params["max_steps"].help.startswith("step cap")
    assert Capped().max_iterations(base.Budget()) == 7 and Capped(max_steps=3).max_iterations(base.Budget()) == 3
    assert Capped.resolve_params({}, base.Budget(max_iterations=4))["max_steps"] == 4
    assert list(Longer.params) == ["x", "max_steps", "y"] and Longer().max_iterations(base.Budget()) == 9
    with pytest.raises(MethodError, match="max_steps"):
        Capped(max_steps=-1)


def test_every_local_method_gets_the_start_policy_before_its_own_params():
    """Issue 25: a LocalMethod declares only its own ``params``; ``start`` and ``restarts`` come first,
    and a redeclared one keeps its place with its own default."""
    from methods.core.local import START_PARAMS, LocalMethod

    class Own(LocalMethod):
        name = "toy-own"
        params = {"ftol": Param(1e-20, "stop below this"), "restarts": Param(3, "more starts", low=0)}

    assert list(Own.params) == [*START_PARAMS, "ftol"] and Own.params["restarts"].default == 3
    assert Own().config == {"start": "centre", "restarts": 3, "ftol": 1e-20}


@pytest.mark.parametrize("name", ["scipy-lsq", "newton", "casadi-ipopt"])
def test_a_local_methods_stepper_solves_a_step_from_the_previous_answer(name, paper):
    """Issue 25: tracking goes through ``LocalMethod.stepper`` (newton's is its compiled descent):
    from a start near the paper's equilibrium each reaches it, and reports its own work's time."""
    from methods.core.registry import make_method
    from problem import scoring
    from tests.paper_reference import EXACT_EQUILIBRIUM

    step = make_method(name).stepper(paper)
    previous = np.asarray(EXACT_EQUILIBRIUM, dtype=float) + np.r_[0.01, -0.01, 0.01, np.zeros(7)]
    z, seconds = step(np.asarray(PAPER_LENGTHS, dtype=float), previous)
    assert scoring.position_error(z, EXACT_EQUILIBRIUM) < 1e-6 and 0.0 < seconds < 10.0


def test_a_stepper_meters_each_step_as_a_run_is_metered(paper):
    """The step's meter has the method's cap and tolerance and the given budget's time limit, and
    the setup is done once, when the stepper is made."""
    from methods.core.local import LocalMethod

    seen = []

    class Recorder(LocalMethod):
        name = "toy-recorder"
        default_max_iterations = 7
        params = {"tol": Param(1e-9, "tolerance", low=0.0, high=1e-4)}

        def setup(self, robot):
            seen.append("setup")

        def solve_from(self, problem, z0, progress):
            seen.append((progress.max_iterations, progress.time_limit, progress.tol))
            return progress.outcome("looked", z=z0)

    step = Recorder().stepper(paper, base.Budget(time_limit=0.5))
    start = np.ones(paper.n_unknowns)
    for _ in range(2):
        z, _seconds = step(np.asarray(PAPER_LENGTHS, dtype=float), start)
        np.testing.assert_array_equal(z, start)
    assert seen == ["setup", (7, 0.5, 1e-9), (7, 0.5, 1e-9)]


@pytest.mark.parametrize(
    "value", [10**400, -(10**400), "1" + "9" * 400, 10**5000, 2**63], ids=["1e400", "-1e400", "text", "1e5000", "2**63"]
)
def test_an_integer_parameter_beyond_64_bits_is_a_method_error(value):
    with pytest.raises(MethodError, match="'n' must fit in 64 bits") as caught:
        Param(0, "a count").convert("n", value)
    assert len(str(caught.value)) < 120  # the value is shown cut, one short line
    assert Param(0, "a count").convert("n", 2**63 - 1) == 2**63 - 1


@pytest.mark.parametrize("value", [10**400, "1e999", float("nan")], ids=["int-1e400", "text-1e999", "nan"])
def test_a_float_parameter_beyond_the_float_range_is_a_method_error(value):
    with pytest.raises(MethodError, match="'x' must be finite"):
        Param(0.5, "a fraction", low=0.0, high=1.0).convert("x", value)


@pytest.mark.parametrize("seed", [-1, MAX_SEED + 1, 1.0, True, "3"])
def test_a_seed_that_is_not_a_non_negative_63_bit_integer_is_a_method_error(seed, paper):
    with pytest.raises(MethodError, match="seed must be an integer from 0 to 2\\*\\*63 - 1"):
        _Worker().solve(DKProblem(paper, PAPER_LENGTHS), seed=seed)


def test_the_largest_seed_runs(paper):
    method = _Worker()
    method.clock = _Clock()
    assert method.solve(DKProblem(paper, PAPER_LENGTHS), seed=MAX_SEED).iterations == 3
