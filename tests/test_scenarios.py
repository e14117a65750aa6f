"""Scenarios and the bundled robots with non-coplanar attachments: every generated case is checked
against the definition of its scenario, from the model, the oracle or the noise model."""

from __future__ import annotations

import csv
import dataclasses

import numpy as np
import pytest

from benchmarks.cli import main
from benchmarks.suites.loading import suites_folder
from problem import model, scenarios, scoring
from problem.equilibria import all_equilibria
from problem.errors import PoseGenerationError
from problem.poses import generate_poses, paper_case
from problem.robot import load_robot
from problem.scenarios import (
    EDGE_TENSION_FRACTION,
    NO_AMBIGUOUS_CASES,
    NOISE_SIGMAS,
    NoisyCase,
    ambiguous_cases,
    clearly_ambiguous,
    dk_condition,
    generate_scenario,
    smallest_tension_share,
)
from tests.regenerated import assert_same_row


@pytest.fixture(scope="module")
def paper():
    return load_robot("paper")


def assert_physical_equilibrium(robot, case, tol=1e-9):
    """The truth solves the case's lengths and is stable, feasible and inside the bounds."""
    assert np.max(np.abs(model.residual_at(robot, case.truth, case.lengths))) < tol
    assert robot.bounds.contains(case.truth)
    assert scoring.stability(robot, case.truth).stable


@pytest.mark.parametrize("name, cables", [("camera4", 4), ("lift5", 5)])
def test_new_robots_have_non_coplanar_attachments_and_feasible_stable_poses(name, cables):
    robot = load_robot(name)
    assert robot.n_cables == cables
    assert np.ptp(robot.attachments[:, 2]) >= 0.1  # two attachment levels, 0.15 to 0.2 m apart
    for case in generate_poses(robot, 3, seed=0):
        assert_physical_equilibrium(robot, case)
        assert np.allclose(model.inverse_kinematics(robot, case.truth[:6]), case.lengths, atol=1e-12)


def test_edge_cases_have_a_nearly_slack_cable_and_reproduce(paper):
    cases = generate_scenario(paper, "edge", 2, seed=2)
    for case in cases:
        assert_physical_equilibrium(paper, case)
        assert 0 <= np.min(case.truth[6:]) <= EDGE_TENSION_FRACTION * paper.weight / paper.n_cables
    again = generate_scenario(paper, "edge", 2, seed=2)
    assert [c.case_id for c in again] == [c.case_id for c in cases]
    assert all(np.array_equal(a.lengths, b.lengths) for a, b in zip(again, cases, strict=True))


def test_edge_cases_exist_for_a_robot_whose_sampling_box_has_none():
    # gantry3's own sampling box gave no pose with a tension below 5 % of m g / n in 100 draws
    robot = load_robot("gantry3")
    for case in generate_scenario(robot, "edge", 2, seed=1):
        assert_physical_equilibrium(robot, case)
        assert smallest_tension_share(robot, case.truth) <= EDGE_TENSION_FRACTION


def test_edge_cases_are_found_for_a_seed_whose_first_ten_pools_hold_too_few():
    # gantry3's pools of 8 from seed 4 hold fewer than 2 edge poses in the first ten (2 by the
    # twelfth): this seed, as 6, 7 and 9 and pallet4's 2 and 8, was refused after ten pools
    robot = load_robot("gantry3")
    cases = generate_scenario(robot, "edge", 2, seed=4)
    assert [c.case_id for c in cases] == ["gantry3-edge-s4-0000", "gantry3-edge-s4-0001"]
    for case in cases:
        assert_physical_equilibrium(robot, case)
        assert np.allclose(model.inverse_kinematics(robot, case.truth[:6]), case.lengths, atol=1e-12)
        assert smallest_tension_share(robot, case.truth) <= EDGE_TENSION_FRACTION


def test_the_edge_search_stops_at_its_budget_with_one_line(monkeypatch):
    monkeypatch.setattr(scenarios, "EDGE_CANDIDATES_PER_CASE", 4)  # one pool of 8 for two cases
    with pytest.raises(PoseGenerationError, match=r"^found only [01] of 2 edge cases of robot 'gantry3' in 8 random "
                                                  r"poses: [^\n]*$"):
        generate_scenario(load_robot("gantry3"), "edge", 2, seed=4)


def test_the_standard_suites_edge_cases_regenerate_unchanged(tmp_path):
    # the longer search only continues after the old one: a seed it served keeps its cases
    from benchmarks.suites.generate_standard import STANDARD_SEED, V2

    out = tmp_path / "edge.csv"
    argv = ["poses", "--robot", "gantry3", "--scenario", "edge", "--count", str(V2.cases_per_cell),
            "--seed", str(STANDARD_SEED), "--out", str(out)]
    assert main(argv) == 0
    written = list(csv.DictReader(out.open()))
    shipped = {row["case_id"]: row for row in csv.DictReader((suites_folder() / V2.file).open())}
    assert len(written) == V2.cases_per_cell
    for row in written:
        assert_same_row(row, {key: shipped[row["case_id"]][key] for key in row}, row["case_id"])


def test_ill_conditioned_cases_lie_in_the_top_decile_of_independent_random_poses(paper):
    cases = generate_scenario(paper, "ill-conditioned", 2, seed=5)
    independent = generate_poses(paper, 20, seed=6)
    decile = np.quantile([dk_condition(paper, c.truth) for c in independent], 0.9)
    for case in cases:
        assert_physical_equilibrium(paper, case)
        # measured against a numerical Jacobian, not the one the scenario ranked by
        step = 1e-6
        jac = np.column_stack(
            [(model.residual_at(paper, case.truth + step * e, case.lengths)
              - model.residual_at(paper, case.truth - step * e, case.lengths)) / (2 * step)
             for e in np.eye(paper.n_unknowns)]
        )
        assert np.linalg.cond(jac) >= 0.9 * decile


@pytest.fixture(scope="module")
def paper_equilibria(paper):
    return all_equilibria(paper, paper_case(paper).lengths)


def test_clearly_ambiguous_needs_two_isolated_loaded_equilibria(paper, paper_equilibria):
    (unique,) = paper_equilibria.physical
    assert clearly_ambiguous(paper, paper_equilibria) == []
    # the same hanging pose under another rotation (same position and tensions): a continuum
    twin = dataclasses.replace(unique, z=np.r_[unique.z[:3], unique.z[3:6] + [0.3, -0.2, 0.1], unique.z[6:]])
    assert clearly_ambiguous(paper, dataclasses.replace(paper_equilibria, solutions=[unique, twin])) == []
    moved = dataclasses.replace(unique, z=np.r_[unique.z[:3] + 0.1, unique.z[3:]])
    assert clearly_ambiguous(paper, dataclasses.replace(paper_equilibria, solutions=[unique, moved])) == [unique, moved]
    # a cable counted as taut with (almost) no tension is a slack cable, not a clear second answer
    barely = dataclasses.replace(moved, z=np.r_[moved.z[:6], 1e-4, moved.z[7:]])
    assert clearly_ambiguous(paper, dataclasses.replace(paper_equilibria, solutions=[unique, barely])) == []


@pytest.mark.parametrize("name", NO_AMBIGUOUS_CASES)
def test_ambiguous_refuses_at_once_the_robots_searched_without_a_find(name, capsys, tmp_path):
    with pytest.raises(PoseGenerationError, match=f"robot '{name}' has no ambiguous cases"):
        generate_scenario(load_robot(name), "ambiguous", 1, seed=0)
    from benchmarks.cli import main

    assert main(["poses", "--robot", name, "--scenario", "ambiguous", "--count", "1", "--seed", "0",
                 "--out", str(tmp_path / "a.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no ambiguous cases" in err and not (tmp_path / "a.csv").exists()


def test_ambiguous_searches_a_changed_copy_of_a_searched_robot(paper):
    # a heavier paper robot is another robot: searched (two candidates here), not refused by its name
    heavier = dataclasses.replace(paper, mass=2 * paper.mass)
    with pytest.raises(PoseGenerationError, match="found only 0 of 1 ambiguous cases of robot 'paper' in 2"):
        ambiguous_cases(heavier, 1, seed=0, candidates_per_case=2)


def test_noisy_cases_follow_the_noise_model(paper):
    cases = generate_scenario(paper, "noisy", 12, seed=3)
    assert all(isinstance(c, NoisyCase) for c in cases)
    assert [c.sigma for c in cases] == [NOISE_SIGMAS[k % 2] for k in range(12)]
    standardised = []
    for case in cases:
        assert_physical_equilibrium(paper, case, tol=1e-10)
        noise = case.lengths - model.inverse_kinematics(paper, case.nominal[:6])
        standardised += list(noise / case.sigma)
        # the truth moved with the noise, by at most what a first-order sensitivity allows
        moved = scoring.position_error(case.truth, case.nominal)
        assert 0 < moved < 1e3 * case.sigma
        assert case.extra_columns["noise_sigma"] == case.sigma
    # 48 standard normal draws: their mean square is 1 within a wide margin
    assert 0.5 < np.mean(np.square(standardised)) < 1.7


def test_noisy_truth_is_the_equilibrium_nearest_the_noise_free_pose(paper):
    case = generate_scenario(paper, "noisy", 2, seed=4)[1]
    distances = [scoring.position_error(e.z, case.nominal) for e in all_equilibria(paper, case.lengths).solutions]
    assert np.isclose(min(distances), scoring.position_error(case.truth, case.nominal), atol=1e-9)


@pytest.mark.parametrize("scenario, count, seed", [("storm", 1, 0), ("edge", -1, 0), ("noisy", 1, -2)])
def test_bad_scenario_arguments_are_refused(paper, scenario, count, seed):
    with pytest.raises(PoseGenerationError):
        generate_scenario(paper, scenario, count, seed)


def test_cli_poses_scenario_writes_a_readable_case_file_with_the_noise_free_pose(paper, tmp_path):
    from benchmarks.cli import main
    from benchmarks.formats.casefile import read_cases

    out = tmp_path / "noisy.csv"
    assert main(["poses", "--count", "2", "--seed", "3", "--scenario", "noisy", "--out", str(out)]) == 0
    header, *rows = out.read_text().splitlines()
    assert header.endswith(",nominal_x,nominal_y,nominal_z,nominal_theta,nominal_phi,nominal_psi,noise_sigma")
    expected = generate_scenario(paper, "noisy", 2, seed=3)
    for row, case, read in zip(rows, expected, read_cases(out, paper), strict=True):
        assert np.array_equal(read.lengths, case.lengths)  # the truth solves the noisy lengths it is written with
        assert np.array_equal(np.array(row.split(",")[-7:-1], dtype=float), case.nominal[:6])
    assert main(["poses", "--count", "1", "--seed", "0", "--scenario", "storm", "--out", str(out)]) == 2


def test_robot_pictures_draw_each_cable_at_its_length():
    import pandas as pd

    from benchmarks.report import robots

    section = robots.build(pd.DataFrame({"robot": ["camera4", "lift5", "missing.toml"]}), {})
    assert list(section.table["robot"]) == ["camera4", "lift5"] and "missing.toml" in section.text
    for ax, name in zip(section.figure.axes[::2], ("camera4", "lift5"), strict=True):  # whole-robot panels
        robot = load_robot(name)
        cables = [np.array(line.get_data_3d()) for line in ax.lines[: robot.n_cables]]
        drawn = [np.linalg.norm(c[:, 1] - c[:, 0]) for c in cables]
        expected = model.inverse_kinematics(robot, generate_poses(robot, 1, seed=0)[0].truth[:6])
        assert np.allclose(drawn, expected, atol=1e-9)
