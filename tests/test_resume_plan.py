"""``--resume`` continues the plan a folder was started with, and nothing else.

Another suite, method list or budget is refused, naming what differs, before the folder is
touched; ``--add-methods`` extends a folder with new methods explicitly. A meta.json of the wrong
shape (or nested too deeply to read) is one line, exit 2. Rows that the plan does not hold (a
duplicate, a run of another case, method or repeat, an unknown status) are moved to
runs.dropped.csv with a one-line warning, and the planned runs among them are done again.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from benchmarks.formats.storage import DROPPED_CSV, META_JSON, RUNS_CSV, ResultsError, load_runs
from benchmarks.harness.plan import plan_runs
from tests.store_kit import bench, keys_of, small_suite, toy_entries
from tests.toy_methods import Midpoint, SecondMidpoint

ROOT = Path(__file__).resolve().parents[1]
SUITE = small_suite(2)
ONE = toy_entries(SUITE, [Midpoint], repeats=2)
TWO = toy_entries(SUITE, [Midpoint, SecondMidpoint], repeats=2)


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    """A finished folder of the toy method on two cases, two repeats (4 rows)."""
    return bench(SUITE, ONE, tmp_path_factory.mktemp("plan") / "out")


@pytest.fixture
def folder(finished, tmp_path) -> Path:
    """A copy of the finished folder that a test may change."""
    return Path(shutil.copytree(finished, tmp_path / "out"))


def _contents(folder: Path) -> dict[str, bytes]:
    return {path.name: path.read_bytes() for path in sorted(folder.iterdir())}


def _refused(folder: Path, entries, match: str, suite=SUITE, **options) -> None:
    """A resume with ``entries`` is refused with one line matching ``match``, the folder unchanged."""
    before = _contents(folder)
    with pytest.raises(ResultsError, match=match) as refusal:
        bench(suite, entries, folder, resume=True, **options)
    assert "\n" not in str(refusal.value)
    assert _contents(folder) == before


def test_a_resume_with_another_method_is_refused_naming_it_and_the_flag(folder):
    """It used to append the new method's runs to the folder silently."""
    _refused(folder, toy_entries(SUITE, [SecondMidpoint]), r"'toy-midpoint', which this command leaves out")
    _refused(folder, TWO, r"method 'toy-midpoint-2' not in its plan: pass --add-methods")


def test_a_resume_with_fewer_methods_is_refused(tmp_path):
    folder = bench(SUITE, TWO, tmp_path / "two")
    _refused(folder, ONE, r"its plan also runs method 'toy-midpoint-2'")


@pytest.mark.parametrize(
    "change, difference",
    [
        (lambda budget: dataclasses.replace(budget, repeats=3), "repeats 2, not 3"),
        (lambda budget: dataclasses.replace(budget, time_limit=5.0), "time_limit 20.0, not 5.0"),
        (lambda budget: dataclasses.replace(budget, params={"points": 4}), "params {}, not {'points': 4}"),
    ],
    ids=["repeats", "time-limit", "params"],
)
def test_a_resume_with_other_budgets_is_refused_naming_the_field(folder, change, difference):
    entries = [dataclasses.replace(entry, budget=change(entry.budget)) for entry in ONE]
    _refused(folder, entries, rf"method 'toy-midpoint' ran there with {re.escape(difference)}")


def test_a_resume_with_another_suite_is_refused(folder):
    _refused(folder, ONE, "with other cases than", suite=dataclasses.replace(SUITE, digest="0" * 64))


def test_add_methods_extends_the_folder_keeping_its_rows(folder):
    before = (folder / RUNS_CSV).read_bytes()
    bench(SUITE, TWO, folder, resume=True, add_methods=True)
    assert (folder / RUNS_CSV).read_bytes().startswith(before), "the folder's rows stay as they were"
    keys = keys_of(folder)
    assert sorted(keys) == sorted(spec.key for spec in plan_runs(SUITE, TWO))
    assert list(json.loads((folder / META_JSON).read_text())["methods"]) == ["toy-midpoint", "toy-midpoint-2"]
    bench(SUITE, TWO, folder, resume=True)  # the extended plan is now the folder's own
    assert len(keys_of(folder)) == len(keys)


def test_add_methods_must_list_the_folders_methods_and_needs_resume(folder, tmp_path):
    _refused(folder, toy_entries(SUITE, [SecondMidpoint]), "list its methods too", add_methods=True)
    with pytest.raises(ResultsError, match="pass it with --resume"):
        bench(SUITE, TWO, tmp_path / "new", add_methods=True)
    assert not (tmp_path / "new").exists()


def _edit_meta(folder: Path, edit) -> None:
    path = folder / META_JSON
    meta = json.loads(path.read_text())
    path.write_text(json.dumps(edit(meta)))


@pytest.mark.parametrize(
    "edit, problem",
    [
        (lambda meta: [1, 2], "holds a JSON list, not an object"),
        (lambda meta: {k: v for k, v in meta.items() if k != "suite"}, "field 'suite' is missing"),
        (lambda meta: {"sutie" if k == "suite" else k: v for k, v in meta.items()}, "did you mean 'suite'"),
        (lambda meta: {k: v for k, v in meta.items() if k != "methods"}, "field 'methods' is missing"),
        (lambda meta: meta | {"methods": ["toy-midpoint"]}, "'methods' is a list, not a object"),
        (lambda meta: meta | {"resumed": "never"}, "'resumed' is a string, not a list"),
        (lambda meta: meta | {"suite": meta["suite"] | {"hash": None}}, r"\[suite\]: 'hash' is a null"),
        (lambda meta: meta | {"suite": meta["suite"] | {"robots": ["paper"]}}, "'robots' is a list"),
        (lambda meta: meta | {"methods": {"toy-midpoint": 3}}, "method 'toy-midpoint' is a number"),
    ],
    ids=["list", "no-suite", "misspelled-suite", "no-methods", "methods-list", "resumed-string", "hash-null",
         "robots-list", "method-number"],
)
def test_a_meta_json_of_the_wrong_shape_is_refused_naming_the_field(folder, edit, problem):
    """Each of these ended a resume in a TypeError, KeyError or AttributeError traceback."""
    _edit_meta(folder, edit)
    _refused(folder, ONE, problem)


def _cli_resume(folder: Path, *options: str) -> subprocess.CompletedProcess:
    command = [sys.executable, "-m", "benchmarks.cli", "run", "--suite", "quick", "--out", str(folder), "--resume",
               "--no-labels", "--no-progress", *options]
    return subprocess.run(command, capture_output=True, text=True, cwd=ROOT, timeout=300)


def test_a_deeply_nested_meta_json_is_one_line_exit_2(folder):
    """200,000 levels of nesting made json raise RecursionError, a traceback."""
    (folder / META_JSON).write_text("[" * 200_000 + "]" * 200_000)
    done = _cli_resume(folder, "--methods", "newton")
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert "nested too deeply" in done.stderr


def test_the_command_line_refuses_another_method_list_in_one_line(folder):
    before = _contents(folder)
    done = _cli_resume(folder, "--methods", "newton")
    assert _contents(folder) == before
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert "method 'newton' not in its plan" in done.stderr and "--add-methods" in done.stderr


def _row(folder: Path, number: int) -> bytes:
    return (folder / RUNS_CSV).read_bytes().splitlines(keepends=True)[number]


def test_rows_the_plan_does_not_hold_are_set_aside_and_planned_runs_redone(folder, caplog):
    """A duplicated row, rows of an unknown case, method or repeat and a row of an unknown status
    used to stay in the folder (parquet 5 rows for 4 planned, an unknown status reported)."""
    first = _row(folder, 1)
    foreign = [
        first,  # the same run again
        first.replace(b"paper,", b"no-such-case,", 1),
        first.replace(b"toy-midpoint", b"toy-gone", 1),
    ]
    csv_path = folder / RUNS_CSV
    lines = csv_path.read_bytes().splitlines(keepends=True)
    lines[2] = lines[2].replace(b",max-iterations,", b",weird-status,", 1)  # its run is done again
    csv_path.write_bytes(b"".join(lines[:4]) + b"".join(foreign) + lines[4])
    with caplog.at_level(logging.WARNING, logger="benchmarks.formats.storage"):
        bench(SUITE, ONE, folder, resume=True)
    warnings = [r.getMessage() for r in caplog.records if DROPPED_CSV in r.getMessage()]
    assert len(warnings) == 1 and "moved 4 row(s)" in warnings[0] and "\n" not in warnings[0]
    keys = keys_of(folder)
    assert sorted(keys) == sorted(spec.key for spec in plan_runs(SUITE, ONE)), "each planned run exactly once"
    assert "weird-status" not in set(load_runs(folder)["status"])
    dropped = (folder / DROPPED_CSV).read_bytes().splitlines(keepends=True)
    assert dropped[0] == lines[0] and sorted(dropped[1:]) == sorted([*foreign, lines[2]])
