"""Method variants from the command line (issue 22): ``--methods "scipy-lsq,newton[start=random,
restarts=10]"`` runs each variant as an entry of its own, labelled and parametrised as the
budgets' ``variants`` are, and ``--budgets FILE.toml`` replaces the bundled budgets; bad names,
keys or values are refused, naming them, before anything runs."""

from __future__ import annotations

import csv
import dataclasses
import json

import pytest

from benchmarks.cli import main
from benchmarks.harness.plan import method_entries, plan_runs
from benchmarks.suites.loading import load_budgets, load_suite, suites_folder, with_method_variants
from methods.core.base import MethodError
from methods.core.registry import parse_method_list


@pytest.fixture(scope="module")
def one_case(tmp_path_factory):
    """A case file holding the quick suite's paper case only."""
    with open(suites_folder() / "quick.csv", newline="") as handle:
        rows = list(csv.reader(handle))[:2]
    path = tmp_path_factory.mktemp("suite") / "one.csv"
    with open(path, "w", newline="") as handle:
        csv.writer(handle).writerows(rows)
    return path


def _labels_and_params(suite, text):
    chosen_suite, names = with_method_variants(suite, parse_method_list(text))
    entries = method_entries(chosen_suite, names)
    return [(entry.label, entry.params) for entry in entries]


def test_a_variant_is_an_entry_of_its_own_with_its_parameters_converted(one_case):
    suite = load_suite(one_case)
    assert _labels_and_params(suite, "scipy-lsq, newton[start=random,restarts=10]") == [
        ("scipy-lsq", {}),
        ("newton[restarts=10,start=random]", {"start": "random", "restarts": 10}),
    ]
    # the plain name beside a variant is the plain entry; the order is that of first mention
    assert [label for label, _ in _labels_and_params(suite, "newton[restarts=010],scipy-lsq,newton")] == [
        "newton[restarts=10]", "newton", "scipy-lsq"
    ]


def test_a_command_line_variant_gives_the_rows_a_budgets_variant_gives(tmp_path, one_case):
    """The same label, parameters and seeds as the standard suite's [start=random] entries."""
    budgets = tmp_path / "budgets.toml"
    budgets.write_text('[file]\nvariants = [{ start = "random" }]\n')
    from_file = load_suite(one_case, budgets=budgets)
    from_cli, names = with_method_variants(load_suite(one_case), parse_method_list("scipy-lsq[start=random]"))
    runs = [plan_runs(suite, method_entries(suite, ["scipy-lsq"] if suite is from_file else names))
            for suite in (from_file, from_cli)]
    assert [(r.method, r.params, r.seed) for r in runs[0]] == [(r.method, r.params, r.seed) for r in runs[1]]
    assert runs[0][0].method == "scipy-lsq[start=random]"


def test_a_method_listed_plain_keeps_the_suites_variants_and_one_listed_with_variants_runs_those(tmp_path, one_case):
    budgets = tmp_path / "budgets.toml"
    budgets.write_text('[file]\nvariants = [{ start = "centre" }, { start = "random" }]\n')
    suite = load_suite(one_case, budgets=budgets)
    assert [label for label, _ in _labels_and_params(suite, "scipy-lsq,newton[restarts=2]")] == [
        "scipy-lsq[start=centre]", "scipy-lsq[start=random]", "newton[restarts=2]"
    ]


def test_a_budgets_file_of_ones_own_sets_the_budgets(tmp_path, one_case):
    budgets = tmp_path / "mine.toml"
    budgets.write_text("[file]\ntime_limit = 7.5\n[file.newton]\nmax_iterations = 9\nparams = { restarts = 3 }\n")
    suite = load_suite(one_case, budgets=budgets)
    newton, lsq = method_entries(suite, ["newton", "scipy-lsq"])
    assert (newton.budget.max_iterations, newton.budget.time_limit, newton.params) == (9, 7.5, {"restarts": 3})
    assert (lsq.budget.max_iterations, lsq.budget.time_limit) == (None, 7.5)
    assert load_suite(one_case).budget_for("newton").time_limit == 60.0  # the bundled [file]


@pytest.mark.parametrize(
    "text, message",
    [
        ("newtn", "unknown method 'newtn' (did you mean 'newton'?); known methods: "),
        ("newton[strat=random]", "--methods 'newton[strat=random]': method 'newton': unknown parameter 'strat' "
         "(did you mean 'start'?)"),
        ("newton[start=rand]", "--methods 'newton[start=rand]': parameter 'start' must be one of centre, random, "
         "got 'rand'"),
        ("newton[restarts=-1]", "parameter 'restarts' must lie in [0, 1000], got '-1'"),
        ("newton[restarts=ten]", "parameter 'restarts' must be of type int, got 'ten'"),
        ("newton[start=random", "a '[' is not closed"),
        ("newton[start=random]]", "brackets must enclose one list of key=value, unnested"),
        ("newton[]", "the brackets hold no key=value"),
        ("newton[start]", "parameter 'start' must look like key=value"),
        ("newton[start=random,start=centre]", "parameter 'start' is given twice"),
        ("newton[start=random]x", "'newton[start=random]x' must look like name or name[key=value,...]"),
        ("scipy-lsq,scipy-lsq", "--methods lists 'scipy-lsq' twice"),
        (" , ", "--methods needs at least one method name"),
    ],
)
def test_a_bad_method_list_is_refused_naming_what_is_wrong(text, message):
    with pytest.raises(MethodError) as caught:
        parse_method_list(text)
    assert message in str(caught.value) and "\n" not in str(caught.value)


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--methods", "newton[strat=random]"], "unknown parameter 'strat' (did you mean 'start'?)"),
        (["--methods", "scipy-lsq", "--budgets", "{budgets}"], "unknown key 'repeat' (did you mean 'repeats'?)"),
        (["--methods", "scipy-lsq", "--budgets", "{missing}"], "cannot be read: No such file or directory"),
    ],
)
def test_run_refuses_bad_variants_or_budgets_in_one_line_before_anything_runs(tmp_path, capsys, one_case, extra,
                                                                             message):
    budgets = tmp_path / "budgets.toml"
    budgets.write_text("[file]\nrepeat = 2\n")
    extra = [arg.format(budgets=budgets, missing=tmp_path / "none.toml") for arg in extra]
    out = tmp_path / "out"
    assert main(["run", "--suite", str(one_case), *extra, "--no-progress", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err
    assert not out.exists()


def test_run_with_a_variant_writes_its_rows_and_meta(tmp_path, capsys, one_case):
    """newton scored 0/12 from the centre start on a user's robot and converged with start=random,
    restarts=10 in 'solve'; 'run' refused 'newton[start=random]' as an unknown method."""
    out = tmp_path / "out"
    argv = ["run", "--suite", str(one_case), "--methods", "scipy-lsq,newton[start=random,restarts=10]",
            "--jobs", "1", "--no-labels", "--no-progress", "--out", str(out)]
    assert main(argv) == 0
    with open(out / "runs.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [row["method"] for row in rows] == ["scipy-lsq", "newton[restarts=10,start=random]"]
    params = json.loads(rows[1]["params"])
    assert (params["start"], params["restarts"]) == ("random", 10)
    meta = json.loads((out / "meta.json").read_text())
    assert meta["methods"]["newton[restarts=10,start=random]"]["variant"] == {"start": "random", "restarts": 10}
    capsys.readouterr()


def test_a_variant_of_the_standard_suite_keeps_its_budget(tmp_path):
    """A variant runs on top of its method's budget in the suite (repeats, cap, time limit, params)."""
    standard = load_suite("standard")
    small = dataclasses.replace(standard, cases=standard.cases[:1])
    suite, names = with_method_variants(small, parse_method_list("paper-ga[elitism=1]"))
    (entry,) = method_entries(suite, names)
    budget = load_budgets("standard")[0]["paper-ga"]
    assert (entry.label, entry.budget.repeats, entry.budget.max_iterations) == (
        "paper-ga[elitism=1]", budget.repeats, budget.max_iterations
    )
