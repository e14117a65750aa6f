"""The report's slack-case and memetic sections, on hand-made runs whose answers are known."""

import json

import pandas as pd

from benchmarks.report import memetic, slack
from problem.slack import generate_slack_cases, slack_cable_of


def _run(method, case, success, z, **extra):
    row = dict(
        method=method,
        case_id=case,
        success=success,
        converged=success,
        status="converged" if success else "failed",
        position_error=0.0 if success else 0.1,
        tension_error=0.0,
        delta=0.0,
        iterations=10,
        wall_time=1.0,
        z=json.dumps(z),
    )
    return row | extra


def test_slack_case_ids_name_the_slack_cable(paper):
    cases = generate_slack_cases(paper, 3, seed=1)
    assert [slack_cable_of(c.case_id) for c in cases] == [0, 1, 2]
    assert slack_cable_of("paper-s2026-0001") is None and slack_cable_of("paper") is None


def test_slack_section_reports_the_tension_of_the_slack_cable():
    z_energy = [1, 1, 1, 0, 0, 0, 0.0, 2.0, 3.0, 4.0]  # cable 1 slack, reported 0
    z_taut = [1, 1, 1, 0, 0, 0, 0.7, 2.0, 3.0, 4.0]  # pulls on the slack cable
    runs = pd.DataFrame(
        [
            _run("energy-ipopt", "paper-slack1-s9-0000", True, z_energy),
            _run("scipy-lsq", "paper-slack1-s9-0000", False, z_taut),
            _run("scipy-lsq", "paper-s9-0001", True, z_taut),  # not a slack case: left out
        ]
    )
    section = slack.build(runs, {})
    table = section.table.set_index("method")
    assert table.loc["energy-ipopt", "slack f (N)"].startswith("0 ")
    assert table.loc["scipy-lsq", "slack f (N)"].startswith("0.7")
    assert table.loc["scipy-lsq", "runs"] == 1 and table.loc["scipy-lsq", "success (pose found)"] == "0%"
    assert "cannot represent" in section.text


def test_slack_section_says_when_a_suite_has_none():
    runs = pd.DataFrame([_run("scipy-lsq", "paper", True, [0] * 10)])
    assert slack.build(runs, {}).table is None


def test_memetic_section_scores_the_cases_where_the_plain_ga_stalls():
    z = [0] * 10
    runs = pd.DataFrame(
        [
            _run("paper-ga", "a", False, z),
            _run("paper-ga", "a", False, z),
            _run("paper-ga", "b", True, z),
            _run("memetic-ga", "a", True, z),
            _run("memetic-ga", "a", False, z),
            _run("memetic-ga", "b", True, z),
        ]
    )
    table = memetic.build(runs, {}).table.set_index("method")
    column = "success where paper-ga stalls (1 cases)"
    assert table.loc["paper-ga", column] == "0/2"
    assert table.loc["memetic-ga", column] == "1/2"
    assert table.loc["memetic-ga", "success"] == "67%"
