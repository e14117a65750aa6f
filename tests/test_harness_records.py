"""A run's record: ``converged`` is the method's claim verified by the verdict, ``success`` the
true pose reached, and ``params`` the resolved configuration whether the run finished or failed;
a noisy case's row adds its errors against the noise-free pose, and a folder of an older version
(without the columns added since) resumes and reads back with them empty."""

from __future__ import annotations

import csv
import dataclasses
import json
import re

import numpy as np
import pandas as pd
import pytest

from benchmarks.formats.casefile import read_suite_cases, write_cases
from benchmarks.formats.cells import CaseFileError
from benchmarks.formats.columns import NOISY_COLUMNS, RECORD_COLUMNS, SENSOR_COLUMNS, TRACKING_COLUMNS
from benchmarks.formats.storage import load_runs
from benchmarks.harness.executors.local import LocalExecutor
from benchmarks.harness.plan import method_entries, plan_runs
from benchmarks.harness.records import any_equilibrium_reached, failure_row, solution_row
from benchmarks.harness.runner import run_benchmark
from benchmarks.report import build_report
from benchmarks.suites.loading import load_suite
from methods.core.base import CONVERGED, FAILED, Budget, Method, Outcome
from methods.core.status import ERROR
from methods.paper_ga import PaperGA
from problem import model, scoring
from problem.dk import DKProblem
from problem.poses import generate_poses
from problem.scenarios import NoisyCase, generate_scenario
from problem.slack import generate_slack_cases
from tests.toy_methods import Midpoint, SecondMidpoint


def _spec(method=Midpoint):
    suite = load_suite("quick")
    return plan_runs(suite, method_entries(suite, [method]))[0]


class Claims(Method):
    """Claims convergence with whatever answer it is given."""

    name = "toy-claims"
    answer: np.ndarray = np.zeros(0)

    def run(self, problem, rng, progress):
        progress.offer(self.answer, 0.0)
        return Outcome(self.answer, CONVERGED, "trust me")


def _row(spec, answer):
    method = Claims()
    method.answer = np.asarray(answer, dtype=float)
    solution = method.solve(DKProblem(spec.robot, spec.lengths), seed=spec.seed)
    return solution, solution_row(spec, solution)


def test_a_claimed_convergence_with_a_wrong_answer_is_neither_converged_nor_successful():
    spec = _spec()
    wrong = np.array(spec.truth) + 0.05
    solution, row = _row(spec, wrong)
    assert row["status"] == FAILED and not row["converged"] and not row["success"]
    assert row["delta"] == solution.delta > 1e-4
    assert row["delta"] == scoring.verdict(spec.robot, wrong, np.asarray(spec.lengths), 1e-4).delta


def test_the_truth_is_converged_and_successful():
    spec = _spec()
    _, row = _row(spec, spec.truth)
    assert row["status"] == CONVERGED and row["converged"] and row["success"] and row["position_error"] == 0.0


def test_converged_is_not_success_when_the_answer_is_another_equilibrium():
    """A slightly moved truth claimed at a loose tolerance: the stop rule holds, the pose is wrong."""
    spec = _spec()
    moved = np.array(spec.truth)
    moved[0] += 0.01
    solution, row = _row(spec, moved)
    if solution.converged:  # Delta of a 1 cm move is below 1e-4 for the paper robot
        assert row["converged"] and not row["success"]
    assert row["position_error"] > scoring.POSITION_TOLERANCE


def test_failed_and_finished_rows_record_the_same_resolved_params():
    spec = dataclasses.replace(_spec(PaperGA), params={"pc": 0.5}, budget=Budget(max_iterations=3))
    solution = PaperGA(**spec.params).solve(DKProblem(spec.robot, spec.lengths), seed=spec.seed, budget=spec.budget)
    finished = json.loads(solution_row(spec, solution)["params"])
    failed = json.loads(failure_row(spec, ERROR, "boom", 0.1)["params"])
    assert finished == failed
    assert set(finished) == set(PaperGA.params) and finished["pc"] == 0.5
    assert finished["max_generations"] == 3  # the cap applied, not the default 20000


class SlackClaims(Claims):
    """Claims convergence, judged slack-aware (as energy-ipopt is)."""

    name = "toy-slack-claims"
    slack_aware = True


def test_a_claimed_convergence_with_a_pushing_cable_fails_and_says_why(paper):
    case = generate_slack_cases(paper, 1, seed=3)[0]
    pushing = case.truth.copy()
    pushing[6] = -1e-10  # the slack cable pushes, a hair inside the bounds' tolerance
    method = SlackClaims()
    method.answer = pushing
    solution = method.solve(DKProblem(paper, case.lengths), seed=0)
    assert solution.judged_delta < solution.tolerance and solution.in_bounds
    assert solution.status == FAILED and "negative tension" in solution.message


def _rotation_angle(a, b):
    """The angle of the rotation between two orientations, from the trace of R_a^T R_b."""
    ra, rb = model.rotation_matrix(np.asarray(a)[3:6]), model.rotation_matrix(np.asarray(b)[3:6])
    return float(np.arccos(np.clip((np.trace(ra.T @ rb) - 1) / 2, -1, 1)))


def test_a_noisy_case_row_records_its_errors_against_the_noise_free_pose(tmp_path, paper):
    noisy = generate_scenario(paper, "noisy", 2, seed=5)
    plain = generate_poses(paper, 1, seed=5)
    path = write_cases([*noisy, *plain], tmp_path / "noisy.csv", paper, "paper")  # a plain row leaves them empty
    suite = load_suite(str(path))
    assert [isinstance(c, NoisyCase) for c in suite.cases] == [True, True, False]
    folder = run_benchmark(suite, method_entries(suite, ["scipy-lsq"]), tmp_path / "out", executor=LocalExecutor(1),
                           progress=False, label_equilibria=False)
    runs = pd.read_csv(folder / "runs.csv")  # plain pandas: the new columns are numbers, empty cells NaN
    assert all(runs[column].dtype == float for column in NOISY_COLUMNS)
    for case in noisy:
        row = runs.set_index("case_id").loc[case.case_id]
        z = np.array(json.loads(row["z"]))
        assert row["success"] and row["noise_sigma"] == case.sigma
        assert row["nominal_position_error"] == pytest.approx(np.linalg.norm(z[:3] - case.nominal[:3]), rel=1e-12)
        assert row["nominal_orientation_error"] == pytest.approx(_rotation_angle(case.nominal, z), abs=1e-9)
        # the answer is the noisy lengths' equilibrium: the noise alone moved it from the noise-free pose
        assert row["position_error"] < 1e-6 < row["nominal_position_error"]
    assert runs.set_index("case_id").loc[plain[0].case_id, list(NOISY_COLUMNS)].isna().all()
    table = build_report(folder)["markdown"].read_text().split("## Sensitivity to encoder noise", 1)[1]
    assert re.search(r"\| scipy-lsq \| 0\.1 \| 1 \| 100% \|", table) and "| scipy-lsq | 1 | 1 | 100% |" in table


@pytest.mark.parametrize(
    "column, text, expected",
    [("nominal_y", "nan", "column 'nominal_y': 'nan' is not a finite number"),
     ("noise_sigma", "-0.001", "column 'noise_sigma': -0.001 is not a standard deviation"),
     ("nominal_psi", "", "column 'nominal_psi': empty (a noisy case fills")],
)
def test_bad_noise_free_poses_are_refused_naming_row_and_column(tmp_path, paper, column, text, expected):
    path = write_cases(generate_scenario(paper, "noisy", 2, seed=5), tmp_path / "noisy.csv", paper, "paper")
    rows = list(csv.reader(path.read_text().splitlines()))
    rows[2][rows[0].index(column)] = text
    path.write_text("\n".join(",".join(row) for row in rows) + "\n")
    with pytest.raises(CaseFileError, match=re.escape(f"row 2, {expected}")):
        read_suite_cases(path, paper)


def test_an_older_results_folder_resumes_and_reads_back_with_the_new_columns(tmp_path):
    suite = load_suite("quick")
    suite = dataclasses.replace(suite, cases=suite.cases[:2])
    folder = tmp_path / "old"
    run_benchmark(suite, method_entries(suite, [Midpoint]), folder, executor=LocalExecutor(1), progress=False)
    # the folder as the version before the noisy, tracking and sensor columns wrote it
    old = len(RECORD_COLUMNS) - len(NOISY_COLUMNS) - len(TRACKING_COLUMNS) - len(SENSOR_COLUMNS)
    with open(folder / "runs.csv", newline="") as handle:
        rows = [row[:old] for row in csv.reader(handle)]
    with open(folder / "runs.csv", "w", newline="") as handle:
        csv.writer(handle).writerows(rows)
    pd.read_csv(folder / "runs.csv").to_parquet(folder / "runs.parquet", index=False)
    assert list(load_runs(folder).columns) == list(RECORD_COLUMNS), "an old parquet reads with the new columns"
    before = load_runs(folder)
    run_benchmark(suite, method_entries(suite, [Midpoint, SecondMidpoint]), folder, executor=LocalExecutor(1),
                  resume=True, add_methods=True, progress=False)
    after = load_runs(folder)
    assert list(after.columns) == list(RECORD_COLUMNS) and len(after) == 4
    assert sorted(set(after["method"])) == ["toy-midpoint", "toy-midpoint-2"]
    pd.testing.assert_frame_equal(after.iloc[:2], before, check_dtype=False)  # the old rows, widened, unchanged
    with open(folder / "runs.csv", newline="") as handle:
        assert {len(row) for row in csv.reader(handle)} == {len(RECORD_COLUMNS)}


def test_the_ambiguity_flag_reads_back_and_a_bad_one_is_refused(tmp_path, paper):
    first, second, third = generate_poses(paper, 3, seed=1)
    cases = [dataclasses.replace(first, ambiguous=True), dataclasses.replace(second, ambiguous=False), third]
    path = write_cases(cases, tmp_path / "flags.csv", paper, "paper")
    assert [entry.case.ambiguous for entry in read_suite_cases(path, paper)] == [True, False, None]
    path.write_text(path.read_text().replace(",true\n", ",maybe\n"))
    with pytest.raises(CaseFileError, match="row 1, column 'ambiguous': 'maybe' is not true, false or none"):
        read_suite_cases(path, paper)


def test_an_ambiguous_case_is_solved_by_any_of_its_equilibria():
    spec = _spec()
    _, row = _row(spec, spec.truth)
    other = np.asarray(spec.truth[:6]) + np.r_[0.2, 0, 0, 0, 0, 0]
    wrong = row | {"success": False, "z": json.dumps([*other, *spec.truth[6:]])}
    # the answer sits at the second equilibrium: solved; with only the first listed, not
    assert any_equilibrium_reached(wrong, np.array([spec.truth[:6], other]))["success"]
    assert not any_equilibrium_reached(wrong, np.array([spec.truth[:6]]))["success"]
    assert not any_equilibrium_reached(wrong | {"feasible": False}, np.array([other]))["success"]
    assert any_equilibrium_reached(wrong, None) == wrong  # the oracle cannot judge: scored against the truth
