"""The command line starts without the heavy libraries it does not need: ``--help``, ``methods``
and ``solve --method newton`` import none of cvxpy, matplotlib, pandas, and ``methods`` with its
listing cached imports not even numpy (checked in a fresh interpreter through ``sys.modules``;
the timings are benchmarks/perf/bench_startup.py's)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

HEAVY = ("cvxpy", "matplotlib", "pandas")
#: the modules whose loading the probe reports
WATCHED = (*HEAVY, "numpy")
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
""" % (WATCHED,)


def _probe(argv: list[str], env: dict | None = None) -> dict:
    done = subprocess.run([sys.executable, "-c", PROBE, *argv], capture_output=True, text=True, timeout=120,
                          check=True, env=env)
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize(
    "argv",
    [["--help"], ["methods"], ["solve", "--lengths", *PAPER_LENGTHS, "--method", "newton", "--json"]],
    ids=["help", "methods", "solve-newton"],
)
def test_quick_commands_import_no_heavy_library(argv):
    found = _probe(argv)
    assert found["code"] == 0, found
    heavy = [name for name in found["loaded"] if name in HEAVY]
    assert heavy == [], f"{' '.join(argv)} imported {heavy}"


def test_a_warm_methods_listing_imports_no_numpy(tmp_path):
    """The first listing in an empty cache folder builds the list (numpy and all); the next reads it."""
    env = {**os.environ, "CDPR_BENCH_CACHE": str(tmp_path)}
    cold, warm = _probe(["methods"], env), _probe(["methods"], env)
    assert cold["code"] == warm["code"] == 0 and cold["out"] == warm["out"]
    assert "numpy" in cold["loaded"] and warm["loaded"] == []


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
