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
* stop rule Delta <= tol (paper: Delta < 1e-4), checked after every generation by
  ``on_generation`` (what PyGAD's ``stop_criteria="reach_<1/tol>"`` would check);
* PyGAD's random streams are its own generators seeded from the run's generator, so a seed
  reproduces a run, but paper-ga and pygad with one seed share only the initial population;
* a perfect chromosome (Delta = 0) gets a finite fitness 1e300 since PyGAD rejects inf.

PyGAD's logging is silenced (a logger with no output) and its warnings suppressed; its
upload/plot/save features are never called. The iteration cap and the time limit are honoured
between generations (``on_generation`` ends the run when the run's meter says so), and the time
limit also once the parents are selected (``on_parents``: that generation is then abandoned).

PyGAD's roulette selection is a Python loop over the population for every parent, so a
generation costs time quadratic in the population: ~1 s at 2000 chromosomes on a loaded 2-core
machine, minutes at 100,000. ``population`` is therefore capped at ``MAX_PYGAD_POPULATION``
(2000), where a time limit is still honoured within about one generation.
"""

from __future__ import annotations

import logging

import numpy as np
import pygad

from problem.dk import DKProblem

from .core.base import Method, Outcome, Param, Progress
from .core.local import random_starts
from .paper_ga import PAPER_SETTINGS, PAPER_TOLERANCE

#: stand-in for an infinite fitness, which PyGAD cannot rank
_FINITE_INF = 1e300
#: the largest population PyGAD's quadratic roulette selection runs in about a second
MAX_PYGAD_POPULATION = 2000


def _silent_logger() -> logging.Logger:
    logger = logging.getLogger("cdpr_bench.pygad")
    logger.propagate = False
    if not logger.handlers:
        logger.addHandler(logging.NullHandler())
    logger.setLevel(logging.CRITICAL + 1)
    return logger


class PyGadGA(Method):
    name = "pygad"
    summary = "PyGAD 3.x with the paper's settings as far as its operators allow (rws, two_points, random mutation)"
    iteration_meaning = "generations"
    tolerance = PAPER_TOLERANCE
    default_max_iterations = 20000
    cap_param = "max_generations"
    params = {
        **PAPER_SETTINGS,  # as sol_per_pop, crossover_probability, mutation_probability, num_generations
        "population": Param(200, "chromosomes per generation", low=2, high=MAX_PYGAD_POPULATION),
        "elitism": Param(0, "PyGAD keep_elitism (paper: silent)", low=0, high=MAX_PYGAD_POPULATION),
        "tol": Param(PAPER_TOLERANCE, "stop when the best Delta <= tol", low=0.0, high=PAPER_TOLERANCE),
    }

    def run(self, problem: DKProblem, rng: np.random.Generator, progress: Progress) -> Outcome:
        cfg = self.config
        initial = random_starts(problem, rng, cfg["population"])
        lower, upper = problem.bounds.lower, problem.bounds.upper

        def fitness(_ga: pygad.GA | None, solutions: np.ndarray, _indices: object) -> np.ndarray:
            solutions = np.asarray(solutions, dtype=float)
            delta = problem.batch_delta(solutions)
            progress.offer_batch(solutions, delta)
            with np.errstate(divide="ignore"):
                return np.minimum(1.0 / delta, _FINITE_INF)

        def on_parents(_ga: pygad.GA, _parents: np.ndarray) -> None:
            if progress.out_of_time():
                raise progress.Stop

        def on_generation(_ga: pygad.GA) -> None:
            progress.iteration_done()
            # raised rather than returning "stop": PyGAD would select parents once more after its loop
            if progress.should_stop(solved=progress.best_delta <= self.tol):
                raise progress.Stop

        if progress.max_iterations > 0:
            ga = pygad.GA(
                num_generations=progress.max_iterations,
                num_parents_mating=cfg["population"],
                fitness_func=fitness,
                fitness_batch_size=cfg["population"],
                initial_population=initial,
                gene_space=[{"low": lo, "high": hi} for lo, hi in zip(lower, upper, strict=True)],
                gene_type=float,
                parent_selection_type="rws",
                keep_parents=0,
                keep_elitism=min(cfg["elitism"], cfg["population"]),
                crossover_type="two_points",
                crossover_probability=cfg["pc"],
                mutation_type="random",
                mutation_probability=cfg["pm"],
                mutation_by_replacement=True,
                on_parents=on_parents,
                on_generation=on_generation,
                random_seed=int(rng.integers(2**31 - 1)),
                suppress_warnings=True,
                logger=_silent_logger(),
                save_best_solutions=False,
                save_solutions=False,
            )
            try:
                ga.run()
            except progress.Stop:
                pass
        else:
            fitness(None, initial, None)
        progress.should_stop(solved=progress.best_delta <= self.tol)
        return progress.outcome(f"best Delta {progress.best_delta:.3g} after {progress.iterations} generations")
