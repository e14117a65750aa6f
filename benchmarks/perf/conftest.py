"""pytest-benchmark suite of cdpr-bench (docs/performance.md): collects the ``bench_*.py`` files
of this folder (the default ``pytest`` run never comes here: its testpaths are ``tests``) and
prints the performance figures of :mod:`benchmarks.perf.figures` after the benchmark table.
Everything runs with one BLAS / OpenMP thread (:func:`benchmarks.harness.worker.limit_threads`)."""

from __future__ import annotations

import pytest

from benchmarks.harness.worker import limit_threads
from benchmarks.perf.figures import figure_lines
from problem.dk import DKProblem
from problem.poses import PAPER_LENGTHS, paper_case
from problem.robot import load_robot

#: the session's benchmark JSON, kept by the pytest-benchmark hook for the terminal summary
_RESULTS: dict = {}


def pytest_configure(config):
    config.addinivalue_line("markers", "harness: benchmarks of the harness (minutes; run without taskset)")
    # one BLAS / OpenMP thread, as in the harness's workers: what a benchmarked run costs there,
    # and the same with or without taskset (pinned to one core, 2 OpenBLAS threads made paper-ga
    # 57-72 % slower)
    limit_threads()


def pytest_collect_file(parent, file_path):
    explicit = parent.session.isinitpath(file_path)  # pytest collects files named on the command line itself
    if file_path.name.startswith("bench_") and file_path.suffix == ".py" and not explicit:
        return pytest.Module.from_parent(parent, path=file_path)
    return None


def pytest_benchmark_update_json(config, benchmarks, output_json):
    _RESULTS["json"] = output_json


def pytest_terminal_summary(terminalreporter):
    if "json" not in _RESULTS:
        hint = "performance figures: run with --benchmark-json=FILE or --benchmark-save=NAME to get them"
        terminalreporter.write_line(hint)
        return
    terminalreporter.section("performance figures (one run)")
    for line in figure_lines(_RESULTS["json"]):
        terminalreporter.write_line(line)


@pytest.fixture(scope="session")
def paper():
    return load_robot("paper")


@pytest.fixture
def paper_problem(paper) -> DKProblem:
    """The paper's case: its rounded lengths, nothing else (the methods never see the truth)."""
    return DKProblem(paper, PAPER_LENGTHS)


@pytest.fixture(scope="session")
def the_paper_truth(paper):
    """The exact equilibrium of the paper's rounded lengths (z, 6 + n)."""
    return paper_case(paper).truth
