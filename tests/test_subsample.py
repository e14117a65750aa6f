"""A budget's ``cases_per_cell``: a slow method runs a seeded subsample of each cell of a suite.

A cell is a robot's cases of one scenario. The subsample must be a subset of each cell of the
asked size, chosen by the seed alone, and the plan must run the method on exactly those cases; the
budgets file refuses the keys misspelled or with values no plan could use, in one line.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections import Counter

import pytest

from benchmarks.cli import main
from benchmarks.harness.plan import count_runs, entry_cases, method_entries, plan_runs
from benchmarks.suites.loading import cell_of, load_budgets, load_suite, subsample
from methods.newton import Newton


@pytest.fixture(scope="module")
def quick():
    """The quick suite: the paper case (a cell of one) and a cell of 10 random cases of the paper robot."""
    return load_suite("quick")


def _cells(suite, cases):
    return Counter(cell_of(suite, case) for case in cases)


def test_the_subsample_is_a_seeded_subset_of_each_cell_of_the_asked_size(quick):
    kept = subsample(quick, 3, seed=11)
    assert _cells(quick, kept) == Counter({("paper", "paper"): 1, ("paper", "random"): 3})
    order = [case.case_id for case in quick.cases]
    assert [case.case_id for case in kept] == [i for i in order if i in {case.case_id for case in kept}]
    # the rank is the SHA-256 of "<seed>/<case_id>": recomputed here from the ids alone
    random_ids = [case.case_id for case in quick.cases if quick.scenarios[case.case_id] == "random"]
    lowest = sorted(random_ids, key=lambda i: hashlib.sha256(f"11/{i}".encode()).hexdigest())[:3]
    assert {case.case_id for case in kept} == {"paper", *lowest}
    assert [c.case_id for c in subsample(quick, 3, seed=11)] == [c.case_id for c in kept]
    assert {c.case_id for c in subsample(quick, 3, seed=12)} != {c.case_id for c in kept}
    assert subsample(quick, None, seed=11) == list(quick.cases) and subsample(quick, 50, seed=0) == list(quick.cases)


def test_a_cell_keeps_its_subsample_when_another_cell_changes(quick):
    fewer = dataclasses.replace(quick, cases=quick.cases[1:])  # the paper case's cell removed
    assert [c.case_id for c in subsample(fewer, 4, 3)] == [c.case_id for c in subsample(quick, 4, 3)][1:]


def test_the_plan_runs_a_subsampled_method_on_its_cases_only_and_meta_records_it(quick):
    budget = dataclasses.replace(quick.default_budget, repeats=2, cases_per_cell=2, subsample_seed=5)
    suite = dataclasses.replace(quick, budgets={"newton": budget})
    (entry,) = method_entries(suite, [Newton])
    plan = plan_runs(suite, [entry])
    chosen = {case.case_id for case in subsample(suite, 2, 5)}
    assert len(plan) == count_runs(suite, [entry]) == 2 * len(chosen) == 6
    assert {spec.case_id for spec in plan} == chosen == {case.case_id for case in entry_cases(suite, entry)}
    assert entry.describe()["cases_per_cell"] == 2 and entry.describe()["subsample_seed"] == 5
    assert "cases_per_cell" not in method_entries(quick, [Newton])[0].describe()


def test_the_standard_suite_runs_the_evolutionary_methods_on_a_subsample_of_every_cell():
    suite = load_suite("standard")
    cells = _cells(suite, suite.cases)
    budgets, _ = load_budgets("standard")
    for name in ("paper-ga", "pygad", "memetic-ga", "cma-es", "scipy-de", "nevergrad"):
        per_cell = budgets[name].cases_per_cell
        assert per_cell is not None and budgets[name].subsample_seed == 2026
        kept = _cells(suite, subsample(suite, per_cell, budgets[name].subsample_seed))
        assert kept == Counter({cell: min(per_cell, size) for cell, size in cells.items()}), name
    assert budgets["homotopy"].cases_per_cell is None


@pytest.mark.parametrize(
    "text, message",
    [
        ("[file]\ncases_per_cel = 2\n", "[file]: unknown key 'cases_per_cel' (did you mean 'cases_per_cell'?)"),
        ("[file.paper-ga]\nsubsample_sed = 2\n", "unknown key 'subsample_sed' (did you mean 'subsample_seed'?)"),
        ("[file.paper-ga]\ncases_per_cell = 0\n", "[file.paper-ga]: 'cases_per_cell' must be an integer >= 1, got 0"),
        ("[file]\ncases_per_cell = true\n", "[file]: 'cases_per_cell' must be an integer >= 1, got True"),
        ("[file]\nsubsample_seed = -1\n", "[file]: 'subsample_seed' must be an integer >= 0, got -1"),
        ("[file]\ncases_per_cell = 2.5\n", "'cases_per_cell' must be an integer >= 1, got 2.5"),
    ],
)
def test_a_misspelled_or_bad_subsample_key_is_refused_in_one_line(tmp_path, capsys, text, message):
    budgets = tmp_path / "budgets.toml"
    budgets.write_text(text)
    argv = ["run", "--suite", "quick", "--methods", "newton", "--budgets", str(budgets), "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and message in error and "Traceback" not in error
    assert not (tmp_path / "o").exists()
