"""``nevergrad``: an optimiser of the ``nevergrad`` package on Delta, NGOpt by default.

NGOpt is nevergrad's recommended "wizard": it picks an algorithm (CMA variants, DE, metamodels,
portfolios of them) from the dimension, the budget and the number of parallel workers. The
variables are one bounded ``ng.p.Array`` (the problem's box) initialised at the centre of the box,
with nevergrad's random state seeded from the run's generator. ``optimizer`` names any optimiser
of nevergrad's registry.

Batched asks: nevergrad is told it has ``batch`` workers (``num_workers``), so it may hand out
that many candidates before hearing their losses; each iteration asks for ``batch`` candidates,
evaluates them with one ``problem.batch_delta`` call and tells the losses back. One iteration is
one such batch. The optimiser's budget is ``max_evaluations`` (default 20 000 evaluations):
NGOpt chooses its algorithm by the budget and ``batch``, and the choice decides its speed. For
the paper's 10 unknowns it picks a CMA-based metamodel at 20 000 evaluations in batches of 50
(and up to 200 000 in batches of 200), ~1 ms of its own CPU time per evaluation
(benchmarks/perf/bench_library_loops.py); at 100 000 in batches of 50, and at the paper's 2.4
million in batches of 1, 10 or 200, it picks a portfolio of rescaled NGOpt14 instances, every one of
which is told every loss: 14-70 ms of wall time per evaluation at load 6-8, so a run of the
paper's budget would take hours (extrapolated). The run stops when the best Delta is below ``tol``
(the paper's stop rule), at the iteration cap, the deadline or when the budget is spent.

A compatibility guard (see :func:`_metamodel_guard`): nevergrad 1.0.12's quadratic metamodel,
which NGOpt uses for this dimension and budget, converts a one-element array to a float, which
numpy >= 2.4 refuses with a TypeError. During a run that error is turned into nevergrad's own
``MetaModelFailure``, on which nevergrad falls back to its base optimiser's candidate, as it does
when a metamodel fails to fit. The run's answer is the best candidate evaluated (nevergrad's
recommendation is not evaluated again).
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Iterator
from typing import Any

import numpy as np

from problem.dk import DKProblem
from problem.robot import Robot

from .core.base import MAX_ITERATIONS, MAX_TOLERANCE, Method, MethodError, Outcome, Param, Progress


@contextlib.contextmanager
def _metamodel_guard(nevergrad: Any) -> Iterator[None]:
    """While active, a TypeError inside nevergrad's ``learn_on_k_best`` becomes a
    ``MetaModelFailure`` (see the module docstring); the original function is restored after."""
    from nevergrad.optimization import metamodel, optimizerlib

    original = metamodel.learn_on_k_best

    def guarded(*args: Any, **kwargs: Any) -> Any:
        try:
            return original(*args, **kwargs)
        except TypeError as error:
            raise metamodel.MetaModelFailure(f"metamodel skipped: {error}") from error

    metamodel.learn_on_k_best = optimizerlib.learn_on_k_best = guarded
    try:
        yield
    finally:
        metamodel.learn_on_k_best = optimizerlib.learn_on_k_best = original


#: the largest batch (see the ``batch`` parameter)
MAX_BATCH = 1000


class NevergradOptimizer(Method):
    name = "nevergrad"
    summary = "a nevergrad optimiser on Delta (NGOpt by default), batched ask/tell through the batched Delta"
    iteration_meaning = "batches of `batch` candidates (ask, one batched Delta, tell)"
    default_max_iterations = 2000
    params = {
        "optimizer": Param("NGOpt", "name of the optimiser in nevergrad's registry (e.g. NGOpt, TwoPointsDE, CMA)"),
        # the time limit is checked between batches and one ask/tell costs nevergrad up to ~1 ms
        # (NGOpt, docs/performance.md), so a batch is capped where a limit still cuts within ~1 s
        "batch": Param(50, "candidates asked per iteration (nevergrad's num_workers)", low=1, high=MAX_BATCH),
        "max_evaluations": Param(20_000, "the optimiser's budget in evaluations (NGOpt picks its algorithm by it)",
                                 low=1, high=10**9),
        "tol": Param(MAX_TOLERANCE, "stop when the best Delta is below this", low=0.0, high=MAX_TOLERANCE),
    }

    def setup(self, robot: Robot) -> None:
        import nevergrad  # imported here, timed as setup: the package takes ~2 s to import

        if self.config["optimizer"] not in nevergrad.optimizers.registry:
            raise MethodError(f"nevergrad has no optimiser '{self.config['optimizer']}' (e.g. NGOpt, TwoPointsDE, CMA)")
        self._ng = nevergrad

    def run(self, problem: DKProblem, rng: np.random.Generator, progress: Progress) -> Outcome:
        ng, cfg = self._ng, self.config
        batch = cfg["batch"]
        budget = cfg["max_evaluations"]
        lower, upper = problem.bounds.lower, problem.bounds.upper
        variables = ng.p.Array(init=(lower + upper) / 2, lower=lower, upper=upper)
        variables.random_state = np.random.RandomState(int(rng.integers(2**32)))
        with warnings.catch_warnings(), _metamodel_guard(ng):
            warnings.simplefilter("ignore")  # nevergrad's advice on settings and infinite losses
            optimizer = ng.optimizers.registry[cfg["optimizer"]](
                parametrization=variables, budget=budget, num_workers=batch
            )
            while not progress.should_stop(solved=progress.best_delta < self.tol):
                size = min(batch, budget - optimizer.num_ask)
                if size <= 0:
                    message = f"budget of {budget} evaluations spent; {self._message(progress)}"
                    return progress.outcome(message, status=MAX_ITERATIONS)
                candidates = [optimizer.ask() for _ in range(size)]
                population = np.array([candidate.value for candidate in candidates], dtype=float)
                deltas = problem.batch_delta(population)
                for candidate, delta in zip(candidates, deltas, strict=True):
                    optimizer.tell(candidate, float(delta))
                progress.offer_batch(population, deltas)
                progress.iteration_done()
        return progress.outcome(self._message(progress))

    def _message(self, progress: Progress) -> str:
        return f"{self.config['optimizer']}: best Delta {progress.best_delta:.3g} after {progress.iterations} batches"
