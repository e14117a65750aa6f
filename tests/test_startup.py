"""The command line starts without the heavy libraries it does not need: ``--help``, ``methods``
and ``solve --method newton`` import none of cvxpy, matplotlib, pandas (checked in a fresh
interpreter through ``sys.modules``; the timings are benchmarks/perf/bench_startup.py's)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("cvxpy", "matplotlib", "pandas")
PAPER_LENGTHS = ["2.3523", "3.4806", "2.9890", "1.6611"]
PROBE = """
import contextlib, io, json, sys
from benchmarks.cli import main
out = io.StringIO()
with contextlib.redirect_stdout(out):
    try:
        code = main(sys.argv[1:])
    except SystemExit as exc:
        code = exc.code
print(json.dumps({"code": code, "out": out.getvalue(), "loaded": [m for m in %r if m in sys.modules]}))
""" % (HEAVY,)


def _probe(argv: list[str]) -> dict:
    done = subprocess.run([sys.executable, "-c", PROBE, *argv], capture_output=True, text=True, timeout=120, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize(
    "argv",
    [["--help"], ["methods"], ["solve", "--lengths", *PAPER_LENGTHS, "--method", "newton", "--json"]],
    ids=["help", "methods", "solve-newton"],
)
def test_quick_commands_import_no_heavy_library(argv):
    found = _probe(argv)
    assert found["code"] == 0, found
    assert found["loaded"] == [], f"{' '.join(argv)} imported {found['loaded']}"


def test_the_probe_sees_a_heavy_import():
    """The check itself: ``report`` of a missing folder does import pandas before refusing."""
    found = _probe(["report", "nowhere"])
    assert found["code"] == 2 and "pandas" in found["loaded"]


def test_the_solve_probe_really_solved():
    record = json.loads(_probe(["solve", "--lengths", *PAPER_LENGTHS, "--method", "newton", "--json"])["out"])
    assert record["method"] == "newton" and record["success"] is True


def test_the_command_list_read_from_the_sources_matches_the_modules():
    import importlib

    from benchmarks.cli import COMMANDS, command_summary

    for name in COMMANDS:
        module = importlib.import_module(f"benchmarks.commands.{name}")
        assert command_summary(name) == (module.NAME, module.HELP)
