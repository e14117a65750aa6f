"""One rule per budget value (methods/core/budget.py), whoever reads it: a method's ``Budget``, a
suite's budgets file and the command line's overrides accept and refuse the same values."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.formats.storage import ResultsError
from benchmarks.harness import plan, runner
from benchmarks.suites.loading import SuiteError, load_budgets, load_suite
from methods.core.base import Budget, MethodError

#: (value, accepted) of an iteration cap: 0 is a budget (a GA's initial population alone)
CAPS = [(0, True), (5, True), (np.int64(3), True), (-1, False), (1.5, False), (True, False)]
#: (value, accepted) of a time limit (s)
LIMITS = [(0.5, True), (2, True), (0, False), (-1.0, False), (float("inf"), False), (float("nan"), False)]


def _file_budget(tmp_path, key: str, value: object):
    """The [file] default budget of a budgets file that sets ``key`` to ``value`` (TOML-written)."""
    text = "nan" if value != value else "inf" if value == float("inf") else str(value).lower()
    path = tmp_path / "budgets.toml"
    path.write_text(f"[file]\n{key} = {text}\n")
    return load_budgets("file", path)[1]


def _accepts(make, error: type[Exception]) -> bool:
    """Whether ``make()`` builds, False when it raises ``error``."""
    try:
        make()
    except error:
        return False
    return True


@pytest.mark.parametrize(("cap", "accepted"), CAPS)
def test_a_method_budget_and_a_budgets_file_take_the_same_iteration_caps(tmp_path, cap, accepted):
    assert _accepts(lambda: Budget(max_iterations=cap), MethodError) is accepted
    if not isinstance(cap, np.integer):  # TOML has no numpy integers
        assert _accepts(lambda: _file_budget(tmp_path, "max_iterations", cap), SuiteError) is accepted


@pytest.mark.parametrize(("limit", "accepted"), LIMITS)
def test_a_method_budget_a_budgets_file_and_the_override_take_the_same_time_limits(tmp_path, limit, accepted):
    assert _accepts(lambda: Budget(time_limit=limit), MethodError) is accepted
    assert _accepts(lambda: _file_budget(tmp_path, "time_limit", limit), SuiteError) is accepted
    assert _accepts(lambda: plan.check_budget_overrides(None, limit), ResultsError) is accepted


def test_a_budgets_file_may_cap_a_method_at_zero_iterations(tmp_path):
    """The equal-budget study gives a GA 0 generations for 200 evaluations; a file could not say so."""
    assert _file_budget(tmp_path, "max_iterations", 0).max_iterations == 0


def test_the_refusal_names_the_file_table_and_key(tmp_path):
    with pytest.raises(SuiteError, match=r"\[file\]: 'max_iterations' must be an integer >= 0, got -1"):
        _file_budget(tmp_path, "max_iterations", -1)


def test_run_suite_checks_the_overrides_once(monkeypatch, tmp_path):
    """``--repeats`` / ``--time-limit`` are checked once per run, where they are applied."""
    calls = []
    checked = plan.check_budget_overrides
    monkeypatch.setattr(plan, "check_budget_overrides", lambda *args: calls.append(args) or checked(*args))
    monkeypatch.setattr(runner, "run_benchmark", lambda suite, entries, out, **kwargs: out)
    runner.run_suite(load_suite("quick"), ["scipy-lsq"], out=tmp_path / "out", repeats=2, time_limit=5.0)
    assert calls == [(2, 5.0)]
