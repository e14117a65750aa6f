"""``scipy-de``: :func:`scipy.optimize.differential_evolution` on Delta.

The objective is evaluated a generation at a time (``vectorized=True``, ``updating="deferred"``,
the only update scheme scipy allows with it) through ``problem.batch_delta``, the bounds are the
problem's box, and the seed comes from the run's generator. ``strategy``, ``popsize`` (scipy's
multiplier: the population is popsize x (6 + n)), ``mutation`` and ``recombination`` are
scipy's, with scipy's defaults. scipy's own convergence test on the spread of the population
is switched off (``tol=atol=0``): the run stops when the best Delta is below ``tol`` (the
paper's stop rule), at the iteration cap, the deadline, or after ``max_evaluations`` residual
evaluations (0: none; checked after each generation), all read in the generation callback.

``polish=False`` (default) keeps it a pure evolutionary method. ``polish=True`` is scipy's
hybrid: after the last generation L-BFGS-B refines the best member on Delta with
finite-difference gradients (its evaluations go through the same counted Delta; the polish is
not an iteration of its own).

One iteration is one generation (scipy's ``nit``); the initial population is evaluated before
the first one.
"""

from __future__ import annotations

import numpy as np

from problem.dk import DKProblem

from .core.base import CONVERGED, MAX_ITERATIONS, MAX_TOLERANCE, Method, Outcome, Param, Progress
from .core.local import random_starts

STRATEGIES = ("best1bin", "rand1bin", "currenttobest1bin", "best2bin", "rand2bin", "randtobest1bin")


class ScipyDE(Method):
    name = "scipy-de"
    summary = "scipy.optimize.differential_evolution on the batched Delta (pure DE, or polished with polish=true)"
    iteration_meaning = "generations"
    default_max_iterations = 20000
    params = {
        "strategy": Param("best1bin", "scipy's DE strategy", STRATEGIES),
        # scipy draws each member's mates by shuffling all members: a generation costs O(members^2)
        # (popsize 1000, 10 000 members: 2 s), and the time limit is checked between generations
        "popsize": Param(15, "population multiplier: popsize x (6 + n) members", low=1, high=100),
        "mutation": Param(0.5, "differential weight F (scipy needs F < 2; no dithering)", low=0.0, high=1.99),
        "recombination": Param(0.7, "crossover probability CR", low=0.0, high=1.0),
        "polish": Param(False, "refine the best member with L-BFGS-B at the end (scipy's hybrid)"),
        "max_evaluations": Param(0, "stop after this many residual evaluations (0: no evaluation cap)", low=0),
        "tol": Param(MAX_TOLERANCE, "stop when the best Delta is below this", low=0.0, high=MAX_TOLERANCE),
    }

    def run(self, problem: DKProblem, rng: np.random.Generator, progress: Progress) -> Outcome:
        cfg = self.config
        evaluation_cap = cfg["max_evaluations"] or np.inf
        capped = False

        def deltas(columns: np.ndarray) -> np.ndarray:
            # scipy passes the members as columns (N, S); a single point (the polish) as (N,)
            population = np.atleast_2d(np.asarray(columns, dtype=float).T)
            values = problem.batch_delta(population)
            progress.offer_batch(population, values)
            return values if np.ndim(columns) > 1 else values[0]

        def generation_done(intermediate_result) -> None:
            nonlocal capped
            progress.iteration_done()
            capped = problem.nfev >= evaluation_cap
            if capped or progress.should_stop(solved=progress.best_delta < self.tol):
                raise StopIteration

        from scipy.optimize import differential_evolution  # ~0.6 s to import: only when a run starts

        differential_evolution(
            deltas,
            list(zip(problem.bounds.lower, problem.bounds.upper, strict=True)),
            strategy=cfg["strategy"],
            maxiter=progress.max_iterations,
            popsize=cfg["popsize"],
            mutation=cfg["mutation"],
            recombination=cfg["recombination"],
            tol=0.0,
            atol=0.0,
            polish=cfg["polish"],
            # uniform in the bounds from the run's generator, like the GAs' initial population
            # (scipy's default is a Latin hypercube from its own generator)
            init=random_starts(problem, rng, cfg["popsize"] * problem.n_unknowns),
            rng=np.random.default_rng(int(rng.integers(2**63))),
            callback=generation_done,
            vectorized=True,
            updating="deferred",
        )
        message = f"best Delta {progress.best_delta:.3g} after {progress.iterations} generations"
        if capped:
            capped_message = f"evaluation cap {cfg['max_evaluations']} reached; {message}"
            return progress.outcome(capped_message, status=MAX_ITERATIONS)
        if cfg["polish"] and progress.best_delta < self.tol:
            return progress.outcome(f"{message}, polished", status=CONVERGED)
        if progress.stop_reason is None:
            progress.should_stop(solved=progress.best_delta < self.tol)
        return progress.outcome(message)
