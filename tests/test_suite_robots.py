"""Suites name the robot of each case: mixed-robot suites run each case with its own robot, and a
case or a resumed folder of another robot is refused, naming both robots."""

from __future__ import annotations

import csv
import json
import re
from importlib import resources

import pytest

from benchmarks.cli import main
from benchmarks.formats.casefile import write_cases
from benchmarks.formats.storage import load_runs
from problem.poses import generate_poses
from problem.robot import bundled_robot_names, load_robot, robot_digest
from tests.regenerated import assert_same_row

PAPER_TOML = resources.files("problem").joinpath("robots", "paper.toml").read_text()


def _robot_file(path, name: str, **numbers: float):
    """A copy of the paper robot named ``name`` with some of its top-level numbers or tension_max changed."""
    text = re.sub(r'^name = "paper"', f'name = "{name}"', PAPER_TOML, flags=re.M)
    for key, value in numbers.items():
        text = re.sub(rf"^{key} = [0-9.]+", f"{key} = {value}", text, flags=re.M)
    path.write_text(text)
    return path


def _fail(argv, capsys) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    return err


def _poses(robot: str, out, count: int = 2) -> None:
    assert main(["poses", "--count", str(count), "--seed", "3", "--robot", robot, "--out", str(out)]) == 0


def _merge(parts, out):
    """One case file of the rows of ``parts``, under the header of the part with the most columns."""
    tables = [list(csv.DictReader(part.open())) for part in parts]
    header = max((list(table[0]) for table in tables), key=len)
    with out.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, header, restval="")
        writer.writeheader()
        for table in tables:
            writer.writerows(table)
    return out


def _run(suite, out, *extra):
    return ["run", "--suite", str(suite), "--methods", "scipy-lsq", "--no-labels", "--no-progress", "--jobs", "1",
            "--out", str(out), *extra]


def test_the_named_suites_name_the_paper_robot_and_refuse_another(capsys, tmp_path):
    assert "gantry3" in bundled_robot_names()
    err = _fail(_run("quick", tmp_path / "out", "--robot", "gantry3"), capsys)
    assert "'paper'" in err and "'gantry3'" in err
    assert not (tmp_path / "out").exists()


def test_a_case_file_of_a_user_robot_is_refused_with_another_robot_and_when_its_robot_changed(capsys, tmp_path):
    wide = _robot_file(tmp_path / "wide.toml", "wide", tension_max=20.0)
    cases = tmp_path / "wide.csv"
    _poses(str(wide), cases)
    rows = list(csv.DictReader(cases.open()))
    assert {row["robot"] for row in rows} == {"wide.toml"}  # relative to the case file's folder
    assert {row["robot_hash"] for row in rows} == {robot_digest(load_robot(str(wide)))}
    err = _fail(_run(cases, tmp_path / "out", "--robot", "paper"), capsys)
    assert "'wide'" in err and "'paper'" in err
    _robot_file(wide, "wide", tension_max=30.0)  # the robot file changed after its cases were written
    err = _fail(_run(cases, tmp_path / "out"), capsys)
    assert "'wide'" in err and "content hash" in err
    assert not (tmp_path / "out").exists()


def test_a_mixed_robot_suite_runs_each_case_with_its_own_robot(tmp_path):
    heavy = _robot_file(tmp_path / "heavy.toml", "heavy", mass=0.6)
    _poses(str(heavy), tmp_path / "heavy.csv")
    _poses("gantry3", tmp_path / "gantry3.csv")
    suite = _merge([tmp_path / "heavy.csv", tmp_path / "gantry3.csv"], tmp_path / "mixed.csv")
    assert main(_run(suite, tmp_path / "out")) == 0
    runs = load_runs(tmp_path / "out").sort_values("case_id")
    assert list(runs["robot"]) == ["gantry3", "gantry3", "heavy", "heavy"]
    assert [c.rsplit("-s3-", 1)[0] for c in runs["case_id"]] == list(runs["robot"])
    assert list(runs["scenario"]) == ["random"] * 4
    assert runs["success"].all()  # each case solved with its own robot: 3 and 4 cables, 0.6 kg
    assert [len(json.loads(z)) for z in runs["z"]] == [9, 9, 10, 10]
    meta = json.loads((tmp_path / "out" / "meta.json").read_text())
    assert meta["suite"]["robots"] == {
        "heavy": robot_digest(load_robot(str(heavy))),
        "gantry3": robot_digest(load_robot("gantry3")),
    }


def test_a_resume_with_another_robot_or_of_an_older_folder_is_refused(capsys, tmp_path):
    paper = load_robot("paper")
    cases = write_cases(generate_poses(paper, 2, seed=5), tmp_path / "plain.csv")  # no robot column
    wide = _robot_file(tmp_path / "wide.toml", "wide", tension_max=20.0)  # its truths solve these lengths too
    out = tmp_path / "out"
    assert main(_run(cases, out, "--robot", "paper")) == 0
    runs = load_runs(out)
    assert set(runs["robot"]) == {"paper"} and set(runs["scenario"]) == {"-"}  # the file does not say
    err = _fail(_run(cases, out, "--robot", str(wide), "--resume"), capsys)
    assert "'paper'" in err and "'wide'" in err and "content hash" in err
    meta_path = out / "meta.json"
    meta = json.loads(meta_path.read_text())
    del meta["suite"]["robots"]  # as meta.json was written before it recorded the robots' hashes
    meta_path.write_text(json.dumps(meta))
    err = _fail(_run(cases, out, "--robot", "paper", "--resume"), capsys)
    assert "older version" in err


@pytest.mark.parametrize("edit, expected", [
    (lambda row: row.update(l4="2.0"), "robot 'gantry3' has 3 cables, the cell must be empty"),
    (lambda row: row.update(robot=""), "column 'robot': empty"),
    (lambda row: row.update(robot="nowhere.toml"), "nowhere.toml"),
])
def test_bad_robot_cells_of_a_mixed_file_are_refused_naming_row_and_column(capsys, tmp_path, edit, expected):
    _poses("paper", tmp_path / "paper.csv")
    _poses("gantry3", tmp_path / "gantry3.csv")
    suite = _merge([tmp_path / "paper.csv", tmp_path / "gantry3.csv"], tmp_path / "mixed.csv")
    rows = list(csv.DictReader(suite.open()))
    edit(rows[2])  # the first gantry3 row
    with suite.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    err = _fail(_run(suite, tmp_path / "out"), capsys)
    assert "row 3" in err and expected in err


@pytest.mark.parametrize("name, version", [("standard-v2", "V2"), ("standard", "V3")])
def test_the_standard_suite_has_each_robot_and_scenario_cell_and_every_case_is_a_physical_equilibrium(name, version):
    from collections import Counter

    from benchmarks.suites import generate_standard
    from benchmarks.suites.loading import load_suite
    from problem import scoring

    made = getattr(generate_standard, version)
    suite = load_suite(name)  # reading checks every truth against its lengths and its robot's hash
    assert list(suite.robots()) == list(made.robots) and suite.name == made.file.removesuffix(".csv")
    cells = Counter((suite.robot_of(case.case_id).name, suite.scenarios[case.case_id]) for case in suite.cases)
    assert cells == Counter({("paper", "paper"): 1, **{cell: made.cases_per_cell for cell in made.cells}})
    for case in suite.cases:
        robot = suite.robot_of(case.case_id)
        lengths = case.lengths if robot.cables.sagging else None  # a catenary's energy needs its lengths
        assert robot.bounds.contains(case.truth), case.case_id
        assert scoring.stability(robot, case.truth, lengths=lengths).stable, case.case_id


@pytest.mark.parametrize(
    "robot, scenario, version",
    [("gantry3", "random", "V2"), ("hall6", "noisy", "V2"), ("camera4", "slack", "V2"), ("pallet4", "ambiguous", "V2"),
     ("grab3-elastic", "random", "V3"), ("grab3-sagging", "noisy", "V3")],
)
def test_the_standard_suite_holds_the_rows_cdpr_bench_poses_writes_for_a_cell(tmp_path, robot, scenario, version):
    from benchmarks.suites import generate_standard
    from benchmarks.suites.loading import suites_folder

    made = getattr(generate_standard, version)
    out = tmp_path / "cell.csv"
    argv = ["poses", "--robot", robot, "--scenario", scenario, "--count", str(made.cases_per_cell),
            "--seed", str(generate_standard.STANDARD_SEED), "--out", str(out)]
    assert main(argv) == 0
    written = {row["case_id"]: row for row in csv.DictReader(out.open())}
    shipped = [row for row in csv.DictReader((suites_folder() / made.file).open()) if row["case_id"] in written]
    assert len(shipped) == made.cases_per_cell
    for row in shipped:  # the suite leaves out the ambiguous column: its scenario column says as much
        mine = {key: value for key, value in written[row["case_id"]].items() if key != "ambiguous"}
        assert_same_row(mine, {key: row[key] for key in mine}, row["case_id"])
        assert written[row["case_id"]].get("ambiguous", "true") == "true"


def test_the_standard_suite_runs_every_local_method_from_both_start_policies():
    from benchmarks.harness.plan import method_entries
    from benchmarks.suites.loading import load_suite
    from methods.core.registry import available_methods, method_class

    labels = {entry.label for entry in method_entries(load_suite("standard"))}
    for name in available_methods():
        if "start" in method_class(name).params:
            assert {f"{name}[start=centre]", f"{name}[start=random]"} <= labels and name not in labels
        else:
            assert name in labels


def test_the_first_standard_suite_is_kept_for_the_committed_reference_results():
    from pathlib import Path

    from benchmarks.suites.loading import load_suite

    meta = json.loads((Path(__file__).parents[1] / "results" / "standard" / "meta.json").read_text())
    first = load_suite("standard-v1")
    assert first.digest == meta["suite"]["hash"] and len(first.cases) == meta["suite"]["cases"]


def test_the_slack_section_reads_the_rows_of_runs_that_left_no_answer():
    # the standard suite has slack cases of lift5, where homotopy is refused: its rows hold z = []
    import pandas as pd

    from benchmarks.report import slack

    def row(method, status, z):
        ok = status == "converged"
        return dict(method=method, case_id="lift5-slack2-s2026-0001", success=ok, converged=ok, status=status,
                    position_error=0.0 if ok else float("nan"), tension_error=0.0, delta=0.0, z=json.dumps(z))

    answer = [3.5, 3.5, 2.0, 0.0, 0.0, 0.0, 80.0, 0.25, 90.0, 100.0, 110.0]  # cable 2 slack, 0.25 N reported
    runs = pd.DataFrame([row("homotopy", "error", []), row("energy-ipopt", "converged", answer)])
    table = slack.build(runs, {}).table.set_index("method")
    assert table.loc["homotopy", "statuses"] == "error 1"
    assert table.loc["homotopy", "slack f (N)"] == "-"  # no answer, no tension
    assert table.loc["energy-ipopt", "slack f (N)"].startswith("0.25")
