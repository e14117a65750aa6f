"""The ambiguous scenario on pallet4: every case has two or more physical equilibria by the oracle,
confirmed by an independent energy minimisation; the standard suite carries them with pallet4's
name and hash; the report draws one such case's equilibria side by side."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.optimize import minimize

from benchmarks.formats.casefile import write_cases
from benchmarks.report import ambiguous as ambiguous_section
from benchmarks.suites.loading import load_suite
from problem import model, scoring
from problem.energy import complementarity_residual, potential_energy
from problem.equilibria import all_equilibria, is_ambiguous
from problem.robot import load_robot, robot_digest
from problem.scenarios import EDGE_TENSION_FRACTION, generate_scenario
from tests.regenerated import assert_same_numbers

ROBOT = "pallet4"


@pytest.fixture(scope="module")
def suite():
    return load_suite("standard-v2")


@pytest.fixture(scope="module")
def ambiguous_cases(suite):
    return [case for case in suite.cases if suite.scenarios[case.case_id] == "ambiguous"]


def test_pallet4_is_top_heavy_with_coplanar_attachments():
    robot = load_robot(ROBOT)
    assert np.all(robot.attachments[:, 2] == 0) and robot.center_of_gravity[2] > 0


def test_every_ambiguous_case_of_the_suite_has_several_physical_equilibria_and_the_truth_is_one(ambiguous_cases, suite):
    assert len(ambiguous_cases) == 5
    for case in ambiguous_cases:
        robot = suite.robot_of(case.case_id)
        assert robot.name == ROBOT
        physical = all_equilibria(robot, case.lengths).physical
        assert len(physical) >= 2, case.case_id
        for e in physical:
            assert np.max(np.abs(complementarity_residual(robot, e.z, case.lengths))) < 1e-8
            assert scoring.stability(robot, e.z).stable and np.all(e.tensions >= 0) and robot.bounds.contains(e.z)
            assert np.min(e.tensions[list(e.taut)]) >= EDGE_TENSION_FRACTION * robot.weight / robot.n_cables
        distances = [scoring.position_error(case.truth, e.z) + scoring.orientation_error(case.truth, e.z)
                     for e in physical]
        assert min(distances) < 1e-8, case.case_id
        assert sorted(distances)[1] > 1e-2, "two distinct equilibria, not one listed twice"


def _energy_minima(robot, lengths: np.ndarray, starts: int, seed: int) -> list[np.ndarray]:
    """Local minima of the potential energy with no cable stretched, from seeded starts in the
    bounds (SLSQP; independent of the oracle's polynomial systems)."""
    rng = np.random.default_rng(seed)
    lower, upper = robot.bounds.lower[:6], robot.bounds.upper[:6]
    stretch = {"type": "ineq", "fun": lambda q: lengths - model.inverse_kinematics(robot, q)}
    minima = []
    for _ in range(starts):
        fit = minimize(lambda q: potential_energy(robot, q) / robot.weight, rng.uniform(lower, upper),
                       constraints=[stretch], method="SLSQP", options={"maxiter": 300, "ftol": 1e-12})
        if fit.status in (0, 8) and np.all(stretch["fun"](fit.x) > -1e-7):  # 8: converged, cannot descend
            minima.append(fit.x)
    return minima


def test_an_independent_energy_minimisation_finds_the_oracles_equilibria(ambiguous_cases, suite):
    case = ambiguous_cases[0]
    robot = suite.robot_of(case.case_id)
    physical = all_equilibria(robot, case.lengths).physical
    minima = _energy_minima(robot, case.lengths, starts=30, seed=1)

    def near(q, e):
        return scoring.position_error(q, e.z) < 1e-4 and scoring.orientation_error(q, e.z) < 1e-4

    assert sum(any(near(q, e) for q in minima) for e in physical) >= 2
    found = all_equilibria(robot, case.lengths)
    candidates = [e for e in found.solutions if e.stable and e.feasible]
    inside = [q for q in minima if np.all(q >= robot.bounds.lower[:6]) and np.all(q <= robot.bounds.upper[:6])]
    assert inside and all(any(near(q, e) for e in candidates) for q in inside), "the oracle missed a minimum"


def test_the_scenario_regenerates_the_suites_ambiguous_cases_flagged(ambiguous_cases):
    cases = generate_scenario(load_robot(ROBOT), "ambiguous", 2, seed=2026)
    assert all(case.ambiguous for case in cases)
    for made, shipped in zip(cases, ambiguous_cases, strict=False):
        assert made.case_id == shipped.case_id
        assert_same_numbers(made.lengths, shipped.lengths, made.case_id)
        assert_same_numbers(made.truth, shipped.truth, made.case_id)


def test_pallet4_rows_of_the_suite_carry_its_name_and_hash_and_its_other_cells_are_unambiguous(suite):
    import csv

    from benchmarks.suites.loading import suites_folder

    rows = [row for row in csv.DictReader((suites_folder() / "standard-v2.csv").open()) if row["robot"] == ROBOT]
    assert len(rows) == 20 and {row["robot_hash"] for row in rows} == {robot_digest(load_robot(ROBOT))}
    assert sorted({row["scenario"] for row in rows}) == ["ambiguous", "ill-conditioned", "noisy", "random"]
    robot = load_robot(ROBOT)
    for case in suite.cases:
        if suite.robot_of(case.case_id).name == ROBOT and suite.scenarios[case.case_id] != "ambiguous":
            assert not is_ambiguous(robot, case.lengths), case.case_id


def test_the_report_draws_each_equilibrium_and_counts_the_runs_that_reached_it(ambiguous_cases, tmp_path):
    import pandas as pd

    case, robot = ambiguous_cases[0], load_robot(ROBOT)
    physical = all_equilibria(robot, case.lengths).physical
    path = write_cases([case], tmp_path / "one.csv", robot, ROBOT, scenario="ambiguous")
    digest = load_suite(str(path)).digest
    meta = {"suite": {"name": "one", "hash": digest}, "command": ["cdpr-bench", "run", "--suite", str(path)]}
    answers = [physical[0].z, physical[0].z, physical[1].z, physical[1].z + 0.1]  # the last one reaches none
    runs = pd.DataFrame([dict(case_id=case.case_id, method=f"m{k}", scenario="ambiguous", feasible=True,
                              z=json.dumps(list(map(float, z)))) for k, z in enumerate(answers)])
    section = ambiguous_section.build(runs, meta)
    assert section is not None and section.figure is not None
    assert len(section.figure.axes) == 2 * len(physical)
    assert list(section.table["runs reaching it"][:2]) == ["2 of 4", "1 of 4"]
    assert section.table["methods"][0] == "m0, m1" and (section.table["stored truth"] == "yes").sum() == 1
    stale = meta | {"suite": {"name": "one", "hash": "0" * 64}}
    assert "cannot be read" in ambiguous_section.build(runs, stale).text
