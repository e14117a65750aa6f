"""The parameter studies: plan, reproducibility, resume, the observed fitness and the tables."""

import csv

import pandas as pd
import pytest
from scipy.stats import binomtest

from benchmarks.cli import main
from benchmarks.studies import STUDIES, StudyError, run_study
from benchmarks.study_tables import summary_table, wilson_interval

TIMING = {"wall_time", "ms_per_generation"}


def _rows(path):
    with open(path, newline="") as handle:
        return [{k: v for k, v in row.items() if k not in TIMING} for row in csv.DictReader(handle)]


def test_wilson_interval_matches_scipy():
    for wins, runs in ((0, 10), (5, 10), (10, 10), (3, 30)):
        ci = binomtest(wins, runs).proportion_ci(method="wilson")
        assert wilson_interval(wins, runs) == pytest.approx((ci.low, ci.high), abs=1e-8)


def test_a_study_runs_every_setting_case_and_seed_and_reproduces(tmp_path):
    first = run_study("crossover", tmp_path / "a", seeds=2, random_cases=1, max_generations=30, observe_at=10)
    again = run_study("crossover", tmp_path / "b", seeds=2, random_cases=1, max_generations=30, observe_at=10)
    rows = _rows(first)
    assert len(rows) == len(STUDIES["crossover"].values) * 2 * 2
    assert rows == _rows(again)
    assert {r["value"] for r in rows} == set(STUDIES["crossover"].values)
    for row in rows:
        assert row["status"] == "max-iterations" and row["generations"] == "30"
        assert row["observed_generation"] == "10"
        assert float(row["best_fitness_observed"]) >= float(row["mean_fitness_observed"]) > 0


def test_resume_skips_finished_runs_and_an_existing_file_is_refused(tmp_path):
    path = run_study("mutation", tmp_path, seeds=1, random_cases=0, max_generations=5)
    with pytest.raises(StudyError, match="--resume"):
        run_study("mutation", tmp_path, seeds=1, random_cases=0, max_generations=5)
    run_study("mutation", tmp_path, seeds=2, random_cases=0, max_generations=5, resume=True)
    rows = _rows(path)
    keys = [(r["value"], r["seed"]) for r in rows]
    assert len(keys) == len(set(keys)) == 2 * len(STUDIES["mutation"].values)


def test_unknown_study_is_an_error(tmp_path):
    with pytest.raises(StudyError, match="known studies: population, mutation, crossover"):
        run_study("elitism", tmp_path)


def test_summary_counts_successes_per_setting():
    runs = pd.DataFrame({
        "parameter": "pm", "value": [0.1, 0.1, 0.2, 0.2], "case_id": "paper",
        "converged": [True, False, False, False], "accurate": [True, False, False, True],
        "generations": [100, 500, 500, 500], "delta": [5e-5, 1e-3, 2e-3, 3e-3], "position_error": [1e-4] * 4,
        "wall_time": [1.0] * 4, "ms_per_generation": [0.3] * 4,
        "best_fitness_observed": [400.0] * 4, "mean_fitness_observed": [200.0] * 4,
    })
    table = summary_table(runs)
    assert list(table["pm"]) == [0.1, 0.2]
    assert table["converged (Delta < 1e-4)"][0].startswith("1/2 (50 %")
    assert table["converged (Delta < 1e-4)"][1].startswith("0/2 (0 %")
    assert table["generations to converge"][0].startswith("100")
    assert "mean/best 0.50" in table["best / mean fitness at the observed generation"][0]


def test_cli_writes_runs_and_a_markdown_table_with_the_claim(tmp_path, capsys):
    assert main(["study", "crossover", "--seeds", "1", "--random-cases", "0", "--max-generations", "10", "--out", str(tmp_path)]) == 0
    page = (tmp_path / "crossover.md").read_text()
    assert "450.6" in page and "| orientation-block |" in page and "| split-after-6 |" in page
    with pytest.raises(SystemExit):
        main(["study", "nonsense", "--out", str(tmp_path)])
