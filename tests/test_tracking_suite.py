"""Tracking suites through the harness: one run tracks one trajectory (as ``cdpr-bench track``
does, same figures), a run stops at its time limit and says so, the report has its
table, and bad tracking suites (another robot, a changed or foreign trajectory, a method that
cannot track) are refused before any run."""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import re

import numpy as np
import pytest

from benchmarks.cli import main
from benchmarks.formats.casefile import TrackingCase, write_cases
from benchmarks.formats.cells import CaseFileError
from benchmarks.formats.columns import NOISY_COLUMNS
from benchmarks.formats.storage import ResultsError, load_runs
from benchmarks.formats.trajectory_file import write_trajectory
from benchmarks.harness.executors.local import LocalExecutor
from benchmarks.harness.plan import method_entries
from benchmarks.harness.records import STEP_DEADLINE_S
from benchmarks.harness.runner import run_benchmark
from benchmarks.harness.tracking import summary, track
from benchmarks.report import build_report
from benchmarks.suites.generate_tracking import regenerate_tracking_suite
from benchmarks.suites.loading import load_suite, suites_folder
from methods.core.registry import make_method
from problem.poses import generate_poses
from problem.robot import load_robot
from problem.trajectory import case_to_case


def _tracking_suite(folder, robot, steps=41, seed=11):
    """A suite file of one move of ``robot`` (``steps`` steps) and its trajectory file, in ``folder``."""
    first, second = generate_poses(robot, 2, seed=seed)
    path = case_to_case(robot, first, second, rate=100, seconds=(steps - 1) / 100)
    digest = hashlib.sha256(write_trajectory(path, folder / "moves" / "move.csv").read_bytes()).hexdigest()
    case = TrackingCase(f"{robot.name}-move", path.lengths[0], path.truth[0], trajectory=path,
                        source="moves/move.csv", digest=digest)
    return write_cases([case], folder / "tracks.csv", robot, robot.name, scenario="tracking"), path


@pytest.fixture(scope="module")
def tracked(paper, tmp_path_factory):
    """(suite file, trajectory, rows) of newton and scipy-root tracking a 41-step move."""
    folder = tmp_path_factory.mktemp("tracking")
    suite_file, path = _tracking_suite(folder, paper)
    suite = load_suite(str(suite_file))
    out = run_benchmark(suite, method_entries(suite, ["newton", "scipy-root"]), folder / "out",
                        executor=LocalExecutor(1), progress=False)
    return suite_file, path, load_runs(out).set_index("method"), out


def test_one_run_tracks_the_whole_trajectory_without_a_jump(paper, tracked):
    _, path, runs, _ = tracked
    for method in ("newton", "scipy-root"):
        row = runs.loc[method]
        direct = summary(track(paper, path, make_method(method)), STEP_DEADLINE_S)  # what `cdpr-bench track` finds
        assert row["steps"] == direct["steps"] == 41 and row["jumps"] == direct["jumps"] == 0
        assert row["position_error"] == pytest.approx(direct["max_position_error"], rel=1e-6, abs=1e-12)
        assert row["orientation_error"] == pytest.approx(direct["max_orientation_error"], rel=1e-6, abs=1e-12)
        assert row["position_error"] < 1e-8 and row["success"] and row["status"] == "converged"
        assert 0 < row["median_step_s"] <= row["p99_step_s"] and 0 <= row["within_budget"] <= 1
        assert row["step_budget_s"] == STEP_DEADLINE_S and row["equilibrium"] == "unlabelled"
        assert row[list(NOISY_COLUMNS)].isna().all()
        assert np.allclose(np.fromstring(row["z"].strip("[]"), sep=","), path.truth[-1], atol=1e-8)


def test_the_report_has_a_tracking_table(tracked):
    markdown = build_report(tracked[3])["markdown"].read_text()
    table = markdown.split("## Tracking along trajectories", 1)[1].split("\n## ", 1)[0]
    assert re.search(r"\| newton \| 1 \| 41 \|.*\| 0 \| 1 of 1 \| converged 1 \|", table)


def test_a_tracking_run_stops_at_its_time_limit_with_the_steps_it_tracked(paper, tmp_path):
    suite_file, _ = _tracking_suite(tmp_path, paper, steps=301)
    suite = load_suite(str(suite_file))
    entries = method_entries(suite, ["casadi-ipopt"], time_limit=0.3)  # ~10 ms a step: ~3 s for the trajectory
    runs = load_runs(run_benchmark(suite, entries, tmp_path / "out", executor=LocalExecutor(1), progress=False))
    row = runs.iloc[0]
    assert row["status"] == "time-limit" and not row["success"] and not row["converged"]
    assert 1 <= row["steps"] < 301 and f"tracked {int(row['steps'])} of 301 steps" in row["message"]


def test_a_suite_with_trajectories_runs_only_methods_that_can_track(tracked):
    suite = load_suite(str(tracked[0]))
    names = [entry.name for entry in method_entries(suite)]
    assert "newton" in names and "scipy-lsq" in names and "paper-ga" not in names and "homotopy" not in names
    with pytest.raises(ResultsError, match="method 'paper-ga' cannot track"):
        method_entries(suite, ["newton", "paper-ga"])


def test_a_tracking_suite_of_another_robot_is_refused_naming_both(capsys):
    assert main(["run", "--suite", "tracking", "--robot", "camera4", "--methods", "newton"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "robot 'paper'" in err and "robot 'camera4'" in err


def test_a_changed_or_foreign_trajectory_is_refused(paper, tmp_path):
    suite_file, path = _tracking_suite(tmp_path, paper)
    moved = tmp_path / "moves" / "move.csv"
    moved.write_text("\n".join(moved.read_text().splitlines()[:-1]) + "\n")  # one step less than when written
    with pytest.raises(CaseFileError, match="changed since the case file was written"):
        load_suite(str(suite_file))
    # the move run backwards, and no hash to compare: it does not start at the row's case
    write_trajectory(dataclasses.replace(path, lengths=path.lengths[::-1], truth=path.truth[::-1]), moved)
    header, row = suite_file.read_text().splitlines()
    suite_file.write_text(f"{header}\n{row.rsplit(',', 1)[0]},\n")
    with pytest.raises(CaseFileError, match="row 1, column 'trajectory'.*does not start at the lengths and truth"):
        load_suite(str(suite_file))


def test_a_suite_row_reads_a_trajectory_naming_its_robot_and_refuses_one_naming_another(paper, tmp_path):
    suite_file, path = _tracking_suite(tmp_path, paper)
    header, row = suite_file.read_text().splitlines()
    suite_file.write_text(f"{header}\n{row.rsplit(',', 1)[0]},\n")  # no hash: the trajectory is rewritten below
    moved = tmp_path / "moves" / "move.csv"
    write_trajectory(path, moved, paper, "paper")
    assert np.array_equal(load_suite(str(suite_file)).cases[0].trajectory.truth, path.truth)
    write_trajectory(path, moved, load_robot("camera4"), "camera4")  # four cables too, another robot
    with pytest.raises(CaseFileError, match="the trajectory is for robot 'camera4'.*not robot 'paper'"):
        load_suite(str(suite_file))


def test_the_bundled_tracking_suite_holds_verified_trajectories_of_two_robots():
    suite = load_suite("tracking")
    assert all(isinstance(case, TrackingCase) and len(case.trajectory.t) == 301 for case in suite.cases)
    assert sorted(suite.robots()) == ["gantry3", "paper"] and set(suite.scenarios.values()) == {"tracking"}


def _assert_same_table(made, bundled, ignore=()):
    """Same header and cells, columns in ``ignore`` not compared; numbers equal to 1e-8, the
    accuracy of a path point (Newton stops at a residual of 1e-10, so a different last bit
    upstream may end it one iteration earlier or later; seen in full test runs, not alone)."""
    made_rows, bundled_rows = (list(csv.reader(path.open(newline=""))) for path in (made, bundled))
    assert made_rows[0] == bundled_rows[0] and len(made_rows) == len(bundled_rows), made.name
    compared = [k for k, name in enumerate(made_rows[0]) if name not in ignore]
    for mine, theirs in zip(made_rows[1:], bundled_rows[1:], strict=True):
        for k in compared:
            try:
                assert float(mine[k]) == pytest.approx(float(theirs[k]), rel=1e-8, abs=1e-8), (made.name, k)
            except ValueError:
                assert mine[k] == theirs[k], (made.name, k)


def test_the_bundled_tracking_suite_regenerates(tmp_path):
    written = regenerate_tracking_suite(tmp_path)
    bundled = suites_folder()
    # a trajectory's hash covers its file's bytes, so it is compared through the files themselves
    _assert_same_table(written, bundled / "tracking.csv", ignore=("trajectory_hash",))
    for path in sorted((bundled / "tracking").glob("*.csv")):
        _assert_same_table(tmp_path / "tracking" / path.name, path)
    assert written == tmp_path / "tracking.csv"
