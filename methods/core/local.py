"""Shared machinery of local methods: where they start, seeded restarts, keeping the best answer.

A local method (scipy-lsq, casadi-ipopt, ...) subclasses :class:`LocalMethod` and implements only
:meth:`LocalMethod.solve_from` (one solve from one start). The rest is common, so every local
method is fair in the same way: it gets exactly the information the GAs get (the bounds).

The start policy (parameters ``start`` and ``restarts``):

* ``start=centre`` (default): the deterministic start (:func:`deterministic_start`), built from
  the bounds only: the centre of the position box, the centre of the angle box (0 for the
  symmetric boxes of the bundled robots), and the weight shared equally, m g / n, clipped to
  the tension bounds. For the paper's robot: X = [1.5, 1.5, 1.5], angles 0, f_i = 0.735 N;
* ``start=random``: a start drawn uniformly in the bounds from the run's seeded generator;
* ``restarts`` (default 0): that many more starts drawn the same way (the GA's initial
  population is drawn so too).

Starts are tried in order until one converges (its solver claims convergence and the verdict
confirms it: the judged residual below the method's tolerance, inside the bounds); the answer
is the best one seen, answers inside the bounds ranking before the others, then by the judged
residual, with its solver's own status. The run's iteration budget and
deadline are shared by all starts (one :class:`~methods.core.base.Progress`). Building the starts
and ranking the answers is bookkeeping, outside the run's clock.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from problem.dk import DKProblem
from problem.robot import Robot
from problem.scoring import Verdict
from problem.sensors import Measurements

from .base import CONVERGED, FAILED, Budget, Method, Outcome, Param, Progress

#: the most restarts a run accepts
MAX_RESTARTS = 1000
#: the machine epsilon, scipy's smallest tolerance (MINPACK's 'lm' refuses smaller ones, 'trf' ignores them)
EPS = float(np.finfo(float).eps)
#: one warm-started solve of a tracked step: (lengths, previous answer[, the step's other sensor
#: readings, problem.sensors.Measurements]) -> (answer, seconds of the method's own work)
Stepper = Callable[..., tuple[np.ndarray, float]]
#: the start policy's parameters, shared by every local method
START_PARAMS = {
    "start": Param(
        "centre", "first start: the centre of the bounds or a seeded point uniform in them", ("centre", "random")
    ),
    "restarts": Param(0, "extra seeded starts uniform in the bounds, tried after the first", low=0, high=MAX_RESTARTS),
}
#: ``restarts`` of a root finder: the equations know no bounds, and from the centre the nearest
#: root often lies outside the box
ROOT_FINDER_RESTARTS = Param(
    20, "extra seeded starts uniform in the bounds, tried after the first (until one is solved)",
    low=0, high=MAX_RESTARTS,
)


def deterministic_start(problem: DKProblem) -> np.ndarray:
    """The ``centre`` start of ``problem`` (see the module docstring).

    Parameters
    ----------
    problem : DKProblem
        The problem whose bounds and robot weight define it.

    Returns
    -------
    numpy.ndarray
        z0, shape (6 + n,).
    """
    lower, upper = problem.bounds.lower, problem.bounds.upper
    share = problem.robot.weight / problem.n_cables
    # sagging cables: H and V each at the even share, clipped like tensions (a cable rising at 45 degrees)
    tensions = np.clip(np.full(problem.n_unknowns - 6, share), lower[6:], upper[6:])
    return np.concatenate([(lower[:6] + upper[:6]) / 2, tensions])


def random_starts(problem: DKProblem, rng: np.random.Generator, count: int) -> np.ndarray:
    """``count`` points uniform in the bounds of ``problem`` drawn from ``rng``, shape (count, 6 + n)."""
    lower, upper = problem.bounds.lower, problem.bounds.upper
    return lower + rng.random((count, problem.n_unknowns)) * (upper - lower)


def start_points(
    problem: DKProblem, rng: np.random.Generator, config: dict[str, Any], centre: np.ndarray
) -> np.ndarray:
    """The starts of a run by the start policy.

    Parameters
    ----------
    problem : DKProblem
        The problem (its bounds).
    rng : numpy.random.Generator
        The run's generator.
    config : dict
        The method's configuration, with ``start`` and ``restarts``.
    centre : numpy.ndarray
        The method's deterministic start (usually :func:`deterministic_start`).

    Returns
    -------
    numpy.ndarray
        The starts in the order they are tried, shape (1 + restarts, 6 + n).
    """
    drawn = random_starts(problem, rng, config["restarts"] + (config["start"] == "random"))
    return drawn if config["start"] == "random" else np.vstack([centre, drawn])


def metered_callbacks(
    problem: DKProblem, progress: Progress, stop_in_residual: bool = False
) -> tuple[Callable[[np.ndarray], np.ndarray], Callable[[np.ndarray], np.ndarray]]:
    """The residual and Jacobian callbacks a library's solver calls, metered by ``progress``.

    The residual offers every point it evaluates to the meter; the Jacobian counts one
    iteration per call and, before that, ends the solve (raises ``progress.Stop``) once
    :meth:`~methods.core.base.Progress.should_stop` says so.

    Parameters
    ----------
    problem : DKProblem
        The equations and counters.
    progress : Progress
        The run's meter.
    stop_in_residual : bool
        Also end the solve in the residual once the deadline has passed: for a solver that may
        evaluate many residuals between two Jacobians (MINPACK's hybr, by Broyden updates).

    Returns
    -------
    tuple of callable
        ``residual(z)`` and ``jacobian(z)``.
    """

    def residual(z: np.ndarray) -> np.ndarray:
        if stop_in_residual and time.perf_counter() >= progress.deadline and progress.should_stop():
            raise progress.Stop
        r = problem.residual(z)
        progress.offer(z, r @ r)
        return r

    def jacobian(z: np.ndarray) -> np.ndarray:
        if progress.should_stop():
            raise progress.Stop
        progress.iteration_done()
        return problem.jacobian(z)

    return residual, jacobian


def _rank(judged: Verdict) -> tuple[bool, float]:
    return not (judged.in_bounds and judged.tensions_admissible), judged.judged_delta


class LocalMethod(Method):
    """A method that refines one start at a time; subclasses implement :meth:`solve_from`.

    Every subclass gets the start policy's parameters (``START_PARAMS``) before its own ``params``;
    a subclass may give one of them another default (scipy-root's ``restarts``) by declaring it.
    """

    params = START_PARAMS
    #: a square-system root finder: a problem with sensors (more equations than unknowns) is
    #: refused once per run or tracked step, before any start (:meth:`refusal`)
    square_only = False

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls.params = {**START_PARAMS, **cls.params}

    def refusal(self, problem: DKProblem) -> Outcome | None:
        """A :attr:`square_only` method's refusal of a problem with sensors, else None.

        Parameters
        ----------
        problem
            The case; with ``measurements`` its weighted residual has M + 6 rows in 6 + n unknowns.

        Returns
        -------
        Outcome or None
            Status ``failed`` without an answer, its message naming the sizes and the sensor set.
        """
        if not self.square_only or problem.measurements is None:
            return None
        rows, unknowns = problem.residual_size, problem.robot.n_unknowns
        return Outcome(None, FAILED, f"{self.name} solves a square system; this problem with sensors "
                       f"{problem.measurements.label} is over-determined ({rows} equations in {unknowns} unknowns)")

    def solve_from(self, problem: DKProblem, z0: np.ndarray, progress: Progress) -> Outcome:
        """Refine the start ``z0``.

        Parameters
        ----------
        problem : DKProblem
            The equations and counters.
        z0 : numpy.ndarray
            The start, shape (6 + n,).
        progress : Progress
            The run's meter, shared by all starts: offer evaluated points, count iterations,
            stop when :meth:`~methods.core.base.Progress.should_stop` says so (or within
            ``progress.left`` iterations).

        Returns
        -------
        Outcome
            The answer from this start and the solver's own status.
        """
        raise NotImplementedError

    def stepper(self, robot: Robot, budget: Budget | None = None) -> Stepper:
        """The warm-started solve of one tracked step, with the one-off setup for ``robot`` done.

        Tracking (``cdpr-bench track``) solves each step from the previous step's answer, as a
        control loop would: one :meth:`solve_from` on the step's problem, metered as
        :meth:`Method.solve` meters a run (the method's cap and tolerance, ``budget``'s limits);
        only the method's own work is timed. A method with a faster warm start overrides it
        (newton: one call of its compiled descent).

        Parameters
        ----------
        robot : Robot
            The robot of the trajectory.
        budget : Budget, optional
            The limits of one step (default: the method's cap, no time limit).

        Returns
        -------
        Stepper
            (lengths, previous answer, measurements=None) -> (answer, seconds of the method's own
            work): ``measurements``, the step's other sensor readings, make its problem the weighted
            estimation problem (docs/sensors.md); the answer is NaN when the method returned none.
        """
        self._prepare(robot)
        budget = budget or Budget()

        def step(
            lengths: np.ndarray, previous: np.ndarray, measurements: Measurements | None = None
        ) -> tuple[np.ndarray, float]:
            problem = DKProblem(robot, lengths, measurements=measurements)
            progress = self._meter(problem, budget)
            refused = self.refusal(problem)
            outcome = refused if refused is not None else self.solve_from(problem, previous, progress)
            z = outcome.z if outcome.z is not None else progress.best_z
            return (np.full(robot.n_unknowns, np.nan) if z is None else np.asarray(z, dtype=float)), progress.elapsed()

        return step

    def run(self, problem: DKProblem, rng: np.random.Generator, progress: Progress) -> Outcome:
        refused = self.refusal(problem)
        if refused is not None:
            return refused
        with progress.paused():
            starts = start_points(problem, rng, self.config, deterministic_start(problem))
        if len(starts) == 1:
            return self.solve_from(problem, starts[0], progress)
        best: tuple[tuple[bool, float], Outcome] | None = None
        for z0 in starts:
            if best is not None and progress.should_stop():
                break
            outcome = self.solve_from(problem, z0, progress)
            with progress.paused():
                judged = self.judge(problem, outcome.z)
            if best is None or _rank(judged) < best[0]:
                best = (_rank(judged), outcome)
            if outcome.status == CONVERGED and judged.solved:
                return outcome
        assert best is not None
        if progress.should_stop():
            reason = progress.stop_reason
            return Outcome(best[1].z, reason, f"{reason} before a start was solved; {best[1].message}")
        return best[1]
