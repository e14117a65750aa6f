"""The all-solutions oracle (problem.equilibria) against independent truth: the paper's checked
reference numbers (tests/paper_reference.py), problem.model.residuals at every root, generating
poses, and msolve's exact solutions."""

import dataclasses
import json
import os

import numpy as np
import pytest

from benchmarks.cli import main
from benchmarks.commands.equilibria import _incomplete_reason
from benchmarks.formats.casefile import read_cases
from problem import model
from problem.equilibria import Certificate, all_equilibria, classify_answer
from problem.equilibria.classify import GENERATING, INFEASIBLE_ROOT, NONE, OTHER_STABLE_FEASIBLE
from problem.equilibria.msolve import msolve_binary, solve_with_msolve
from problem.equilibria.polynomial import quadratic_system, unknowns_from_z
from problem.errors import LengthsError
from problem.poses import generate_poses, mark_ambiguity
from problem.robot import load_robot
from problem.scoring import STABLE, orientation_error
from problem.slack import generate_slack_cases
from tests.paper_reference import EXACT_EQUILIBRIUM, PAPER_GA_ANSWERS, PAPER_LENGTHS

needs_msolve = pytest.mark.skipif(
    msolve_binary() is None, reason="msolve not installed (see problem/equilibria/msolve.py)"
)
#: lengths of the paper's platform level at the workspace centre (psi = 0): every cable alike
SYMMETRIC_POSE = np.array([1.5, 1.5, 1.5, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def paper_set(paper):
    return all_equilibria(paper, PAPER_LENGTHS)


def _same_pose(a, b, tol):
    return np.linalg.norm(a[:3] - b[:3]) < tol and orientation_error(a, b) < tol


def test_paper_case_has_140_roots_12_real_3_feasible_one_in_bounds(paper_set):
    taut = [s for s in paper_set.solutions if all(s.taut)]
    assert paper_set.complex_count == 140
    assert paper_set.real_count == len(taut) == 12
    assert sum(s.feasible for s in taut) == 3
    inside = [s for s in taut if s.in_bounds]
    assert len(inside) == 1
    assert np.allclose(inside[0].z, EXACT_EQUILIBRIUM, atol=2e-7)
    assert inside[0].stable and not paper_set.degenerate and paper_set.complete
    cert = paper_set.taut_certificate
    assert (cert.paths_tracked, cert.paths_failed, cert.paths_at_infinity, cert.duplicate_endpoints) == (140, 0, 0, 0)


def test_paper_case_is_unambiguous(paper_set):
    physical = paper_set.physical
    assert len(physical) == 1 and not paper_set.ambiguous
    assert np.allclose(physical[0].z, EXACT_EQUILIBRIUM, atol=2e-7)


def test_every_real_root_is_a_root_of_the_model(paper_set, paper):
    assert paper_set.solutions
    for root in paper_set.solutions:
        taut = np.flatnonzero(root.taut)
        r = model.residuals(paper, root.z, PAPER_LENGTHS)
        assert np.max(np.abs(np.r_[r[taut], r[paper.n_cables:]])) < 1e-10
        assert np.all(root.tensions[~np.array(root.taut)] == 0.0)


@pytest.mark.parametrize("name", ["paper", "gantry3"])
def test_generating_pose_is_among_the_roots(name):
    robot = load_robot(name)
    for case in generate_poses(robot, 3, seed=11):
        found = all_equilibria(robot, case.lengths, slack=False)
        cert = found.taut_certificate
        assert cert.paths_failed == 0 and not found.degenerate
        assert found.complete and cert.trace_test_passed and cert.paths_tracked == cert.start_roots_verified
        matches = [s for s in found.solutions if _same_pose(s.z, case.truth, 1e-7)]
        assert len(matches) == 1 and matches[0].physical
        assert np.allclose(matches[0].tensions, case.truth[6:], atol=1e-6)
        assert classify_answer(found, case.truth, case.truth) == GENERATING


def test_slack_equilibrium_is_found_with_its_slack_cable(paper):
    for case in generate_slack_cases(paper, 2, seed=5):
        found = all_equilibria(paper, case.lengths)
        for k, first in enumerate(found.solutions):  # each pose once, whatever its Euler angles
            assert not any(_same_pose(first.z, other.z, 1e-7) for other in found.solutions[k + 1 :])
        matches = [s for s in found.solutions if _same_pose(s.z, case.truth, 1e-7)]
        assert len(matches) == 1
        assert list(matches[0].taut) == [bool(f > 0) for f in case.truth[6:]]
        assert matches[0].physical


def test_classify_answer_labels(paper_set):
    truth = EXACT_EQUILIBRIUM
    for answer, _ in PAPER_GA_ANSWERS:  # ~5 mm / 0.01 rad off: still the generating equilibrium
        assert classify_answer(paper_set, answer, truth) == GENERATING
    flipped = next(s for s in paper_set.solutions if s.feasible and not s.in_bounds)
    assert classify_answer(paper_set, flipped.z, truth) == INFEASIBLE_ROOT
    assert classify_answer(paper_set, np.r_[1.5, 1.5, 1.0, np.zeros(3), np.ones(4)], truth) == NONE


def test_classify_answer_other_stable_feasible(paper_set):
    # no generated paper case is ambiguous, so make the flipped root a second valid equilibrium
    flipped = next(s for s in paper_set.solutions if s.feasible and not s.in_bounds)
    valid = dataclasses.replace(flipped, in_bounds=True, stability=STABLE)
    ambiguous = dataclasses.replace(paper_set, solutions=[valid if s is flipped else s for s in paper_set.solutions])
    assert ambiguous.ambiguous and not paper_set.ambiguous
    assert classify_answer(ambiguous, flipped.z, EXACT_EQUILIBRIUM) == OTHER_STABLE_FEASIBLE
    assert classify_answer(ambiguous, EXACT_EQUILIBRIUM, EXACT_EQUILIBRIUM) == GENERATING


def test_symmetric_lengths_are_reported_degenerate(paper):
    lengths = model.inverse_kinematics(paper, SYMMETRIC_POSE)
    assert np.ptp(lengths) < 1e-12
    found = all_equilibria(paper, lengths, slack=False)
    assert found.degenerate
    assert "degenerate" in found.message and "not isolated" in found.message


def test_spatial_system_vanishes_at_a_non_coplanar_equilibrium(paper):
    bent = dataclasses.replace(paper, name="paper-bent", attachments=paper.attachments + np.array([0.0, 0.0, 0.05]))
    (case,) = generate_poses(bent, 1, seed=3)
    system = quadratic_system(bent)
    assert system.spatial and not quadratic_system(paper).spatial
    x = unknowns_from_z(system, bent, case.truth, case.lengths)
    values, _ = system.evaluate(np.r_[x, 1.0][None], (case.lengths**2)[None])
    assert np.max(np.abs(values)) < 1e-9
    values, _ = system.evaluate(np.r_[x + 1e-3, 1.0][None], (case.lengths**2)[None])
    assert np.max(np.abs(values)) > 1e-4


def test_bad_lengths_raise_lengths_error(paper):
    with pytest.raises(LengthsError, match="4 cables but 3"):
        all_equilibria(paper, [2.0, 2.0, 2.0])


def test_polynomial_system_vanishes_at_the_exact_equilibrium(paper):
    system = quadratic_system(paper)
    x = unknowns_from_z(system, paper, EXACT_EQUILIBRIUM, PAPER_LENGTHS)
    values, _ = system.evaluate(np.r_[x, 1.0][None], (PAPER_LENGTHS**2)[None])
    assert np.max(np.abs(values)) < 1e-6  # the notes' 7 digits
    perturbed = x + 1e-3
    values, _ = system.evaluate(np.r_[perturbed, 1.0][None], (PAPER_LENGTHS**2)[None])
    assert np.max(np.abs(values)) > 1e-4


def test_cli_json_contract(capsys):
    code = main(["equilibria", "--lengths", *map(str, PAPER_LENGTHS), "--json", "--no-slack"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    assert {"solutions", "complex_count", "real_count", "paths_tracked", "paths_failed", "paths_at_infinity",
            "max_residual", "max_condition_number"} <= set(out)
    assert (out["complex_count"], out["real_count"], len(out["solutions"])) == (140, 12, 12)
    keys = {"position", "euler", "tensions", "feasible", "in_bounds", "stable", "taut"}
    assert all(keys <= set(s) for s in out["solutions"])
    assert sum(s["in_bounds"] for s in out["solutions"]) == 1


def test_a_subset_not_certified_says_why(capsys):
    """A start system missing roots (monodromy stopped short of msolve's count) makes its subset's
    JSON say how many may be missing; a certified one says nothing."""
    full = Certificate((0, 1, 2, 3), 216, 0, 0, 0, 216, 10, 1.0, start_roots_verified=216, trace_test_passed=True)
    short = dataclasses.replace(full, paths_tracked=212, trace_test_passed=False)
    assert _incomplete_reason(full) == ""
    assert "216 start roots and 212 are known: up to 4 roots" in _incomplete_reason(short)
    assert "trace test" in _incomplete_reason(dataclasses.replace(short, start_roots_verified=-1))
    main(["equilibria", "--lengths", *map(str, PAPER_LENGTHS), "--json"])
    assert all(subset["incomplete_reason"] == "" for subset in json.loads(capsys.readouterr().out)["subsets"])


def test_cli_reports_degenerate_and_bad_input(capsys, paper):
    lengths = model.inverse_kinematics(paper, SYMMETRIC_POSE)
    assert main(["equilibria", "--lengths", *(repr(float(v)) for v in lengths), "--no-slack"]) == 1
    assert "degenerate" in capsys.readouterr().err
    assert main(["equilibria", "--lengths", "1", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "4 cables but 2" in err[0]


@needs_msolve
def test_msolve_flags_symmetric_lengths_positive_dimensional(paper):
    lengths = np.round(model.inverse_kinematics(paper, SYMMETRIC_POSE), 4)
    assert solve_with_msolve(quadratic_system(paper), lengths).positive_dimensional


#: msolve's real roots of 5 cases took 36 s on the paper robot, 100 s gantry3, 139 s hall6, 391 s
#: camera4 and more than 600 s lift5 (15 Dec 2026, 2-core machine at load 3 to 4): all but the
#: paper robot only on request, each with an hour's timeout
FULL_CROSS_CHECK = os.environ.get("CDPR_BENCH_FULL_CROSS_CHECK") == "1"
on_request = [pytest.mark.skipif(not FULL_CROSS_CHECK, reason="minutes; CDPR_BENCH_FULL_CROSS_CHECK=1"),
              pytest.mark.timeout(3600)]


@needs_msolve
@pytest.mark.slow
@pytest.mark.parametrize(
    "name",
    ["paper", *(pytest.param(name, marks=on_request) for name in ("gantry3", "camera4", "lift5", "hall6", "pallet4"))],
)
def test_real_roots_equal_msolve_on_5_random_cases(name):
    """Every real root msolve finds, and no other, on seeded random cases of every bundled robot
    (camera4 and lift5 have attachments off one plane: the spatial formulation)."""
    robot = load_robot(name)
    system = quadratic_system(robot)
    for case in generate_poses(robot, 5, seed=2026):
        lengths = np.round(case.lengths, 4)
        exact = solve_with_msolve(system, lengths, timeout=900.0)
        found = all_equilibria(robot, lengths, slack=False)
        ours = np.array([unknowns_from_z(system, robot, s.z, lengths) for s in found.solutions])
        assert not exact.positive_dimensional and found.taut_certificate.paths_failed == 0
        assert found.taut_certificate.trace_test_passed
        assert len(ours) == len(exact.real), case.case_id
        for root in exact.real:
            assert np.min(np.max(np.abs(ours - root), axis=1)) < 1e-8, case.case_id


def test_poses_mark_ambiguous_writes_a_readable_column(tmp_path, paper):
    out = tmp_path / "cases.csv"
    assert main(["poses", "--count", "1", "--seed", "4", "--out", str(out), "--mark-ambiguous"]) == 0
    header, *rows = out.read_text().splitlines()
    assert header.split(",")[-1] == "ambiguous" and all(r.split(",")[-1] in ("true", "false") for r in rows)
    cases = read_cases(out, paper)
    assert len(cases) == 1 and cases[0].ambiguous == (rows[0].split(",")[-1] == "true")  # read back
    (marked,) = mark_ambiguity(paper, cases)
    assert rows[0].split(",")[-1] == str(marked.ambiguous).lower()
