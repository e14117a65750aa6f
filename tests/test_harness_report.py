"""The report's statistics on hand-made runs whose answers are known."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pandas as pd
import pytest

from benchmarks.formats.atomic import OutputError
from benchmarks.harness.records import compact_history
from benchmarks.report import build_report
from benchmarks.report.base import median_iqr
from benchmarks.report.delta_axes import best_delta_on_grid
from benchmarks.report.sections.cases import case_table
from benchmarks.report.sections.profile import performance_ratios
from benchmarks.report.sections.summary import summary_table

#: the shared session fixtures (small_suite, broken_run), run once per test session
pytest_plugins = ["tests.harness_fixtures"]


def _runs(rows):
    columns = [
        "case_id",
        "method",
        "status",
        "success",
        "converged",
        "wall_time",
        "position_error",
        "delta",
        "iterations",
        "nfev",
    ]
    return pd.DataFrame(rows, columns=columns)


RUNS = _runs(
    [
        ("A", "fast", "converged", True, True, 1.0, 1e-9, 1e-20, 5, 10),
        ("A", "slow", "converged", True, True, 2.0, 1e-9, 1e-20, 7, 30),
        ("B", "fast", "converged", False, True, 0.5, 5e-3, 5e-5, 9, 50),
        ("B", "slow", "converged", True, True, 3.0, 1e-9, 1e-20, 11, 70),
        ("C", "fast", "timeout", False, False, 0.1, math.nan, math.inf, 1, 1),
        ("C", "slow", "time-limit", False, False, 9.0, 1.0, 1.0, 20, 90),
    ]
)


def test_performance_ratios_put_failures_at_infinity():
    ratios = performance_ratios(RUNS)
    assert list(ratios.columns) == ["fast", "slow"]
    assert ratios.loc["A"].tolist() == [1.0, 2.0]
    assert ratios.loc["B"].tolist() == [math.inf, 1.0]
    assert ratios.loc["C"].tolist() == [math.inf, math.inf]


def test_summary_counts_success_against_the_truth_not_convergence():
    table = summary_table(RUNS).set_index("method")
    assert table.loc["fast", "success rate"] == "33%" and table.loc["fast", "converged rate"] == "67%"
    assert table.loc["slow", "success rate"] == "67%"
    assert table.loc["slow", "wall time (s)"] == "3 [2.5, 6]"


def test_runs_cut_by_a_time_limit_are_counted_apart():
    table = summary_table(pd.concat([RUNS, RUNS.iloc[[5]]])).set_index("method")
    assert table.loc["fast", "cut by time limit"] == 1 and table.loc["slow", "cut by time limit"] == 2


def test_median_iqr_ignores_missing_and_infinite_values():
    assert median_iqr(pd.Series([1.0, 2.0, 3.0, np.nan, np.inf])) == "2 [1.5, 2.5]"
    assert median_iqr(pd.Series([np.nan])) == "-"


def test_case_table_counts_successes_per_case():
    table = case_table(RUNS).set_index("case")
    assert table.loc["B", "fast"] == "0/1 · 0.005 m" and table.loc["C", "fast"] == "0/1 · -"


def test_compact_history_keeps_the_best_delta_and_the_end_points():
    history = [5.0, 7.0, 3.0] + [2.0] * 997
    points = np.array(json.loads(compact_history(history, list(range(10, 10010, 10)))))
    assert len(points) <= 48 and points[0].tolist() == [1, 10, 5.0] and points[-1].tolist() == [1000, 10000, 2.0]
    assert points[1].tolist() == [2, 20, 5.0]  # the best so far, not the worse 7.0
    assert np.all(np.diff(points[:, 0]) > 0)


def test_compact_history_keeps_every_point_of_a_short_history():
    points = json.loads(compact_history([4.0, 6.0, 1.0] * 10, list(range(1, 31))))
    assert [p[0] for p in points] == list(range(1, 31)) and [p[2] for p in points[:4]] == [4.0, 4.0, 1.0, 1.0]


def test_convergence_grid_holds_the_best_delta_between_points():
    run = np.array([[1, 10, 1.0], [2, 20, 0.1], [3, 40, 0.01]])
    grid = np.array([5, 10, 15, 20, 39, 40, 1000])
    values = best_delta_on_grid([run], grid)[0]
    assert np.isnan(values[0])
    assert values[1:].tolist() == pytest.approx([1.0, 1.0, 0.1, 0.1, 0.01, 0.01])


@pytest.mark.parametrize("keep", ["failed runs", "no runs"])
def test_a_folder_without_answers_gets_a_report_saying_why(broken_run, tmp_path, keep):
    folder, _ = broken_run
    out = tmp_path / "out"
    shutil.copytree(folder, out)
    (out / "runs.parquet").unlink()
    header, *lines = (out / "runs.csv").read_text().splitlines(keepends=True)
    failed = [line for line in lines if ",toy-midpoint," not in line] if keep == "failed runs" else []
    (out / "runs.csv").write_text(header + "".join(failed))
    written = build_report(out)
    page = written["markdown"].read_text()
    expected = f"none of the {len(failed)} runs left an answer" if failed else "no run is recorded in this folder yet"
    assert page.count(expected) == sum(1 for key in written if key.startswith("figure:")) > 0


def test_a_report_that_cannot_be_written_is_one_output_error_and_leaves_the_old_report(broken_run, tmp_path):
    folder, _ = broken_run
    out = tmp_path / "out"
    shutil.copytree(folder, out)
    before = build_report(out)["markdown"].read_text()
    shutil.rmtree(out / "figures")
    (out / "figures").write_text("a file where the figures folder belongs")
    with pytest.raises(OutputError, match="figures"):
        build_report(out)
    assert (out / "report.md").read_text() == before
    assert not list(out.glob(".*.tmp"))
