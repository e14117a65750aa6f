"""Shared machinery of local methods: where they start, seeded restarts, keeping the best answer.

A local method (scipy-lsq, casadi-ipopt, ...) subclasses :class:`LocalMethod` and implements only
:meth:`LocalMethod.solve_from` (one solve from one start). The rest is common, so every local
method is fair in the same way: it gets exactly the information the GAs get (the bounds).

Deterministic start (:func:`deterministic_start`), built from the bounds only:

* position: the centre of the position box;
* angles: the centre of the angle box (0 for the symmetric boxes of the bundled robots);
* tensions: the weight shared equally, m g / n, clipped to the tension bounds.

For the paper's robot this is X = [1.5, 1.5, 1.5], angles 0, f_i = 0.735 N.

Restarts (parameter ``restarts``, default 0): that many extra starts drawn uniformly in the bounds
from the run's seeded generator (the GA's initial population is drawn the same way). Starts are
tried in order until one is solved (Delta below the method's tolerance, inside the bounds); the
answer is the best one seen, feasible answers (inside the bounds) ranking before infeasible ones,
then by Delta. The iteration budget is shared by all starts: each start gets what is left.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from problem.dk import DKProblem

from .base import CONVERGED, MAX_ITERATIONS, TIME_LIMIT, Budget, Method, Param, RunOutcome


def deterministic_start(problem: DKProblem) -> np.ndarray:
    """Centre of the pose box, tensions m g / n clipped to the tension bounds (see module docs)."""
    lower, upper = problem.bounds.lower, problem.bounds.upper
    share = problem.robot.weight / problem.n_cables
    tensions = np.clip(np.full(problem.n_cables, share), lower[6:], upper[6:])
    return np.concatenate([(lower[:6] + upper[:6]) / 2, tensions])


def random_starts(problem: DKProblem, rng: np.random.Generator, count: int) -> np.ndarray:
    """``count`` starts uniform in the bounds, shape (count, 6 + n)."""
    lower, upper = problem.bounds.lower, problem.bounds.upper
    return lower + rng.random((count, problem.n_unknowns)) * (upper - lower)


@dataclass
class LocalRun:
    """The result of one local solve from one start.

    ``claimed_status``: converged / max-iterations / time-limit / failed as the solver saw it;
    ``history``: best Delta after each of its iterations, ``history_nfev`` the problem's nfev then.
    """

    z: np.ndarray
    iterations: int
    claimed_status: str
    message: str = ""
    history: list[float] | None = None
    history_nfev: list[int] | None = None


class LocalMethod(Method):
    """A method that refines one start at a time; subclasses implement :meth:`solve_from`."""

    params = {
        "restarts": Param(0, "extra seeded starts uniform in the bounds, tried after the deterministic one", low=0),
    }

    def solve_from(
        self, problem: DKProblem, z0: np.ndarray, *, max_iterations: int | None, deadline: float
    ) -> LocalRun:
        """Refine ``z0``: at most ``max_iterations`` iterations (``None``: the solver's default)
        and stop by ``deadline`` (a ``time.perf_counter()`` value)."""
        raise NotImplementedError

    def run(self, problem: DKProblem, *, rng: np.random.Generator, budget: Budget, deadline: float) -> RunOutcome:
        starts = [deterministic_start(problem), *random_starts(problem, rng, int(self.config.get("restarts", 0)))]
        best: LocalRun | None = None
        best_rank = (True, math.inf)
        used = 0
        stopped_by: LocalRun | None = None
        history: list[float] = []
        history_nfev: list[int] = []
        for z0 in starts:
            left = None if budget.max_iterations is None else budget.max_iterations - used
            if best is not None and (left is not None and left <= 0 or time.perf_counter() >= deadline):
                limit = MAX_ITERATIONS if left is not None and left <= 0 else TIME_LIMIT
                stopped_by = LocalRun(best.z, 0, limit, f"{limit} reached before trying every start")
                break
            attempt = self.solve_from(problem, z0, max_iterations=left, deadline=deadline)
            used += attempt.iterations
            rank = self._rank(problem, attempt.z)
            if rank < best_rank or best is None:
                best, best_rank = attempt, rank
            own = attempt.history or [rank[1]]
            previous = history[-1] if history else math.inf
            history += np.minimum.accumulate([previous, *own])[1:].tolist()
            history_nfev += attempt.history_nfev if attempt.history_nfev else [problem.nfev] * len(own)
            if attempt.claimed_status in (MAX_ITERATIONS, TIME_LIMIT):
                stopped_by = attempt
            solved = not best_rank[0] and best_rank[1] < self.tol
            if solved:
                break
        assert best is not None
        report = best if solved or stopped_by is None else stopped_by
        return RunOutcome(best.z, used, report.claimed_status, report.message, history, history_nfev)


    def _rank(self, problem: DKProblem, z: np.ndarray) -> tuple[bool, float]:
        """Sort key of an answer: inside the bounds first (False sorts first), then by the value
        the judge decides success on (Delta, unless the method overrides ``judge_residual``),
        which costs no counted evaluation."""
        z = np.asarray(z, dtype=float)
        if z.shape != (problem.n_unknowns,) or not np.all(np.isfinite(z)):
            return True, math.inf
        return not problem.in_bounds(z), float(np.sum(np.square(self.judge_residual(problem, z))))
