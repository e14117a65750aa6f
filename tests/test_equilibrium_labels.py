"""The harness's ``equilibrium`` column and its report table (benchmarks.harness.labels)."""

import dataclasses
import json
import os
import signal
import stat
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from benchmarks.cli import main
from benchmarks.harness import labels
from benchmarks.harness.labels import UNLABELLED, with_equilibrium
from benchmarks.report import equilibria
from benchmarks.report.sections.equilibria import LABELS_OFF, TRACKING, equilibrium_table, unlabelled_cases
from benchmarks.suites.loading import load_suite
from problem.equilibria import startdata
from problem.equilibria.classify import GENERATING, INFEASIBLE_ROOT, NONE, RootTable
from problem.poses import Case
from problem.robot import load_robot
from tests import test_oracle_user_robot as user_robot
from tests.paper_reference import EXACT_EQUILIBRIUM, PAPER_LENGTHS

PAPER_CASE = Case("paper", PAPER_LENGTHS, EXACT_EQUILIBRIUM)
#: the platform hung upside down at the same position: a root with tensions >= 0 outside the angle bounds
FLIPPED = np.array([0.46482, 1.01635, 1.83943, 2.84755, -0.86329, 0.00343, 2.08092, 0.29679, 0.79883, 2.41549])


def _row(z) -> dict:
    return {"case_id": "paper", "method": "m", "z": json.dumps(list(map(float, z)))}


def test_rows_are_labelled_against_every_equilibrium(paper):
    assert with_equilibrium(_row(EXACT_EQUILIBRIUM), paper, PAPER_CASE)["equilibrium"] == GENERATING
    assert with_equilibrium(_row(FLIPPED), paper, PAPER_CASE)["equilibrium"] == INFEASIBLE_ROOT
    far = np.r_[1.5, 1.5, 1.0, np.zeros(3), np.ones(4)]
    assert with_equilibrium(_row(far), paper, PAPER_CASE)["equilibrium"] == NONE
    assert with_equilibrium({"case_id": "paper", "z": "[]"}, paper, PAPER_CASE)["equilibrium"] == NONE


def test_robot_without_start_roots_is_not_judged(tmp_path, monkeypatch, paper):
    monkeypatch.setenv("CDPR_BENCH_CACHE", str(tmp_path))  # an empty cache, and nothing shipped for this robot
    moved = dataclasses.replace(paper, name="paper-moved", anchors=paper.anchors + 0.01)
    case = Case("c", np.full(4, 2.5), np.zeros(10))
    row = {"case_id": "c", "z": json.dumps([0.0] * 10)}
    assert with_equilibrium(row, moved, case)["equilibrium"] == UNLABELLED
    assert labels.physical_poses(moved, tuple(case.lengths)) is None


def test_physical_poses_are_the_stable_feasible_in_bounds_roots(paper):
    poses = labels.physical_poses(paper, tuple(PAPER_LENGTHS))
    assert poses.shape == (1, 6) and np.allclose(poses[0], EXACT_EQUILIBRIUM[:6], atol=1e-6)


def test_report_table_shares_per_method():
    labels_ = [GENERATING, GENERATING, NONE, INFEASIBLE_ROOT]
    runs = pd.DataFrame({"method": ["a", "a", "a", "b"], "equilibrium": labels_})
    table = equilibrium_table(runs).set_index("method")
    assert table.loc["a", "runs"] == 3 and table.loc["a", GENERATING] == "67%" and table.loc["a", NONE] == "33%"
    assert table.loc["b", INFEASIBLE_ROOT] == "100%" and table.loc["b", GENERATING] == "0%"


#: the reason the stand-in oracle below gives for the case it cannot judge
DEGENERATE = "degenerate lengths (stand-in)"


def _tables():
    poses = np.array([EXACT_EQUILIBRIUM[:6], FLIPPED[:6]])
    return [(RootTable(poses, np.array([True, False])), ""), (None, DEGENERATE)]


def test_label_tables_round_trip_through_the_cache_and_refuse_a_corrupted_file(tmp_path, monkeypatch, paper, capsys):
    monkeypatch.setenv("CDPR_BENCH_CACHE", str(tmp_path))
    cases = [PAPER_CASE, Case("other", PAPER_LENGTHS + 0.01, EXACT_EQUILIBRIUM)]
    computed = []
    monkeypatch.setattr(labels, "_compute_in_parallel", lambda robot, lengths, jobs: computed.append(1) or _tables())
    path = labels.prepare_labels(paper, cases)
    assert path.parent == tmp_path / "labels" and stat.S_IMODE(path.parent.stat().st_mode) == 0o700
    assert stat.S_IMODE(path.stat().st_mode) == 0o600 and len(computed) == 1
    announced = capsys.readouterr().err.splitlines()
    assert announced == [f"cdpr-bench: 1 of 2 cases of robot 'paper' will be {UNLABELLED} ({DEGENERATE}: other)"]
    labels._tables.clear()
    labels._reasons.clear()
    assert labels.unlabelled_reasons(paper, cases) == {"other": DEGENERATE}  # from the cache file alone
    assert labels.prepare_labels(paper, cases) == path and len(computed) == 1  # read back, not recomputed
    assert with_equilibrium(_row(FLIPPED), paper, PAPER_CASE)["equilibrium"] == INFEASIBLE_ROOT
    assert with_equilibrium(_row(FLIPPED), paper, cases[1])["equilibrium"] == UNLABELLED
    assert labels.unlabelled_reasons(paper, cases) == {"other": DEGENERATE}
    path.write_bytes(path.read_bytes()[:-1] + b"x")  # the digest no longer matches
    labels.prepare_labels(paper, cases)
    assert len(computed) == 2
    labels._tables.clear()


def test_suite_digest_follows_the_lengths_and_the_robot(paper):
    one = labels.suite_digest(paper, [tuple(PAPER_LENGTHS)])
    assert one == labels.suite_digest(paper, [tuple(PAPER_LENGTHS)])
    assert one != labels.suite_digest(paper, [tuple(PAPER_LENGTHS + 1e-9)])
    assert one != labels.suite_digest(load_robot("gantry3"), [tuple(PAPER_LENGTHS[:3])])


def test_unlabelled_is_read_back_as_text_by_plain_pandas(tmp_path):
    out = tmp_path / "runs.csv"
    pd.DataFrame({"equilibrium": [UNLABELLED, NONE]}).to_csv(out, index=False)
    assert list(pd.read_csv(out)["equilibrium"]) == [UNLABELLED, NONE]


def test_label_helper_process_dies_with_a_sigkilled_main_process(tmp_path):
    script = "from benchmarks.harness.labels import _on_demand_process\nimport os, time\n" \
             "print(_on_demand_process().submit(os.getpid).result(), flush=True)\ntime.sleep(60)\n"
    main_process = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True,
                                    cwd=Path(__file__).resolve().parents[1])
    try:
        helper = int(main_process.stdout.readline())
        os.kill(main_process.pid, signal.SIGKILL)
        main_process.wait(timeout=10)
        for _ in range(100):  # the kernel's parent-death signal or the watchdog thread (0.5 s)
            if not Path(f"/proc/{helper}").exists() or "zombie" in Path(f"/proc/{helper}/status").read_text():
                break
            time.sleep(0.1)
        else:
            os.kill(helper, signal.SIGKILL)
            raise AssertionError("the label helper process outlived its SIGKILLed parent")
    finally:
        main_process.kill()


moved = user_robot.moved  # a robot file with no start systems, and an exact stand-in for building them


@pytest.fixture
def in_process(monkeypatch):
    """The label helpers as threads of this process, so the stand-in start systems apply; the
    prepared tables and reasons forgotten afterwards."""
    monkeypatch.setattr(labels, "_pool", lambda workers: ThreadPoolExecutor(workers))
    yield
    labels._tables.clear()
    labels._reasons.clear()
    startdata.forget_start_systems()


def _moved_case():
    """The paper's case on the moved robot: the same lengths, the equilibrium moved with the anchors."""
    truth = np.array(EXACT_EQUILIBRIUM, dtype=float)
    truth[:3] += user_robot.SHIFT
    return Case("moved-paper-case", PAPER_LENGTHS, truth)


def test_the_first_run_on_a_robot_file_builds_its_start_systems_and_labels(moved, in_process, capsys):
    """Issue 22: the first benchmark on a robot file labelled every run unlabelled, silently."""
    path, computed = moved
    robot, case = load_robot(str(path)), _moved_case()
    labels.prepare_labels(robot, [case], cache=False)
    announced = capsys.readouterr().err
    assert "building the start systems of robot 'moved-paper'" in announced and UNLABELLED not in announced
    assert set(computed) == set(startdata.cable_subsets(robot))  # every subset, built once
    assert with_equilibrium(_row(case.truth), robot, case)["equilibrium"] == GENERATING
    assert labels.unlabelled_reasons(robot, [case]) == {}


def test_a_failed_build_is_said_before_the_runs_and_in_the_report(moved, in_process, monkeypatch, capsys, tmp_path):
    path, _ = moved

    def no_msolve(robot, progress):
        raise RuntimeError("msolve is not\n  installed")  # a message over two lines still makes one line

    monkeypatch.setattr(labels, "_build_start_systems", no_msolve)
    cases_file = tmp_path / "cases.csv"
    assert main(["poses", "--count", "2", "--seed", "3", "--robot", str(path), "--out", str(cases_file)]) == 0
    suite = load_suite(str(cases_file))
    robot = suite.robot_of(suite.cases[0].case_id)
    capsys.readouterr()
    labels.prepare_labels(robot, suite.cases)
    (line,) = capsys.readouterr().err.splitlines()[1:]  # after the line announcing the build
    why = "building the start systems of robot 'moved-paper' failed (RuntimeError: msolve is not installed)"
    assert line == f"cdpr-bench: 2 of 2 cases of robot 'moved-paper' will be {UNLABELLED} ({why}: " \
                   f"{suite.cases[0].case_id}, {suite.cases[1].case_id})"
    runs = pd.DataFrame({"case_id": [c.case_id for c in suite.cases], "method": "m", "equilibrium": UNLABELLED})
    meta = {"suite": {"name": suite.name, "hash": suite.digest}, "command": ["cdpr-bench", "run", "--suite",
                                                                              str(cases_file)]}
    assert unlabelled_cases(runs, meta) == dict.fromkeys(runs["case_id"], why)
    text = equilibria.build(runs, meta).text
    assert f"**Unlabelled:** 2 case(s) (`{suite.cases[0].case_id}`, `{suite.cases[1].case_id}`): {why}." in text
    labels._reasons.clear()
    labels._tables.clear()  # a later `cdpr-bench report`: nothing prepared, nothing cached, the robot as it stands
    assert set(unlabelled_cases(runs, meta).values()) == {labels.unjudgeable_robot(robot)}


def test_the_report_says_when_labels_were_off_or_the_run_tracked():
    runs = pd.DataFrame({"case_id": ["a", "b"], "method": "m", "equilibrium": [UNLABELLED, GENERATING]})
    assert unlabelled_cases(runs, {"command": ["cdpr-bench", "run", "--no-labels"]}) == {"a": LABELS_OFF}
    tracked = runs.assign(steps=[301.0, np.nan])
    assert unlabelled_cases(tracked, {"command": ["cdpr-bench", "run"]}) == {"a": TRACKING}
    assert "n/a" not in equilibria.TEXT and UNLABELLED in equilibria.TEXT


def test_a_long_list_of_names_is_cut_to_a_few():
    assert labels.named_few(["a", "b", "c", "d", "e"]) == "a, b, c and 2 more"
    assert labels.named_few(["a", "b"]) == "a, b" and labels.named_few([]) == ""
