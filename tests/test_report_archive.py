"""A new method run alone and reported beside a reference folder of the same suite (``cdpr-bench report
DIR --with REF``, ``run --compare``): the merged "which method for which job" table is a full run's,
folders of other cases or robots are refused, and every folder records its calibration."""

from __future__ import annotations

import dataclasses
import json
import shutil

import pytest

from benchmarks.cli import main
from benchmarks.commands.run import comparison_folders
from benchmarks.formats.storage import load_runs, read_meta
from benchmarks.harness.executors.local import LocalExecutor
from benchmarks.harness.plan import method_entries
from benchmarks.harness.runner import run_benchmark
from benchmarks.report.groups import with_groups
from benchmarks.report.intervals import rate_with_interval
from benchmarks.report.merge import ARCHIVE, merge_folders, reference_folder
from benchmarks.report.sections.jobs import jobs_table
from benchmarks.report.sections.origins import NOT_CALIBRATED, origins_table
from benchmarks.report.standing import ALL
from benchmarks.suites.loading import load_suite
from methods.newton import Newton
from tests.toy_methods import CHOOSY_LENGTH, Choosy, Midpoint

#: what the jobs table decides (its times and intervals are measurements, not compared)
DECIDED = ["robot", "scenario", "cases", "use", "success [95% CI]", "runner-up", "its success"]


@pytest.fixture(scope="module")
def suite():
    """The paper case and four random cases of the quick suite: toy-choosy tries one of them (0003)."""
    quick = load_suite("quick")
    return dataclasses.replace(quick, cases=quick.cases[:5])


def _run(suite, methods, folder):
    entries = method_entries(suite, methods)
    run_benchmark(
        suite, entries, folder, executor=LocalExecutor(2), progress=False, command=["test"], label_equilibria=False
    )
    return folder


@pytest.fixture(scope="module")
def folders(suite, tmp_path_factory):
    """(reference, new, full): newton and toy-midpoint, toy-choosy alone, and all three in one run."""
    root = tmp_path_factory.mktemp("archive")
    reference = _run(suite, [Newton, Midpoint], root / "reference")
    new = _run(suite, [Choosy], root / "new")
    full = _run(suite, [Newton, Midpoint, Choosy], root / "full")
    return reference, new, full


def _decided(runs, meta):
    """The decided columns of the jobs table, its rows in job order (a table lists its jobs in the order
    their first rows finished, which parallel runs do not fix)."""
    return jobs_table(with_groups(runs, meta))[DECIDED].sort_values(["robot", "scenario"]).reset_index(drop=True)


def test_the_merged_jobs_table_is_the_full_runs(folders, suite):
    reference, new, full = folders
    merged, meta = merge_folders([new, reference])
    expected = _decided(load_runs(full), read_meta(full))
    got = _decided(merged, meta)
    assert got.equals(expected), f"merged:\n{got}\nfull run:\n{expected}"
    # independent truth: toy-choosy tries only the cases whose first cable is long, newton solves all five
    tried = sum(case.lengths[0] >= CHOOSY_LENGTH for case in suite.cases)
    everything = got[got["robot"] == ALL].iloc[0]
    assert everything["use"] == "newton" and everything["runner-up"] == "toy-choosy"
    assert everything["its success"] == rate_with_interval(tried, len(suite.cases))
    assert set(merged["origin"]) == {str(new), str(reference)}


def test_report_with_writes_one_report_with_each_rows_origin(folders, tmp_path, capsys):
    reference, new, _ = folders
    out = tmp_path / "merged"
    assert main(["report", str(new), "--with", str(reference), "--out", str(out)]) == 0
    text = (out / "report.md").read_text()
    assert "## Where the runs come from" in text and "its origin" in text
    assert "toy-choosy" in text and "toy-midpoint" in text and "newton" in text
    assert not (new / "report.md").exists() or "Where the runs come from" not in (new / "report.md").read_text()
    assert "origin" not in load_runs(new).columns  # the stored rows are unchanged


def _edited_copy(folder, target, edit):
    shutil.copytree(folder, target)
    meta = json.loads((target / "meta.json").read_text())
    edit(meta)
    (target / "meta.json").write_text(json.dumps(meta))
    return target


@pytest.mark.parametrize(
    "edit, named",
    [
        (lambda meta: meta["suite"].update(hash="0" * 64), "other cases"),
        (lambda meta: meta["suite"]["robots"].update(paper="f" * 64), "robot 'paper'"),
        (lambda meta: meta["methods"]["newton"].update(repeats=7), "method 'newton'"),
    ],
)
def test_a_folder_of_other_cases_robots_or_budgets_is_refused_in_one_line(folders, tmp_path, capsys, edit, named):
    reference, _, full = folders
    other = _edited_copy(reference, tmp_path / "other", edit)
    assert main(["report", str(full), "--with", str(other), "--out", str(tmp_path / "out")]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and named in error and str(other) in error and str(full) in error
    assert not (tmp_path / "out").exists()


def test_a_method_in_two_folders_with_the_same_budgets_keeps_the_first_folders_rows(folders):
    reference, _, full = folders
    merged, meta = merge_folders([full, reference])
    assert (merged.loc[merged["method"] == "newton", "origin"] == str(full)).all()
    assert len(merged) == len(load_runs(full))
    assert {item["method"] for item in meta["left_out"]} == {"newton", "toy-midpoint"}


def test_every_run_records_a_calibration_and_the_report_scales_times_by_its_ratio(folders, tmp_path):
    reference, new, _ = folders
    assert read_meta(new)["calibration"]["seconds"] > 0
    doubled = _edited_copy(reference, tmp_path / "slow", lambda meta: meta["calibration"].update(
        seconds=2 * meta["calibration"]["seconds"]))  # fmt: skip
    uncalibrated = _edited_copy(reference, tmp_path / "old", lambda meta: meta.pop("calibration"))
    merged, meta = merge_folders([new, doubled])
    ratio = read_meta(new)["calibration"]["seconds"] / (2 * read_meta(reference)["calibration"]["seconds"])
    row = origins_table(merged, meta["origins"]).set_index("method").loc["newton"]
    assert float(row["time ratio"]) == pytest.approx(ratio, rel=1e-2)
    raw = float(row["median wall time, raw (s)"])
    assert float(row["median wall time, calibrated (s)"]) == pytest.approx(raw * ratio, rel=1e-2)
    merged, meta = merge_folders([new, uncalibrated])
    row = origins_table(merged, meta["origins"]).set_index("method").loc["newton"]
    assert row["time ratio"] == NOT_CALIBRATED and row["median wall time, calibrated (s)"] == NOT_CALIBRATED


def test_compare_without_a_reference_run_says_so_in_one_line_and_reports_the_folder_alone(folders, capsys):
    _, new, _ = folders
    assert comparison_folders(new) == []
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and "no reference run matches suite 'quick'" in error


def test_compare_finds_the_bundled_reference_run_only_for_the_current_suite():
    standard, second = load_suite("standard"), load_suite("standard-v2")
    assert reference_folder("standard", standard.digest) == ARCHIVE / "standard-v3"
    assert reference_folder("standard-v2", second.digest) == ARCHIVE / "standard-v2"
    assert reference_folder("standard", second.digest) is None  # the second version's cases, under the new name
    assert reference_folder("standard", "0" * 64) is None
    assert reference_folder("quick", load_suite("quick").digest) is None


def test_a_toy_method_run_on_the_standard_suite_is_compared_with_its_bundled_reference_run(tmp_path):
    standard = load_suite("standard")
    first = dataclasses.replace(standard, cases=standard.cases[:3])  # a partial run keeps the suite's hash
    new = _run(first, [Choosy], tmp_path / "mine")
    (reference,) = comparison_folders(new)
    assert reference == ARCHIVE / "standard-v3"
    merged, meta = merge_folders([new, reference])
    archived, mine = load_runs(reference), load_runs(new)
    assert len(mine) >= len(first.cases) and set(mine["case_id"]) == {case.case_id for case in first.cases}
    assert len(merged) == len(archived) + len(mine)
    assert set(merged["method"]) == set(archived["method"]) | set(mine["method"])
    # the paper case's job ranks the toy method among the archive's, on the archive's own rows
    paper = with_groups(merged[merged["case_id"] == "paper"], meta)
    table = jobs_table(paper)
    expected = jobs_table(with_groups(archived[archived["case_id"] == "paper"], read_meta(reference)))
    assert first.cases[0].lengths[0] < CHOOSY_LENGTH  # the paper case: toy-choosy gives up on it
    toy = paper[paper["method"].str.startswith("toy-choosy")]  # one row a start variant of the budgets
    assert len(toy) == len(mine[mine["case_id"] == "paper"]) >= 1 and not toy["success"].any()
    assert table[DECIDED].equals(expected[DECIDED])  # a failed run changes neither the winner nor the runner-up
