"""The report's ranking sections (which method for which job, statuses, per-scenario groups, runtime
ECDF over Delta targets) and their intervals, on hand-made runs whose answers are known."""

import json

import numpy as np
import pandas as pd
import pytest

from benchmarks.report import profile
from benchmarks.report.groups import parse_case_id, start_label, with_groups
from benchmarks.report.intervals import bootstrap_median_interval, wilson_interval
from benchmarks.report.sections.jobs import jobs_table
from benchmarks.report.sections.statuses import ALL_STATUSES, status_counts
from benchmarks.report.sections.targets import costs_to_targets, evaluations_to_targets, pooled_ecdf


def _run(method, case, success, wall_time, status="converged", history="[]", nfev=10):
    return dict(
        method=method, case_id=case, success=success, converged=success, status=status,
        wall_time=wall_time, history=history, nfev=nfev, position_error=0.0, tension_error=0.0, params="{}",
    )  # fmt: skip


@pytest.mark.parametrize(
    "successes, n, low, high",
    # Newcombe (1998), Statistics in Medicine 17:857, Table I, method 3 (Wilson score, no continuity correction)
    [(81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605), (0, 20, 0.0, 0.1611), (1, 29, 0.0061, 0.1718),
     (29, 29, 0.8830, 1.0)],
)  # fmt: skip
def test_wilson_interval_matches_the_published_values(successes, n, low, high):
    assert wilson_interval(successes, n) == pytest.approx((low, high), abs=5e-5)


def test_bootstrap_interval_is_reproducible_from_its_seed_and_brackets_the_median():
    sample = np.random.default_rng(7).lognormal(size=41)
    first, again = bootstrap_median_interval(sample, seed=3), bootstrap_median_interval(sample, seed=3)
    assert first == again and bootstrap_median_interval(sample) == bootstrap_median_interval(sample.copy())
    assert first[0] < np.median(sample) < first[1]
    assert bootstrap_median_interval(np.full(5, 2.0)) == (2.0, 2.0)
    assert np.isnan(bootstrap_median_interval(np.array([np.inf]))).all()


def test_bootstrap_interval_has_the_width_of_the_median_asymptotic_standard_error():
    # median of n normal draws: standard error sqrt(pi / 2) sigma / sqrt(n), so a 95 % width of 2 * 1.96 * that
    n = 401
    low, high = bootstrap_median_interval(np.random.default_rng(11).normal(size=n))
    assert high - low == pytest.approx(2 * 1.96 * np.sqrt(np.pi / 2) / np.sqrt(n), rel=0.25)


def test_evaluations_to_targets_take_the_first_history_point_at_or_below_each_target():
    history = np.array([[1, 10, 0.5], [2, 20, 5e-3], [3, 40, 1e-7]])
    assert evaluations_to_targets(history, (1e-2, 1e-3, 1e-7, 1e-8)).tolist() == [20, 40, 40, np.inf]


def test_time_to_target_scales_the_wall_time_by_the_share_of_evaluations():
    history = json.dumps([[1, 10, 0.5], [2, 20, 5e-3], [3, 40, 1e-7]])
    runs = pd.DataFrame([_run("a", "c", True, 2.0, history=history, nfev=80)])
    evaluations, seconds = costs_to_targets(runs, (1e-2, 1e-7, 1e-9))
    assert evaluations.tolist() == [[20, 40, np.inf]] and seconds.tolist() == [[0.5, 1.0, np.inf]]


def test_pooled_ecdf_counts_run_target_pairs_by_hand():
    # two runs x two targets: costs 1, 3 | 2, never -> shares at 0.5, 1, 2.5, 3, 100: 0, 1/4, 2/4, 3/4, 3/4
    costs = np.array([[1.0, 3.0], [2.0, np.inf]])
    assert pooled_ecdf(costs, np.array([0.5, 1.0, 2.5, 3.0, 100.0])).tolist() == [0, 0.25, 0.5, 0.75, 0.75]


def _job_runs():
    rows = []
    for k in range(10):
        case = f"paper-s1-{k:04d}"
        rows += [
            _run("often-fails", case, k > 0, 0.001),  # fastest, but 9/10
            _run("slow", case, True, 1.0 + k),
            _run("quick", case, True, 0.1 + 0.01 * k),
            _run("as-slow", f"paper-ill-conditioned-s1-{k:04d}", True, 1.0 + k),
            _run("slow", f"paper-ill-conditioned-s1-{k:04d}", True, 1.5 + k),
        ]
        rows += [_run("quick", f"paper-edge-s1-{k:04d}", False, 0.1, "failed")]
        rows += [_run("slow", f"paper-edge-s1-{k:04d}", True, 2.0)]
    return pd.DataFrame(rows)


def test_which_method_picks_the_highest_rate_then_the_fastest_per_job():
    table = jobs_table(with_groups(_job_runs(), {"suite": {"robot": "paper"}})).set_index("scenario")
    assert table.loc["random", "use"] == "quick" and table.loc["random", "runner-up"] == "slow"
    assert table.loc["random", "ahead"] == "equal rates: by time"
    assert table.loc["random", "success [95% CI]"].startswith("100% [72%, 100%]")  # Wilson 10/10
    assert table.loc["edge", "use"] == "slow" and table.loc["edge", "ahead"] == "by success rate"
    ill = table.loc["ill-conditioned"]  # 1..10 s against 1.5..10.5 s: faster, but not beyond the noise
    assert ill["use"] == "as-slow" and ill["ahead"] == "no (equal rates, times' intervals overlap)"
    # slow (30/30, median 2 s) and as-slow (10/10, median 5.5 s) beat quick's 10/20 and often-fails' 9/10
    assert table.loc["all cases", "use"] == "slow"


def test_a_few_runs_do_not_separate_two_methods_by_time():
    runs = pd.DataFrame([_run("a", "paper", True, 1.0), _run("b", "paper", True, 2.0)])
    table = jobs_table(with_groups(runs, {}))
    assert table[["use", "ahead"]].values.tolist() == [["a", "too few runs to tell"]]


def test_a_folder_of_one_job_names_it_instead_of_all_cases():
    runs = _job_runs()
    table = jobs_table(with_groups(runs[runs["case_id"].str.contains("edge")], {"suite": {"robot": "paper"}}))
    assert table[["robot", "scenario", "use"]].values.tolist() == [["paper", "edge", "slow"]]


def test_the_job_table_lists_each_cable_models_jobs_after_all_of_its_cases():
    from benchmarks.report.sections.jobs import cable_model
    from problem.robot import load_robot

    robots = ("paper", "irma4u", "irma4u-elastic")
    assert [cable_model(load_robot(name)) for name in robots] == ["ideal", "pulleys", "elastic + pulleys"]
    ideal = with_groups(_job_runs(), {"suite": {"robot": "paper"}})
    pulleys = ideal.assign(robot="irma4u", case_id="irma4u-" + ideal["case_id"])
    pulleys.loc[pulleys["method"] == "quick", ["success", "status"]] = [True, "converged"]  # quick solves all
    table = jobs_table(pd.concat([ideal, pulleys]), {"paper": "ideal", "irma4u": "pulleys"})
    assert table[["cable model", "robot"]].values.tolist() == [
        ["all cases", "all cases"], ["ideal", "all ideal"], ["ideal", "paper"], ["ideal", "paper"],
        ["ideal", "paper"], ["pulleys", "all pulleys"], ["pulleys", "irma4u"], ["pulleys", "irma4u"],
        ["pulleys", "irma4u"],
    ]
    # a model's row is what a folder of that model's runs alone says of all its cases
    for model, runs in (("ideal", ideal), ("pulleys", pulleys)):
        alone = jobs_table(runs).set_index("robot").loc["all cases"]
        mine = table.set_index("robot").loc[f"all {model}"]
        assert (mine["use"], mine["runner-up"], mine["success [95% CI]"]) == (
            alone["use"], alone["runner-up"], alone["success [95% CI]"])
    assert table.set_index("robot").loc["all ideal", "use"] == "slow"
    assert table.set_index("robot").loc["all pulleys", "use"] == "quick"
    assert "cable model" not in jobs_table(ideal, {"paper": "ideal"}).columns


def test_a_random_start_is_a_method_of_its_own_in_the_job_table():
    runs = _job_runs()
    runs.loc[runs["method"] == "often-fails", "params"] = json.dumps({"start": "random", "restarts": 0})
    runs.loc[runs["method"] == "quick", "params"] = json.dumps({"start": "centre"})
    labels = set(with_groups(runs, {})["method"])
    assert labels == {"often-fails (start=random)", "quick", "slow", "as-slow"}


def test_status_counts_count_each_status_per_method_and_show_every_status():
    runs = _job_runs()
    table = status_counts(runs).set_index("method")
    assert list(table.columns) == [*ALL_STATUSES, "runs"]
    assert table.loc["quick", "converged"] == 10 and table.loc["quick", "failed"] == 10
    assert table.loc["quick", "runs"] == 20 and table.loc["slow", "timeout"] == 0
    assert table["runs"].sum() == len(runs)


def test_case_ids_of_the_generators_name_robot_and_scenario():
    assert parse_case_id("paper-s2026-0003") == ("paper", "random")
    assert parse_case_id("hall6-ill-conditioned-s1-0002") == ("hall6", "ill-conditioned")
    assert parse_case_id("paper-slack1-s9-0000") == ("paper", "slack")
    assert parse_case_id("gantry3-noisy100um-s4-0001") == ("gantry3", "noisy")
    assert parse_case_id("paper") == (None, "paper") and parse_case_id("my case") == (None, "-")


def test_performance_profile_names_the_methods_that_never_solve_a_case():
    runs = _job_runs().assign(success=lambda r: r["success"] & ~r["method"].eq("often-fails"))
    section = profile.build(runs, {})
    assert section.text.endswith("Never solved a case (their curves lie on 0): often-fails.")


def test_start_label_names_a_random_start_once():
    assert start_label("scipy-lsq", '{"start": "random"}') == "scipy-lsq (start=random)"
    assert start_label("scipy-lsq[start=random]", '{"start": "random"}') == "scipy-lsq[start=random]"
    assert start_label("scipy-lsq", '{"start": "centre"}') == "scipy-lsq"
    assert start_label("paper-ga", "") == "paper-ga"
