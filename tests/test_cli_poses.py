"""The ``cdpr-bench poses`` command and the CLI's error contract."""

import subprocess
import sys

import pytest

from benchmarks.cli import main
from benchmarks.formats.casefile import case_columns, read_cases


def test_poses_writes_the_contract_columns(tmp_path, paper):
    out = tmp_path / "p.csv"
    assert main(["poses", "--count", "20", "--seed", "7", "--out", str(out)]) == 0
    header = out.read_text().splitlines()[0].split(",")
    assert header[: len(case_columns(4))] == [
        "case_id",
        "l1",
        "l2",
        "l3",
        "l4",
        "x",
        "y",
        "z",
        "theta",
        "phi",
        "psi",
        "f1",
        "f2",
        "f3",
        "f4",
    ]
    assert len(read_cases(out, paper)) == 20


def test_poses_for_another_robot(tmp_path):
    out = tmp_path / "g.csv"
    assert main(["poses", "--count", "3", "--seed", "1", "--robot", "gantry3", "--out", str(out)]) == 0
    assert out.read_text().splitlines()[0].startswith("case_id,l1,l2,l3,x,")


@pytest.mark.parametrize(
    "args, message",
    [
        (["--count", "-3", "--seed", "1"], "count must be an integer from 0 to"),
        (["--count", "2", "--seed", "1", "--robot", "missing.toml"], "robot file 'missing.toml' does not exist"),
        (["--count", "1", "--seed", "0", "--tension-margin", "nan"], "tension_margin must be in [0, 0.5)"),
        (["--count", "1", "--seed", "0", "--slack", "--tension-margin", "nan"], "tension_margin must be in [0, 0.5)"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, args, message):
    assert main(["poses", *args, "--out", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "x.csv").exists()


def test_console_script_help_lists_the_commands():
    result = subprocess.run(
        [sys.executable, "-m", "benchmarks.cli", "--help"], capture_output=True, text=True, check=True
    )
    assert "poses" in result.stdout
