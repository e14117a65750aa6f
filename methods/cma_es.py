"""``cma-es``: CMA-ES from the ``cma`` package on Delta, with IPOP restarts.

The search runs in z itself. The box is handled by ``cma``'s own bound handling (option
``bounds``: its default BoundTransform maps every sampled point into the box before it is
evaluated), and the initial step size is ``sigma0`` times each variable's range (option
``CMA_stds``), so angles, metres and newtons are explored alike. The mean starts at a point drawn
uniformly in the bounds from the run's generator, and CMA's normal samples come from a generator
seeded from it too (option ``randn``), so a run never touches numpy's global random state.

Each generation asks for the whole population and evaluates it with one
``problem.batch_delta`` call; one iteration is one generation. The run stops when the best Delta
is below ``tol`` (the paper's stop rule), at the iteration cap, the deadline or after
``max_evaluations`` residual evaluations (0: no evaluation cap; the last generation is
completed, so the cap may be passed by less than one population). When CMA's own termination
criteria fire first (the search has converged to a local minimum of Delta, or stagnates),
``restart="ipop"`` starts again from a new uniform point with twice the population (IPOP-CMA-ES,
Auger & Hansen 2005), ``restart="none"`` ends the run there as failed.

``population`` defaults to 10, CMA's own default 4 + floor(3 ln N) for the paper's N = 10
unknowns (and for N = 9; for the 5- and 6-cable robots CMA would pick 11); the paper's GA used
200. CMA needs at least 2.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from problem.dk import DKProblem
from problem.robot import Robot

from .core.base import FAILED, MAX_ITERATIONS, MAX_TOLERANCE, Method, Outcome, Param, Progress
from .core.local import random_starts

#: the largest population a run accepts (also the IPOP doubling stops there)
MAX_POPULATION = 100_000


def cma_options(problem: DKProblem, population: int, rng: np.random.Generator) -> dict[str, Any]:
    """The ``cma`` options of one CMA-ES start: the box, per-variable step scales (the
    strategy's ``sigma0`` multiplies them), a silent logger and normal samples from a generator
    seeded by ``rng``.

    Parameters
    ----------
    problem : DKProblem
        The problem whose bounds define the box and the step sizes.
    population : int
        Population size (at least 2).
    rng : numpy.random.Generator
        The run's generator (a child generator is seeded from it).

    Returns
    -------
    dict
        Options for :class:`cma.CMAEvolutionStrategy`.
    """
    normal = np.random.default_rng(int(rng.integers(2**63)))
    return {
        "bounds": [problem.bounds.lower.tolist(), problem.bounds.upper.tolist()],
        "CMA_stds": problem.bounds.width.tolist(),
        "randn": lambda *shape: normal.standard_normal(shape),
        "seed": np.nan,  # the samples come from ``randn``; no global seeding
        "verbose": -9,
        "verb_log": 0,
        "verb_disp": 0,
        "maxiter": np.inf,
        "maxfevals": np.inf,
        "popsize": population,
    }


class CmaES(Method):
    name = "cma-es"
    summary = "CMA-ES (package cma) on Delta, box by its bound handling, IPOP restarts on stagnation"
    iteration_meaning = "generations"
    default_max_iterations = 20000
    params = {
        "population": Param(10, "population per generation (CMA's default for 10 unknowns; the paper's GA: 200)",
                            low=2, high=MAX_POPULATION),
        "sigma0": Param(0.3, "initial step size as a fraction of each variable's range", low=1e-6, high=10.0),
        "restart": Param("ipop", "after CMA's own stop: restart with twice the population, or end", ("ipop", "none")),
        "max_evaluations": Param(0, "stop after this many residual evaluations (0: no evaluation cap)", low=0),
        "tol": Param(MAX_TOLERANCE, "stop when the best Delta is below this", low=0.0, high=MAX_TOLERANCE),
    }

    def setup(self, robot: Robot) -> None:
        import cma  # imported here, timed as setup: the package takes ~1 s to import

        self._cma = cma

    def run(self, problem: DKProblem, rng: np.random.Generator, progress: Progress) -> Outcome:
        cfg = self.config
        population, restarts = cfg["population"], 0
        evaluation_cap = cfg["max_evaluations"] or np.inf
        while True:
            start = random_starts(problem, rng, 1)[0]
            options = cma_options(problem, population, rng)
            strategy = self._cma.CMAEvolutionStrategy(start.tolist(), cfg["sigma0"], options)
            while not strategy.stop():
                candidates = np.asarray(strategy.ask(), dtype=float)
                deltas = problem.batch_delta(candidates)
                strategy.tell(list(candidates), deltas.tolist())
                if progress.step(candidates, deltas):
                    return progress.outcome(self._message(progress, restarts))
                if problem.nfev >= evaluation_cap:
                    return progress.outcome(
                        f"evaluation cap {cfg['max_evaluations']} reached; {self._message(progress, restarts)}",
                        status=MAX_ITERATIONS,
                    )
            reasons = ", ".join(strategy.stop())
            if cfg["restart"] == "none":
                return progress.outcome(f"CMA stopped ({reasons}); {self._message(progress, restarts)}", status=FAILED)
            population = min(2 * strategy.popsize, MAX_POPULATION)
            restarts += 1

    @staticmethod
    def _message(progress: Progress, restarts: int) -> str:
        return f"best Delta {progress.best_delta:.3g} after {progress.iterations} generations, {restarts} restarts"
