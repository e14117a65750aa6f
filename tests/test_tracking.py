"""Trajectories (length profiles and their verified equilibrium path) and tracking a method along
one: answers against the path and against NewtonSolver.track, jumps, the file format, bad input."""

from __future__ import annotations

import dataclasses
import json
import re
import shutil
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from benchmarks.cli import main
from benchmarks.formats.trajectory_file import load_trajectory, read_trajectory, write_trajectory
from benchmarks.harness.tracking import SUMMARY_KEYS, summary, track
from methods.core.base import MethodError
from methods.core.registry import make_method
from methods.newton import NewtonSolver
from problem import model
from problem.poses import generate_poses
from problem.robot import load_robot
from problem.trajectory import TrajectoryError, case_to_case, equilibrium_path, quintic_profile


@pytest.fixture(scope="module")
def paper():
    return load_robot("paper")


@pytest.fixture(scope="module")
def move(paper):
    """A 0.2 s move at 500 Hz (101 steps) between two random cases of the paper robot."""
    first, second = generate_poses(paper, 2, seed=11)
    return case_to_case(paper, first, second, rate=500, seconds=0.2), first, second


def test_quintic_profile_starts_and_stops_at_rest():
    start, end = np.array([1.0, 2.0]), np.array([1.5, 1.0])
    t, lengths = quintic_profile(start, end, rate=1000, seconds=2)
    assert len(t) == 2001 and t[-1] == pytest.approx(2.0)
    assert np.array_equal(lengths[0], start) and np.allclose(lengths[-1], end, atol=1e-15)
    velocity = np.diff(lengths, axis=0) * 1000
    assert np.max(np.abs(velocity[[0, -1]])) < 1e-5  # finite-difference speed at both ends ~ 0
    assert np.all(np.diff(lengths[:, 0]) >= 0) and np.all(np.diff(lengths[:, 1]) <= 0)  # monotone blend


def test_equilibrium_path_solves_every_step_and_reaches_the_target(paper, move):
    path, first, second = move
    assert path.truth.shape == (101, paper.n_unknowns)
    for lengths, truth in zip(path.lengths, path.truth, strict=True):
        assert np.max(np.abs(model.residual_at(paper, truth, lengths))) < 1e-10
    assert np.allclose(path.truth[0], first.truth, atol=1e-9) and np.allclose(path.truth[-1], second.truth, atol=1e-8)


@pytest.mark.parametrize("profile", ["pose", "lengths"])
def test_both_profiles_run_from_one_case_to_the_other(paper, move, profile):
    _, first, second = move
    path = case_to_case(paper, first, second, rate=100, seconds=0.2, profile=profile)
    assert np.allclose(path.lengths[[0, -1]], [first.lengths, second.lengths], atol=1e-12)
    assert np.allclose(path.truth[-1], second.truth, atol=1e-8)


def test_a_path_that_ends_elsewhere_is_refused(paper, move):
    path, first, second = move
    elsewhere = second.truth + np.r_[0.01, np.zeros(paper.n_unknowns - 1)]
    with pytest.raises(TrajectoryError, match="another branch"):
        equilibrium_path(paper, path.t, path.lengths, first.truth, elsewhere)


def test_trajectory_file_round_trip(paper, move, tmp_path):
    path = move[0]
    back = read_trajectory(write_trajectory(path, tmp_path / "t.csv"), paper)
    assert np.array_equal(back.t, path.t) and np.array_equal(back.lengths, path.lengths)
    assert np.array_equal(back.truth, path.truth)
    lengths_only = dataclasses.replace(path, truth=None)
    assert read_trajectory(write_trajectory(lengths_only, tmp_path / "l.csv"), paper).truth is None


def test_newton_tracks_the_path_without_jumps_like_newton_solver_track(paper, move):
    path = move[0]
    records = track(paper, path, make_method("newton"))
    result = summary(records, deadline_s=1e-3)
    assert tuple(result) == SUMMARY_KEYS and result["steps"] == 101
    assert result["jumps"] == 0 and result["max_position_error"] < 1e-8 and result["max_orientation_error"] < 1e-8
    # the one-call tracker of the compiled solver, from the same start, gives the same answers
    reference = NewtonSolver(paper).track(path.lengths, path.truth[0])
    assert not reference.left_branch.any()
    assert np.allclose(reference.z, path.truth, atol=1e-8)


def test_scipy_lsq_tracks_a_short_path_without_jumps(paper, move):
    path = move[0]
    short = dataclasses.replace(path, t=path.t[:21], lengths=path.lengths[:21], truth=path.truth[:21])
    result = summary(track(paper, short, make_method("scipy-lsq")), deadline_s=1.0)
    assert result["jumps"] == 0 and result["max_position_error"] < 1e-6 and result["within_budget"] == 1.0


def test_a_jump_to_another_branch_is_counted_once(paper, move):
    path = move[0]
    # from step 60 the file's truth is another pose: the answers (still on the real path) leave it
    shifted = path.truth.copy()
    shifted[60:, :3] += 0.05
    records = track(paper, dataclasses.replace(path, truth=shifted), make_method("newton"))
    assert [r.step for r in records if r.jump] == [60]
    assert summary(records, 1e-3)["jumps"] == 1


def test_tracking_needs_a_local_method(paper, move):
    with pytest.raises(MethodError, match="not a local method"):
        track(paper, move[0], make_method("paper-ga"))


def test_bad_trajectory_files_are_refused_naming_the_problem(paper, move, tmp_path):
    good = write_trajectory(move[0], tmp_path / "good.csv").read_text().splitlines()
    broken = tmp_path / "nan.csv"
    broken.write_text("\n".join([good[0], good[1], good[2].replace(good[2].split(",")[3], "nan", 1)]) + "\n")
    with pytest.raises(TrajectoryError, match="row 2, column 'l2'"):
        read_trajectory(broken, paper)
    with pytest.raises(TrajectoryError, match="4 length columns but robot .gantry3. has 3 cables"):
        read_trajectory(tmp_path / "good.csv", load_robot("gantry3"))


def test_cli_trajectory_then_track(tmp_path, capsys):
    out = tmp_path / "move.csv"
    argv = ["trajectory", "--from-case", "paper-s2026-0000", "--to-case", "paper-s2026-0001",
            "--rate", "100", "--seconds", "0.3", "--out", str(out)]
    assert main(argv) == 0
    assert main(["track", "--trajectory", str(out), "--method", "newton", "--json"]) == 0
    result = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert tuple(result) == SUMMARY_KEYS and result["steps"] == 31 and result["jumps"] == 0
    assert main(["track", "--trajectory", str(tmp_path / "missing.csv")]) == 2
    assert main(["trajectory", "--from-case", "nope", "--to-case", "paper", "--out", str(out)]) == 2


def test_cli_track_budget_us_is_the_step_deadline(tmp_path, capsys):
    """``--budget-us`` (the public flag) sets the deadline ``within_budget`` counts steps against:
    no newton step takes a day, every step takes more than a picosecond; 0 is refused in one line."""
    out = tmp_path / "move.csv"
    argv = ["trajectory", "--from-case", "paper-s2026-0000", "--to-case", "paper-s2026-0001",
            "--rate", "100", "--seconds", "0.05", "--out", str(out)]
    assert main(argv) == 0
    shares = []
    for deadline_us in ("86400e6", "1e-6"):
        assert main(["track", "--trajectory", str(out), "--method", "newton", "--json", "--budget-us", deadline_us]) \
            == 0
        shares.append(json.loads(capsys.readouterr().out.splitlines()[-1])["within_budget"])
    assert shares == [1.0, 0.0]
    assert main(["track", "--trajectory", str(out), "--budget-us", "0"]) == 2
    assert capsys.readouterr().err.strip().endswith("--budget-us must be positive, got 0.0")


def test_a_trajectory_of_another_robot_with_as_many_cables_is_refused(paper, move, tmp_path):
    heavy = dataclasses.replace(paper, name="heavy", mass=1.5 * paper.mass)  # same geometry, reachable lengths
    written = write_trajectory(move[0], tmp_path / "paper.csv")
    with pytest.raises(TrajectoryError, match="row 1, robot 'heavy': the truth is not an equilibrium"):
        read_trajectory(written, heavy)


def _user_robot(folder: Path) -> Path:
    """A robot TOML file 'shop4': the paper robot's geometry with a 1 kg platform (not 0.3 kg)."""
    text = resources.files("problem").joinpath("robots", "paper.toml").read_text()
    text = re.sub(r"(?m)^mass = [0-9.]+", "mass = 1.0", re.sub(r'(?m)^name = ".*"', 'name = "shop4"', text))
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "shop4.toml").write_text(text)
    return folder / "shop4.toml"


@pytest.fixture(scope="module")
def shop_move(tmp_path_factory):
    """(folder, robot file, trajectory file) of an 11-step move of robot 'shop4', written by the CLI
    from a case file of its cases: folder/robots/shop4.toml, folder/cases/shop4.csv, folder/out/move.csv."""
    folder = tmp_path_factory.mktemp("shop")
    robot_file, cases = _user_robot(folder / "robots"), folder / "cases" / "shop4.csv"
    move = folder / "out" / "move.csv"
    assert main(["poses", "--robot", str(robot_file), "--count", "2", "--seed", "3", "--out", str(cases)]) == 0
    argv = ["trajectory", "--cases", str(cases), "--from-case", "shop4-s3-0000", "--to-case", "shop4-s3-0001",
            "--rate", "50", "--seconds", "0.2", "--out", str(move)]
    assert main(argv) == 0
    return folder, robot_file, move


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    return err


def test_track_reads_the_robot_the_trajectory_file_names(shop_move, capsys):
    _, robot_file, move = shop_move
    capsys.readouterr()
    for extra in ([], ["--robot", str(robot_file)]):
        assert main(["track", "--trajectory", str(move), "--method", "newton", "--json", *extra]) == 0
        result = json.loads(capsys.readouterr().out.splitlines()[-1])
        # answers on the true path of robot 'shop4', which the paper robot's equations do not have
        assert result["steps"] == 11 and result["jumps"] == 0 and result["max_position_error"] < 1e-8
    robot, path = load_trajectory(move)
    assert robot.name == "shop4" and robot.mass == 1.0 and path.truth.shape == (11, 10)


def test_track_refuses_another_robot_than_the_file_names_naming_both(shop_move, capsys):
    _, _, move = shop_move
    assert main(["track", "--trajectory", str(move), "--robot", "paper"]) == 2
    err = _one_line_error(capsys)
    assert "the trajectory is for robot 'shop4'" in err and "not robot 'paper'" in err
    with pytest.raises(TrajectoryError, match="for robot 'shop4'.*not robot 'paper'"):  # as a suite row's reader
        read_trajectory(move, load_robot("paper"))


def test_a_trajectory_whose_robot_file_changed_since_is_refused(shop_move, tmp_path, capsys):
    copy = shutil.copytree(shop_move[0], tmp_path / "copy")
    robot_file = copy / "robots" / "shop4.toml"
    robot_file.write_text(robot_file.read_text().replace("mass = 1.0", "mass = 1.1"))
    assert main(["track", "--trajectory", str(copy / "out" / "move.csv")]) == 2
    assert "robot 'shop4' is not the robot the trajectory was written for" in _one_line_error(capsys)


def test_a_trajectory_without_its_robot_suggests_robot(shop_move, tmp_path, capsys):
    unnamed = tmp_path / "old.csv"  # as written before trajectory files named their robot
    rows = [line.rsplit(",", 2)[0] for line in shop_move[2].read_text().splitlines()]
    unnamed.write_text("\n".join(rows) + "\n")
    assert main(["track", "--trajectory", str(unnamed)]) == 2
    err = _one_line_error(capsys)
    assert "robot 'paper'" in err and "the file names no robot" in err and "--robot" in err
    assert main(["track", "--trajectory", str(unnamed), "--robot", str(shop_move[1])]) == 0


def _unwritable(tmp_path: Path, kind: str) -> Path:
    """An output path that cannot be written, of one kind."""
    if kind == "below a file":
        (tmp_path / "file").write_text("x")
        return tmp_path / "file" / "out.csv"
    target = {"folder": tmp_path, "device": Path("/dev/full"), "proc": Path("/proc/x.csv")}[kind]
    if not target.parent.is_dir():
        pytest.skip(f"no {target.parent} here")
    return target


@pytest.mark.parametrize("kind", ["folder", "below a file", "device", "proc"])
def test_unwritable_outputs_of_trajectory_and_track_are_one_line_exit_2(shop_move, tmp_path, capsys, kind):
    out = str(_unwritable(tmp_path, kind))
    move_argv = ["trajectory", "--from-case", "paper-s2026-0000", "--to-case", "paper-s2026-0001",
                 "--rate", "50", "--seconds", "0.1", "--out", out]
    for argv in (move_argv, ["track", "--trajectory", str(shop_move[2]), "--out", out]):
        assert main(argv) == 2
        assert f"cannot write '{out}'" in _one_line_error(capsys)


def _underscored(text: str) -> str:
    """A decimal with an underscore after its first fraction digit: '0.002' -> '0.0_02'."""
    at = text.index(".") + 2
    return f"{text[:at]}_{text[at:]}"


def _other_script(text: str, zero: int) -> str:
    """A decimal with its digits in the script whose zero is ``chr(zero)`` (Arabic-Indic, full-width)."""
    return "".join(chr(zero + int(c)) if c.isdigit() else c for c in text)


@pytest.mark.parametrize("row, column, respell", [
    (2, "t", _underscored),
    (3, "step", lambda text: _other_script(text, 0x660)),
    (4, "l1", lambda text: _other_script(text, 0xFF10)),
], ids=["underscore", "arabic-indic", "full-width"])
def test_trajectory_numbers_only_float_reads_are_refused_naming_row_and_column(paper, move, tmp_path, row, column,
                                                                              respell):
    lines = write_trajectory(move[0], tmp_path / "good.csv").read_text().splitlines()  # row k is lines[k]
    cells = lines[row].split(",")
    at = lines[0].split(",").index(column)
    text = respell(cells[at])
    assert float(text) == float(cells[at])  # float() takes it for the value the writer wrote
    lines[row] = ",".join([*cells[:at], text, *cells[at + 1 :]])
    broken = tmp_path / "broken.csv"
    broken.write_text("\n".join(lines) + "\n")
    with pytest.raises(TrajectoryError, match=f"row {row}, column '{column}': .* is not a number"):
        read_trajectory(broken, paper)


@pytest.mark.parametrize("column, misspelled", [("theta", "thta"), ("robot", "robto"), ("robot_hash", "robot_hsh")])
def test_a_misspelled_trajectory_column_is_named_with_the_nearest_known_one(paper, move, tmp_path, column,
                                                                           misspelled):
    lines = write_trajectory(move[0], tmp_path / "named.csv", paper, "paper").read_text().splitlines()
    header = lines[0].split(",")
    header[header.index(column)] = misspelled
    broken = tmp_path / "misspelled.csv"
    broken.write_text("\n".join([",".join(header), *lines[1:]]) + "\n")
    with pytest.raises(TrajectoryError, match=f"unknown key '{misspelled}' \\(did you mean '{column}'\\?\\)"):
        load_trajectory(broken)


def test_tracking_goes_through_the_methods_own_stepper(paper, move):
    """Issue 25: the tracking runner asks the method for its stepper (one step's time limit as the
    budget) instead of re-implementing its solve or looking inside newton."""
    from benchmarks.harness.tracking import STEP_TIME_LIMIT
    from methods.scipy_lsq import ScipyLeastSquares

    budgets = []

    class Watched(ScipyLeastSquares):
        def stepper(self, robot, budget=None):
            budgets.append(budget)
            return super().stepper(robot, budget)

    path = move[0]
    short = dataclasses.replace(path, t=path.t[:3], lengths=path.lengths[:3], truth=path.truth[:3])
    records = track(paper, short, Watched())
    assert len(records) == 3 and [b.time_limit for b in budgets] == [STEP_TIME_LIMIT]
    assert all(r.position_error < 1e-6 for r in records)


def test_the_trajectory_class_is_named_for_what_it_is():
    """Issue 25: problem.trajectory.Trajectory (it was problem.tracking.Path, shadowing pathlib.Path)."""
    import problem.trajectory as trajectory

    assert trajectory.Trajectory.__name__ == "Trajectory" and not hasattr(trajectory, "Path")
