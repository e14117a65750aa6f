"""Small Method subclasses for the harness tests (an honest one and broken ones), and the
settings and row comparison the harness tests share.

They live in an importable module (not in a test file) so worker processes can unpickle them.
"""

from __future__ import annotations

import os
import time

import numpy as np

from benchmarks.formats.columns import KEY_COLUMNS
from methods.core.base import CONVERGED, FAILED, Method, Outcome, Param
from methods.newton import Newton


class Midpoint(Method):
    """Evaluates a few seeded random points per iteration and returns the best; optionally pauses first."""

    name = "toy-midpoint"
    summary = "best of a few seeded random points in the bounds (test method)"
    default_max_iterations = 3
    params = {
        "pause": Param(0.0, "seconds to sleep before answering", low=0.0, high=600.0),
        "points": Param(8, "points to try per iteration", low=1, high=10_000),
    }

    def run(self, problem, rng, progress):
        time.sleep(self.config["pause"])
        lo, hi = problem.bounds.lower, problem.bounds.upper
        while True:
            population = rng.uniform(lo, hi, size=(self.config["points"], problem.n_unknowns))
            if progress.step(population, problem.batch_delta(population), solved=False):
                return progress.outcome("tried random points")


class Raises(Method):
    name = "toy-raises"
    summary = "raises inside run (test method)"

    def run(self, problem, rng, progress):
        raise RuntimeError("deliberate failure inside the method")


class ReturnsNan(Method):
    name = "toy-nan"
    summary = "claims convergence with a NaN answer (test method)"

    def run(self, problem, rng, progress):
        return Outcome(np.full(problem.n_unknowns, np.nan), CONVERGED, "all good, trust me")


class Hangs(Method):
    name = "toy-hangs"
    summary = "sleeps far past any time limit (test method)"

    def run(self, problem, rng, progress):
        time.sleep(600)
        raise AssertionError("a hung run must have been killed")


class Crashes(Method):
    name = "toy-crashes"
    summary = "kills its own process, as a segfaulting extension would (test method)"

    def run(self, problem, rng, progress):
        os._exit(3)


class SecondMidpoint(Midpoint):
    """The honest toy under a second name, for benchmarks with two methods."""

    name = "toy-midpoint-2"


class Choosy(Newton):
    """Newton on the cases whose first cable is at least CHOOSY_LENGTH long; gives up on the others, so
    its success rate on a suite is known from the suite's lengths alone."""

    name = "toy-choosy"
    summary = "newton on cases whose first cable is long, gives up on the others (test method)"

    def run(self, problem, rng, progress):
        if problem.lengths[0] >= CHOOSY_LENGTH:
            return super().run(problem, rng, progress)
        return Outcome((problem.bounds.lower + problem.bounds.upper) / 2, FAILED, "first cable too short: not tried")


#: the first cable's length from which toy-choosy tries a case
CHOOSY_LENGTH = 2.5
#: the benchmark the shared ``broken_run`` fixture (tests/harness_fixtures.py) runs
BROKEN_RUN_METHODS = [Midpoint, Raises, ReturnsNan, Hangs, Crashes]
TIME_LIMIT = 0.3
KILL_GRACE = 0.5
#: columns that may differ between two executions of the same runs
TIMING_COLUMNS = ["wall_time", "setup_time", "solve_time", "host"]


def comparable_rows(runs):
    """The rows without TIMING_COLUMNS, in key order, for comparing two executions."""
    return runs.drop(columns=TIMING_COLUMNS).sort_values(list(KEY_COLUMNS)).reset_index(drop=True)
