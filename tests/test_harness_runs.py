"""The runner: broken methods become recorded statuses, the honest method's rows are complete
and correct, any single run reproduces alone, and an existing folder is never overwritten."""

from __future__ import annotations

import dataclasses
import html
import json
import subprocess
import sys

import numpy as np
import pytest

from benchmarks.formats.columns import (
    NOISY_COLUMNS,
    RECORD_COLUMNS,
    SENSOR_COLUMNS,
    TRACKING_COLUMNS,
    TRACKING_SENSOR_COLUMNS,
)
from benchmarks.formats.storage import ResultsError
from benchmarks.harness.executors.local import LocalExecutor
from benchmarks.harness.plan import method_entries, plan_runs
from benchmarks.harness.runner import run_benchmark
from benchmarks.harness.seeds import run_seed
from benchmarks.harness.worker import execute
from benchmarks.report import build_report
from benchmarks.suites.loading import SuiteError, load_budgets
from problem import model, scoring
from tests.toy_methods import TIME_LIMIT, Midpoint

#: the shared session fixtures (small_suite, broken_run), run once per test session
pytest_plugins = ["tests.harness_fixtures"]


def test_each_broken_method_is_recorded_with_its_status(broken_run):
    _, runs = broken_run
    expected = {"toy-raises": "error", "toy-nan": "failed", "toy-hangs": "timeout", "toy-crashes": "crashed"}
    for method, status in expected.items():
        mine = runs[runs["method"] == method]
        assert len(mine) == 2 and set(mine["status"]) == {status}, mine[["status", "message"]]
        assert not mine["success"].any() and not mine["converged"].any()
    assert runs.loc[runs["method"] == "toy-raises", "message"].str.contains("deliberate failure").all()
    assert runs.loc[runs["method"] == "toy-nan", "message"].str.contains("non-finite").all()
    hung = runs[runs["method"] == "toy-hangs"]
    assert (hung["wall_time"] >= TIME_LIMIT).all() and (hung["wall_time"] < 30).all()


def test_honest_rows_are_complete_and_scored_against_the_truth(broken_run, small_suite):
    _, runs = broken_run
    honest = runs[runs["method"] == "toy-midpoint"].set_index("case_id")
    assert sorted(honest.index) == sorted(c.case_id for c in small_suite.cases)
    assert list(runs.columns) == list(RECORD_COLUMNS)
    empty = [*NOISY_COLUMNS, *TRACKING_COLUMNS, *SENSOR_COLUMNS[1:], *TRACKING_SENSOR_COLUMNS]
    assert honest.drop(columns=["max_iterations", *empty]).notna().all().all()
    assert honest[empty].isna().all().all(), "plain cases leave them empty"
    assert (honest["sensors"] == "lengths").all()
    assert (honest["status"] == "max-iterations").all()
    for case in small_suite.cases:
        row = honest.loc[case.case_id]
        z = np.array(json.loads(row["z"]))
        assert row["delta"] == pytest.approx(model.deltas(small_suite.robot, z, case.lengths), rel=1e-12)
        assert row["position_error"] == pytest.approx(np.linalg.norm(z[:3] - case.truth[:3]), rel=1e-12)
        assert row["seed"] == run_seed(case.case_id, "toy-midpoint", 0)
        history = np.array(json.loads(row["history"]))
        assert history[-1, 2] == pytest.approx(row["delta"]) and np.all(np.diff(history[:, 2]) <= 0)
        assert row["nfev"] == history[-1, 1] == 3 * Midpoint.params["points"].default
        assert row["success"] == bool(
            row["feasible"] and row["position_error"] <= 1e-3 and row["orientation_error"] <= 1e-3
        )
        assert row["stable"] == scoring.stability(small_suite.robot, z).stable


def test_a_single_run_reproduces_alone(broken_run, small_suite):
    _, runs = broken_run
    entry = method_entries(small_suite, [Midpoint])
    spec = plan_runs(small_suite, entry)[1]
    alone = execute(spec)
    stored = runs[(runs["case_id"] == spec.case_id) & (runs["method"] == spec.method)].iloc[0]
    assert alone["seed"] == stored["seed"] and json.loads(alone["z"]) == json.loads(stored["z"])


def test_seeds_are_the_same_in_another_process_and_differ_between_runs():
    code = "from benchmarks.harness.seeds import run_seed; print(run_seed('paper', 'paper-ga', 3))"
    other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert int(other) == run_seed("paper", "paper-ga", 3)
    seeds = {run_seed(case, method, r) for case in ("a", "b") for method in ("m", "n") for r in range(3)}
    assert len(seeds) == 12


def test_an_existing_folder_is_refused_without_resume(broken_run, small_suite):
    folder, runs = broken_run
    before = (folder / "runs.csv").read_bytes()
    entries = method_entries(small_suite, [Midpoint])
    with pytest.raises(ResultsError, match="already exists"):
        run_benchmark(small_suite, entries, folder, executor=LocalExecutor(1), progress=False)
    assert (folder / "runs.csv").read_bytes() == before


def test_meta_records_the_environment_and_budgets(broken_run, small_suite):
    folder, _ = broken_run
    meta = json.loads((folder / "meta.json").read_text())
    assert meta["suite"]["hash"] == small_suite.digest and meta["command"] == ["test"]
    assert meta["methods"]["toy-hangs"]["time_limit"] == TIME_LIMIT
    assert meta["environment"]["packages"]["numpy"] == np.__version__
    assert meta["environment"]["git_commit"] and meta["finished"] >= meta["started"]


def test_the_report_is_written_with_embedded_figures(broken_run):
    folder, _ = broken_run
    written = build_report(folder)
    figures = sorted(p.name for p in (folder / "figures").glob("*.png"))
    assert figures == sorted(path.name for key, path in written.items() if key.startswith("figure:"))
    assert {"boxplots.png", "convergence.png", "ecdf_time_to_success.png", "performance_profile.png"} <= set(figures)
    assert all((folder / "figures" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for name in figures)
    page = written["html"].read_text()
    assert page.count('src="data:image/png;base64,') == len(figures) and "figures/" not in page
    markdown = written["markdown"].read_text()
    for title in ("Summary per method", "The paper's case", "Performance profile", "Per case", "Environment"):
        assert f"## {title}" in markdown and html.escape(title) in page
    assert all(f"(figures/{name})" in markdown for name in figures)
    assert "7.4e-05 reported, 7.4e-05 recomputed" in markdown and "2.2e-05 reported, 2.2e-05 recomputed" in markdown


def test_budget_variants_give_one_entry_per_fitting_variant(tmp_path, small_suite):
    budgets = tmp_path / "budgets.toml"
    budgets.write_text('[s]\nvariants = [{ start = "centre" }, { start = "random" }]\n[s.paper-ga]\nmax_iterations = 5')
    by_method, default = load_budgets("s", budgets)
    suite = dataclasses.replace(small_suite, budgets=by_method, default_budget=default)
    entries = method_entries(suite, ["scipy-lsq", "paper-ga"])
    # paper-ga has no start parameter: it runs once, plain, with its own table's budget
    assert [e.label for e in entries] == ["scipy-lsq[start=centre]", "scipy-lsq[start=random]", "paper-ga"]
    assert [e.params.get("start") for e in entries] == ["centre", "random", None]
    assert entries[2].budget.max_iterations == 5
    runs = plan_runs(suite, entries)
    assert len(runs) == 3 * len(suite.cases) and len({spec.key for spec in runs}) == len(runs)
    budgets.write_text("[s]\nvariants = [1]\n")
    with pytest.raises(SuiteError, match="'variants' must be a list of non-empty tables"):
        load_budgets("s", budgets)
