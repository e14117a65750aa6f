"""Cost of the all-equilibria oracle (problem.equilibria) side by side with msolve on the same
cases: every equilibrium of the paper case (all-taut only, and with the slack subsets), the
same all-taut system solved exactly by msolve, and labelling the quick suite from scratch."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.equilibrium_labels import prepare_labels
from benchmarks.suites import load_suite
from problem.equilibria import all_equilibria
from problem.equilibria.msolve import msolve_binary, solve_with_msolve
from problem.equilibria.polynomial import quadratic_system
from problem.poses import PAPER_LENGTHS, generate_poses

#: cases per figure besides the paper's: seeded random poses of the paper robot, lengths rounded
#: to 4 decimals so that msolve takes them exactly
CASES = 4


@pytest.fixture(scope="module")
def cases(paper) -> list[np.ndarray]:
    return [np.asarray(PAPER_LENGTHS)] + [np.round(c.lengths, 4) for c in generate_poses(paper, CASES, seed=2026)]


@pytest.mark.parametrize("slack", [False, True], ids=["all-taut", "with-slack"])
def test_oracle_case(benchmark, paper, cases, slack):
    """Every equilibrium of one case (the paper's and seeded random ones, one after the other)."""
    all_equilibria(paper, cases[0], slack=slack)  # start systems and kernels loaded once
    counter = iter(range(10**9))
    benchmark.extra_info.update(figure="oracle", slack=slack, cases=len(cases))
    benchmark(lambda: all_equilibria(paper, cases[next(counter) % len(cases)], slack=slack))


@pytest.mark.skipif(msolve_binary() is None, reason="msolve not installed")
def test_msolve_case(benchmark, paper, cases):
    """msolve's real roots of the same all-taut system at the same lengths."""
    system = quadratic_system(paper)
    counter = iter(range(10**9))
    benchmark.extra_info.update(figure="msolve", cases=len(cases))
    benchmark.pedantic(lambda: solve_with_msolve(system, cases[next(counter) % len(cases)]), rounds=10, iterations=1)


def test_label_quick_suite(benchmark):
    """Root tables of the quick suite's 11 cases, computed (no cache) in fresh helper processes."""
    suite = load_suite("quick")
    benchmark.extra_info.update(figure="labels", cases=len(suite.cases))
    benchmark.pedantic(prepare_labels, args=(suite.robot, suite.cases), kwargs={"cache": False}, rounds=2, iterations=1)
