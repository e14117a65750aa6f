"""Property: every registered method, given random parameters (typed or as command-line text,
in range or not) and a random small budget, is refused with a CdprError or returns a Solution;
a Solution that claims convergence holds an answer that solves the equations (checked here from
the residual of problem.model, not by the method's judge), and no run outlives its bound.

Parameter values inside a method's range are drawn from the cheap end of the range (a run must
take milliseconds here); the expensive ends are left to the benchmarks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from methods.core.base import MAX_TOLERANCE, Budget, MethodError, Param, Solution
from methods.core.registry import available_methods, make_method
from problem import model
from problem.dk import DKProblem
from problem.poses import paper_case
from problem.robot import load_robot
from problem.slack import generate_slack_cases
from tests.property_kit import bounded, examples, outcome

ROBOT = load_robot("paper")
CASES = [paper_case(ROBOT), *generate_slack_cases(ROBOT, 2, seed=4)]
#: largest integer drawn inside a range: keeps a run at milliseconds
CHEAP_INT_SPAN = 6
#: how far a converged answer may be from solving the equations, per component (Delta <= 1e-4)
SOLVED = math.sqrt(MAX_TOLERANCE)

junk = st.sampled_from(["", "abc", "nan", "inf", "-inf", "1e400", "None", "true", "[1]", "0x10", " 1 "])


def _valid(spec: Param) -> st.SearchStrategy:
    if spec.choices is not None:
        return st.sampled_from(spec.choices)
    if spec.kind is bool:
        return st.booleans()
    if spec.kind is int:
        low = int(spec.low) if spec.low is not None else 0
        high = int(spec.high) if spec.high is not None else low + CHEAP_INT_SPAN
        return st.integers(low, min(high, low + CHEAP_INT_SPAN))
    if spec.kind is float:
        low = spec.low if spec.low is not None else -1e3
        high = spec.high if spec.high is not None else 1e3
        edges = [low, high] + ([math.sqrt(low * high)] if low > 0 else [])
        return st.floats(low, high) | st.sampled_from(edges)
    return st.text(max_size=4)


def _invalid(spec: Param) -> st.SearchStrategy:
    wrong = [junk, st.none(), st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**400, 10**400)]
    if spec.low is not None:
        wrong.append(st.just(spec.low - 1) | st.floats(max_value=spec.low, exclude_max=True, allow_nan=False))
    if spec.high is not None:
        wrong.append(st.just(spec.high + 1) | st.floats(min_value=spec.high, exclude_min=True, allow_nan=False))
    return st.one_of(*wrong)


@st.composite
def method_params(draw, name: str) -> dict:
    specs = available_methods()[name].params
    params = {}
    for key in draw(st.lists(st.sampled_from(sorted(specs)), unique=True, max_size=len(specs))) if specs else []:
        value = draw(_invalid(specs[key]) if draw(st.integers(0, 9)) == 0 else _valid(specs[key]))
        params[key] = str(value) if draw(st.booleans()) and not isinstance(value, str) else value  # CLI text too
    if draw(st.integers(0, 19)) == 0:
        params[draw(st.sampled_from(["unknown", "Tol", "max_iterations"]))] = 1
    return params


def _mostly(good: list, bad: list) -> st.SearchStrategy:
    """One of ``good`` nine times in ten, else one of ``bad``."""
    return st.integers(0, 9).flatmap(lambda k: st.sampled_from(bad if k == 0 else good))


budgets = st.builds(
    dict,
    max_iterations=_mostly([0, 1, 2, 3, 5], [-1, 1.5, True, 10**30]),
    time_limit=_mostly([5.0], [0.0, -1.0, math.nan, math.inf, "5"]),
)


def _check_converged(solution: Solution, lengths: np.ndarray, slack_aware: bool) -> None:
    """A converged claim is an answer inside the bounds that solves the equations (a slack-aware
    method may leave a cable slack: no tension, not longer than its length)."""
    z, n = solution.z, ROBOT.n_cables
    r = model.residuals(ROBOT, z, lengths)
    gap, tensions = r[:n], z[6:]
    assert ROBOT.bounds.contains(z, tol=1e-6), f"converged outside the bounds: {z}"
    assert np.linalg.norm(r[n:]) <= SOLVED, f"converged out of balance: {r[n:]}"
    if slack_aware:
        assert np.all(gap <= SOLVED) and np.all((np.abs(gap) <= SOLVED) | (np.abs(tensions) <= SOLVED)), gap
    else:
        assert np.all(np.abs(gap) <= SOLVED), f"converged at wrong lengths: {gap}"


def _solve(name: str, params: dict, budget: dict, case_index: int):
    method = make_method(name, **params)
    return method.solve(DKProblem(ROBOT, CASES[case_index].lengths), seed=case_index, budget=Budget(**budget))


#: examples per method; these libraries' own start-up costs ~0.3 s a run, so they get fewer
EXAMPLES = {"pygad": 20, "nevergrad": 20}


@pytest.mark.parametrize("name", sorted(available_methods()))
def test_methods_return_a_solution_or_a_clean_error(name):
    @settings(max_examples=examples(EXAMPLES.get(name, 60)))
    @given(method_params(name), budgets, st.integers(0, len(CASES) - 1))
    def check(params, budget, case_index):
        with bounded(30):
            solution = outcome("method parameters", lambda: _solve(name, params, budget, case_index))
        if isinstance(solution, Solution) and solution.converged:
            _check_converged(solution, CASES[case_index].lengths, available_methods()[name].slack_aware)

    check()


def test_a_parameter_too_large_for_a_float_is_a_clean_error():
    from methods.core.base import MethodError

    with pytest.raises(MethodError):
        make_method("paper-ga", elitism=10**400)


# Single examples the properties once failed on (cma-es refused population 1, scipy-de mutation 2.0)
@pytest.mark.parametrize("name, params", [("cma-es", {"population": 1}), ("scipy-de", {"mutation": 2.0})])
def test_the_ends_of_a_parameter_range_run_or_are_refused_cleanly(name, params):
    if name not in available_methods():
        pytest.skip(f"{name} not installed")
    outcome("method parameters", lambda: _solve(name, params, {"max_iterations": 1, "time_limit": 5.0}, 0))


def test_a_population_beyond_the_range_is_refused_and_the_largest_keeps_to_the_time_limit():
    if "scipy-de" not in available_methods():
        pytest.skip("scipy-de not installed")
    with pytest.raises(MethodError, match="popsize"):
        make_method("scipy-de", popsize=1000)  # once ran 2 s past a 0.2 s limit; 10 000 did not return
    with bounded(10):
        solution = _solve("scipy-de", {"popsize": 100}, {"max_iterations": 1000, "time_limit": 0.2}, 0)
    assert solution.status in ("time-limit", "converged") and solution.wall_time < 2.0
