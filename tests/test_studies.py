"""The parameter studies: a grid of the main runner that reproduces the committed studies, resumes,
observes the population's fitness, and gives the tables."""

import csv
from pathlib import Path

import pandas as pd
import pytest
from scipy.stats import binomtest

from benchmarks.cli import main
from benchmarks.formats.storage import ResultsError, RunStore, load_runs
from benchmarks.harness.plan import plan_runs
from benchmarks.harness.worker import execute
from benchmarks.studies.observed_ga import read_observation
from benchmarks.studies.parameter_studies import STUDIES, StudyError, run_study, study_entries, study_suite
from benchmarks.studies.tables import summary_table, wilson_interval
from problem.robot import load_robot

COMMITTED = Path(__file__).resolve().parents[1] / "results" / "studies"
#: columns that differ between two runs of the same study (clock, machine, compiled-kernel timing)
TIMING = ["wall_time", "setup_time", "solve_time", "host"]


def _rows(folder):
    return load_runs(folder).drop(columns=TIMING)


def test_wilson_interval_matches_scipy():
    for wins, runs in ((0, 10), (5, 10), (10, 10), (3, 30)):
        ci = binomtest(wins, runs).proportion_ci(method="wilson")
        assert wilson_interval(wins, runs) == pytest.approx((ci.low, ci.high), abs=1e-8)


def test_a_study_runs_every_setting_case_and_seed_and_reproduces(tmp_path):
    first = run_study("crossover", tmp_path / "a", seeds=2, random_cases=1, max_generations=30, observe_at=10)
    again = run_study("crossover", tmp_path / "b", seeds=2, random_cases=1, max_generations=30, observe_at=10)
    rows = _rows(first)
    assert len(rows) == len(STUDIES["crossover"].values) * 2 * 2
    pd.testing.assert_frame_equal(rows, _rows(again))
    assert set(rows["method"]) == {f"paper-ga[crossover={v}]" for v in STUDIES["crossover"].values}
    assert set(rows["seed"]) == {0, 1}
    for row in rows.itertuples():
        assert row.status == "max-iterations" and row.iterations == 30
        generation, best, mean = read_observation(row.message)
        assert generation == 10 and best >= mean > 0


def test_a_committed_study_row_is_reproduced():
    """The mutation study's pm = 0.3 run on the paper case with seed 7 (results/studies/mutation)."""
    with open(COMMITTED / "mutation" / "runs.csv", newline="") as handle:
        committed = next(
            r
            for r in csv.DictReader(handle)
            if (r["method"], r["case_id"], r["seed"]) == ("paper-ga[pm=0.3]", "paper", "7")
        )
    entries = [e for e in study_entries(STUDIES["mutation"], 8, 6000, 60.0, 4000) if e.variant == {"pm": 0.3}]
    spec = next(s for s in plan_runs(study_suite(load_robot("paper"), 0), entries) if s.repeat == 7)
    row = execute(spec)
    assert (row["status"], row["iterations"]) == (committed["status"], int(committed["iterations"]))
    assert row["delta"] == pytest.approx(float(committed["delta"]), rel=1e-9)
    assert row["position_error"] == pytest.approx(float(committed["position_error"]), rel=1e-9)


def test_resume_completes_an_interrupted_study_and_an_existing_folder_is_refused(tmp_path):
    folder = run_study("mutation", tmp_path / "s", seeds=2, random_cases=0, max_generations=5)
    with pytest.raises(ResultsError, match="--resume"):
        run_study("mutation", folder, seeds=2, random_cases=0, max_generations=5)
    whole = _rows(folder)
    lines = (folder / "runs.csv").read_text().splitlines(keepends=True)
    (folder / "runs.csv").write_text("".join(lines[:-3]))  # as if killed after all but three runs
    RunStore.open(folder)
    run_study("mutation", folder, seeds=2, random_cases=0, max_generations=5, resume=True)
    resumed = _rows(folder)
    assert len(resumed) == 2 * len(STUDIES["mutation"].values) == len(whole)
    key = ["method", "case_id", "repeat"]
    pd.testing.assert_frame_equal(
        resumed.sort_values(key).reset_index(drop=True), whole.sort_values(key).reset_index(drop=True)
    )


def test_unknown_study_is_an_error(tmp_path):
    with pytest.raises(StudyError, match="known studies: population, mutation, crossover"):
        run_study("elitism", tmp_path)


def test_summary_counts_successes_per_setting():
    runs = pd.DataFrame(
        {
            "parameter": "pm",
            "value": [0.1, 0.1, 0.2, 0.2],
            "case_id": "paper",
            "converged": [True, False, False, False],
            "accurate": [True, False, False, True],
            "generations": [100, 500, 500, 500],
            "delta": [5e-5, 1e-3, 2e-3, 3e-3],
            "position_error": [1e-4] * 4,
            "wall_time": [1.0] * 4,
            "ms_per_generation": [0.3] * 4,
            "best_fitness_observed": [400.0] * 4,
            "mean_fitness_observed": [200.0] * 4,
        }
    )
    table = summary_table(runs)
    assert list(table["pm"]) == [0.1, 0.2]
    assert table["converged (Delta < 1e-4)"][0].startswith("1/2 (50 %")
    assert table["converged (Delta < 1e-4)"][1].startswith("0/2 (0 %")
    assert table["generations to converge"][0].startswith("100")
    assert "mean/best 0.50" in table["best / mean fitness at the observed generation"][0]


def test_cli_writes_a_results_folder_and_a_markdown_table_with_the_claim(tmp_path, capsys):
    out = tmp_path / "s"
    argv = ["study", "crossover", "--seeds", "1", "--random-cases", "0", "--max-generations", "10", "--out", str(out)]
    assert main([*argv, "--no-progress"]) == 0
    page = (out / "crossover.md").read_text()
    assert "450.6" in page and "| orientation-block |" in page and "| split-after-6 |" in page
    assert (out / "report.md").is_file() and len(load_runs(out)) == 2
    with pytest.raises(SystemExit):
        main(["study", "nonsense", "--out", str(tmp_path)])


def test_the_default_output_is_a_new_folder_not_a_committed_one(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    folder = run_study("crossover", seeds=1, random_cases=0, max_generations=3)
    assert folder.parent == Path("results") and folder.name.startswith("study-crossover-")
