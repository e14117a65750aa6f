"""``pygad``: the paper's GA settings run by PyGAD 3.x's own operators.

(The module is not called ``pygad.py``: that would shadow the package.)

Same as ``paper-ga``: genes and ranges (``gene_space`` = the bounds), the initial population
(drawn uniformly in the bounds from the run's generator, passed as ``initial_population``),
fitness 1 / Delta evaluated for the whole population at once (``fitness_batch_size``), roulette
selection (``parent_selection_type="rws"``), population 200, pc 0.7, pm 0.1, per-gene random
mutation by replacement with a value drawn from the gene's range, no elitism by default, the
answer is the best chromosome ever evaluated, one iteration is one generation.

Different, because PyGAD's operators are its own:

* crossover is PyGAD's "two_points" with random sites per offspring, not the paper's fixed
  exchange of the orientation block (genes 4-6);
* ``crossover_probability`` is PyGAD's: for every offspring each parent takes part with
  probability pc and two of those taking part are mated (none: a parent is copied), rather
  than "each roulette pair crosses with probability pc";
* stop rule ``stop_criteria="reach_10000"`` (for the default ``tol`` 1e-4): fitness >= 1 / tol,
  i.e. Delta <= tol (paper: Delta < 1e-4);
* PyGAD's random streams are its own generators seeded from the run's generator, so a seed
  reproduces a run, but paper-ga and pygad with one seed share only the initial population;
* a perfect chromosome (Delta = 0) gets a finite fitness 1e300 since PyGAD rejects inf.

PyGAD's logging is silenced (a logger with no output) and its warnings suppressed; its
upload/plot/save features are never called. The time limit is honoured between generations
(``on_generation`` returns "stop").
"""

from __future__ import annotations

import logging
import time

import numpy as np
import pygad

from problem.dk import DKProblem

from .base import CONVERGED, MAX_ITERATIONS, TIME_LIMIT, Budget, Method, Param, RunOutcome
from .local import random_starts
from .paper_ga import PAPER_SETTINGS, PAPER_TOLERANCE

#: stand-in for an infinite fitness, which PyGAD cannot rank
_FINITE_INF = 1e300


def _silent_logger() -> logging.Logger:
    logger = logging.getLogger("cdpr_bench.pygad")
    logger.propagate = False
    if not logger.handlers:
        logger.addHandler(logging.NullHandler())
    logger.setLevel(logging.CRITICAL + 1)
    return logger


class _Tracker:
    """The batched fitness function PyGAD calls once per generation (generation 0 included): it
    keeps the best chromosome and the best Delta per generation, and stops PyGAD at the deadline."""

    def __init__(self, problem: DKProblem, deadline: float):
        self.problem = problem
        self.deadline = deadline
        self.best_z: np.ndarray | None = None
        self.best_delta = np.inf
        self.history: list[float] = []
        self.history_nfev: list[int] = []
        self.timed_out = False

    def fitness(self, _ga: pygad.GA, solutions: np.ndarray, _indices) -> np.ndarray:
        solutions = np.asarray(solutions, dtype=float)
        delta = self.problem.batch_delta(solutions)
        best = int(np.argmin(delta))
        if delta[best] < self.best_delta:
            self.best_z, self.best_delta = solutions[best].copy(), float(delta[best])
        self.history.append(self.best_delta)
        self.history_nfev.append(self.problem.nfev)
        with np.errstate(divide="ignore"):
            return np.minimum(1.0 / delta, _FINITE_INF)

    def on_generation(self, _ga: pygad.GA) -> str | None:
        if time.perf_counter() >= self.deadline:
            self.timed_out = True
            return "stop"
        return None


class PyGadGA(Method):
    name = "pygad"
    summary = "PyGAD 3.x with the paper's settings as far as its operators allow (rws, two_points, random mutation)"
    iteration_meaning = "generations"
    tolerance = PAPER_TOLERANCE
    params = {
        **PAPER_SETTINGS,  # as sol_per_pop, crossover_probability, mutation_probability, num_generations
        "elitism": Param(0, "PyGAD keep_elitism (paper: silent)", low=0),
        "tol": Param(PAPER_TOLERANCE, "stop when the best Delta <= tol (stop_criteria reach_<1/tol>)", low=1e-300),
    }

    def run(self, problem: DKProblem, *, rng: np.random.Generator, budget: Budget, deadline: float) -> RunOutcome:
        cfg = self.config
        lower, upper = problem.bounds.lower, problem.bounds.upper
        initial = random_starts(problem, rng, cfg["population"])
        cap = budget.iteration_cap(cfg["max_generations"])
        tracker = _Tracker(problem, deadline)
        if cap > 0:
            ga = pygad.GA(
                num_generations=cap,
                num_parents_mating=cfg["population"],
                fitness_func=tracker.fitness,
                fitness_batch_size=cfg["population"],
                initial_population=initial,
                gene_space=[{"low": lo, "high": hi} for lo, hi in zip(lower, upper)],
                gene_type=float,
                parent_selection_type="rws",
                keep_parents=0,
                keep_elitism=min(cfg["elitism"], cfg["population"]),
                crossover_type="two_points",
                crossover_probability=cfg["pc"],
                mutation_type="random",
                mutation_probability=cfg["pm"],
                mutation_by_replacement=True,
                stop_criteria=f"reach_{1.0 / self.tol:.17g}",
                on_generation=tracker.on_generation,
                random_seed=int(rng.integers(2**31 - 1)),
                suppress_warnings=True,
                logger=_silent_logger(),
                save_best_solutions=False,
                save_solutions=False,
            )
            ga.run()
            generations = int(ga.generations_completed)
        else:
            tracker.fitness(None, initial, None)
            generations = 0
        reached = tracker.best_delta <= self.tol
        status = CONVERGED if reached else TIME_LIMIT if tracker.timed_out else MAX_ITERATIONS
        message = f"best Delta {tracker.best_delta:.3g} after {generations} generations"
        return RunOutcome(tracker.best_z, generations, status, message, tracker.history, tracker.history_nfev)
