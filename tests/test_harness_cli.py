"""``cdpr-bench run`` / ``report`` from the command line: bad suites and folders are refused with
one line before any run starts; a real run writes rows, meta and the report."""

from __future__ import annotations

import csv
import json

import pytest

from benchmarks.cli import main
from benchmarks.formats.storage import load_runs
from benchmarks.suites.loading import suites_folder


def _quick_rows() -> list[list[str]]:
    with open(suites_folder() / "quick.csv", newline="") as handle:
        return list(csv.reader(handle))


def _write(path, rows):
    with open(path, "w", newline="") as handle:
        csv.writer(handle).writerows(rows)
    return path


def _drop_column(rows, name):
    index = rows[0].index(name)
    return [row[:index] + row[index + 1 :] for row in rows]


def _nan_in(rows, row, name):
    rows = [list(r) for r in rows]
    rows[row][rows[0].index(name)] = "nan"
    return rows


def _fail(argv, capsys) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    return err


@pytest.mark.parametrize(
    "rows, expected",
    [
        (_drop_column(_quick_rows(), "f4"), "lacks column(s) f4"),
        (_nan_in(_quick_rows(), 3, "l2"), "row 3, column 'l2'"),
        (_drop_column(_drop_column(_quick_rows(), "l4"), "f4"), "3 length columns but robot 'paper' has 4 cables"),
    ],
    ids=["missing-column", "nan", "wrong-cable-count"],
)
def test_a_bad_suite_file_is_refused_before_any_run(tmp_path, capsys, rows, expected):
    suite = _write(tmp_path / "bad.csv", rows)
    out = tmp_path / "out"
    err = _fail(["run", "--suite", str(suite), "--methods", "scipy-lsq", "--out", str(out)], capsys)
    assert expected in err
    assert not out.exists()


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["run", "--suite", "no-such-suite"], "unknown suite 'no-such-suite'"),
        (["run", "--suite", "missing.csv"], "does not exist"),
        (["run", "--methods", "no-such-method"], "known methods: "),
        (["run", "--methods", "scipy-lsq", "--repeats", "0"], "--repeats must be an integer >= 1"),
        (["run", "--resume"], "--resume needs the --out folder"),
        (["report", "nowhere"], "not a results folder"),
        (["run", "--executor", "dask", "--jobs", "2"], "with --executor dask use --workers"),
        (["run", "--scheduler", "tcp://127.0.0.1:1"], "need --executor dask"),
        (["run", "--jobs", "0"], "--jobs must be >= 1"),
        (["run", "--dashboard"], "need --executor dask"),
        (["run", "--executor", "dask", "--scheduler", "tcp://127.0.0.1:1"], "cannot reach the Dask scheduler"),
        (["run", "--executor", "dask", "--scheduler", "nonsense"], "is not a scheduler address"),
        (
            ["run", "--executor", "dask", "--security", "tls.yaml"],
            "--security configures the connection to a --scheduler",
        ),
        (["run", "--executor", "dask", "--dashboard", "--scheduler", "tcp://127.0.0.1:1"], "has its own"),
        (
            ["run", "--executor", "dask", "--scheduler", "tls://127.0.0.1:1", "--security", "missing.yaml"],
            "cannot be read",
        ),
        (["run", "--methods", "scipy-lsq", "--time-limit", "nan"], "positive, finite number"),
    ],
)
def test_bad_arguments_are_one_line_errors(tmp_path, capsys, monkeypatch, argv, expected):
    monkeypatch.chdir(tmp_path)
    assert expected in _fail(argv, capsys)
    assert not (tmp_path / "results").exists()


def test_an_existing_output_folder_is_not_overwritten(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    err = _fail(["run", "--methods", "scipy-lsq", "--out", str(out)], capsys)
    assert "already exists" in err and "--resume" in err
    assert [p.name for p in out.iterdir()] == ["keep.txt"]


def test_run_writes_rows_meta_and_report(tmp_path, capsys):
    suite = _write(tmp_path / "three.csv", _quick_rows()[:4])
    out = tmp_path / "out"
    assert (
        main(
            ["run", "--suite", str(suite), "--methods", "scipy-lsq", "--jobs", "1", "--out", str(out), "--no-progress"]
        )
        == 0
    )
    runs = load_runs(out)
    assert len(runs) == 3 and set(runs["method"]) == {"scipy-lsq"}
    paper = runs[runs["case_id"] == "paper"].iloc[0]
    assert paper["success"] and paper["position_error"] < 1e-8
    meta = json.loads((out / "meta.json").read_text())
    assert meta["command"][:2] == ["cdpr-bench", "run"] and meta["suite"]["name"] == "three"
    for name in ("runs.csv", "runs.parquet", "report.md", "report.html"):
        assert (out / name).is_file(), name
    assert str(out / "report.html") in capsys.readouterr().out


def test_no_labels_leaves_the_equilibrium_column_unlabelled(tmp_path):
    from benchmarks.harness.labels import UNLABELLED

    suite = _write(tmp_path / "two.csv", _quick_rows()[:3])
    out = tmp_path / "out"
    argv = ["run", "--suite", str(suite), "--methods", "scipy-lsq", "--no-labels", "--no-progress", "--out", str(out)]
    assert main(argv) == 0
    assert set(load_runs(out)["equilibrium"]) == {UNLABELLED}
