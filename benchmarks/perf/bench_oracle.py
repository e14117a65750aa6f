"""Cost of the all-equilibria oracle (problem.equilibria) side by side with msolve on the same
cases: every equilibrium of the paper case (all-taut only, and with the slack subsets) with the
compiled path tracker and with the numpy one it replaces, the same all-taut system solved
exactly by msolve, and labelling the quick suite from scratch (fresh helper processes) and from
its cache. Besides the wall clock, each oracle figure records its median CPU time over the cases
(``cpu_median``) and the first labelling its CPU time with its helper processes' (``cpu``): a
loaded machine inflates those less."""

from __future__ import annotations

import resource

import numpy as np
import pytest

from benchmarks.harness.environment import usable_cores
from benchmarks.harness.labels import prepare_labels
from benchmarks.perf.bench_newton import cpu_median
from benchmarks.suites.loading import load_suite
from problem.equilibria import all_equilibria, tracker
from problem.equilibria.msolve import msolve_binary, solve_with_msolve
from problem.equilibria.polynomial import quadratic_system
from problem.poses import PAPER_LENGTHS, generate_poses

#: cases per figure besides the paper's: seeded random poses of the paper robot, lengths rounded
#: to 4 decimals so that msolve takes them exactly
CASES = 4
#: targets per case (s, CPU time on one core; issue 26 item 6): all-taut, with the slack
#: subsets; and for labelling the quick suite
TARGETS = {False: 0.005, True: 0.020}
LABEL_TARGET = 1.0


@pytest.fixture(scope="module")
def cases(paper) -> list[np.ndarray]:
    return [np.asarray(PAPER_LENGTHS)] + [np.round(c.lengths, 4) for c in generate_poses(paper, CASES, seed=2026)]


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "numpy-tracker"])
@pytest.mark.parametrize("slack", [False, True], ids=["all-taut", "with-slack"])
def test_oracle_case(benchmark, paper, cases, slack, compiled, monkeypatch, capsys):
    """Every equilibrium of one case (the paper's and seeded random ones, one after the other);
    prints the wall-clock and CPU medians against the target."""
    if not compiled:
        monkeypatch.setattr(tracker, "load_tracker", lambda system: None)
    all_equilibria(paper, cases[0], slack=slack)  # start systems and kernels loaded once
    counter = iter(range(10**9))
    benchmark.extra_info.update(figure="oracle", slack=slack, tracker="compiled" if compiled else "numpy",
                                cases=len(cases), target=TARGETS[slack])
    benchmark(lambda: all_equilibria(paper, cases[next(counter) % len(cases)], slack=slack))
    cpu = float(np.median(
        [cpu_median(lambda lengths=lengths: all_equilibria(paper, lengths, slack=slack)) for lengths in cases]
    ))
    benchmark.extra_info["cpu_median"] = cpu
    wall = benchmark.stats.stats.median if benchmark.stats else float("nan")
    with capsys.disabled():
        print(f"\n{_figure_line(slack, compiled, wall, cpu)}")


def _figure_line(slack: bool, compiled: bool, wall: float, cpu: float) -> str:
    """One oracle figure: which case and tracker, the wall-clock and CPU medians per case, and
    whether the CPU time meets its target (CPU: a loaded machine inflates it less)."""
    case = "with the slack subsets" if slack else "all-taut"
    verdict = "met" if cpu <= TARGETS[slack] else "missed"
    return (f"oracle, {case}, {'compiled' if compiled else 'numpy'} tracker: {1e3 * wall:.1f} ms wall, "
            f"{1e3 * cpu:.1f} ms CPU per case (median; target {1e3 * TARGETS[slack]:g} ms CPU: {verdict})")


@pytest.mark.skipif(msolve_binary() is None, reason="msolve not installed")
def test_msolve_case(benchmark, paper, cases):
    """msolve's real roots of the same all-taut system at the same lengths."""
    system = quadratic_system(paper)
    counter = iter(range(10**9))
    benchmark.extra_info.update(figure="msolve", cases=len(cases))
    benchmark.pedantic(lambda: solve_with_msolve(system, cases[next(counter) % len(cases)]), rounds=10, iterations=1)


@pytest.mark.parametrize("cached", [False, True], ids=["first-run", "from-cache"])
def test_label_quick_suite(benchmark, cached):
    """Root tables of the quick suite's 11 cases: computed in fresh helper processes (one per
    usable core; compiled kernels come from their cache), or read from the suite's labels cache."""
    suite = load_suite("quick")
    if cached:
        prepare_labels(suite.robot, suite.cases)
    benchmark.extra_info.update(figure="labels", cached=cached, cases=len(suite.cases), helpers=usable_cores(),
                                target=LABEL_TARGET)
    benchmark.pedantic(prepare_labels, args=(suite.robot, suite.cases), kwargs={"cache": cached}, rounds=3,
                       iterations=1)
    if not cached:  # the CPU time of one labelling in this process and its (reaped) helpers
        began = _cpu_with_children()
        prepare_labels(suite.robot, suite.cases, cache=False)
        benchmark.extra_info["cpu"] = _cpu_with_children() - began


def _cpu_with_children() -> float:
    """CPU seconds of this process and of its finished child processes."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime
